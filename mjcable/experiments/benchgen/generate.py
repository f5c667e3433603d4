"""Making benchmark tasks: one task per seed from a family's path, a benchmark of many, and its
files (see :mod:`mjcable.experiments.benchgen`)."""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mjcable.core.task import (
    SETUPS,
    BenchmarkInfo,
    Cable,
    Task,
    task_from_dict,
    task_to_toml,
)
from mjcable.errors import ConfigError, MjcableError, TaskError
from mjcable.experiments.benchgen.families import (
    FAMILIES,
    FAMILY_SETUPS,
    MIN_CHANGE_MM,
    check_outcome,
    waypoints,
)
from mjcable.experiments.benchgen.paths import PathRejected, Statics, follow, start, statics_for
from mjcable.experiments.taskgen import CABLE_50, CABLE_70

#: Paths drawn per task before giving up.
MAX_ATTEMPTS = 60


class GenerationFailed(MjcableError):
    """No path passed the checks within MAX_ATTEMPTS draws."""


# ---------------------------------------------------------------------------------------------
# Tasks.


def cable_for(setup: str) -> Cable:
    """The shipped tasks' cables: 0.70 m for UIDeform and BIDeform, 0.50 m for BMDeform."""
    return CABLE_50 if setup == "BMDeform" else CABLE_70


def task_seed(seed: int, index: int) -> int:
    """Task `index`'s own seed, from the benchmark's."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@dataclass
class Made:
    task: Task
    attempts: int
    rejections: Counter


def make_task(name: str, setup: str, family: str, model: str, seed: int) -> Made:
    """One task: draw paths from ``default_rng(seed)`` until one passes every check."""
    if setup not in FAMILY_SETUPS[family]:
        raise ConfigError(f"--families: {family} does not apply to {setup}")
    rng = np.random.default_rng(seed)
    cable = cable_for(setup)
    statics = statics_for(cable, model)
    rejections: Counter = Counter()
    for attempt in range(1, MAX_ATTEMPTS + 1):
        path = waypoints(family, setup, cable, rng)
        try:
            task = _task_from_path(name, setup, family, statics, seed, path)
        except PathRejected as exc:
            rejections[exc.reason] += 1
            continue
        return Made(task, attempt, rejections)
    raise GenerationFailed(
        f"{name}: no {family} path passed the checks in {MAX_ATTEMPTS} draws "
        f"({', '.join(f'{k} {v}' for k, v in rejections.most_common())})"
    )


def _task_from_path(name, setup, family, statics: Statics, seed, path) -> Task:
    trace = follow(statics, start(statics, path[0]), path)
    initial, desired = statics.observe(trace.initial), statics.observe(trace.final)
    change = float(np.linalg.norm(desired - initial, axis=1).mean()) * 1e3
    if change < MIN_CHANGE_MM[family]:
        raise PathRejected("too close", f"{change:.1f} mm")
    check_outcome(family, initial, desired, statics.cable)
    moves = np.diff(path, axis=0)
    info = BenchmarkInfo(
        family=family,
        model=statics.name,
        seed=seed,
        path_length_m=float(
            np.linalg.norm(moves[:, 0, :2], axis=1).sum()
            + np.linalg.norm(moves[:, 1, :2], axis=1).sum()
        ),
        path_length_rad=float(np.abs(moves[:, :, 2]).sum()),
        max_joint_bend=trace.max_joint_bend,
        min_slack=1.0 - trace.max_end_distance / statics.cable.length,
        generating_poses=path.reshape(-1, 6),
    )
    data = {
        "name": name,
        "setup": setup,
        "description": f"Generated {family} task on the {statics.name} statics.",
        "cable": asdict(statics.cable),  # the field names are the schema's
        "shape": {
            "initial": initial.tolist(),
            "desired": desired.tolist(),
            "initial_poses": trace.initial.poses.tolist(),
        },
        "benchmark": info.to_dict(),
    }
    try:
        return task_from_dict(data, f"<generated {name}>")
    except TaskError as exc:
        raise PathRejected("task check", str(exc)) from None


def combos(setups: tuple[str, ...], families: tuple[str, ...]) -> list[tuple[str, str]]:
    """The (setup, family) pairs a benchmark cycles through, in a fixed order."""
    return [
        (s, f)
        for s in SETUPS
        if s in setups
        for f in FAMILIES
        if f in families and s in FAMILY_SETUPS[f]
    ]


@dataclass
class Summary:
    """Per family: tasks made, paths drawn, and why the rejected ones failed; seconds per task."""

    made: Counter = field(default_factory=Counter)
    drawn: Counter = field(default_factory=Counter)
    reasons: dict[str, Counter] = field(default_factory=dict)
    seconds: list[float] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = []
        for family in FAMILIES:
            if not self.made[family]:
                continue
            drawn = self.drawn[family]
            rejected = drawn - self.made[family]
            why = ", ".join(f"{k} {v}" for k, v in self.reasons[family].most_common())
            out.append(
                f"{family}: {self.made[family]} tasks, {drawn} paths drawn, "
                f"{rejected / drawn:.0%} rejected{f' ({why})' if why else ''}"
            )
        if self.seconds:
            t = np.array(self.seconds)
            out.append(
                f"time per task: mean {t.mean():.2f} s, max {t.max():.2f} s, total {t.sum():.1f} s"
            )
        return out


def make_benchmark(
    count: int,
    seed: int,
    setups: tuple[str, ...] = SETUPS,
    families: tuple[str, ...] = FAMILIES,
    model: str = "mass-spring",
    progress: Callable[[str], None] | None = None,
) -> tuple[list[Task], Summary]:
    """`count` tasks spread evenly over the setups x families that apply."""
    pairs = combos(tuple(setups), tuple(families))
    if not pairs:
        raise ConfigError(
            f"--families: none of {', '.join(families)} applies to {', '.join(setups)}"
        )
    width = max(3, len(str(count - 1)))
    tasks, summary = [], Summary()
    for index in range(count):
        setup, family = pairs[index % len(pairs)]
        name = f"bench-{setup.lower()}-{family}-{index:0{width}d}"
        began = time.perf_counter()
        made = make_task(name, setup, family, model, task_seed(seed, index))
        took = time.perf_counter() - began
        tasks.append(made.task)
        summary.made[family] += 1
        summary.drawn[family] += made.attempts
        summary.reasons.setdefault(family, Counter()).update(made.rejections)
        summary.seconds.append(took)
        if progress is not None:
            rejected = ", ".join(f"{k} {v}" for k, v in made.rejections.most_common())
            progress(
                f"[{index + 1}/{count}] {name}: {made.attempts} path(s)"
                f"{f' (rejected: {rejected})' if rejected else ''}, {took:.2f} s"
            )
    return tasks, summary


def write_benchmark(directory: str | Path, tasks: list[Task]) -> list[Path]:
    """One `<name>.toml` per task in `directory` (made if missing)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for task in tasks:
        path = directory / f"{task.name}.toml"
        path.write_text(
            "# Made by `mjcable make-benchmark` (mjcable/experiments/benchgen/).\n"
            + task_to_toml(task)
        )
        paths.append(path)
    return paths


def stderr_progress(line: str) -> None:
    """Progress lines go to stderr, one per task."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
