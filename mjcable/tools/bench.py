"""`mjcable bench`: speed figures, printed (never asserted in tests, which would flake).

- mass-spring: mean wall time of one simulation step at N = 10, 20, 50, 100, 200, both solvers;
- mujoco: the physics-only real-time factor of the `mujoco` and `mujoco-iiwa` plants at 20
  segments, median of 3, variant by variant (the default, the hinge idealisation, and one
  table-physics setting changed at a time), with each variant's shape change;
- planner: the median wall time of one control step (``plan()``) of each planner, over a whole
  mass-spring run of BIDeform TC2 at N = 10 and at N = 20 (the task's shapes resampled);
- reproduce: `mjcable reproduce --model mass-spring --out DIR` as the user runs it (a fresh
  process; every shipped task with both planners, plots and report, 2 workers), timed end to
  end, the median of 3 (the issue's target: under 15 s on a 2-core machine);
- engines: one batch - the 208 tasks of the published reconfig-mass-spring set with
  `equilibrium` on mass-spring, with the oracle, as `mjcable benchmark` runs them, 2 workers - on
  the local engine and on a private Ray instance, one after the other: wall times, their ratio,
  and each engine's overhead per run (wall x workers minus the runs' own wall time, per run);
- benchmark: the published benchmark as `mjcable benchmark` runs it (every run with the oracle),
  on the three plants with the paper's two planners - `mass-spring` on reconfig-mass-spring,
  `mujoco` and `mujoco-iiwa` on reconfig-chain, 2 workers, local engine: wall time, run time per
  plant and the overhead per run. Long (tens of minutes).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from mjcable import resources
from mjcable.core.task import Task
from mjcable.planners import PlannerContext, make_planner
from mjcable.planners.base import Planner

PLANNER_TASK = resources.shipped_task("bideform-tc2")


class TimedPlanner(Planner):
    """Wraps the planner `inner` and reports the wall time of each of its control steps (ms) in
    its diagnostics, as ``plan_step_ms``."""

    def __init__(self, context: PlannerContext, inner: str = "equilibrium", **options: Any):
        self.inner = make_planner(inner, context, **options)
        self.times: list[float] = []

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        self.inner.reset(measured, poses)

    def profiles(self, initial, desired, l_s, lam):
        return self.inner.profiles(initial, desired, l_s, lam)

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        out = self.inner.plan(measured, poses, profile)
        self.times.append((time.perf_counter() - t0) * 1e3)
        return out

    def diagnostics(self) -> dict[str, Any]:
        return {**self.inner.diagnostics(), "plan_step_ms": self.times}


def resampled(task: Task, n: int) -> Task:
    """`task` with N = n points: its shapes resampled by arc length (no longer exact equilibria
    of the cable, which settles first: good enough for timing)."""
    from mjcable.core.geometry import resample_by_arclength

    return dataclasses.replace(
        task,
        cable=dataclasses.replace(task.cable, points=n),
        initial=resample_by_arclength(task.initial, n),
        desired=resample_by_arclength(task.desired, n),
        initial_poses=None,
    )


def bench_planner(
    planners: list[str] | None = None, ns: tuple[int, ...] = (10, 20), task: Path = PLANNER_TASK
) -> list[dict[str, Any]]:
    """Median plan() wall time per planner and N, over one mass-spring run each (at most 60 s
    simulated). A planner that fails to build or run gets an `error` instead."""
    from mjcable.core.task import load_task
    from mjcable.planners import planner_names
    from mjcable.runner import RunConfig, run_task

    base = load_task(task)
    rows = []
    for n in ns:
        t = base if n == base.cable.points else resampled(base, n)
        for name in planners or planner_names():
            config = RunConfig(
                model="mass-spring",
                planner="mjcable.tools.bench:TimedPlanner",
                planner_options={"inner": name},
                max_sim_s=60.0,
            )
            row: dict[str, Any] = {"planner": name, "n": n}
            try:
                summary = run_task(t, config).summary
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, never stops
                row["error"] = f"{type(exc).__name__}: {exc}"
                rows.append(row)
                continue
            times = np.asarray(summary.get("plan_step_ms", []), float)
            row.update(
                steps=int(times.size),
                median_ms=float(np.median(times)) if times.size else float("nan"),
                p90_ms=float(np.percentile(times, 90)) if times.size else float("nan"),
                success=bool(summary["success"]),
            )
            rows.append(row)
    return rows


def format_planner_rows(rows: list[dict[str, Any]]) -> str:
    lines = [
        f"control step plan() on mass-spring, {PLANNER_TASK.stem} (median / 90th percentile, ms)",
        f"{'planner':<14}{'N':>4}{'steps':>8}{'median':>10}{'p90':>10}",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['planner']:<14}{r['n']:>4}  failed: {r['error']}")
        else:
            lines.append(
                f"{r['planner']:<14}{r['n']:>4}{r['steps']:>8}{r['median_ms']:>10.3f}"
                f"{r['p90_ms']:>10.3f}"
            )
    return "\n".join(lines) + "\n"


def bench_reproduce(
    tasks: Path | None = None, workers: int | None = None, repeats: int = 3
) -> dict[str, Any]:
    """What the user runs, end to end: ``mjcable reproduce --model mass-spring --out DIR``
    (plots and report included; 2 workers, the command's default) in a fresh process each
    time, `repeats` times one after the other. Returns the median, min and max wall time, and
    from the last repeat's results the runs, their summed wall time and the simulated time."""
    import json
    import statistics
    import subprocess

    command = [sys.executable, "-m", "mjcable", "reproduce", "--model", "mass-spring", "--quiet"]
    if tasks is not None:
        command += ["--tasks", str(tasks)]
    if workers is not None:
        command += ["--jobs", str(workers)]
    walls = []
    results: list[dict[str, Any]] = []
    for _ in range(max(1, repeats)):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([*command, "--out", out], check=True, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - start)
            results = json.loads((Path(out) / "results.json").read_text())
    return {
        "runs": len(results),
        "workers": workers or min(2, os.cpu_count() or 1),  # the command's default
        "repeats": len(walls),
        "wall_s": statistics.median(walls),
        "wall_min_s": min(walls),
        "wall_max_s": max(walls),
        "sim_s": sum(r.get("sim_time_s", 0.0) for r in results),
        "run_wall_s": sum(r.get("wall_time_s", 0.0) for r in results),
    }


def format_reproduce(r: dict[str, Any]) -> str:
    return (
        f"reproduce --model mass-spring, end to end (a fresh process, plots and report): "
        f"{r['wall_s']:.1f} s wall, median of {r['repeats']} (min {r['wall_min_s']:.1f}, max "
        f"{r['wall_max_s']:.1f}); {r['runs']} runs, {r['workers']} workers, "
        f"{r['run_wall_s']:.1f} s summed over runs, {r['sim_s']:.0f} s simulated "
        f"(target: 15 s on 2 cores)\n"
    )


#: The `engines` target's batch: the mass-spring set with `equilibrium` (long enough that a Ray
#: instance's start-up is a small part of it).
ENGINE_SETS = (("reconfig-mass-spring", ("mass-spring",)),)
ENGINE_PLANNERS = ("equilibrium",)


def bench_engines(workers: int = 2) -> list[dict[str, Any]]:
    """Wall time of one batch on each engine (see the module docstring)."""
    return bench_benchmark(("local", "ray"), workers, ENGINE_PLANNERS, ENGINE_SETS)


#: (published benchmark, plants) of the `benchmark` target: each set on the plants it was made for.
BENCHMARK_SETS = (
    ("reconfig-mass-spring", ("mass-spring",)),
    ("reconfig-chain", ("mujoco", "mujoco-iiwa")),
)


def bench_benchmark(
    engines: tuple[str, ...] = ("local",),
    workers: int = 2,
    planners: tuple[str, ...] = ("paper", "equilibrium"),
    sets: tuple[tuple[str, tuple[str, ...]], ...] = BENCHMARK_SETS,
) -> list[dict[str, Any]]:
    """One row per engine: the published benchmark's runs (see the module docstring) as one
    batch with the oracle, its wall time, each plant's summed run time and the overhead per run
    (wall x workers minus the runs' own wall time, per run)."""
    from mjcable.experiments.batch import run_batch
    from mjcable.experiments.benchmark import make_jobs, read_task_info
    from mjcable.plants import check_plant_resources

    for _, models in sets:  # e.g. the arms' model on disk, before anything runs
        for model in models:
            check_plant_resources(model)
    config = {"plant_options": {}}
    jobs = []
    for name, models in sets:
        infos = [
            read_task_info(p)
            for p in sorted((resources.benchmarks_dir() / name / "tasks").glob("*.toml"))
        ]
        jobs += make_jobs(infos, list(models), list(planners), config)
    rows = []
    for engine in engines:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            try:
                results = run_batch(
                    jobs, Path(out), workers=workers, quiet=True, engine=engine, oracle=True
                )
            except Exception as exc:  # noqa: BLE001 - a benchmark reports, never stops
                rows.append({"engine": engine, "error": f"{type(exc).__name__}: {exc}"})
                continue
            wall = time.perf_counter() - start
        per_plant: dict[str, float] = {}
        for job, result in zip(jobs, results, strict=True):
            per_plant[job.model] = per_plant.get(job.model, 0.0) + result.get("wall_time_s", 0.0)
        own = sum(per_plant.values())
        rows.append(
            {
                "engine": engine,
                "runs": len(results),
                "succeeded": sum(1 for r in results if r.get("success")),
                "wall_s": wall,
                "run_time_s": per_plant,
                "overhead_per_run_s": (wall * workers - own) / len(results),
            }
        )
    return rows


def format_benchmark_rows(
    rows: list[dict[str, Any]],
    planners: tuple[str, ...] = ("paper", "equilibrium"),
    sets: tuple[tuple[str, tuple[str, ...]], ...] = BENCHMARK_SETS,
) -> str:
    named = "; ".join(f"{name} on {', '.join(models)}" for name, models in sets)
    lines = [f"published benchmark ({named}; planners {', '.join(planners)}; 2 workers, oracle)"]
    for r in rows:
        if "error" in r:
            lines.append(f"  {r['engine']:<6} failed: {r['error']}")
            continue
        plants = ", ".join(f"{m} {t / 60:.1f} min" for m, t in r["run_time_s"].items())
        lines.append(
            f"  {r['engine']:<6} {r['runs']} runs ({r['succeeded']} succeeded) in "
            f"{r['wall_s'] / 60:.1f} min wall; run time summed per plant: {plants}; overhead "
            f"{r['overhead_per_run_s']:.2f} s per run"
        )
    walls = {r["engine"]: r.get("wall_s") for r in rows}
    if walls.get("local") and walls.get("ray"):
        lines.append(f"  ray / local wall time: {walls['ray'] / walls['local']:.3f}")
    return "\n".join(lines) + "\n"


def run_benchmarks(what: list[str]) -> int:
    if "all" in what:
        what = ["mass-spring", "mujoco", "planner", "reproduce", "engines"]
    out = sys.stdout
    if "mass-spring" in what:
        from mjcable.tools.bench_mass_spring import main as mass_spring_main

        mass_spring_main()
    if "mujoco" in what:
        from mjcable.tools.bench_mujoco import main as mujoco_main

        mujoco_main([])
    if "planner" in what:
        out.write("\n" + format_planner_rows(bench_planner()))
    if "reproduce" in what:
        out.write("\n" + format_reproduce(bench_reproduce()))
    if "engines" in what:
        out.write("\n" + format_benchmark_rows(bench_engines(), ENGINE_PLANNERS, ENGINE_SETS))
    if "benchmark" in what:
        out.write("\n" + format_benchmark_rows(bench_benchmark()))
    return 0
