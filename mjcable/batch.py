"""Batches of runs (`reproduce`, `compare`): one job per task x model x planner.

- Each job runs in a worker process; a failed job (a crash included) is recorded with
  `success: false` and its `reason`, and the others go on.
- Each job's outputs are written atomically (to a temporary name, then renamed) to
  `OUT/runs/<task>__<model>__<planner>[__mismatch[-seedS]]/` the moment it finishes.
- `resume=True` skips jobs whose `result.json` exists and was made with the same job key (the
  job and its task file's contents; jobs that crashed are run again), so an interrupted batch
  (Ctrl-C, kill) picks up where it stopped; the final tables equal an uninterrupted batch's
  because every number in them comes from those per-job files.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mjcable.task import PlantMismatch, load_task

#: The `[plant]` table used by `--mismatch` (issue 2's example).
DEFAULT_MISMATCH = PlantMismatch(
    bending_scale=1.5, natural_curvature=0.03, stiffness_scatter=0.3, seed=0
)


def mismatch_with_seed(seed: int) -> PlantMismatch:
    """DEFAULT_MISMATCH with another scatter draw."""
    return replace(DEFAULT_MISMATCH, seed=int(seed))


@dataclass(frozen=True)
class Job:
    task_path: str
    model: str
    planner: str
    mismatch: bool = False
    config: dict[str, Any] = field(default_factory=dict)  # RunConfig overrides
    mismatch_seed: int = 0  # the scatter draw of DEFAULT_MISMATCH when `mismatch`

    @property
    def name(self) -> str:
        stem = Path(self.task_path).stem
        variant = ""
        if self.mismatch:
            variant = "__mismatch" + (f"-seed{self.mismatch_seed}" if self.mismatch_seed else "")
        return f"{stem}__{self.model}__{self.planner}{variant}"

    def key(self) -> str:
        """What a finished run must match to be resumed: the job and its task file's contents
        (a regenerated task reruns)."""
        try:
            digest = hashlib.sha256(Path(self.task_path).read_bytes()).hexdigest()
        except OSError:
            digest = "missing"
        return json.dumps({**asdict(self), "task_sha256": digest}, sort_keys=True, default=str)


def write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=True))
    os.replace(tmp, path)


def run_job(job: Job, out_dir: str, plots: bool = True) -> dict[str, Any]:
    """Run one job and write its folder. Never raises: a crash becomes a failed result."""
    from mjcable.runner import RunConfig, run_task

    folder = Path(out_dir) / "runs" / job.name
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        task = load_task(job.task_path)
        if job.mismatch:
            task = task.with_plant(mismatch_with_seed(job.mismatch_seed))
        config = RunConfig(model=job.model, planner=job.planner, **job.config)
        result = run_task(task, config)
        summary = result.summary
        from mjcable.reachability import error_bounds

        # What a planner could at best reach: on its own model where the setup cannot reach
        # the task, on the plant's own statics (scatter, finer discretisation) where they differ.
        summary.update(error_bounds(task, result.statics))
        np.savez_compressed(
            folder / "log.npz", **result.log.arrays(), profiles=np.array(result.profiles)
        )
        if plots:
            from mjcable.plots import plot_run_error, plot_run_shapes

            title = f"{task.name} - {job.model} - {job.planner}"
            plot_run_shapes(folder / "shapes.png", task, result.profiles, result.final_shape, title)
            plot_run_error(folder / "error.png", result.log.arrays(), title)
    except Exception as exc:  # a crash in one job must not stop the batch
        summary = {
            "task": Path(job.task_path).stem,
            "model": job.model,
            "planner": job.planner,
            "success": False,
            "reason": f"crashed: {type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "wall_time_s": time.perf_counter() - start,
        }
    summary["mismatch"] = job.mismatch
    summary["job_key"] = job.key()
    write_json_atomic(folder / "result.json", summary)
    return summary


def load_done(out_dir: Path, job: Job) -> dict[str, Any] | None:
    path = out_dir / "runs" / job.name / "result.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if data.get("job_key") != job.key():
        return None
    reason = data.get("reason") or ""
    if reason.startswith(("crashed:", "worker died:")):
        return None  # a crash (e.g. a missing Menagerie) is retried, a failed run is not
    return data


class Progress:
    """A one-line text progress bar on stderr (plain lines when stderr is not a terminal)."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.start = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def update(self, label: str) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        width = 24
        filled = int(width * self.done / max(1, self.total))
        bar = "#" * filled + "-" * (width - filled)
        line = f"[{bar}] {self.done}/{self.total} {elapsed:5.0f}s eta {eta:4.0f}s  {label}"
        if self.tty:
            self.stream.write("\r\033[K" + line)
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def run_batch(
    jobs: list[Job],
    out_dir: Path,
    *,
    workers: int = 1,
    resume: bool = False,
    plots: bool = True,
    quiet: bool = False,
) -> list[dict[str, Any]]:
    """Run the jobs, `workers` at a time; returns their summaries in job order."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict[int, dict[str, Any]] = {}
    todo = []
    for i, job in enumerate(jobs):
        done = load_done(out_dir, job) if resume else None
        if done is not None:
            results[i] = done
        else:
            todo.append(i)
    progress = Progress(len(jobs)) if not quiet else None
    if progress is not None:
        progress.done = len(results)
        if results:
            sys.stderr.write(f"resuming: {len(results)} of {len(jobs)} jobs already done\n")

    def label(summary: dict[str, Any]) -> str:
        state = "ok" if summary.get("success") else "FAILED"
        err = summary.get("e_mean_mm")
        err_text = f" e_mean {err:.3f} mm" if isinstance(err, float) else ""
        who = f"{summary.get('task')} {summary.get('model')} {summary.get('planner')}"
        return f"{who}: {state}{err_text}"

    if workers <= 1:
        for i in todo:
            results[i] = run_job(jobs[i], str(out_dir), plots)
            if progress:
                progress.update(label(results[i]))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            pending = {pool.submit(run_job, jobs[i], str(out_dir), plots): i for i in todo}
            try:
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        i = pending.pop(fut)
                        try:
                            results[i] = fut.result()
                        except Exception as exc:  # the worker process itself died
                            results[i] = {
                                "task": Path(jobs[i].task_path).stem,
                                "model": jobs[i].model,
                                "planner": jobs[i].planner,
                                "success": False,
                                "reason": f"worker died: {type(exc).__name__}: {exc}",
                                "mismatch": jobs[i].mismatch,
                                "job_key": jobs[i].key(),
                            }
                            folder = out_dir / "runs" / jobs[i].name
                            folder.mkdir(parents=True, exist_ok=True)
                            write_json_atomic(folder / "result.json", results[i])
                        if progress:
                            progress.update(label(results[i]))
            except KeyboardInterrupt:
                for fut in pending:
                    fut.cancel()
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    return [results[i] for i in range(len(jobs))]
