"""`mjcable bench`: speed figures, printed (never asserted in tests, which would flake).

- mass-spring: mean wall time of one simulation step at N = 10, 20, 50, 100, 200, both solvers;
- mujoco: real-time factors of the `mujoco` and `mujoco-iiwa` plants at 10, 20, 40 segments and
  the IK solve time per call;
- reproduce: `mjcable reproduce --model mass-spring` over every shipped task with both planners,
  timed end to end (the issue's target: under 30 s on a 2-core machine).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path


def bench_reproduce(tasks: Path = Path("tasks"), workers: int | None = None) -> dict:
    from mjcable.batch import Job, run_batch
    from mjcable.task import find_tasks

    workers = workers or min(2, os.cpu_count() or 1)
    paths = find_tasks(tasks)
    jobs = [
        Job(str(p), "mass-spring", planner) for p in paths for planner in ("paper", "equilibrium")
    ]
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        results = run_batch(jobs, Path(out), workers=workers, plots=False, quiet=True)
        wall = time.perf_counter() - start
    return {
        "runs": len(results),
        "workers": workers,
        "wall_s": wall,
        "sim_s": sum(r.get("sim_time_s", 0.0) for r in results),
        "run_wall_s": sum(r.get("wall_time_s", 0.0) for r in results),
    }


def run_benchmarks(what: list[str]) -> int:
    if "all" in what:
        what = ["mass-spring", "mujoco", "reproduce"]
    out = sys.stdout
    if "mass-spring" in what:
        from mjcable.bench_massspring import main as mass_spring_main

        mass_spring_main()
    if "mujoco" in what:
        from mjcable.bench_mujoco import main as mujoco_main

        mujoco_main([])
    if "reproduce" in what:
        r = bench_reproduce()
        out.write(
            f"\nreproduce --model mass-spring: {r['runs']} runs in {r['wall_s']:.1f} s wall "
            f"({r['workers']} workers; {r['run_wall_s']:.1f} s summed over runs, "
            f"{r['sim_s']:.0f} s simulated, "
            f"{r['sim_s'] / max(r['run_wall_s'], 1e-9):.0f}x real time per core)\n"
        )
    return 0
