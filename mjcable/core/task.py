"""Tasks: plain data loaded from `tasks/*.toml`, validated field by field.

A task is a cable (its physical parameters and N), an initial shape at rest and a desired shape,
each N points in metres spaced evenly along the cable (:mod:`mjcable.core.shape_rules` says what
that allows), and a setup that says which end-effector degrees of freedom the planner may use.
An optional `[plant]` table says how the simulated cable differs from what a planner assumes; an
optional `[benchmark]` table (:class:`BenchmarkInfo`) says how a generated task was made.

Every problem is reported as a :class:`~mjcable.errors.TaskError` whose message names the file
and the field, e.g. ``tasks/x.toml: cable.length: expected a number > 0, got -1.0``
(:mod:`mjcable.core.task_schema` reads the fields).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core.geometry import poses_from_shape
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

#: The statics a benchmark task can be made on (mjcable.experiments.benchgen.MODELS).
BENCHMARK_MODELS = ("mass-spring", "mujoco", "mujoco-paper-ends")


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

    def material(self) -> dict[str, float]:
        """The physical parameters a MuJoCo cable is built from (length, diameter, E, density)."""
        return {
            "length": self.length,
            "diameter": self.diameter,
            "youngs_modulus": self.youngs_modulus,
            "linear_density": self.linear_density,
        }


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
    #: How the simulated cable differs from what a planner assumes (the file's `[plant]` table).
    mismatch: PlantMismatch = PlantMismatch()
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

    def with_mismatch(self, mismatch: PlantMismatch) -> Task:
        return replace(self, mismatch=mismatch)


def task_from_dict(data: dict, source: str = "<task>") -> Task:
    """Validate a parsed TOML document and build a :class:`Task` (:mod:`mjcable.core.task_schema`).
    Raises :class:`TaskError` naming `source` and the field."""
    from mjcable.core.task_schema import read_task

    return read_task(data, source)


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
    if not task.mismatch.is_nominal:
        p = task.mismatch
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
