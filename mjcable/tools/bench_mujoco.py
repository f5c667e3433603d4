"""How much faster than real time the MuJoCo plants run: `mujoco` (ideal grippers) and
`mujoco-iiwa` (two KUKA iiwa 14 arms, mink IK at 100 Hz; planar chain by default, and with
mjchain's ball joints), for a few chain resolutions.

Each case builds the plant for the demo cable (a 0.70 m arc, :func:`demo_task`), then drives
both grippers the way the runner does, in 0.05 s moves each followed by ``measure()``, along
a slow motion: a smooth back-and-forth of a few centimetres and about 0.15 rad (peak speeds
~0.02 m/s, ~0.1 rad/s, within the paper's eta). The real-time factor is simulated seconds per
second, by the wall clock and by the process's CPU clock (the CPU figure is what one core
gives when the machine is shared). Plant construction is not timed.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from mjcable.errors import MjcableError

MODELS = ("mujoco", "mujoco-iiwa")

#: The benchmarked cases: (label, plant name, plant options besides segments).
CASES = (
    ("mujoco", "mujoco", {}),
    ("mujoco-iiwa", "mujoco-iiwa", {}),
    ("mujoco-iiwa ball", "mujoco-iiwa", {"planar": False}),
)

#: Amplitude of the back-and-forth per end: dx, dy (m), dphi (rad).
AMPLITUDE = np.array([[0.02, 0.015, 0.12], [-0.03, 0.02, -0.15]])


def _task():
    from mjcable.plants.iiwa.demo import demo_task

    return demo_task()


def drive(plant: Any, seconds: float, period: float = 6.0, step: float = 0.05) -> None:
    """The benchmark motion: `seconds` of 0.05 s moves, with a measurement after each."""
    start = np.asarray(plant.poses(), dtype=float).copy()
    if hasattr(plant, "commanded"):
        start = plant.commanded()
    n = max(1, round(seconds / step))
    for k in range(1, n + 1):
        s = math.sin(math.pi * k * step / period) ** 2  # 0 -> 1 -> 0 smoothly
        plant.move(start + s * AMPLITUDE, step)
        plant.measure()


def realtime_factors(
    segments: tuple[int, ...] = (10, 20, 40),
    *,
    models: tuple[str, ...] = MODELS,
    seconds: float = 6.0,
    ik_rate: float = 100.0,
) -> list[dict[str, Any]]:
    """One row per case and segment count: simulated seconds per wall and per CPU second, the
    mean IK time per step (mujoco-iiwa), or the reason a case could not run (no Menagerie).
    Cases: the `mujoco` plant, `mujoco-iiwa` (planar chain, its default) and `mujoco-iiwa
    ball` (mjchain's ball joints, ``planar=False``), restricted to `models`."""
    from mjcable.plants import make_plant

    task = _task()
    rows: list[dict[str, Any]] = []
    for label, model, extra in CASES:
        if model not in models:
            continue
        for m in segments:
            row: dict[str, Any] = {"model": label, "segments": m}
            options: dict[str, Any] = {"segments": m, **extra}
            if model == "mujoco-iiwa":
                options["ik_rate"] = ik_rate
            try:
                plant = make_plant(model, task, **options)
            except MjcableError as exc:
                row["skipped"] = str(exc)
                rows.append(row)
                continue
            t0 = plant.time
            wall0, cpu0 = time.perf_counter(), time.process_time()
            drive(plant, seconds)
            wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
            sim = plant.time - t0
            row.update(
                sim_s=sim,
                wall_s=wall,
                cpu_s=cpu,
                rtf_wall=sim / wall if wall > 0 else math.inf,
                rtf_cpu=sim / cpu if cpu > 0 else math.inf,
            )
            diag = plant.diagnostics()
            if "ik_solve_ms_mean" in diag:
                row["ik_ms_mean"] = diag["ik_solve_ms_mean"]
                row["ik_rate_hz"] = diag.get("ik_rate_hz")
            if hasattr(plant, "close"):
                plant.close()
            rows.append(row)
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        f"{'model':<17} {'segments':>8} {'sim s':>6} {'wall s':>7} {'RTF wall':>9} "
        f"{'RTF cpu':>8} {'IK ms/step':>10}"
    ]
    for r in rows:
        if "skipped" in r:
            lines.append(f"{r['model']:<17} {r['segments']:>8}  skipped: {r['skipped']}")
            continue
        ik = f"{r['ik_ms_mean']:.3f}" if "ik_ms_mean" in r else "-"
        lines.append(
            f"{r['model']:<17} {r['segments']:>8} {r['sim_s']:>6.1f} {r['wall_s']:>7.2f} "
            f"{r['rtf_wall']:>9.1f} {r['rtf_cpu']:>8.1f} {ik:>10}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--segments", type=int, nargs="+", default=[10, 20, 40])
    parser.add_argument("--seconds", type=float, default=6.0, help="simulated seconds per case")
    parser.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = parser.parse_args(argv)
    rows = realtime_factors(tuple(args.segments), models=tuple(args.models), seconds=args.seconds)
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
