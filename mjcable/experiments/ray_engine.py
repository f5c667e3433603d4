"""The Ray engine: a batch's jobs as Ray tasks, on this machine or on an existing cluster.

`pip install "mjcable[ray]"`. ``address=None`` starts a private local Ray instance with
`workers` CPUs; ``address="auto"`` (or ``"HOST:PORT"``) joins a cluster started with
``ray start --head`` (README). One job is one Ray task with one CPU; a worker that dies
mid-run (killed, out of memory, its node lost) is retried up to :data:`MAX_RETRIES` times,
so nothing is lost: the run is simply redone, and a run is deterministic. Workers get the task
text and return the summary and the files' bytes; the driver writes them as they arrive
(:func:`mjcable.experiments.batch.run_batch`), exactly as the local engine does.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

from mjcable.errors import ConfigError

#: Retries of a job whose worker process died (a job that fails by itself is not retried).
MAX_RETRIES = 3

#: Environment the workers need to build the same plants as the driver.
_FORWARDED_ENV = ("MJCABLE_MENAGERIE", "MUJOCO_GL", "PYTHONPATH")


def _ray():
    try:
        import ray
    except ImportError:
        raise ConfigError(
            '--engine ray: Ray is not installed (pip install "mjcable[ray]")'
        ) from None
    return ray


def run_on_ray(
    jobs: list,
    todo: list[int],
    texts: dict[int, str],
    plots: bool,
    oracle: bool,
    *,
    address: str | None = None,
    workers: int = 1,
) -> Iterator[tuple[int, dict[str, Any], dict[str, bytes]]]:
    """Yield (index, summary, files) for each job in `todo` as its Ray task finishes."""
    ray = _ray()
    from mjcable.experiments.batch import _died, compute_job

    env = {k: os.environ[k] for k in _FORWARDED_ENV if k in os.environ}
    started_here = not ray.is_initialized()
    if started_here:
        options: dict[str, Any] = {
            "include_dashboard": False,
            "log_to_driver": False,
            "configure_logging": False,
        }
        if address:
            # Another machine's workers need the environment; a runtime env costs every worker
            # its setup, so a private instance (whose workers inherit this process's) has none.
            options["address"] = address
            options["runtime_env"] = {"env_vars": env}
        else:
            options["num_cpus"] = workers
        try:
            ray.init(**options)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise ConfigError(
                f"--address: cannot connect to a Ray cluster at {address!r} ({exc})"
            ) from None
    remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(compute_job)
    pending: dict[Any, int] = {}
    try:
        pending = {remote.remote(jobs[i], texts[i], plots, oracle): i for i in todo}
        while pending:
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                i = pending.pop(ref)
                try:
                    summary, files = ray.get(ref)
                except ray.exceptions.RayError as exc:  # every retry's worker died
                    summary, files = _died(jobs[i], exc)
                yield i, summary, files
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started_here:
            ray.shutdown()
