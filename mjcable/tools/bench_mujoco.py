"""How much faster than real time the MuJoCo chain plants run, variant by variant: `mujoco`
(ideal grippers) and `mujoco-iiwa` (two KUKA iiwa 14 arms, mink IK at 100 Hz), the default
(ball joints on the table) beside the hinge idealisation and one change at a time of the
table physics (contacts, cone, noslip, impratio, contact softness and time constant, solver
tolerance, Jacobian, timestep, twist springs).

Each case builds the plant for the demo cable (a 0.70 m arc, :func:`demo_task`), then drives
both grippers the way the runner does, in 0.05 s moves each followed by ``measure()``, along
a slow motion: a smooth back-and-forth of a few centimetres and about 0.15 rad (peak speeds
~0.02 m/s, ~0.1 rad/s, within the paper's eta). The real-time factor is simulated seconds per
wall-clock second, the median of `repeats` runs, each on a freshly built plant (construction is
not timed; the variants take turns, one run of each per round), after one untimed warm-up
run per plant (the first run in a process pays for imports and caches). Besides speed, each
row gives what the change costs in accuracy: the largest distance of its cable, at the end of
the motion, from the default's, and its largest distance from the task plane. ``x hinge`` is
the speed relative to the same plant's hinge idealisation measured in the same run (a ratio
that travels between machines).

Some variants change the compiled model after the plant is built (``tweak``): settings a user
does not reach through plant options, measured here to justify the defaults.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from mjcable.cables.twist import twist_actuator_ids
from mjcable.errors import MenagerieNotFound, MjcableError
from mjcable.plants import plant_class

MODELS = ("mujoco", "mujoco-iiwa")


def _pyramidal(plant: Any) -> None:
    plant.model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL


def _noslip(plant: Any) -> None:
    plant.model.opt.noslip_iterations = 10


def _impratio(plant: Any) -> None:
    plant.model.opt.impratio = 10.0


def _touching(m: mujoco.MjModel) -> np.ndarray:
    """The geoms that take part in contacts."""
    return (m.geom_contype != 0) | (m.geom_conaffinity != 0)


def _mujoco_solimp(plant: Any) -> None:
    plant.model.geom_solimp[_touching(plant.model), :2] = [0.9, 0.95]


def _mujoco_solref_tolerance(plant: Any) -> None:
    plant.model.geom_solref[_touching(plant.model)] = [0.02, 1.0]
    plant.model.opt.tolerance = 1e-8


def _sparse(plant: Any) -> None:
    plant.model.opt.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE


def _no_twist(plant: Any) -> None:
    plant.model.actuator_biasprm[twist_actuator_ids(plant.model, plant.handles.joints), 1] = 0.0


@dataclass(frozen=True)
class Variant:
    """One benchmarked case: `plant` built with `options`, then `tweak` applied to it."""

    label: str
    plant: str
    options: dict[str, Any] = field(default_factory=dict)
    tweak: Callable[[Any], None] | None = None


HINGE = "hinge, floating"

#: The default first for each plant: the others are compared with it.
VARIANTS = (
    Variant("default (ball, table)", "mujoco"),
    Variant(HINGE, "mujoco", {"planar": True, "on_table": False}),
    Variant("capsule contacts", "mujoco", {"table_contacts": "capsules"}),
    Variant("pyramidal cones", "mujoco", tweak=_pyramidal),
    Variant("noslip 10", "mujoco", tweak=_noslip),
    Variant("impratio 10", "mujoco", tweak=_impratio),
    Variant("MuJoCo solimp", "mujoco", tweak=_mujoco_solimp),
    Variant("MuJoCo solref, tol", "mujoco", tweak=_mujoco_solref_tolerance),
    Variant("sparse Jacobian", "mujoco", tweak=_sparse),
    Variant("no twist springs", "mujoco", tweak=_no_twist),
    Variant("timestep 5 ms", "mujoco", {"timestep": 0.005}),
    Variant("timestep 2 ms", "mujoco", {"timestep": 0.002}),
    Variant("default (ball, table)", "mujoco-iiwa"),
    Variant(HINGE, "mujoco-iiwa", {"planar": True, "on_table": False}),
    Variant("capsule contacts", "mujoco-iiwa", {"table_contacts": "capsules"}),
    Variant("timestep 5 ms", "mujoco-iiwa", {"timestep": 0.005}),
)

#: Amplitude of the back-and-forth per end: dx, dy (m), dphi (rad).
AMPLITUDE = np.array([[0.02, 0.015, 0.12], [-0.03, 0.02, -0.15]])


def _task():
    from mjcable.plants.iiwa.demo import demo_task

    return demo_task()


def drive(plant: Any, seconds: float, period: float = 6.0, step: float = 0.05) -> np.ndarray:
    """The benchmark motion: `seconds` of 0.05 s moves, with a measurement after each; returns
    the last measured shape."""
    start = np.asarray(plant.poses(), dtype=float).copy()
    if hasattr(plant, "commanded"):
        start = plant.commanded()
    n = max(1, round(seconds / step))
    shape = plant.measure()
    for k in range(1, n + 1):
        s = math.sin(math.pi * k * step / period) ** 2  # 0 -> 1 -> 0 smoothly
        plant.move(start + s * AMPLITUDE, step)
        shape = plant.measure()
    return np.asarray(shape, dtype=float)


def _build(variant: Variant, task: Any, segments: int) -> Any:
    from mjcable.plants import make_plant

    plant = make_plant(variant.plant, task, segments=segments, **variant.options)
    if variant.tweak is not None:
        variant.tweak(plant)
    return plant


def _run_once(variant: Variant, task: Any, segments: int, seconds: float):
    """(real-time factor, final shape, largest plane deviation in m) of one timed run."""
    plant = _build(variant, task, segments)
    t0 = plant.time
    wall0 = time.perf_counter()
    shape = drive(plant, seconds)
    wall = time.perf_counter() - wall0
    rtf = (plant.time - t0) / wall if wall > 0 else math.inf
    plane = plant.diagnostics().get("max_plane_deviation_m")
    if hasattr(plant, "close"):
        plant.close()
    return rtf, shape, plane


def realtime_factors(
    segments: int = 20,
    *,
    models: tuple[str, ...] = MODELS,
    seconds: float = 6.0,
    repeats: int = 3,
    variants: tuple[Variant, ...] = VARIANTS,
) -> list[dict[str, Any]]:
    """One row per variant of the plants in `models`: median real-time factor of `repeats`
    runs, the runs' spread, the final shape's distance from its plant's default (mm), the
    plane deviation (mm), or the reason it could not run (no Menagerie)."""
    task = _task()
    chosen = [v for v in variants if v.plant in models]
    missing: dict[str, str] = {}  # plant -> why it cannot be built (asked once)
    failed: dict[int, str] = {}  # variant index -> why it could not run
    for plant in dict.fromkeys(v.plant for v in chosen):  # one untimed warm-up per plant
        first = next(i for i, v in enumerate(chosen) if v.plant == plant)
        try:
            plant_class(plant).check_resources()
            _run_once(chosen[first], task, segments, min(seconds, 1.0))
        except MenagerieNotFound as exc:
            missing[plant] = str(exc)
        except MjcableError as exc:
            failed[first] = str(exc)
    # Round-robin, every variant once per round: a machine whose speed drifts during the
    # benchmark shifts every variant alike, and the ratios between them hold.
    runs: dict[int, list[tuple[float, np.ndarray, Any]]] = {i: [] for i in range(len(chosen))}
    for _ in range(repeats):
        for i, variant in enumerate(chosen):
            if variant.plant in missing or i in failed:
                continue
            try:
                runs[i].append(_run_once(variant, task, segments, seconds))
            except MjcableError as exc:
                failed[i] = str(exc)
    rows: list[dict[str, Any]] = []
    reference: dict[str, np.ndarray] = {}
    for i, variant in enumerate(chosen):
        row: dict[str, Any] = {"plant": variant.plant, "variant": variant.label}
        if variant.plant in missing or i in failed:
            row["skipped"] = missing.get(variant.plant) or failed[i]
            rows.append(row)
            continue
        rtfs = [r[0] for r in runs[i]]
        shape, plane = runs[i][-1][1], runs[i][-1][2]
        reference.setdefault(variant.plant, shape)
        row.update(
            rtf=statistics.median(rtfs),
            rtf_min=min(rtfs),
            rtf_max=max(rtfs),
            vs_default_mm=1e3
            * float(np.linalg.norm(shape - reference[variant.plant], axis=1).max()),
            plane_mm=None if plane is None else 1e3 * plane,
        )
        rows.append(row)
    for row in rows:  # speed relative to the same plant's hinge idealisation, same run
        hinge = next(
            (
                r
                for r in rows
                if r["plant"] == row["plant"] and r["variant"] == HINGE and "rtf" in r
            ),
            None,
        )
        if hinge is not None and "rtf" in row:
            row["vs_hinge"] = row["rtf"] / hinge["rtf"]
    return rows


def format_table(rows: list[dict[str, Any]], segments: int, repeats: int) -> str:
    lines = [
        f"physics-only real-time factor, {segments} segments, median of {repeats} runs",
        f"{'plant':<12} {'variant':<22} {'RTF':>6} {'(min-max)':>12} {'x hinge':>8} "
        f"{'vs default mm':>14} {'plane mm':>9}",
    ]
    for r in rows:
        if "skipped" in r:
            lines.append(f"{r['plant']:<12} {r['variant']:<22} skipped: {r['skipped']}")
            continue
        spread = f"({r['rtf_min']:.1f}-{r['rtf_max']:.1f})"
        plane = "-" if r["plane_mm"] is None else f"{r['plane_mm']:.2f}"
        ratio = f"{r['vs_hinge']:.2f}" if "vs_hinge" in r else "-"
        lines.append(
            f"{r['plant']:<12} {r['variant']:<22} {r['rtf']:>6.1f} {spread:>12} {ratio:>8} "
            f"{r['vs_default_mm']:>14.2f} {plane:>9}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--segments", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=6.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per variant")
    parser.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.segments < 4 or not args.seconds > 0:
        parser.error("expected --repeats >= 1, --segments >= 4 and --seconds > 0")
    rows = realtime_factors(
        args.segments, models=tuple(args.models), seconds=args.seconds, repeats=args.repeats
    )
    print(format_table(rows, args.segments, args.repeats))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
