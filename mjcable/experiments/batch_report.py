"""Batch reports: results.csv / results.json, Markdown tables laid out like the paper's Tables 2
and 3 with the paper's numbers beside ours, box plots (Figs. 7/10) and shape grids (Figs. 6/9)."""

from __future__ import annotations

import csv
import glob
import io
import json
import math
import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core.task import load_task
from mjcable.experiments.outputs import safe_name, write_bytes_atomic, write_text_atomic
from mjcable.experiments.plots import plot_boxes, plot_shape_grid

#: The paper's Table 2 (UIDeform, BIDeform) and Table 3 (BMDeform): (e_max, e_mean, e_std) mm.
PAPER = {
    "UIDeform": {
        1: (3.4, 2.1, 1.1),
        2: (53.2, 28.4, 21.5),
        3: (11.6, 4.6, 4.6),
        4: (50.9, 24.0, 20.1),
        5: (8.5, 4.1, 2.9),
        6: (68.7, 31.7, 26.9),
    },
    "BIDeform": {
        1: (3.3, 1.6, 1.0),
        2: (2.7, 1.0, 1.0),
        3: (16.0, 5.1, 5.0),
        4: (3.4, 1.7, 1.2),
        5: (2.9, 1.3, 1.1),
        6: (3.1, 0.9, 1.1),
    },
    "BMDeform": {
        1: (2.0, 1.5, 0.3),
        2: (2.3, 0.8, 0.7),
        3: (8.7, 2.8, 3.2),
        4: (2.3, 1.0, 0.7),
        5: (1.8, 0.8, 0.6),
        6: (2.0, 1.3, 0.3),
    },
}

CSV_KEYS = [
    "task",
    "task_file",
    "setup",
    "model",
    "planner",
    "mismatch",
    "success",
    "reason",
    "e_max_mm",
    "e_max_euclid_mm",
    "e_mean_mm",
    "e_std_mm",
    "stages",
    "stages_completed",
    "sim_time_s",
    "wall_time_s",
    "best_reachable_e_mean_mm",
]


def _tc(task_name: str) -> int | None:
    m = re.search(r"tc(\d+)", task_name)
    return int(m.group(1)) if m else None


def _f(value: Any, digits: int = 2) -> str:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return f"{value:.{digits}f}"
    return "-"


def flat_row(summary: dict[str, Any]) -> dict[str, Any]:
    row = {k: summary.get(k) for k in CSV_KEYS}
    best = summary.get("best_reachable") or {}
    row["best_reachable_e_mean_mm"] = best.get("e_mean_mm")
    return row


def write_tables(out_dir: Path, results: list[dict[str, Any]]) -> None:
    """results.csv (one row per run, :data:`CSV_KEYS`) and results.json, each atomically."""
    rows = [flat_row(r) for r in results]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_KEYS)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(out_dir / "results.csv", buffer.getvalue())
    slim = [{k: v for k, v in r.items() if k not in ("traceback",)} for r in results]
    write_text_atomic(out_dir / "results.json", json.dumps(slim, indent=1, allow_nan=True))


def _draw(plot, *args: Any) -> bytes:
    """The PNG that `plot(file, *args)` draws."""
    buffer = io.BytesIO()
    plot(buffer, *args)
    return buffer.getvalue()


def _draw_star(spec: tuple[str, Any, tuple]) -> bytes:
    _, plot, args = spec
    return _draw(plot, *args)


def _draw_all(specs: list[tuple[str, Any, tuple]], workers: int) -> list[bytes]:
    """Every figure of `specs` ((name, plot, args) each), `workers` at a time in forked
    processes where processes fork (cheap: matplotlib is loaded already), else one by one.
    They are the serial tail of a batch: 3.3 s for reproduce's seven, on a loaded 2-core
    machine (a scratch timing)."""
    import multiprocessing

    if workers <= 1 or len(specs) < 2 or multiprocessing.get_start_method() != "fork":
        return [_draw_star(spec) for spec in specs]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(workers, len(specs))) as pool:
        return list(pool.map(_draw_star, specs))


def _metric_cells(r: dict[str, Any] | None) -> list[str]:
    if r is None:
        return ["-", "-", "-", "-"]
    ok = "yes" if r.get("success") else "**no**"
    return [_f(r.get("e_max_mm")), _f(r.get("e_mean_mm")), _f(r.get("e_std_mm")), ok]


def paper_tables(results: list[dict[str, Any]], model: str, mismatch: bool) -> str:
    """Tables 2 and 3 for one model (and plant variant), ours beside the paper's, per planner."""
    by_key = {
        (r.get("task"), r.get("planner")): r
        for r in results
        if r.get("model") == model and bool(r.get("mismatch")) == mismatch
    }
    planners = sorted({p for (_, p) in by_key})
    variant = "mismatched plant" if mismatch else "plant equal to the planner's assumptions"
    out = [f"### {model}, {variant}", ""]
    for planner in planners:
        out += [
            f"**Table 2 (UIDeform vs BIDeform), planner `{planner}`** (mm; paper in brackets; "
            "`ok` = run met the success tolerance)",
            "",
        ]
        out.append(
            "| TC | UI e_max | UI e_mean | UI e_std | UI ok | UI best one-arm e_mean "
            "| BI e_max | BI e_mean | BI e_std | BI ok |"
        )
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        for tc in range(1, 7):
            ui = by_key.get((f"uideform-tc{tc}", planner))
            bi = by_key.get((f"bideform-tc{tc}", planner))
            if ui is None and bi is None:
                continue
            cells = [f"TC{tc}"]
            for setup, r in (("UIDeform", ui), ("BIDeform", bi)):
                ours = _metric_cells(r)
                paper = PAPER[setup][tc]
                cells += [
                    f"{ours[0]} ({paper[0]})",
                    f"{ours[1]} ({paper[1]})",
                    f"{ours[2]} ({paper[2]})",
                    ours[3],
                ]
                if setup == "UIDeform":
                    best = (r or {}).get("best_reachable") or {}
                    cells.append(_f(best.get("e_mean_mm")) if best else "n/a (reachable)")
            out.append("| " + " | ".join(cells) + " |")
        out += ["", f"**Table 3 (BMDeform), planner `{planner}`** (mm; paper in brackets)", ""]
        out.append("| | " + " | ".join(f"TC{tc}" for tc in range(1, 7)) + " |")
        out.append("|---|" + "---|" * 6)
        cells = {name: [] for name in ("e_max", "e_mean", "e_std", "ok")}
        for tc in range(1, 7):
            ours = _metric_cells(by_key.get((f"bmdeform-tc{tc}", planner)))
            paper = PAPER["BMDeform"][tc]
            cells["e_max"].append(f"{ours[0]} ({paper[0]})")
            cells["e_mean"].append(f"{ours[1]} ({paper[1]})")
            cells["e_std"].append(f"{ours[2]} ({paper[2]})")
            cells["ok"].append(ours[3])
        for name, values in cells.items():
            out.append(f"| {name} | " + " | ".join(values) + " |")
        out.append("")
    return "\n".join(out)


def oracle_table(results: list[dict[str, Any]]) -> str:
    """Each planner's e_mean beside the oracle's best: the best poses found on the plant's
    own statics (its stiffness scatter, its discretisation), which only the oracle knows. One
    row per task, model and plant."""
    rows: dict[tuple, dict[str, dict[str, Any]]] = {}
    for r in results:
        if r.get("oracle_best"):
            key = (r["task"], r["model"], "mismatch" if r.get("mismatch") else "nominal")
            rows.setdefault(key, {})[r["planner"]] = r
    if not rows:
        return ""
    planners = sorted({p for v in rows.values() for p in v})
    lines = [
        "| task | model | plant | oracle best e_mean | " + " | ".join(planners) + " |",
        "|---|---|---|---|" + "---|" * len(planners),
    ]
    for key in sorted(rows):
        oracle = next(iter(rows[key].values()))["oracle_best"].get("e_mean_mm")
        cells = [_f(rows[key][p].get("e_mean_mm")) if p in rows[key] else "-" for p in planners]
        lines.append(f"| {' | '.join(key)} | {_f(oracle)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def seed_table(task_paths: list[str], mismatch, seeds=range(10), tolerance_mm: float = 1.0) -> str:
    """For each reachable task, the oracle's best e_mean on the mass-spring cable for the
    mismatch with each of `seeds`: the runs use one draw, and the draw decides what any planner
    can reach."""
    from mjcable.experiments.oracle import oracle_over_seeds

    seeds = list(seeds)
    lines = [
        f"| task | seed {mismatch.seed} (the mass-spring runs') | min | median | max | "
        f"seeds <= {tolerance_mm:g} mm |",
        "|---|---|---|---|---|---|",
    ]
    every = np.ones(len(seeds), bool)
    for path in sorted(task_paths):
        task = load_task(path)
        if task.expect_unreachable:
            continue
        v = oracle_over_seeds(task, mismatch, seeds)
        if mismatch.seed in seeds:
            ours = float(v[seeds.index(mismatch.seed)])
        else:
            ours = float(oracle_over_seeds(task, mismatch, [mismatch.seed])[0])
        if task.setup != "UIDeform":
            every &= v <= tolerance_mm
        lines.append(
            f"| {task.name} | {_f(ours)} | {_f(v.min())} | {_f(float(np.median(v)))} | "
            f"{_f(v.max())} | {int((v <= tolerance_mm).sum())}/{len(seeds)} |"
        )
    good = [s for s, ok in zip(seeds, every, strict=True) if ok]
    lines += [
        "",
        f"Seeds {seeds[0]}-{seeds[-1]} for which every BIDeform and BMDeform task is reachable "
        f"to {tolerance_mm:g} mm: {', '.join(map(str, good)) or 'none'}.",
    ]
    return "\n".join(lines) + "\n"


def failures_section(results: list[dict[str, Any]]) -> str:
    failed = [r for r in results if not r.get("success")]
    if not failed:
        return "All runs met the success tolerance.\n"
    lines = [f"{len(failed)} of {len(results)} runs did not succeed:", ""]
    for r in failed:
        expected = (
            " (expected: the desired shape breaks the setup's clamp)"
            if r.get("expect_unreachable")
            else ""
        )
        variant = " [mismatch]" if r.get("mismatch") else ""
        lines.append(
            f"- `{r.get('task')}` {r.get('model')} / {r.get('planner')}{variant}: "
            f"{r.get('reason')}{expected}"
        )
    return "\n".join(lines) + "\n"


def _errors(r: dict[str, Any]) -> list[float]:
    return list(r.get("point_errors_mm") or [])


def figures(out_dir: Path, results: list[dict[str, Any]], workers: int = 1) -> list[str]:
    """Box plots and shape grids, drawn `workers` at a time; returns the file names written."""
    specs = _figure_specs(out_dir, results)
    for (name, _, _), image in zip(specs, _draw_all(specs, workers), strict=True):
        write_bytes_atomic(out_dir / name, image)
    return [name for name, _, _ in specs]


def _figure_specs(out_dir: Path, results: list[dict[str, Any]]) -> list[tuple[str, Any, tuple]]:
    """What :func:`figures` draws: (file name, plot function, its arguments after the file)."""
    specs: list[tuple[str, Any, tuple]] = []
    models = sorted({r.get("model") for r in results})
    planners = sorted({r.get("planner") for r in results})
    for mismatch in sorted({bool(r.get("mismatch")) for r in results}):
        suffix = "_mismatch" if mismatch else ""
        subset = [r for r in results if bool(r.get("mismatch")) == mismatch]
        for model in models:
            for planner in planners:
                rs = {
                    r["task"]: r
                    for r in subset
                    if r.get("model") == model and r.get("planner") == planner and "task" in r
                }
                if not rs:
                    continue
                groups: dict[str, dict[str, list[float]]] = defaultdict(dict)
                for setup in ("UIDeform", "BIDeform"):
                    for tc in range(1, 7):
                        r = rs.get(f"{setup.lower()}-tc{tc}")
                        if r:
                            groups[f"TC{tc}"][setup] = _errors(r)
                if groups:
                    name = safe_name(f"box_fig7_{model}_{planner}{suffix}") + ".png"
                    title = f"Fig. 7: point errors, {model}, {planner}{suffix}"
                    specs.append((name, plot_boxes, (dict(groups), title)))
                groups = defaultdict(dict)
                for tc in range(1, 7):
                    r = rs.get(f"bmdeform-tc{tc}")
                    if r:
                        groups[f"TC{tc}"]["BMDeform"] = _errors(r)
                if groups:
                    name = safe_name(f"box_fig10_{model}_{planner}{suffix}") + ".png"
                    title = f"Fig. 10: point errors, BMDeform, {model}, {planner}{suffix}"
                    specs.append((name, plot_boxes, (dict(groups), title)))
        # Shape grids: per setup, all models and planners' final shapes on one panel per task.
        for setup in ("UIDeform", "BIDeform", "BMDeform"):
            panels = []
            for tc in range(1, 7):
                task_name = f"{setup.lower()}-tc{tc}"
                rs = [r for r in subset if r.get("task") == task_name and r.get("final_shape")]
                if not rs:
                    continue
                task = load_task(rs[0]["source"])
                profiles = _profiles(out_dir, rs[0])
                finals = {f"{r['model']} {r['planner']}": np.array(r["final_shape"]) for r in rs}
                panels.append(
                    {
                        "initial": task.initial,
                        "desired": task.desired,
                        "profiles": profiles,
                        "finals": finals,
                        "title": task_name,
                    }
                )
            if panels:
                name = f"shapes_{setup.lower()}{suffix}.png"
                specs.append((name, plot_shape_grid, (panels, f"{setup}: final shapes{suffix}")))
    return specs


def _profiles(out_dir: Path, summary: dict[str, Any]) -> list[np.ndarray]:
    """Algorithm 1's profiles for a task, from any of its runs' log.npz (they are equal)."""
    stem = safe_name(Path(summary.get("task_file") or str(summary["task"])).stem)
    for folder in (out_dir / "runs").glob(f"{glob.escape(stem)}__*"):
        log = folder / "log.npz"
        if log.exists():
            with np.load(log) as data:
                return list(data["profiles"])
    return []


def model_disagreement(results: list[dict[str, Any]]) -> str:
    """Where models disagree: the largest distance between final shapes, per task and planner."""
    by = defaultdict(dict)
    for r in results:
        if r.get("final_shape") and not r.get("mismatch"):
            by[(r["task"], r["planner"])][r["model"]] = np.array(r["final_shape"])
    models = sorted({m for v in by.values() for m in v})
    if len(models) < 2:
        return ""
    pairs = [(a, b) for i, a in enumerate(models) for b in models[i + 1 :]]
    lines = [
        "| task | planner | " + " | ".join(f"{a} vs {b} (mm)" for a, b in pairs) + " |",
        "|---|---|" + "---|" * len(pairs),
    ]
    for (task, planner), shapes in sorted(by.items()):
        cells = []
        for a, b in pairs:
            if a in shapes and b in shapes:
                cells.append(_f(float(np.linalg.norm(shapes[a] - shapes[b], axis=1).max()) * 1e3))
            else:
                cells.append("-")
        lines.append(f"| {task} | {planner} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def results_table(results: list[dict[str, Any]]) -> str:
    lines = [
        "| task | model | planner | plant | e_max | e_mean | e_std | ok | sim s | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(
        results,
        key=lambda r: (
            r.get("task", ""),
            r.get("model", ""),
            r.get("planner", ""),
            bool(r.get("mismatch")),
        ),
    ):
        lines.append(
            f"| {r.get('task')} | {r.get('model')} | {r.get('planner')} | "
            f"{'mismatch' if r.get('mismatch') else 'nominal'} | {_f(r.get('e_max_mm'))} | "
            f"{_f(r.get('e_mean_mm'))} | {_f(r.get('e_std_mm'))} | "
            f"{'yes' if r.get('success') else 'no'} | {_f(r.get('sim_time_s'), 1)} | "
            f"{_f(r.get('wall_time_s'), 2)} |"
        )
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class BatchInfo:
    """What a batch report says about the batch besides its results."""

    tasks: Path  # the task folder
    task_paths: tuple[str, ...]  # its task files, for the mismatch seed table
    wall_s: float
    workers: int
    mismatch: Any = None  # the PlantMismatch of --mismatch, or None
    compare: bool = False  # a comparison across models: all runs and their disagreement


def batch_markdown(
    title: str,
    results: list[dict[str, Any]],
    models: list[str],
    planners: list[str],
    info: BatchInfo,
    figures: list[str],
) -> str:
    """report.md of `reproduce` / `compare`: the paper's tables per model, the oracle's best, the
    mismatch seeds, failures and figures."""
    lines = [
        f"# {title}",
        "",
        f"{len(results)} runs ({', '.join(models)}; planners {', '.join(planners)}) from "
        f"`{info.tasks}`, in {info.wall_s:.1f} s wall with {info.workers} worker(s). Errors in mm. "
        "Success: e_mean <= 1 mm and Euclidean e_max <= 5 mm after the settle phase.",
        "",
    ]
    for model in models:
        for mismatch in [False, True] if info.mismatch is not None else [False]:
            lines.append(paper_tables(results, model, mismatch))
    if info.compare:
        lines += ["## All runs", "", results_table(results)]
        disagreement = model_disagreement(results)
        if disagreement:
            lines += [
                "## Where the models disagree",
                "",
                "Largest point distance between the final shapes of two models "
                "(same task, same planner, nominal plant):",
                "",
                disagreement,
            ]
    oracle = oracle_table(results)
    if oracle:
        lines += [
            "## Planners against the oracle's best",
            "",
            "e_mean in mm. The oracle knows the simulated cable's statics (a mismatched "
            "plant's stiffness scatter; the MuJoCo chain's capsules where the planner assumes "
            "N points) and optimises the poses on them, pulling the cable at most 1e-5 L "
            "beyond its length: the best a planner can do on that cable without stretching "
            "it, up to the local optimisation (a planner's path may end slightly below). The "
            "planner's own model needs no oracle.",
            "",
            oracle,
        ]
    if info.mismatch is not None:
        lines += [
            "## Mismatched plant: how much the stiffness draw matters",
            "",
            "The oracle's best e_mean (mm) on the mass-spring cable with the same mismatch "
            "and seeds 0-9 (each seed draws another per-joint scatter; a MuJoCo chain draws "
            "one factor per chain joint from the same seed, so another pattern):",
            "",
            seed_table(list(info.task_paths), info.mismatch),
        ]
    lines += ["## Failures", "", failures_section(results), "## Figures", ""]
    lines += [f"![{name}]({name})" for name in figures]
    return "\n".join(lines) + "\n"
