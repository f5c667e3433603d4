"""The `mjcable` command line's parser: one function per group of commands. Parsing only: the
commands themselves are in :mod:`mjcable.cli.commands`."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from mjcable.cli.arguments import (
    Parser,
    count,
    key_value,
    names,
    non_negative,
    number_list,
    plugin,
    positive,
    seed,
)

#: The planners `reproduce` and `compare` run by default: the paper's eq. 5 and our model-based
#: reading of it (the benchmark runs every planner).
PAPER_PLANNERS = ("paper", "equilibrium")

DESCRIPTION = (
    "The `mjcable` command line. Bad input exits with code 2 and one line saying what is wrong."
)


def build_parser() -> argparse.ArgumentParser:
    from mjcable.planners import planner_names
    from mjcable.plants import plant_names

    parser = Parser(prog="mjcable", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    plants, planners = plant_names(), planner_names()
    _add_run(sub, plants, planners)
    _add_batches(sub, plants, planners)
    _add_benchmark(sub, plants, planners)
    _add_friction_study(sub, plants, planners)
    _add_checks(sub, plants, planners)
    _add_task_files(sub, plants, planners)
    _add_scene(sub, plants, planners)
    return parser


def _add_run(sub, plants: list[str], planners: list[str]) -> None:
    """One task, with its flags."""
    p = sub.add_parser("run", help="run one task")
    p.add_argument("task", type=Path, help="task file (TOML)")
    p.add_argument("--model", type=plugin(plants, "mjcable.plants", "model"), default="mass-spring")
    p.add_argument(
        "--planner",
        type=plugin(planners, "mjcable.planners", "planner"),
        default="equilibrium",
    )
    p.add_argument(
        "--out", type=Path, help="output folder (default results/<task>-<model>-<planner>)"
    )
    p.add_argument("--video", type=Path, help="write an MP4 (MuJoCo models), 640x480 at 30 fps")
    p.add_argument(
        "--mismatch",
        action="store_true",
        help="simulate a cable unlike the planner's assumptions (overrides [plant])",
    )
    p.add_argument("--quiet", action="store_true")
    add_run_options(p)


def _add_batches(sub, plants: list[str], planners: list[str]) -> None:
    """`reproduce` and `compare`: every task of a folder with the paper's planners."""
    for name, help_text in (
        ("reproduce", "every task with both planners on one model"),
        ("compare", "every task on every model, side by side"),
    ):
        p = sub.add_parser(name, help=help_text)
        if name == "reproduce":
            p.add_argument(
                "--model",
                type=plugin(plants, "mjcable.plants", "model"),
                default="mass-spring",
            )
        else:
            p.add_argument(
                "--models",
                type=names(plants, "models", "mjcable.plants"),
                default=plants,
            )
        p.add_argument(
            "--planners",
            type=names(planners, "planners", "mjcable.planners"),
            default=list(PAPER_PLANNERS),
            help=f"comma-separated (default: {','.join(PAPER_PLANNERS)}, the paper's)",
        )
        p.add_argument(
            "--tasks",
            type=Path,
            help="folder of task files (default: ./tasks when the working folder has one, else "
            "the 18 tasks shipped in the package)",
        )
        p.add_argument("--out", type=Path, required=True)
        p.add_argument(
            "--mismatch", action="store_true", help="also run every task on a mismatched plant"
        )
        p.add_argument(
            "--jobs",
            type=count,
            default=min(2, os.cpu_count() or 1),
            help="worker processes (default: up to 2)",
        )
        p.add_argument("--resume", action="store_true", help="skip jobs already done in --out")
        p.add_argument("--no-plots", action="store_true", help="skip per-run figures")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        add_run_options(p)


def _add_benchmark(sub, plants: list[str], planners: list[str]) -> None:
    """`benchmark`: every generated task x model x planner, with a report."""
    p = sub.add_parser("benchmark", help="every generated task x model x planner, with a report")
    p.add_argument("--tasks", type=Path, required=True, help="folder of task files")
    p.add_argument("--models", type=names(plants, "models", "mjcable.plants"), default=plants)
    p.add_argument(
        "--planners",
        type=names(planners, "planners", "mjcable.planners"),
        default=planners,
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--jobs",
        type=count,
        default=min(2, os.cpu_count() or 1),
        help="parallel runs (default: up to 2)",
    )
    p.add_argument("--engine", choices=["local", "ray"], default="local")
    p.add_argument(
        "--address", help="Ray cluster to join (e.g. auto); default: a private local instance"
    )
    p.add_argument("--resume", action="store_true", help="skip jobs already done in --out")
    p.add_argument("--plots", action="store_true", help="also write every run's figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--noise-levels",
        type=number_list(0.0, "noise-levels"),
        default=[0.0],
        help="comma-separated perception noise sigmas in mm, each a run (default 0)",
    )
    p.add_argument(
        "--occlusion-levels",
        type=number_list(0, "occlusion-levels", whole=True),
        default=[0],
        help="comma-separated counts of hidden interior points, each a run (default 0)",
    )
    p.add_argument(
        "--mismatch-scatter",
        type=number_list(0.0, "mismatch-scatter"),
        help="run on the --mismatch plant instead, with these +- stiffness scatter fractions "
        "(comma-separated, e.g. 0,0.1,0.2,0.3)",
    )
    p.add_argument(
        "--mismatch-seeds",
        type=number_list(0, "mismatch-seeds", whole=True),
        default=[0],
        help="scatter draws for --mismatch-scatter (comma-separated, default 0)",
    )
    add_run_options(p, mismatch=False, perception=False)


def _add_friction_study(sub, plants: list[str], planners: list[str]) -> None:
    """`friction-study`: final error and hysteresis against the table's friction."""
    from mjcable.resources import benchmarks_dir, tasks_dir

    p = sub.add_parser(
        "friction-study", help="final error and hysteresis against the table's friction"
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--tasks",
        type=Path,
        action="append",
        help="folder of task files (repeatable; default: the shipped tasks and the published "
        "reconfig-chain set)",
    )
    p.add_argument("--sample", type=count, help="at most this many tasks per folder, evenly spaced")
    p.add_argument("--models", type=names(plants, "models", "mjcable.plants"), default=["mujoco"])
    p.add_argument(
        "--planners", type=names(planners, "planners", "mjcable.planners"), default=planners
    )
    p.add_argument(
        "--frictions",
        type=number_list(0.0, "frictions"),
        default=[0.0, 0.1, 0.3, 0.6],
        help="comma-separated friction coefficients (default 0,0.1,0.3,0.6)",
    )
    p.add_argument(
        "--jobs",
        type=count,
        default=min(2, os.cpu_count() or 1),
        help="parallel runs (default: up to 2)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="skip planner runs already done in --out (the hysteresis is measured again)",
    )
    add_planner_option(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(
        default_task_folders=[tasks_dir(), benchmarks_dir() / "reconfig-chain" / "tasks"]
    )


def _add_checks(sub, plants: list[str], planners: list[str]) -> None:
    """`validate` (physics) and `bench` (speed)."""
    p = sub.add_parser("validate", help="physics validation of every cable model")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--quick", action="store_true", help="fewer resolutions (what the tests run)")

    p = sub.add_parser("bench", help="speed benchmarks (print figures)")
    p.add_argument(
        "what",
        nargs="*",
        default=["mass-spring", "reproduce"],
        choices=["mass-spring", "mujoco", "planner", "reproduce", "engines", "benchmark", "all"],
    )


def _add_task_files(sub, plants: list[str], planners: list[str]) -> None:
    """`make-tasks`, `make-benchmark` and `check`: writing and checking task files."""
    from mjcable.resources import tasks_dir

    p = sub.add_parser("make-tasks", help="rewrite the shipped task files")
    p.add_argument(
        "--out", type=Path, default=tasks_dir(), help="folder (default: the package's tasks)"
    )

    from mjcable.core.task import SETUPS
    from mjcable.experiments.benchgen import FAMILIES, MODELS

    p = sub.add_parser("make-benchmark", help="generate tasks reachable by construction")
    p.add_argument("--out", type=Path, required=True, help="folder for the task files")
    p.add_argument("--count", type=count, required=True, help="number of tasks")
    p.add_argument("--seed", type=seed, required=True, help="benchmark seed (>= 0)")
    p.add_argument("--setups", type=names(list(SETUPS), "setups"), default=list(SETUPS))
    p.add_argument("--families", type=names(list(FAMILIES), "families"), default=list(FAMILIES))
    p.add_argument("--model", choices=MODELS, default="mass-spring", help="statics to use")

    p = sub.add_parser("check", help="validate task files")
    p.add_argument("tasks", type=Path, nargs="+")


def _add_scene(sub, plants: list[str], planners: list[str]) -> None:
    """`export-scene` and `view`: the work cell as MJCF."""
    shipped = "a task file, or the name of a shipped task (e.g. bideform-tc1)"
    p = sub.add_parser("export-scene", help="write a task's mujoco-iiwa scene as standalone MJCF")
    p.add_argument("task", help=shipped)
    p.add_argument("--out", type=Path, required=True, help="folder for scene.xml and assets/")

    p = sub.add_parser("view", help="open the MuJoCo viewer on the work cell (needs a display)")
    p.add_argument("task", nargs="?", help=f"{shipped}; default: the cell's demo cable")


def add_run_options(
    p: argparse.ArgumentParser, mismatch: bool = True, perception: bool = True
) -> None:
    if mismatch:
        p.add_argument(
            "--mismatch-seed",
            type=seed,
            default=0,
            help="seed of --mismatch's per-joint stiffness scatter (0)",
        )
    p.add_argument(
        "--lam", type=positive("lam"), help="Algorithm 1's lambda in m (default 0.5 l_s)"
    )
    p.add_argument("--dt", type=positive("dt"), default=0.01, help="control period, s (0.01)")
    p.add_argument("--settle", type=non_negative, default=1.0, help="final settle time, s (1.0)")
    p.add_argument(
        "--max-sim-time",
        type=positive("max-sim-time"),
        default=600.0,
        help="give up after this much simulated time, s (600)",
    )
    p.add_argument(
        "--max-wall-time",
        type=positive("max-wall-time"),
        default=900.0,
        help="give up after this much wall time, s (900)",
    )
    p.add_argument("--segments", type=count, help="MuJoCo chain segments (default 20)")
    p.add_argument("--solver", choices=["banded", "cg"], help="mass-spring linear solver")
    p.add_argument(
        "--plant-option",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra keyword for the plant (repeatable)",
    )
    add_planner_option(p)
    if perception:
        p.add_argument(
            "--noise-mm",
            type=non_negative,
            default=0.0,
            help="Gaussian noise (sigma, mm) on every point the planner sees (0)",
        )
        p.add_argument(
            "--occluded",
            type=seed,
            default=0,
            help="interior points missing from every measurement the planner sees (0)",
        )
    p.add_argument(
        "--perception-seed", type=seed, default=0, help="seed of the noise and occlusion (0)"
    )


def add_planner_option(p: argparse.ArgumentParser) -> None:
    """`--planner-option KEY=VALUE`, repeatable (checked against each named planner later)."""
    p.add_argument(
        "--planner-option",
        type=key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keyword option of the planner (repeatable; every planner named must take it), "
        "e.g. refine_iterations=4 for route",
    )
