"""Tasks: plain data loaded from `tasks/*.toml`, validated field by field.

A task is a cable (its physical parameters and N), an initial shape at rest and a desired shape,
each N points in metres spaced evenly along the cable (see :func:`shortest_chord` for what that
allows), and a setup that says which end-effector degrees of freedom the planner may use. An
optional `[plant]` table says how the simulated cable differs from what a planner assumes; an
optional `[benchmark]` table (:class:`BenchmarkInfo`) says how a generated task was made.

Every problem is reported as a :class:`~mjcable.errors.TaskError` whose message names the file
and the field, e.g. ``tasks/x.toml: cable.length: expected a number > 0, got -1.0``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core import workspace
from mjcable.core.geometry import poses_from_shape, segment_angles, self_intersects
from mjcable.errors import TaskError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SETUPS = ("UIDeform", "BIDeform", "BMDeform")

#: Which end-effector coordinates (x, y, phi) each setup lets the planner move, per end.
#: UIDeform: end 1 fully fixed; BIDeform: end 1 may only rotate; BMDeform: both ends 3-DoF.
SETUP_DOF = {
    "UIDeform": np.array([[False, False, False], [True, True, True]]),
    "BIDeform": np.array([[False, False, True], [True, True, True]]),
    "BMDeform": np.array([[True, True, True], [True, True, True]]),
}

#: No chord (the distance between adjacent points) may exceed l_s by more than this fraction
#: (0.5 %): points spaced by l_s along the cable are at most l_s apart, and the shapes made by
#: `mjcable make-tasks` are inextensible, exact to round-off.
SPACING_RTOL = 5e-3

#: The tightest bend a task's cable may take, as two limits (:func:`curvature_limit`): a radius
#: of MIN_BEND_DIAMETERS diameters (bending strain d / 2R = 10 %: an elastic cable kinks or yields
#: before), and at most MAX_TURN_PER_CHORD rad of turning between adjacent points (beyond a
#: quarter turn the N points no longer say which way the cable ran between them, and the
#: planners, Algorithm 1 and the metrics, which all join the points by straight chords, would
#: see another cable). For the shipped cables (L = 0.70 m and 0.50 m, N = 10, d = 4 mm) the
#: second limit binds: 20.2 /m and 28.3 /m, chords down to 90.0 % of l_s.
MIN_BEND_DIAMETERS = 5.0
MAX_TURN_PER_CHORD = math.pi / 2

#: How closely the desired first point (UIDeform, BIDeform) must equal the initial one, and the
#: desired second point the initial one for the N-point model's rigid first segment, in metres.
CLAMP_ATOL = 1e-6

#: UIDeform on a cable finer than N points: how far the desired start tangent may differ from the
#: initial one, rad. The tangent at c1 is estimated from the first two chord angles,
#: (3 a_1 - a_2) / 2, exact on a circular arc; on a curve whose curvature changes at a rate
#: kappa' it is off by kappa' l_s^2 / 3. In an elastica kappa' = F_perp / EI (the internal
#: force across the cable), so two shapes with F_perp / EI up to 3 * tol / (2 l_s^2) each pass:
#: 37 /m^2 at L = 0.70 m, N = 10 (half the clamped-clamped buckling load 4 pi^2 / L^2).
#: Measured on 150 UIDeform tasks made on the 20-capsule chain (`make-benchmark --model mujoco`):
#: at most 0.043 rad (the estimate itself is off by up to 0.16 rad there, alike in both
#: shapes). Tighter than the smallest end-1 turn of the shipped UIDeform TC2/4/6 (0.22 rad,
#: which the estimate reads as 0.28 rad on the N-point model), which must stay refused.
START_TANGENT_ATOL = 0.15

#: How closely given grasp poses (``shape.initial_poses``, ``benchmark.generating_poses``) must
#: hold their shape's end points, m (the shape model's stiff end spring gives way by micrometres).
POSE_ATOL = 1e-5
#: The statics a benchmark task can be made on (mjcable.experiments.benchgen.MODELS).
BENCHMARK_MODELS = ("mass-spring", "mujoco")


@dataclass(frozen=True)
class Cable:
    """Physical cable parameters (SI units)."""

    length: float  # m
    points: int  # N
    diameter: float  # m
    youngs_modulus: float  # Pa
    damping: float  # k_d, N s/m
    linear_density: float  # kg/m; the paper gives no mass

    @property
    def segment_length(self) -> float:
        """l_s = L / (N - 1)."""
        return self.length / (self.points - 1)

    @property
    def area(self) -> float:
        return math.pi * self.diameter**2 / 4.0

    @property
    def second_moment(self) -> float:
        """I = pi d^4 / 64."""
        return math.pi * self.diameter**4 / 64.0

    @property
    def bending_rigidity(self) -> float:
        """Continuum E*I in N m^2."""
        return self.youngs_modulus * self.second_moment


def curvature_limit(cable: Cable) -> float:
    """The tightest curvature (1/m) a task's shape may have: see MIN_BEND_DIAMETERS."""
    return min(
        1.0 / (MIN_BEND_DIAMETERS * cable.diameter), MAX_TURN_PER_CHORD / cable.segment_length
    )


def shortest_chord(cable: Cable) -> float:
    """The shortest distance (m) between two points l_s apart along a cable that bends no
    tighter than :func:`curvature_limit`: the chord of an arc of that curvature,
    2 sin(kappa l_s / 2) / kappa. By Schur's comparison theorem no curve of length l_s with
    |curvature| <= kappa (and kappa l_s <= pi) has a shorter chord."""
    kappa, l_s = curvature_limit(cable), cable.segment_length
    return 2.0 * math.sin(0.5 * kappa * l_s) / kappa


def start_tangent(points: np.ndarray) -> float:
    """The cable's direction at its first point, rad, estimated as (3 a_1 - a_2) / 2 from the
    first two chord angles (exact for points on a circular arc)."""
    a = segment_angles(points[:3])
    return float(1.5 * a[0] - 0.5 * a[1])


@dataclass(frozen=True)
class PlantMismatch:
    """How the simulated cable differs from a planner's assumptions (the optional `[plant]`)."""

    bending_scale: float = 1.0  # multiplies every bending stiffness
    natural_curvature: float = 0.0  # rest angle per joint, rad
    stiffness_scatter: float = 0.0  # +- fraction, drawn uniformly per joint
    seed: int = 0

    @property
    def is_nominal(self) -> bool:
        return (
            self.bending_scale == 1.0
            and self.natural_curvature == 0.0
            and self.stiffness_scatter == 0.0
        )

    def joint_factors(self, joints: int) -> np.ndarray:
        """Per-joint stiffness multipliers: bending_scale * (1 + U(-s, s)), from `seed`."""
        rng = np.random.default_rng(self.seed)
        scatter = rng.uniform(-self.stiffness_scatter, self.stiffness_scatter, size=joints)
        return self.bending_scale * (1.0 + scatter)


@dataclass(frozen=True)
class BenchmarkInfo:
    """How a generated task was made (the optional `[benchmark]` table;
    mjcable.experiments.benchgen). Planners never see it: the generating poses are for the oracle
    only."""

    family: str
    model: str  # the statics it was generated on, one of BENCHMARK_MODELS
    seed: int  # this task's own seed
    path_length_m: float  # gripper translation along the path, both ends summed
    path_length_rad: float  # |dphi| along the path, both ends summed
    max_joint_bend: float  # rad, largest |theta_j - theta_{j-1}| of the N points on the path
    min_slack: float  # 1 - (largest end distance along the path) / L
    #: (K, 6) waypoints (x1, y1, phi1, x2, y2, phi2), joined by straight lines; None if absent.
    generating_poses: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """The table as :func:`task_from_dict` reads it."""
        data: dict[str, Any] = {
            "family": self.family,
            "model": self.model,
            "seed": self.seed,
            "path_length_m": self.path_length_m,
            "path_length_rad": self.path_length_rad,
            "max_joint_bend": self.max_joint_bend,
            "min_slack": self.min_slack,
        }
        if self.generating_poses is not None:
            data["generating_poses"] = self.generating_poses.tolist()
        return data


@dataclass(frozen=True)
class Task:
    name: str
    setup: str
    description: str
    cable: Cable
    initial: np.ndarray = field(repr=False)  # (N, 2)
    desired: np.ndarray = field(repr=False)  # (N, 2)
    plant: PlantMismatch = PlantMismatch()
    #: True for tasks shipped to show a setup's limits (UIDeform TC2/4/6): the desired shape
    #: breaks the setup's clamp, so the run is expected to fail and report the best error.
    expect_unreachable: bool = False
    source: str = "<task>"
    benchmark: BenchmarkInfo | None = None
    #: (2, 3) the grasp poses the initial shape is at rest at, where the shape alone does not
    #: say (a cable finer than N points: its end tangents are not the end chords); else None.
    initial_poses: np.ndarray | None = field(default=None, repr=False)

    @property
    def dof(self) -> np.ndarray:
        """(2, 3) bool mask of the end-effector coordinates the planner may move."""
        return SETUP_DOF[self.setup]

    def grasp_poses(self) -> np.ndarray:
        """(2, 3) the poses that hold the initial shape: `initial_poses` where given, else the
        end chords' (:func:`~mjcable.core.geometry.poses_from_shape`, exact for the N-point
        model)."""
        if self.initial_poses is not None:
            return self.initial_poses.copy()
        return poses_from_shape(self.initial)

    def with_plant(self, plant: PlantMismatch) -> Task:
        return replace(self, plant=plant)


# ---------------------------------------------------------------------------------------------
# Field readers: each raises TaskError naming `source` and the dotted field.

_SCHEMA_TOP = {
    "name",
    "setup",
    "description",
    "cable",
    "shape",
    "plant",
    "expect_unreachable",
    "benchmark",
}
_SCHEMA_CABLE = {"length", "points", "diameter", "youngs_modulus", "damping", "linear_density"}
_SCHEMA_SHAPE = {"initial", "desired", "initial_poses"}
_SCHEMA_PLANT = {"bending_scale", "natural_curvature", "stiffness_scatter", "seed"}
_SCHEMA_BENCHMARK = {
    "family",
    "model",
    "seed",
    "path_length_m",
    "path_length_rad",
    "max_joint_bend",
    "min_slack",
    "generating_poses",
}


def _table(data: dict, key: str, src: str, required: bool = True) -> dict:
    if key not in data:
        if required:
            raise TaskError(src, key, "missing table")
        return {}
    value = data[key]
    if not isinstance(value, dict):
        raise TaskError(src, key, f"expected a table [{key}], got {_kind(value)}")
    return value


def _unknown(data: dict, allowed: set[str], prefix: str, src: str) -> None:
    for key in data:
        if key not in allowed:
            where = f"{prefix}{key}"
            raise TaskError(src, where, f"unknown field (allowed: {', '.join(sorted(allowed))})")


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, (list, tuple)):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"{type(value).__name__} ({value!r})"


def _number(
    data: dict,
    key: str,
    src: str,
    prefix: str,
    *,
    lower: float | None = None,
    strict: bool = True,
    upper: float | None = None,
    default: float | None = None,
) -> float:
    where = f"{prefix}{key}"
    if key not in data:
        if default is not None:
            return default
        raise TaskError(src, where, "missing field (expected a number)")
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskError(src, where, f"expected a number, got {_kind(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise TaskError(src, where, f"expected a finite number, got {value}")
    if lower is not None and (value <= lower if strict else value < lower):
        raise TaskError(
            src, where, f"expected a number {'>' if strict else '>='} {lower}, got {value}"
        )
    if upper is not None and value >= upper:
        raise TaskError(src, where, f"expected a number < {upper}, got {value}")
    return value


def _integer(
    data: dict, key: str, src: str, prefix: str, lower: int, default: int | None = None
) -> int:
    where = f"{prefix}{key}"
    if key not in data:
        if default is not None:
            return default
        raise TaskError(src, where, "missing field (expected an integer)")
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise TaskError(src, where, f"expected an integer, got {_kind(value)}")
    if value < lower:
        raise TaskError(src, where, f"expected an integer >= {lower}, got {value}")
    return value


def _string(data: dict, key: str, src: str, default: str | None = None, prefix: str = "") -> str:
    where = f"{prefix}{key}"
    if key not in data:
        if default is not None:
            return default
        raise TaskError(src, where, "missing field (expected a string)")
    value = data[key]
    if not isinstance(value, str):
        raise TaskError(src, where, f"expected a string, got {_kind(value)}")
    return value


def _points(data: dict, key: str, src: str, n: int) -> np.ndarray:
    where = f"shape.{key}"
    if key not in data:
        raise TaskError(src, where, f"missing field (expected {n} rows [x, y])")
    rows = data[key]
    if not isinstance(rows, list):
        raise TaskError(src, where, f"expected an array of {n} rows [x, y], got {_kind(rows)}")
    if len(rows) != n:
        raise TaskError(src, where, f"expected {n} rows (cable.points), got {len(rows)}")
    return _rows(rows, where, src, 2)


def _rows(rows: Any, where: str, src: str, width: int, minimum: int = 0) -> np.ndarray:
    """An array of rows of `width` finite numbers (at least `minimum` rows)."""
    what = "[x, y]" if width == 2 else f"of {width} numbers"
    if not isinstance(rows, list):
        raise TaskError(src, where, f"expected an array of rows {what}, got {_kind(rows)}")
    if len(rows) < minimum:
        raise TaskError(src, where, f"expected at least {minimum} rows, got {len(rows)}")
    out = np.empty((len(rows), width))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            raise TaskError(src, f"{where}[{i}]", f"expected a row {what}, got {_kind(row)}")
        for j, value in enumerate(row):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TaskError(src, f"{where}[{i}][{j}]", f"expected a number, got {_kind(value)}")
            if not math.isfinite(value):
                raise TaskError(src, f"{where}[{i}][{j}]", f"expected a finite number, got {value}")
            out[i, j] = value
    return out


def _check_shape(points: np.ndarray, cable: Cable, where: str, src: str) -> None:
    """N points evenly spaced along a cable of length L: no chord longer than l_s (within
    SPACING_RTOL), none shorter than :func:`shortest_chord`, and no chords crossing."""
    l_s = cable.segment_length
    shortest = shortest_chord(cable)
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    bad = np.flatnonzero((gaps > (1.0 + SPACING_RTOL) * l_s) | (gaps < shortest))
    if bad.size:
        i = int(bad[0])
        radius = 1.0 / curvature_limit(cable)
        raise TaskError(
            src,
            where,
            f"points {i} and {i + 1} are {gaps[i] * 1e3:.3f} mm apart; expected at most "
            f"length/(points-1) = {l_s * 1e3:.3f} mm (+{SPACING_RTOL:.1%}) and at least "
            f"{shortest * 1e3:.3f} mm (the chord of a bend of radius {radius * 1e3:.1f} mm, "
            f"the tightest allowed)",
        )
    if self_intersects(points):
        raise TaskError(src, where, "the cable crosses itself (two non-adjacent chords meet)")


# ---------------------------------------------------------------------------------------------


def task_from_dict(data: dict, source: str = "<task>") -> Task:
    """Validate a parsed TOML document and build a :class:`Task`. Raises :class:`TaskError`."""
    src = source
    if not isinstance(data, dict):
        raise TaskError(src, "", f"expected a TOML document (a table), got {_kind(data)}")
    _unknown(data, _SCHEMA_TOP, "", src)
    name = _string(data, "name", src)
    if not name.strip():
        raise TaskError(src, "name", "expected a non-empty string")
    setup = _string(data, "setup", src)
    if setup not in SETUPS:
        raise TaskError(src, "setup", f"expected one of {', '.join(SETUPS)}, got {setup!r}")
    description = _string(data, "description", src, default="")
    unreachable = data.get("expect_unreachable", False)
    if not isinstance(unreachable, bool):
        raise TaskError(
            src, "expect_unreachable", f"expected true or false, got {_kind(unreachable)}"
        )

    c = _table(data, "cable", src)
    _unknown(c, _SCHEMA_CABLE, "cable.", src)
    cable = Cable(
        length=_number(c, "length", src, "cable.", lower=0.0),
        points=_integer(c, "points", src, "cable.", lower=5),
        diameter=_number(c, "diameter", src, "cable.", lower=0.0),
        youngs_modulus=_number(c, "youngs_modulus", src, "cable.", lower=0.0),
        damping=_number(c, "damping", src, "cable.", lower=0.0, strict=False),
        linear_density=_number(c, "linear_density", src, "cable.", lower=0.0),
    )
    if cable.diameter >= cable.segment_length:
        raise TaskError(
            src,
            "cable.diameter",
            f"expected less than the segment length length/(points-1) = "
            f"{cable.segment_length:.4g} m, got {cable.diameter}",
        )

    s = _table(data, "shape", src)
    _unknown(s, _SCHEMA_SHAPE, "shape.", src)
    initial = _points(s, "initial", src, cable.points)
    desired = _points(s, "desired", src, cable.points)
    _check_shape(initial, cable, "shape.initial", src)
    _check_shape(desired, cable, "shape.desired", src)
    initial_poses = None
    if "initial_poses" in s:
        initial_poses = _initial_poses(s["initial_poses"], initial, cable, src)

    p = _table(data, "plant", src, required=False)
    _unknown(p, _SCHEMA_PLANT, "plant.", src)
    plant = PlantMismatch(
        bending_scale=_number(p, "bending_scale", src, "plant.", lower=0.0, default=1.0),
        natural_curvature=_number(p, "natural_curvature", src, "plant.", default=0.0),
        stiffness_scatter=_number(
            p, "stiffness_scatter", src, "plant.", lower=0.0, strict=False, upper=1.0, default=0.0
        ),
        seed=_integer(p, "seed", src, "plant.", lower=0, default=0),
    )
    if abs(plant.natural_curvature) >= math.pi / 2:
        raise TaskError(src, "plant.natural_curvature", "expected |value| < pi/2 rad per joint")

    _check_reachable_by_construction(setup, initial, desired, unreachable, src)
    for where, pts in (("shape.initial", initial), ("shape.desired", desired)):
        bad = workspace.first_point_outside(pts)
        if bad is not None:
            raise TaskError(
                src,
                f"{where}[{bad}]",
                f"point ({pts[bad, 0]:.3f}, {pts[bad, 1]:.3f}) m is outside the arms' workspace "
                f"{workspace.describe()}",
            )
    benchmark = None
    if "benchmark" in data:
        benchmark = _benchmark(_table(data, "benchmark", src), setup, initial, desired, src)
    return Task(
        name=name,
        setup=setup,
        description=description,
        cable=cable,
        initial=initial,
        desired=desired,
        plant=plant,
        expect_unreachable=unreachable,
        source=src,
        benchmark=benchmark,
        initial_poses=initial_poses,
    )


def _initial_poses(rows: Any, initial: np.ndarray, cable: Cable, src: str) -> np.ndarray:
    """Two rows (x, y, phi) at the initial shape's ends, each phi within kappa_max l_s / 2 of
    its end chord: a cable bending no tighter than :func:`curvature_limit` turns by no more
    than that between its end and the middle of its end chord."""
    where = "shape.initial_poses"
    poses = _rows(rows, where, src, 3, minimum=2)
    if len(poses) != 2:
        raise TaskError(src, where, f"expected 2 rows [x, y, phi], got {len(poses)}")
    chords = poses_from_shape(initial)
    limit = 0.5 * curvature_limit(cable) * cable.segment_length
    for end, point in ((0, initial[0]), (1, initial[-1])):
        if np.linalg.norm(poses[end, :2] - point) > POSE_ATOL:
            raise TaskError(
                src,
                f"{where}[{end}]",
                f"({poses[end, 0]:.4f}, {poses[end, 1]:.4f}) does not hold the initial shape's "
                f"end ({point[0]:.4f}, {point[1]:.4f})",
            )
        turn = (poses[end, 2] - chords[end, 2] + math.pi) % (2.0 * math.pi) - math.pi
        if abs(turn) > limit:
            raise TaskError(
                src,
                f"{where}[{end}][2]",
                f"phi differs from the end chord's direction by {turn:.3f} rad; a cable within "
                f"the curvature limit allows {limit:.3f} rad",
            )
    return poses


def _benchmark(
    b: dict, setup: str, initial: np.ndarray, desired: np.ndarray, src: str
) -> BenchmarkInfo:
    _unknown(b, _SCHEMA_BENCHMARK, "benchmark.", src)
    family = _string(b, "family", src, prefix="benchmark.")
    if not family.strip():
        raise TaskError(src, "benchmark.family", "expected a non-empty string")
    model = _string(b, "model", src, prefix="benchmark.")
    if model not in BENCHMARK_MODELS:
        raise TaskError(
            src, "benchmark.model", f"expected one of {', '.join(BENCHMARK_MODELS)}, got {model!r}"
        )

    def measure(key: str, upper: float | None = None) -> float:
        return _number(b, key, src, "benchmark.", lower=0.0, strict=False, upper=upper)

    info = BenchmarkInfo(
        family=family,
        model=model,
        seed=_integer(b, "seed", src, "benchmark.", lower=0),
        path_length_m=measure("path_length_m"),
        path_length_rad=measure("path_length_rad"),
        max_joint_bend=measure("max_joint_bend"),
        min_slack=measure("min_slack", upper=1.0),
    )
    if "generating_poses" not in b:
        return info
    poses = _rows(b["generating_poses"], "benchmark.generating_poses", src, 6, minimum=2)
    where = "benchmark.generating_poses"
    for row, shape, label in ((0, initial, "initial"), (len(poses) - 1, desired, "desired")):
        for end, point in ((0, shape[0]), (1, shape[-1])):
            if np.linalg.norm(poses[row, 3 * end : 3 * end + 2] - point) > POSE_ATOL:
                raise TaskError(
                    src,
                    f"{where}[{row}]",
                    f"end {end + 1} at ({poses[row, 3 * end]:.4f}, {poses[row, 3 * end + 1]:.4f})"
                    f" does not hold the {label} shape's end ({point[0]:.4f}, {point[1]:.4f})",
                )
    held = np.flatnonzero(~SETUP_DOF[setup].ravel())
    moved = np.flatnonzero(np.any(poses[:, held] != poses[0, held], axis=1))
    if moved.size:
        raise TaskError(src, f"{where}[{int(moved[0])}]", f"moves a coordinate {setup} holds fixed")
    return replace(info, generating_poses=poses)


def _check_reachable_by_construction(
    setup: str, initial: np.ndarray, desired: np.ndarray, unreachable: bool, src: str
) -> None:
    """A clamped end cannot move: BIDeform keeps c1 (it may rotate), UIDeform c1 and the
    cable's tangent there. On the N-point model the tangent is the first chord, so c2 stays
    put; on a finer cable c2 moves as the cable bends, and the start tangent is compared
    (:func:`start_tangent`, within START_TANGENT_ATOL)."""
    if setup == "BMDeform":
        return
    if np.linalg.norm(desired[0] - initial[0]) > CLAMP_ATOL:
        raise TaskError(
            src,
            "shape.desired[0]",
            f"{setup} clamps the first cable point at ({initial[0, 0]:.4f}, {initial[0, 1]:.4f}); "
            f"the desired shape starts at ({desired[0, 0]:.4f}, {desired[0, 1]:.4f})",
        )
    if setup != "UIDeform" or unreachable:
        return
    if np.linalg.norm(desired[1] - initial[1]) <= CLAMP_ATOL:
        return
    turn = start_tangent(desired) - start_tangent(initial)
    turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
    if abs(turn) > START_TANGENT_ATOL:
        raise TaskError(
            src,
            "shape.desired[1]",
            f"UIDeform holds end 1 fixed, but the desired shape leaves it turned by {turn:.3f} "
            f"rad (allowed: {START_TANGENT_ATOL} rad for a cable finer than N points; set "
            "expect_unreachable = true to run it anyway and measure the best error)",
        )


def load_task(path: str | Path) -> Task:
    """Read and validate one task file."""
    path = Path(path)
    src = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise TaskError(src, "", "no such file") from None
    except IsADirectoryError:
        raise TaskError(src, "", "is a directory, expected a .toml file") from None
    except UnicodeDecodeError as exc:
        raise TaskError(src, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise TaskError(src, "", f"cannot read ({exc.strerror})") from None
    return load_task_text(text, src)


def load_task_text(text: str, source: str = "<task>") -> Task:
    """Parse and validate a task file's text; `source` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskError(source, "", f"invalid TOML: {exc}") from None
    return task_from_dict(data, source)


def task_to_toml(task: Task) -> str:
    """Write a task as TOML in the schema :func:`load_task` reads (full float precision)."""

    def rows(values: np.ndarray) -> str:
        body = ",\n".join("  [" + ", ".join(repr(v) for v in row) + "]" for row in values.tolist())
        return f"[\n{body},\n]"

    c = task.cable
    lines = [
        f"name = {_toml_str(task.name)}",
        f"setup = {_toml_str(task.setup)}",
        f"description = {_toml_str(task.description)}",
    ]
    if task.expect_unreachable:
        lines.append("expect_unreachable = true")
    lines += [
        "",
        "[cable]",
        f"length = {c.length!r}",
        f"points = {c.points}",
        f"diameter = {c.diameter!r}",
        f"youngs_modulus = {c.youngs_modulus!r}",
        f"damping = {c.damping!r}",
        f"linear_density = {c.linear_density!r}",
    ]
    if not task.plant.is_nominal:
        p = task.plant
        lines += [
            "",
            "[plant]",
            f"bending_scale = {p.bending_scale!r}",
            f"natural_curvature = {p.natural_curvature!r}",
            f"stiffness_scatter = {p.stiffness_scatter!r}",
            f"seed = {p.seed}",
        ]
    lines += [
        "",
        "[shape]",
        f"initial = {rows(task.initial)}",
        f"desired = {rows(task.desired)}",
    ]
    if task.initial_poses is not None:
        lines.append(f"initial_poses = {rows(task.initial_poses)}")
    if task.benchmark is not None:
        b = task.benchmark
        lines += [
            "",
            "[benchmark]",
            f"family = {_toml_str(b.family)}",
            f"model = {_toml_str(b.model)}",
            f"seed = {b.seed}",
            f"path_length_m = {b.path_length_m!r}",
            f"path_length_rad = {b.path_length_rad!r}",
            f"max_joint_bend = {b.max_joint_bend!r}",
            f"min_slack = {b.min_slack!r}",
        ]
        if b.generating_poses is not None:
            lines.append(f"generating_poses = {rows(b.generating_poses)}")
    lines.append("")
    return "\n".join(lines)


def _toml_str(value: str) -> str:
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def find_tasks(directory: str | Path) -> list[Path]:
    """The task files directly in `directory`, sorted by name."""
    return sorted(Path(directory).glob("*.toml"))
