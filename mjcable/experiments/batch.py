"""Batches of runs (`reproduce`, `compare`, `benchmark`): one job per task x model x planner.

- Each job runs in a worker (a local process, or a Ray task on a cluster) that reads nothing but
  the task text it is given and writes nothing; a failed job (a crash included) comes back with
  `success: false` and its `reason`, and the others go on.
- The driver writes each job's folder `OUT/runs/<task>__<model>__<planner>[__mismatch[-seedS]]/`
  the moment the job comes back, every file atomically and `result.json` last
  (:func:`mjcable.experiments.pipeline.store`), the same way for every engine.
- `resume=True` skips jobs whose `result.json` exists and was made with the same job key (the
  job and its task file's contents; jobs that crashed are run again), so an interrupted batch
  (Ctrl-C, kill) picks up where it stopped; the final tables equal an uninterrupted batch's
  because every number in them comes from those per-job files.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from mjcable.core.task import PlantMismatch
from mjcable.experiments.outputs import safe_name

#: The `[plant]` table used by `--mismatch` (issue 2's example).
DEFAULT_MISMATCH = PlantMismatch(
    bending_scale=1.5, natural_curvature=0.03, stiffness_scatter=0.3, seed=0
)


def mismatch_with_seed(seed: int, scatter: float | None = None) -> PlantMismatch:
    """DEFAULT_MISMATCH with another scatter draw (and, if given, another scatter size)."""
    mismatch = replace(DEFAULT_MISMATCH, seed=int(seed))
    return mismatch if scatter is None else replace(mismatch, stiffness_scatter=float(scatter))


@dataclass(frozen=True)
class Job:
    task_path: str
    model: str
    planner: str
    mismatch: bool = False
    config: dict[str, Any] = field(default_factory=dict)  # RunConfig overrides
    mismatch_seed: int = 0  # the scatter draw of DEFAULT_MISMATCH when `mismatch`
    mismatch_scatter: float | None = None  # its +- scatter fraction (None: DEFAULT_MISMATCH's)

    @property
    def name(self) -> str:
        """The job's folder name under ``runs/``: from the task file's name (unique within a
        folder), made safe and bounded (:func:`mjcable.experiments.outputs.safe_name`)."""
        stem = safe_name(Path(self.task_path).stem)
        variant = ""
        if self.mismatch:
            variant = "__mismatch" + (f"-seed{self.mismatch_seed}" if self.mismatch_seed else "")
            if self.mismatch_scatter is not None:
                variant += f"-scatter{self.mismatch_scatter:g}"
        seen = self.config.get("perception")
        if seen is not None and not seen.exact:
            variant += f"__noise{seen.noise_mm:g}mm-occluded{seen.occluded}-seed{seen.seed}"
        return f"{stem}__{self.model}__{safe_name(self.planner)}{variant}"

    def key(self) -> str:
        """What a finished run must match to be resumed: the job and its task file's contents
        (a regenerated task reruns)."""
        try:
            digest = hashlib.sha256(Path(self.task_path).read_bytes()).hexdigest()
        except OSError:
            digest = "missing"
        return json.dumps({**asdict(self), "task_sha256": digest}, sort_keys=True, default=str)


def read_task_text(job: Job) -> str:
    """The task file's text, read by the driver so that a worker on another machine needs no
    copy of the task folder."""
    return Path(job.task_path).read_text(encoding="utf-8")


def compute_job(
    job: Job, task_text: str, plots: bool = True, oracle: bool = False
) -> tuple[dict[str, Any], dict[str, bytes]]:
    """Run one job; returns its summary and the bytes of its other files. Writes nothing (the
    driver does, as results arrive) and never raises: a crash becomes a failed result."""
    from mjcable.core.task import load_task_text
    from mjcable.experiments.pipeline import artifacts, execute
    from mjcable.runner import RunConfig

    start = time.perf_counter()
    files: dict[str, bytes] = {}
    try:
        task = load_task_text(task_text, job.task_path)
        if job.mismatch:
            task = task.with_mismatch(mismatch_with_seed(job.mismatch_seed, job.mismatch_scatter))
        config = RunConfig(model=job.model, planner=job.planner, **job.config)
        result = execute(task, config, oracle=oracle)
        summary = result.summary
        files = artifacts(result, f"{task.name} - {job.model} - {job.planner}", plots)
    except Exception as exc:  # a crash in one job must not stop the batch
        summary = _failed(job, f"crashed: {type(exc).__name__}: {exc}")
        summary["traceback"] = traceback.format_exc()
        summary["wall_time_s"] = time.perf_counter() - start
    return _stamped(job, summary), files


def _failed(job: Job, reason: str) -> dict[str, Any]:
    """The summary of a job that produced no run (it crashed, or its worker died)."""
    return {
        "task": Path(job.task_path).stem,
        "model": job.model,
        "planner": job.planner,
        "success": False,
        "reason": reason,
    }


def _stamped(job: Job, summary: dict[str, Any]) -> dict[str, Any]:
    """`summary` with what identifies its job (the plant variant, task file, resume key)."""
    summary["mismatch"] = job.mismatch
    if job.mismatch:
        summary["mismatch_seed"] = job.mismatch_seed
        summary["mismatch_scatter"] = (
            DEFAULT_MISMATCH.stiffness_scatter
            if job.mismatch_scatter is None
            else job.mismatch_scatter
        )
    summary["task_file"] = Path(job.task_path).name
    summary["job_key"] = job.key()
    return summary


def store_job(out_dir: Path, job: Job, summary: dict[str, Any], files: dict[str, bytes]) -> None:
    from mjcable.experiments.pipeline import store

    store(Path(out_dir) / "runs" / job.name, summary, files)


def run_job(job: Job, out_dir: str, plots: bool = True) -> dict[str, Any]:
    """Run one job and write its folder (in this process)."""
    summary, files = compute_job(job, read_task_text(job), plots)
    store_job(Path(out_dir), job, summary, files)
    return summary


def load_done(out_dir: Path, job: Job) -> dict[str, Any] | None:
    path = out_dir / "runs" / job.name / "result.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("job_key") != job.key():
        return None  # also `[]`, `null`: not a result of this job
    if crashed(data):
        return None  # a crash (e.g. a missing Menagerie) is retried, a failed run is not
    return data


def crashed(summary: dict[str, Any]) -> bool:
    """Whether a job crashed (an exception, a dead worker) rather than ran and failed."""
    reason = summary.get("reason")
    return isinstance(reason, str) and reason.startswith(("crashed:", "worker died:"))


def _progress(total: int, done: int, quiet: bool):
    """A tqdm bar on stderr (plain lines when stderr is not a terminal)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=done,
        disable=quiet,
        file=sys.stderr,
        unit="run",
        dynamic_ncols=True,
        mininterval=0.0 if not sys.stderr.isatty() else 0.1,
    )


def _label(summary: dict[str, Any]) -> str:
    state = "ok" if summary.get("success") else "FAILED"
    err = summary.get("e_mean_mm")
    err_text = f" e_mean {err:.3f} mm" if isinstance(err, float) else ""
    who = f"{summary.get('task')} {summary.get('model')} {summary.get('planner')}"
    return f"{who}: {state}{err_text}"


def _died(job: Job, exc: BaseException) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The summary of a job whose worker process died (every retry of it)."""
    return _stamped(job, _failed(job, f"worker died: {type(exc).__name__}: {exc}")), {}


#: How often a worker checks that the batch that started it is still there, s.
PARENT_POLL_S = 0.5


def _watch_parent(parent: int) -> None:
    """Run in each worker: end it as soon as its parent (the batch) is gone, so a killed batch
    leaves no worker computing and no result written after it. Signals are the parent's to
    handle: it stops the workers itself on Ctrl-C and SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="mjcable-parent-watch", daemon=True).start()


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's processes now (shutdown alone lets running jobs finish)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


#: Modules of the jobs that are plain Python and numpy, safe to import before forking.
_PRELOAD_PLANTS = {"mass-spring": "mjcable.plants.mass_spring"}


def _preload(jobs: list[Job], plots: bool) -> None:
    """Import what the jobs will import before the pool starts its workers: forked workers (the
    default on Linux) then find it loaded instead of each importing it again, and the driver
    needs the plots for the report anyway. The built-in planners and the mass-spring plant
    only (plain Python and numpy); nothing that starts threads or opens devices."""
    import importlib

    import mjcable.experiments.oracle  # noqa: F401
    import mjcable.experiments.pipeline  # noqa: F401
    from mjcable.planners import PLANNERS

    if plots:
        import mjcable.experiments.plots  # noqa: F401
    modules = {PLANNERS[j.planner].partition(":")[0] for j in jobs if j.planner in PLANNERS}
    modules |= {_PRELOAD_PLANTS[j.model] for j in jobs if j.model in _PRELOAD_PLANTS}
    for name in sorted(modules):
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - the jobs that need it report it, as they did
            pass


def _run_local(jobs, todo, texts, workers, plots, oracle):
    """Yield (index, summary, files) as jobs finish, in worker processes (or inline)."""
    if workers <= 1:
        for i in todo:
            yield (i, *compute_job(jobs[i], texts[i], plots, oracle))
        return
    _preload([jobs[i] for i in todo], plots)
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=_watch_parent, initargs=(os.getpid(),)
    )
    with pool:
        pending = {pool.submit(compute_job, jobs[i], texts[i], plots, oracle): i for i in todo}
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    i = pending.pop(fut)
                    try:
                        yield (i, *fut.result())
                    except Exception as exc:  # the worker process itself died
                        yield (i, *_died(jobs[i], exc))
        except BaseException:  # Ctrl-C, SIGTERM (see cli), a failed write: stop every worker
            _stop_workers(pool)
            raise


def run_batch(
    jobs: list[Job],
    out_dir: Path,
    *,
    workers: int = 1,
    resume: bool = False,
    plots: bool = True,
    quiet: bool = False,
    engine: str = "local",
    address: str | None = None,
    oracle: bool = False,
) -> list[dict[str, Any]]:
    """Run the jobs on `engine` ("local": `workers` processes; "ray": a Ray cluster, see
    :mod:`mjcable.experiments.ray_engine`) and write each job's folder as it finishes; returns the
    summaries in job order. With `oracle`, every run gets the oracle's best on its plant."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict[int, dict[str, Any]] = {}
    todo = []
    for i, job in enumerate(jobs):
        done = load_done(out_dir, job) if resume else None
        if done is not None:
            results[i] = done
        else:
            todo.append(i)
    if results and not quiet:
        sys.stderr.write(f"resuming: {len(results)} of {len(jobs)} jobs already done\n")
    texts = {i: read_task_text(jobs[i]) for i in todo}
    if engine == "ray":
        from mjcable.experiments.ray_engine import run_on_ray

        stream = run_on_ray(jobs, todo, texts, plots, oracle, address=address, workers=workers)
    else:
        stream = _run_local(jobs, todo, texts, workers, plots, oracle)
    with _progress(len(jobs), len(results), quiet) as bar:
        for i, summary, files in stream:
            store_job(out_dir, jobs[i], summary, files)
            results[i] = summary
            bar.set_postfix_str(_label(summary), refresh=False)
            bar.update(1)
    return [results[i] for i in range(len(jobs))]
