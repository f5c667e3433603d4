"""`mjcable benchmark`: every generated task x model x planner, and a report that tells planners
apart.

Tasks come from `mjcable make-benchmark` (each with a ``[benchmark]`` table: its family and
difficulty; any task file without one counts as family ``-``). Every run also gets the oracle's
best on its plant's own statics (:func:`mjcable.experiments.pipeline.execute` with ``oracle=True``),
so the report can give each planner's gap to what was possible.

Files in ``--out``: ``runs/<job>/result.json`` (+ ``log.npz``; per-run plots with ``--plots``),
``results.csv`` / ``results.json`` (one row per run), ``report.md`` with

- the success rate per model x planner x family with its 95 % Wilson interval;
- planners ranked per model and family (success rate, then median e_mean), with the median gap
  to the oracle;
- success against each difficulty measure (``success_vs_<measure>.png``) and the e_mean
  distributions (``e_mean_cdf.png``);
- the ten worst runs, each with its shape plot (``worst/``).

Every file is written atomically; the run folders as the runs finish, the tables at the end.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core.task import find_tasks, load_task, tomllib
from mjcable.errors import ConfigError
from mjcable.experiments.batch import Job, run_batch
from mjcable.experiments.outputs import write_bytes_atomic, write_json_atomic, write_text_atomic
from mjcable.perception import Perception
from mjcable.plants import plant_options_for

#: Difficulty measures kept in a task's [benchmark] table, with the axis label of their plot.
DIFFICULTY = {
    "path_length_m": "gripper path length (m)",
    "path_length_rad": "gripper rotation along the path (rad)",
    "max_joint_bend": "largest joint bend (rad)",
    "min_slack": "least slack, 1 - end distance / L",
}

CSV_KEYS = [
    "task",
    "setup",
    "family",
    "model",
    "planner",
    "success",
    "reason",
    "e_mean_mm",
    "e_max_euclid_mm",
    "e_max_mm",
    "e_std_mm",
    "oracle_e_mean_mm",
    "gap_to_oracle_mm",
    "noise_mm",
    "occluded",
    "mismatch_scatter",
    "mismatch_seed",
    *DIFFICULTY,
    "plan_time_s",
    "time_to_last_stage_s",
    "sim_time_s",
    "wall_time_s",
]


@dataclass(frozen=True)
class TaskInfo:
    path: str
    name: str
    setup: str
    family: str
    difficulty: dict[str, float]
    points: int


def read_task_info(path: Path) -> TaskInfo:
    """A task's name, setup, family and difficulty (the loader validates the whole file)."""
    task = load_task(path)
    table = tomllib.loads(path.read_text(encoding="utf-8")).get("benchmark", {})
    difficulty = {k: float(table[k]) for k in DIFFICULTY if k in table}
    family = str(table.get("family", "-"))
    return TaskInfo(str(path), task.name, task.setup, family, difficulty, task.cable.points)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (0, 1 for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def make_jobs(
    tasks: list[TaskInfo],
    models,
    planners,
    config: dict[str, Any],
    perceptions: list[Perception] | None = None,
    mismatches: list[tuple[float, int]] | None = None,
) -> list[Job]:
    """Every task x model x planner x perception (default: exact points only) x plant
    (default: the nominal plant; `mismatches`: (scatter, seed) pairs of the `--mismatch` plant
    instead)."""
    jobs = []
    plants = [(False, None, 0)] if not mismatches else [(True, a, b) for a, b in mismatches]
    for info in tasks:
        for model in models:
            for planner in planners:
                for seen in perceptions or [Perception()]:
                    options = {**config, "perception": seen}
                    # each plant gets the options it declares (e.g. segments: the chains only)
                    options["plant_options"] = plant_options_for(
                        model, config.get("plant_options", {})
                    )
                    for mismatch, scatter, seed in plants:
                        jobs.append(
                            Job(info.path, model, planner, mismatch, options, seed, scatter)
                        )
    return jobs


def run_benchmark(
    tasks_dir: Path,
    models: list[str],
    planners: list[str],
    out: Path,
    config: dict[str, Any],
    *,
    jobs: int = 1,
    engine: str = "local",
    address: str | None = None,
    resume: bool = False,
    plots: bool = False,
    quiet: bool = False,
    perceptions: list[Perception] | None = None,
    mismatches: list[tuple[float, int]] | None = None,
) -> list[dict[str, Any]]:
    """Run the benchmark and write its tables and report; returns one row per run. With
    `perceptions`, every run is repeated for each (noise, occlusion) setting."""
    paths = find_tasks(tasks_dir)
    if not paths:
        raise ConfigError(f"--tasks: no *.toml files in {tasks_dir}")
    infos = [read_task_info(p) for p in paths]  # every file valid before anything runs
    for seen in perceptions or []:
        for n in sorted({info.points for info in infos}):
            seen.validate(n, "--occlusion-levels")
    names = defaultdict(list)
    for info in infos:
        names[info.name].append(info.path)
    clash = next((v for v in names.values() if len(v) > 1), None)
    if clash:
        raise ConfigError(f"--tasks: two task files share the name: {', '.join(clash)}")
    job_list = make_jobs(infos, models, planners, config, perceptions, mismatches)
    start = time.perf_counter()
    summaries = run_batch(
        job_list,
        out,
        workers=jobs,
        resume=resume,
        plots=plots,
        quiet=quiet,
        engine=engine,
        address=address,
        oracle=True,
    )
    wall = time.perf_counter() - start
    by_path = {info.path: info for info in infos}
    rows = [flat_row(s, by_path[j.task_path], j) for j, s in zip(job_list, summaries, strict=True)]
    write_tables(out, rows)
    figures = plot_figures(out, rows)
    worst = worst_runs(out, rows, job_list, summaries)
    text = report_markdown(rows, models, planners, wall, engine, jobs, figures, worst, tasks_dir)
    write_text_atomic(out / "report.md", text)
    return rows


def flat_row(summary: dict[str, Any], info: TaskInfo, job: Job) -> dict[str, Any]:
    row: dict[str, Any] = {k: summary.get(k) for k in CSV_KEYS}
    row["task"], row["setup"], row["family"] = info.name, info.setup, info.family
    seen = job.config.get("perception") or Perception()
    row["noise_mm"], row["occluded"] = seen.noise_mm, seen.occluded
    if not job.mismatch:
        row["mismatch_scatter"] = row["mismatch_seed"] = None
    row["plan_time_s"] = summary.get("route_plan_time_s")  # the route planner's search
    row.update({k: info.difficulty.get(k) for k in DIFFICULTY})
    oracle = (summary.get("oracle_best") or {}).get("e_mean_mm")
    row["oracle_e_mean_mm"] = oracle
    e_mean = summary.get("e_mean_mm")
    row["gap_to_oracle_mm"] = e_mean - oracle if _finite(e_mean) and _finite(oracle) else None
    ends = summary.get("stage_ends") or []
    row["time_to_last_stage_s"] = ends[-2]["t"] if len(ends) >= 2 else (0.0 if ends else None)
    row["success"] = bool(summary.get("success"))
    return row


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def write_tables(out: Path, rows: list[dict[str, Any]]) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_KEYS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(out / "results.csv", buffer.getvalue())
    write_json_atomic(out / "results.json", rows)


def _groups(rows, *keys):
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(r[k] for k in keys)].append(r)
    return groups


def _rate_cell(rs: list[dict[str, Any]]) -> str:
    k, n = sum(r["success"] for r in rs), len(rs)
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({100 * k / n:.0f} %, {100 * lo:.0f}-{100 * hi:.0f})"


def _median(values) -> float:
    values = [v for v in values if _finite(v)]
    return float(np.median(values)) if values else math.nan


def _f(value: Any, digits: int = 2) -> str:
    return f"{value:.{digits}f}" if _finite(value) else "-"


def success_table(rows: list[dict[str, Any]]) -> str:
    families = sorted({r["family"] for r in rows})
    lines = [
        "| model | planner | all | " + " | ".join(families) + " |",
        "|---|---|---|" + "---|" * len(families),
    ]
    for (model, planner), rs in sorted(_groups(rows, "model", "planner").items()):
        by_family = _groups(rs, "family")
        cells = [_rate_cell(by_family[(f,)]) if (f,) in by_family else "-" for f in families]
        lines.append(f"| {model} | {planner} | {_rate_cell(rs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def ranking_table(rows: list[dict[str, Any]]) -> str:
    """Planners ranked per model and family: success rate, then median e_mean."""
    lines = [
        "| model | family | rank | planner | success | median e_mean | median gap to oracle |",
        "|---|---|---|---|---|---|---|",
    ]
    for (model, family), rs in sorted(_groups(rows, "model", "family").items()):
        scored = []
        for (planner,), prs in _groups(rs, "planner").items():
            rate = sum(r["success"] for r in prs) / len(prs)
            median = _median(r["e_mean_mm"] for r in prs)
            scored.append((-rate, median if math.isfinite(median) else math.inf, planner, prs))
        for rank, (neg_rate, _, planner, prs) in enumerate(sorted(scored), start=1):
            lines.append(
                f"| {model} | {family} | {rank} | {planner} | {100 * -neg_rate:.0f} % | "
                f"{_f(_median(r['e_mean_mm'] for r in prs), 3)} | "
                f"{_f(_median(r['gap_to_oracle_mm'] for r in prs), 3)} |"
            )
    return "\n".join(lines) + "\n"


def perception_table(rows: list[dict[str, Any]]) -> str:
    """Success per model x planner against the perception noise and occlusion (only where more
    than one setting ran)."""
    settings = sorted({(r["noise_mm"], r["occluded"]) for r in rows})
    if len(settings) < 2:
        return ""
    head = " | ".join(f"noise {n:g} mm, {k} hidden" for n, k in settings)
    lines = [f"| model | planner | {head} |", "|---|---|" + "---|" * len(settings)]
    for (model, planner), rs in sorted(_groups(rows, "model", "planner").items()):
        by = _groups(rs, "noise_mm", "occluded")
        cells = [_rate_cell(by[s]) if s in by else "-" for s in settings]
        lines.append(f"| {model} | {planner} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_figures(out: Path, rows: list[dict[str, Any]]) -> list[str]:
    """Success against each difficulty measure, and the e_mean distributions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    series = sorted(_groups(rows, "model", "planner").items())
    for measure, label in DIFFICULTY.items():
        values = [r[measure] for r in rows if _finite(r.get(measure))]
        if len(values) < 2:
            continue
        edges = np.unique(np.quantile(values, np.linspace(0, 1, 6)))
        if edges.size < 2:
            continue
        fig, ax = plt.subplots(figsize=(6.5, 4))
        centres = 0.5 * (edges[:-1] + edges[1:])
        for (model, planner), rs in series:
            rate = []
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                inside = [
                    r["success"] for r in rs if _finite(r.get(measure)) and lo <= r[measure] <= hi
                ]
                rate.append(100 * np.mean(inside) if inside else np.nan)
            ax.plot(centres, rate, "o-", label=f"{model} {planner}")
        ax.set_xlabel(label)
        ax.set_ylabel("success (%)")
        ax.set_ylim(-5, 105)
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
        ax.set_title(f"Success against {label} (quintile bins)", fontsize=9)
        fig.tight_layout()
        name = f"success_vs_{measure}.png"
        _save(fig, out / name)
        plt.close(fig)
        written.append(name)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for (model, planner), rs in series:
        e = np.sort([r["e_mean_mm"] for r in rs if _finite(r.get("e_mean_mm"))])
        if e.size:
            ax.step(
                np.maximum(e, 1e-3),
                np.arange(1, e.size + 1) / e.size,
                where="post",
                label=f"{model} {planner}",
            )
    ax.set_xscale("log")
    ax.axvline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("final e_mean (mm)")
    ax.set_ylabel("fraction of runs at or below")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Distribution of the final e_mean", fontsize=9)
    fig.tight_layout()
    _save(fig, out / "e_mean_cdf.png")
    plt.close(fig)
    written.append("e_mean_cdf.png")
    return written


def _save(fig, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    write_bytes_atomic(path, buffer.getvalue())


def worst_runs(out: Path, rows, jobs: list[Job], summaries, count: int = 10) -> list[str]:
    """The `count` runs with the largest e_mean, each with a shape plot in worst/."""
    from mjcable.experiments.plots import plot_run_shapes

    order = sorted(
        range(len(rows)),
        key=lambda i: -(rows[i]["e_mean_mm"] if _finite(rows[i]["e_mean_mm"]) else math.inf),
    )[:count]
    (out / "worst").mkdir(exist_ok=True)
    lines = []
    for i in order:
        row, job, summary = rows[i], jobs[i], summaries[i]
        line = (
            f"- `{row['task']}` ({row['family']}) {row['model']} / {row['planner']}: e_mean "
            f"{_f(row['e_mean_mm'])} mm, oracle {_f(row['oracle_e_mean_mm'])} mm; "
            f"{summary.get('reason') or 'success'}"
        )
        final = summary.get("final_shape")
        if final is not None:
            task = load_task(job.task_path)
            profiles = []
            log = out / "runs" / job.name / "log.npz"
            if log.exists():
                with np.load(log) as data:
                    profiles = list(data["profiles"])
            buffer = io.BytesIO()
            title = f"{row['task']} - {row['model']} - {row['planner']}"
            plot_run_shapes(buffer, task, profiles, np.array(final), title)
            name = f"worst/{job.name}.png"
            write_bytes_atomic(out / name, buffer.getvalue())
            line += f" ![shapes]({name})"
        lines.append(line)
    return lines


def mismatch_table(rows: list[dict[str, Any]]) -> str:
    """On mismatched plants: per model x planner x scatter, the share of runs within the
    margin of the oracle (the verdict there) and the median gap, over every task and seed."""
    rows = [r for r in rows if r.get("mismatch_scatter") is not None]
    if not rows:
        return ""
    scatters = sorted({r["mismatch_scatter"] for r in rows})
    head = " | ".join(f"scatter {100 * s:.0f} %" for s in scatters)
    lines = [f"| model | planner | {head} |", "|---|---|" + "---|" * len(scatters)]
    for (model, planner), rs in sorted(_groups(rows, "model", "planner").items()):
        by = _groups(rs, "mismatch_scatter")
        cells = []
        for s in scatters:
            group = by.get((s,), [])
            gap = _median(r["gap_to_oracle_mm"] for r in group)
            cells.append(f"{_rate_cell(group)}; gap {_f(gap, 3)}" if group else "-")
        lines.append(f"| {model} | {planner} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plan_time_lines(rows: list[dict[str, Any]]) -> list[str]:
    """The route planner's initial plan time per model (median and largest), if it ran."""
    lines = []
    for (model, planner), rs in sorted(_groups(rows, "model", "planner").items()):
        times = [r["plan_time_s"] for r in rs if _finite(r.get("plan_time_s"))]
        if times:
            lines.append(
                f"- {model} / {planner}: initial plan {np.median(times):.2f} s median, "
                f"{max(times):.2f} s largest, over {len(times)} runs"
            )
    return ["## Planning time", "", *lines, ""] if lines else []


def report_markdown(rows, models, planners, wall, engine, jobs, figures, worst, tasks_dir) -> str:
    n_tasks = len({r["task"] for r in rows})
    failed = [r for r in rows if not r["success"]]
    reasons: dict[str, int] = defaultdict(int)
    for r in failed:
        reasons[(r.get("reason") or "?").split(":")[0]] += 1
    lines = [
        "# Planner benchmark",
        "",
        f"{len(rows)} runs: {n_tasks} tasks from `{tasks_dir}` x models {', '.join(models)} x "
        f"planners {', '.join(planners)}, in {wall:.1f} s wall on the `{engine}` engine with "
        f"{jobs} worker(s). Errors in mm. Success: e_mean <= 1 mm and Euclidean e_max <= 5 mm "
        "after the settle phase (a mismatched plant: within 0.2 mm of the oracle). The "
        "oracle optimises the poses on the plant's own statics from several starts, the "
        "task's generating path among them; the gap is the planner's e_mean minus the oracle's.",
        "",
        "## Success rate per model, planner and family",
        "",
        "Successes / runs (rate, 95 % Wilson interval).",
        "",
        success_table(rows),
        "## Planners ranked per model and family",
        "",
        ranking_table(rows),
        *(
            [
                "## Success against perception noise and occlusion",
                "",
                "Noise: sigma per coordinate of every point the planner sees; hidden: interior "
                "points missing from every measurement (filled by the planner's `perceive`). "
                "Metrics on the true shape.",
                "",
                perception_table(rows),
            ]
            if perception_table(rows)
            else []
        ),
        *(
            [
                "## Mismatched plants against the oracle",
                "",
                "Bending x1.5, 0.03 rad natural curvature per joint, per-joint stiffness "
                "scatter of the size given, over the scatter seeds run. A run succeeds when "
                "its e_mean is within 0.2 mm of the oracle's best on that plant's statics; "
                "cells: successes / runs (rate, 95 % Wilson interval); median gap (mm).",
                "",
                mismatch_table(rows),
            ]
            if mismatch_table(rows)
            else []
        ),
        *plan_time_lines(rows),
        "## Figures",
        "",
        *[f"![{name}]({name})" for name in figures],
        "",
        "## The ten worst runs",
        "",
        *worst,
        "",
        "## Why runs failed",
        "",
        *[f"- {reason}: {count}" for reason, count in sorted(reasons.items())],
        "",
    ]
    return "\n".join(lines)
