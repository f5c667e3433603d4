"""Tasks: plain data loaded from `tasks/*.toml`, validated field by field.

A task is a cable (its physical parameters and N), an initial shape at rest and a desired shape,
each N points in metres, adjacent points `length / (N - 1)` apart, and a setup that says which
end-effector degrees of freedom the planner may use. An optional `[plant]` table says how the
simulated cable differs from what a planner assumes.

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

from mjcable import workspace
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

#: Adjacent points must be l_s apart within this fraction of l_s (0.5 %). Shapes made by
#: `mjcable make-tasks` are inextensible equilibria, exact to round-off.
SPACING_RTOL = 5e-3

#: How closely the desired first point (BIDeform) or first two points (UIDeform) must equal the
#: initial ones, in metres: a clamped end cannot move them.
CLAMP_ATOL = 1e-6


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

    @property
    def dof(self) -> np.ndarray:
        """(2, 3) bool mask of the end-effector coordinates the planner may move."""
        return SETUP_DOF[self.setup]

    def with_plant(self, plant: PlantMismatch) -> Task:
        return replace(self, plant=plant)


# ---------------------------------------------------------------------------------------------
# Field readers: each raises TaskError naming `source` and the dotted field.

_SCHEMA_TOP = {"name", "setup", "description", "cable", "shape", "plant", "expect_unreachable"}
_SCHEMA_CABLE = {"length", "points", "diameter", "youngs_modulus", "damping", "linear_density"}
_SCHEMA_SHAPE = {"initial", "desired"}
_SCHEMA_PLANT = {"bending_scale", "natural_curvature", "stiffness_scatter", "seed"}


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


def _string(data: dict, key: str, src: str, default: str | None = None) -> str:
    if key not in data:
        if default is not None:
            return default
        raise TaskError(src, key, "missing field (expected a string)")
    value = data[key]
    if not isinstance(value, str):
        raise TaskError(src, key, f"expected a string, got {_kind(value)}")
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
    out = np.empty((n, 2))
    for i, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != 2:
            raise TaskError(src, f"{where}[{i}]", f"expected a row [x, y], got {_kind(row)}")
        for j, value in enumerate(row):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TaskError(src, f"{where}[{i}][{j}]", f"expected a number, got {_kind(value)}")
            if not math.isfinite(value):
                raise TaskError(src, f"{where}[{i}][{j}]", f"expected a finite number, got {value}")
            out[i, j] = value
    return out


def _check_spacing(points: np.ndarray, l_s: float, where: str, src: str) -> None:
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    bad = np.flatnonzero(np.abs(gaps - l_s) > SPACING_RTOL * l_s)
    if bad.size:
        i = int(bad[0])
        raise TaskError(
            src,
            where,
            f"points {i} and {i + 1} are {gaps[i] * 1e3:.3f} mm apart; expected "
            f"length/(points-1) = {l_s * 1e3:.3f} mm within {SPACING_RTOL:.1%}",
        )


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
    l_s = cable.segment_length
    _check_spacing(initial, l_s, "shape.initial", src)
    _check_spacing(desired, l_s, "shape.desired", src)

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
    )


def _check_reachable_by_construction(
    setup: str, initial: np.ndarray, desired: np.ndarray, unreachable: bool, src: str
) -> None:
    """A clamped end cannot move: UIDeform keeps c1 and c2, BIDeform keeps c1 (it may rotate)."""
    if setup == "BMDeform":
        return
    if np.linalg.norm(desired[0] - initial[0]) > CLAMP_ATOL:
        raise TaskError(
            src,
            "shape.desired[0]",
            f"{setup} clamps the first cable point at ({initial[0, 0]:.4f}, {initial[0, 1]:.4f}); "
            f"the desired shape starts at ({desired[0, 0]:.4f}, {desired[0, 1]:.4f})",
        )
    if setup == "UIDeform" and np.linalg.norm(desired[1] - initial[1]) > CLAMP_ATOL:
        if unreachable:
            return
        raise TaskError(
            src,
            "shape.desired[1]",
            "UIDeform holds end 1 fixed, so the desired second point must equal the initial "
            "one (set expect_unreachable = true to run it anyway and measure the best error)",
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

    def rows(points: np.ndarray) -> str:
        body = ",\n".join(f"  [{x!r}, {y!r}]" for x, y in points.tolist())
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
        "",
    ]
    return "\n".join(lines)


def _toml_str(value: str) -> str:
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def find_tasks(directory: str | Path) -> list[Path]:
    """The task files directly in `directory`, sorted by name."""
    return sorted(Path(directory).glob("*.toml"))
