"""`mjcable friction-study`: what the table's friction does to the planners and to the cable.

Three measurements for each friction coefficient (default 0, 0.1, 0.3, 0.6) on the chain plants
(any plant with a ``friction`` option):

- **Final error.** Every task x model x planner, run as `mjcable benchmark` runs it
  (:func:`mjcable.experiments.batch.run_batch`, without the oracle), with ``friction`` set:
  successes and the median final e_mean. Runs go to ``<out>/friction-<mu>/runs/``.
- **Hysteresis.** The same gripper poses reached from two sides: the grippers go from the
  task's initial poses to its desired shape's end poses P (side A: straight there), or first
  past them to P + 0.25 (P - P0) and back (side B), at bounded speed (0.05 m/s, 0.25 rad/s), and
  are held still for 5 s. The largest point distance between the two settled shapes is the
  hysteresis: zero for an elastic cable with one equilibrium at P, and the friction's hold on
  the shape otherwise. The overshoot is halved (down to 1/64 of the path) where it would pull
  the grippers further apart than 0.95 L.
- **Creep.** Side A's settled cable held still for 30 s more: the largest point displacement
  over that time divided by it (mm/s). A cable resting on a table should stay put.
- **Replay.** A generated task's own gripper path (``benchmark.generating_poses``, the poses
  that made its desired shape on the generator's frictionless statics), driven at SPEED without
  a planner and held 5 s: the settled shape's mean point distance from the desired shape (mm).
  At friction 0 it measures the statics' gap to the plant; with friction, how far the table
  holds the cable from the shape the task asks for at the poses that make it.

Files in ``--out``: ``results.json`` (every run's row and every hysteresis row),
``report.md`` (the tables), ``friction_study.png`` (success rate and hysteresis against
friction).
"""

from __future__ import annotations

import io
import math
import os
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core.metrics import point_errors
from mjcable.errors import ConfigError, MjcableError

FRICTIONS = (0.0, 0.1, 0.3, 0.6)
#: Side B goes this fraction of the path past the target poses before coming back.
OVERSHOOT = 0.25
#: Gripper speeds of the hysteresis moves (m/s, rad/s): well within the paper's eta.
SPEED = (0.05, 0.25)
#: Hold at the target before the shape is taken (s).
SETTLE_S = 5.0
#: Creep: side A's settled cable is held still this much longer (s).
CREEP_S = 30.0
#: Step of the hysteresis moves (s): each a straight, slow leg (the bench motion's move length).
STEP_S = 0.05


def sample_tasks(folders: list[Path], sample: int | None) -> list[Path]:
    """Each folder's task files by name; with `sample`, at most that many of each, evenly
    spaced (deterministic)."""
    from mjcable.core.task import find_tasks

    chosen: list[Path] = []
    for folder in folders:
        paths = sorted(find_tasks(folder))
        if not paths:
            raise ConfigError(f"--tasks: no *.toml files in {folder}")
        if sample is not None and len(paths) > sample:
            picks = np.linspace(0, len(paths) - 1, sample).round().astype(int)
            paths = [paths[i] for i in sorted(set(picks.tolist()))]
        chosen.extend(paths)
    return chosen


def _drive(plant: Any, target: np.ndarray) -> None:
    """Grippers from where they are to `target` at SPEED, in STEP_S moves."""
    start = np.asarray(plant.poses(), dtype=float).copy()
    delta = target - start
    dist = max(
        float(np.linalg.norm(delta[:, :2], axis=1).max()) / SPEED[0],
        float(np.abs(delta[:, 2]).max()) / SPEED[1],
    )
    steps = max(1, math.ceil(dist / STEP_S))
    for k in range(1, steps + 1):
        plant.move(start + delta * k / steps, STEP_S)


def _largest(delta: np.ndarray) -> float:
    return float(np.linalg.norm(delta, axis=1).max())


def _hold(plant: Any, seconds: float = SETTLE_S) -> np.ndarray:
    target = np.asarray(plant.poses(), dtype=float).copy()
    for _ in range(round(seconds / STEP_S)):
        plant.move(target, STEP_S)
    return np.asarray(plant.measure(), dtype=float).copy()


def settle_at(plant: Any, target: np.ndarray) -> np.ndarray:
    """Drive the grippers from where they are to `target` at SPEED and hold them there SETTLE_S:
    the settled shape."""
    _drive(plant, target)
    return _hold(plant)


def creep_mm_per_s(plant: Any, settled: np.ndarray) -> float:
    """Hold the grippers still CREEP_S more: the largest point displacement from `settled` (the
    shape :func:`settle_at` returned) over that time, mm/s."""
    held = _hold(plant, CREEP_S)
    return 1e3 * _largest(held - settled) / CREEP_S


def replay_error_mm(plant: Any, waypoints: np.ndarray, desired: np.ndarray) -> float:
    """Drive the grippers through `waypoints` ((K, 2, 3), straight legs at SPEED) and hold
    SETTLE_S: the mean point distance of the settled shape from `desired`, mm."""
    for waypoint in waypoints[:-1]:  # the first is the initial poses: a 0.05 s hold there
        _drive(plant, waypoint)
    return 1e3 * float(point_errors(settle_at(plant, waypoints[-1]), desired).mean())


def overshoot_poses(start: np.ndarray, target: np.ndarray, length: float) -> np.ndarray:
    """P + OVERSHOOT (P - P0), halved while the grippers would be more than 0.95 `length` apart:
    a quarter, an eighth, a sixteenth, a thirty-second of the path, and then a sixty-fourth
    whatever the gap (a target already near taut keeps a small overshoot, which may take the
    grippers past 0.95 `length`; the row records its size)."""
    fraction = OVERSHOOT
    for _ in range(4):
        beyond = target + fraction * (target - start)
        if np.linalg.norm(beyond[1, :2] - beyond[0, :2]) <= 0.95 * length:
            return beyond
        fraction *= 0.5
    return target + fraction * (target - start)


def hysteresis(task_path: str, model: str, friction: float) -> dict[str, Any]:
    """The two-sided approach of one task on one plant at one friction (see the module
    docstring): its gap in mm, or the reason it could not be measured."""
    from mjcable.core.geometry import poses_from_shape
    from mjcable.core.task import load_task
    from mjcable.plants import make_plant

    task = load_task(Path(task_path))
    row: dict[str, Any] = {"task": task.name, "model": model, "friction": friction}
    start = time.perf_counter()
    try:
        target = poses_from_shape(task.desired)
        shapes = []
        for side in ("A", "B"):
            plant = make_plant(model, task, friction=friction)
            try:
                p0 = np.asarray(plant.poses(), dtype=float).copy()
                if side == "B":
                    beyond = overshoot_poses(p0, target, task.cable.length)
                    row["overshoot_m"] = _largest((beyond - target)[:, :2])
                    _drive(plant, beyond)
                shapes.append(settle_at(plant, target))
                if side == "A":  # creep: the settled cable held still for CREEP_S more
                    row["creep_mm_per_s"] = creep_mm_per_s(plant, shapes[0])
            finally:
                if hasattr(plant, "close"):
                    plant.close()
        row["gap_mm"] = 1e3 * _largest(shapes[0] - shapes[1])
        row["reason"] = None
    except MjcableError as exc:
        row["gap_mm"] = row["creep_mm_per_s"] = None
        row["reason"] = str(exc).splitlines()[0]
    info = task.benchmark
    if info is not None and info.generating_poses is not None:
        row["replay_mm"] = None
        plant = make_plant(model, task, friction=friction)
        try:
            waypoints = info.generating_poses.reshape(-1, 2, 3)
            row["replay_mm"] = replay_error_mm(plant, waypoints, task.desired)
        except MjcableError as exc:
            row["replay_reason"] = str(exc).splitlines()[0]
        finally:
            if hasattr(plant, "close"):
                plant.close()
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _hysteresis_star(args: tuple[str, str, float]) -> dict[str, Any]:
    return hysteresis(*args)


def run_study(
    task_paths: list[Path],
    models: list[str],
    planners: list[str],
    frictions: list[float],
    out: Path,
    *,
    jobs: int = 1,
    quiet: bool = False,
    resume: bool = False,
    planner_options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Both measurements; writes results.json, report.md and friction_study.png in `out` and
    returns {"runs": [...], "hysteresis": [...]}. `planner_options` go to every planner run
    (the hysteresis moves the grippers without a planner)."""
    from mjcable.experiments.batch import run_batch
    from mjcable.experiments.benchmark import flat_row, make_jobs, read_task_info
    from mjcable.experiments.outputs import write_json_atomic, write_text_atomic

    infos = [read_task_info(p) for p in task_paths]
    started = time.perf_counter()
    runs: list[dict[str, Any]] = []
    for mu in frictions:
        config = {"plant_options": {"friction": mu}, "planner_options": dict(planner_options or {})}
        job_list = make_jobs(infos, models, planners, config)
        if not quiet:
            print(f"friction {mu:g}: {len(job_list)} runs", flush=True)
        summaries = run_batch(
            job_list,
            out / f"friction-{mu:g}",
            workers=jobs,
            plots=False,
            quiet=quiet,
            resume=resume,
        )
        by_path = {info.path: info for info in infos}
        for job, summary in zip(job_list, summaries, strict=True):
            row = flat_row(summary, by_path[job.task_path], job)
            row["friction"] = mu
            runs.append(row)
    cases = [(str(p), m, mu) for mu in frictions for m in models for p in task_paths]
    if not quiet:
        print(f"hysteresis: {len(cases)} two-sided approaches", flush=True)
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            loops = list(pool.map(_hysteresis_star, cases))
    else:
        loops = [hysteresis(*c) for c in cases]
    wall = time.perf_counter() - started
    result = {"runs": runs, "hysteresis": loops}
    write_json_atomic(out / "results.json", result)
    figure = plot_study(out / "friction_study.png", runs, loops, frictions)
    text = report_markdown(runs, loops, models, planners, frictions, wall, len(task_paths), figure)
    write_text_atomic(out / "report.md", text)
    return result


def _median(values: list[float]) -> float:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(values)) if values else math.nan


def error_table(runs: list[dict[str, Any]], frictions: list[float]) -> str:
    """Rows model x planner, a column per friction: successes / runs; median final e_mean."""
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        groups[(r["model"], r["planner"], r["friction"])].append(r)
    pairs = sorted({(r["model"], r["planner"]) for r in runs})
    head = "| model | planner | " + " | ".join(f"friction {mu:g}" for mu in frictions) + " |"
    lines = [head, "|---|---|" + "---|" * len(frictions)]
    for model, planner in pairs:
        cells = []
        for mu in frictions:
            rs = groups.get((model, planner, mu), [])
            ok = sum(bool(r["success"]) for r in rs)
            e = _median([r.get("e_mean_mm") for r in rs])
            cells.append(f"{ok}/{len(rs)}; {e:.2f} mm")
        lines.append(f"| `{model}` | `{planner}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def hysteresis_table(loops: list[dict[str, Any]], frictions: list[float]) -> str:
    """Rows per model, a column per friction: median and largest gap (mm), failures; then the
    same for the creep (mm/s)."""
    return (
        _loop_table(loops, frictions, "gap_mm", 2, "gap (mm)")
        + "\n\n"
        + _loop_table(loops, frictions, "creep_mm_per_s", 4, "creep (mm/s)")
    )


def replay_table(loops: list[dict[str, Any]], frictions: list[float]) -> str:
    """Rows per model, a column per friction: the median and largest final e_mean (mm) of
    replaying each generated task's own gripper path, over the tasks that have one; "" if
    none has."""
    if not any("replay_mm" in r for r in loops):
        return ""
    return _loop_table(loops, frictions, "replay_mm", 2, "replay e_mean (mm)")


def _loop_table(loops, frictions, key: str, digits: int, label: str) -> str:
    models = sorted({r["model"] for r in loops})
    head = f"| model: {label} | " + " | ".join(f"friction {mu:g}" for mu in frictions) + " |"
    lines = [head, "|---|" + "---|" * len(frictions)]
    for model in models:
        cells = []
        for mu in frictions:
            rs = [r for r in loops if r["model"] == model and r["friction"] == mu and key in r]
            gaps = [r[key] for r in rs if r[key] is not None]
            failed = len(rs) - len(gaps)
            cell = f"{_median(gaps):.{digits}f} / {max(gaps):.{digits}f}" if gaps else "-"
            if failed:
                cell += f" ({failed} failed)"
            cells.append(cell)
        lines.append(f"| `{model}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_study(
    path: Path, runs: list[dict[str, Any]], loops: list[dict[str, Any]], frictions: list[float]
) -> str:
    """Success rate per model x planner and hysteresis (median, largest) against friction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mjcable.experiments.outputs import write_bytes_atomic

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for model, planner in sorted({(r["model"], r["planner"]) for r in runs}):
        rates = []
        for mu in frictions:
            rs = [
                r
                for r in runs
                if r["model"] == model and r["planner"] == planner and r["friction"] == mu
            ]
            rates.append(100.0 * sum(bool(r["success"]) for r in rs) / max(1, len(rs)))
        left.plot(frictions, rates, marker="o", label=f"{model} {planner}")
    left.set_xlabel("friction coefficient")
    left.set_ylabel("success (%)")
    left.set_ylim(-5, 105)
    left.set_title("success: e_mean <= 1 mm, e_max <= 5 mm")
    left.legend(fontsize=7)
    for model in sorted({r["model"] for r in loops}):
        med, top = [], []
        for mu in frictions:
            gaps = [
                r["gap_mm"]
                for r in loops
                if r["model"] == model and r["friction"] == mu and r["gap_mm"] is not None
            ]
            med.append(_median(gaps))
            top.append(max(gaps) if gaps else math.nan)
        right.plot(frictions, med, marker="o", label=f"{model} median")
        right.plot(frictions, top, marker="^", linestyle="--", label=f"{model} largest")
    right.set_xlabel("friction coefficient")
    right.set_ylabel("two-sided gap (mm)")
    right.set_yscale("symlog", linthresh=0.01)  # a branch switch is 100x a friction gap
    right.set_title("hysteresis: same poses from two sides")
    right.legend(fontsize=7)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())
    return path.name


def report_markdown(runs, loops, models, planners, frictions, wall, n_tasks, figure) -> str:
    return "\n".join(
        [
            "# Friction study",
            "",
            f"{n_tasks} tasks x models {', '.join(models)} x planners {', '.join(planners)} x "
            f"friction {', '.join(f'{mu:g}' for mu in frictions)}; {len(runs)} runs and "
            f"{len(loops)} two-sided approaches"
            + ("." if wall is None else f" in {wall / 60:.1f} min wall."),
            "",
            "## Final error",
            "",
            "Successes / runs (the runner's success rule: e_mean <= 1 mm and Euclidean e_max "
            "<= 5 mm); median final e_mean.",
            "",
            error_table(runs, frictions),
            "",
            "## Hysteresis",
            "",
            "Median / largest distance (mm) between the shapes settled at the same gripper poses "
            f"reached from two sides (overshoot {OVERSHOOT:g} of the path, {SETTLE_S:g} s hold); "
            f"then the creep, median / largest (mm/s) over {CREEP_S:g} s more of holding still.",
            "",
            hysteresis_table(loops, frictions),
            "",
            *_replay_section(loops, frictions),
            f"![friction study]({figure})",
            "",
        ]
    )


def _replay_section(loops: list[dict[str, Any]], frictions: list[float]) -> list[str]:
    table = replay_table(loops, frictions)
    if not table:
        return []
    n = len({r["task"] for r in loops if "replay_mm" in r})
    return [
        "## Replaying the generating path",
        "",
        f"The {n} generated tasks' own gripper paths (`benchmark.generating_poses`), driven "
        f"without a planner at the same speeds and held {SETTLE_S:g} s: median / largest "
        "e_mean (mm) of the settled shape from the desired one. Without friction it is the "
        "gap between the statics the task was made on and the plant; with friction, how far "
        "the table holds the cable from the shape the path made on the frictionless statics.",
        "",
        table,
        "",
    ]


def default_jobs() -> int:
    return min(2, os.cpu_count() or 1)
