"""One run from task to verdict, shared by `mjcable run` and every batch engine.

:func:`execute` runs the task (:func:`mjcable.runner.run_task`), adds the error bounds (the best a
setup can reach, and the oracle on the plant's own statics), and gives the verdict;
:func:`artifacts` turns the run into the bytes of its files, and :func:`store` writes them, each
atomically, ``result.json`` last (so a folder with a ``result.json`` is complete).

The verdict. On a plant equal to what a planner may assume (nominal `[plant]`), a run succeeds
when e_mean <= 1 mm and the Euclidean e_max <= 5 mm (:class:`~mjcable.runner.RunConfig`). On a
mismatched plant the desired shape is in general not an equilibrium of that cable, so no planner
can reach it (shown with the oracle); there a run succeeds when its e_mean is within
:data:`ORACLE_MARGIN_MM` of the oracle's best on the plant's own statics. Where the plant has no
statics (a cable on a table, ball joints), the absolute rule stays.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.core.task import Task
from mjcable.experiments.outputs import write_bytes_atomic, write_json_atomic
from mjcable.runner import RunConfig, RunResult, run_task

#: How far above the oracle's best e_mean (mm) a run on a mismatched plant may end.
ORACLE_MARGIN_MM = 0.2


def execute(
    task: Task,
    config: RunConfig,
    *,
    progress: Callable[[dict[str, Any]], None] | None = None,
    frame_sink: Callable[[np.ndarray], None] | None = None,
    oracle: bool = False,
) -> RunResult:
    """Run `task` and complete its summary with the error bounds and the verdict. With
    `oracle`, the oracle's best on the plant's statics is computed for every run (the
    benchmark's gap to it), not only where the plant differs from the planner's model."""
    from mjcable.cables.shape_model import EquilibriumNotFound
    from mjcable.experiments.oracle import best_error, error_bounds

    result = run_task(task, config, progress=progress, frame_sink=frame_sink)
    summary = result.summary
    summary.update(error_bounds(task, result.statics))
    if oracle and "oracle_best" not in summary:
        # On the plant's own statics only: another model's optimum is no bound for this plant.
        if result.statics is None:
            summary["oracle_best"] = {
                "e_mean_mm": math.nan,
                "reason": f"the {config.model} plant has no quasi-static model (statics)",
            }
        else:
            try:
                summary["oracle_best"] = best_error(task, result.statics)
            except EquilibriumNotFound as exc:
                summary["oracle_best"] = {
                    "e_mean_mm": math.nan,
                    "reason": f"no equilibrium: {exc}",
                }
    judge(summary, task)
    return result


def judge(summary: dict[str, Any], task: Task) -> None:
    """Apply the verdict rule of the module docstring to a run's summary (in place)."""
    summary["success_rule"] = "absolute"
    oracle = (summary.get("oracle_best") or {}).get("e_mean_mm")
    if task.mismatch.is_nominal or not isinstance(oracle, float) or not math.isfinite(oracle):
        return
    summary["success_rule"] = f"oracle + {ORACLE_MARGIN_MM:g} mm"
    reason = summary.get("reason")
    if reason is not None and not reason.startswith("final error above tolerance"):
        return  # the run itself failed (diverged, unreachable, time limit, ...)
    limit = oracle + ORACLE_MARGIN_MM
    ok = summary["e_mean_mm"] <= limit
    summary["success"] = bool(ok)
    summary["reason"] = (
        None
        if ok
        else f"final error above the oracle's: e_mean {summary['e_mean_mm']:.2f} mm > "
        f"{oracle:.2f} + {ORACLE_MARGIN_MM:g} mm"
    )


def artifacts(result: RunResult, title: str, plots: bool = True) -> dict[str, bytes]:
    """The files of one run folder besides result.json, as bytes: log.npz and, with `plots`,
    shapes.png (initial, desired, profiles, final) and error.png (error over time)."""
    files: dict[str, bytes] = {}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **result.log.arrays(), profiles=np.array(result.profiles))
    files["log.npz"] = buffer.getvalue()
    if plots:
        from mjcable.experiments.plots import plot_run_error, plot_run_shapes

        buffer = io.BytesIO()
        plot_run_shapes(buffer, result.task, result.profiles, result.final_shape, title)
        files["shapes.png"] = buffer.getvalue()
        buffer = io.BytesIO()
        plot_run_error(buffer, result.log.arrays(), title)
        files["error.png"] = buffer.getvalue()
    return files


def store(folder: Path, summary: dict[str, Any], files: dict[str, bytes]) -> None:
    """Write a run folder: every file atomically, result.json last."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        write_bytes_atomic(folder / name, data)
    write_json_atomic(folder / "result.json", summary)
