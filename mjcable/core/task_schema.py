"""Reading a task document: every table and field checked, each problem a
:class:`~mjcable.errors.TaskError` naming the file and the dotted field, e.g.
``tasks/x.toml: cable.length: expected a number > 0, got -1.0``."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from mjcable.core.geometry import poses_from_shape, wrap_angle_low
from mjcable.core.shape_rules import (
    POSE_ATOL,
    check_clamps,
    check_shape,
    curvature_limit,
)
from mjcable.core.task import (
    BENCHMARK_MODELS,
    SETUP_DOF,
    SETUPS,
    BenchmarkInfo,
    Cable,
    PlantMismatch,
    Task,
)
from mjcable.errors import TaskError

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


def read_task(data: dict, source: str = "<task>") -> Task:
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
    cable = _read_cable(_table(data, "cable", src), src)
    initial, desired, initial_poses = _read_shapes(_table(data, "shape", src), cable, src)
    plant = _read_mismatch(_table(data, "plant", src, required=False), src)
    check_clamps(setup, initial, desired, unreachable, src)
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
        mismatch=plant,
        expect_unreachable=unreachable,
        source=src,
        benchmark=benchmark,
        initial_poses=initial_poses,
    )


def _read_cable(c: dict, src: str) -> Cable:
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
    return cable


def _read_shapes(
    s: dict, cable: Cable, src: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The `[shape]` table: the initial and desired points, and the optional grasp poses."""
    _unknown(s, _SCHEMA_SHAPE, "shape.", src)
    initial = _points(s, "initial", src, cable.points)
    desired = _points(s, "desired", src, cable.points)
    check_shape(initial, cable, "shape.initial", src)
    check_shape(desired, cable, "shape.desired", src)
    initial_poses = None
    if "initial_poses" in s:
        initial_poses = _initial_poses(s["initial_poses"], initial, cable, src)
    return initial, desired, initial_poses


def _read_mismatch(p: dict, src: str) -> PlantMismatch:
    """The optional `[plant]` table: how the simulated cable differs from the nominal one."""
    _unknown(p, _SCHEMA_PLANT, "plant.", src)
    mismatch = PlantMismatch(
        bending_scale=_number(p, "bending_scale", src, "plant.", lower=0.0, default=1.0),
        natural_curvature=_number(p, "natural_curvature", src, "plant.", default=0.0),
        stiffness_scatter=_number(
            p, "stiffness_scatter", src, "plant.", lower=0.0, strict=False, upper=1.0, default=0.0
        ),
        seed=_integer(p, "seed", src, "plant.", lower=0, default=0),
    )
    if abs(mismatch.natural_curvature) >= math.pi / 2:
        raise TaskError(src, "plant.natural_curvature", "expected |value| < pi/2 rad per joint")
    return mismatch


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
        turn = wrap_angle_low(poses[end, 2] - chords[end, 2])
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
