"""The `mjcable` command line. Bad input exits with code 2 and one line saying what is wrong."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import stat
import sys
import threading
import time
from pathlib import Path
from typing import Any

from mjcable.errors import ConfigError, MjcableError

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2

#: The planners `reproduce` and `compare` run by default: the paper's eq. 5 and our model-based
#: reading of it (the benchmark runs every planner).
PAPER_PLANNERS = ("paper", "equilibrium")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (no usage dump) and exit code 2."""

    def error(self, message: str):  # noqa: D401
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _positive(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
        return value

    parse.__name__ = name
    return parse


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _whole_number(minimum: int):
    def parse(text: str) -> int:
        try:
            value: int | None = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
        return value

    return parse


_count = _whole_number(1)
_seed = _whole_number(0)


#: Largest task file read: a task is a few kB; this refuses a device file or a huge one.
MAX_TASK_BYTES = 10_000_000


def _load_task(path: Path):
    """:func:`mjcable.core.task.load_task`, refusing first what must not be opened (a FIFO would
    block, a device never end) and reporting a too deeply nested file as one line."""
    from mjcable.core.task import load_task
    from mjcable.errors import TaskError

    try:
        info = path.stat()
    except OSError:
        info = None  # load_task names the problem
    if info is not None and not stat.S_ISDIR(info.st_mode):
        if not stat.S_ISREG(info.st_mode):
            raise TaskError(str(path), "", "not a regular file")
        if info.st_size > MAX_TASK_BYTES:
            raise TaskError(str(path), "", f"larger than {MAX_TASK_BYTES} bytes")
    try:
        return load_task(path)
    except RecursionError:
        raise TaskError(str(path), "", "invalid TOML: nested too deeply") from None


def _check_mismatch_seed(args) -> None:
    if args.mismatch_seed != 0 and not args.mismatch:
        raise ConfigError("--mismatch-seed: only with --mismatch")


def _mismatch(args):
    """The `[plant]` table of --mismatch, with --mismatch-seed's draw."""
    from mjcable.experiments.batch import mismatch_with_seed

    return mismatch_with_seed(args.mismatch_seed)


def _plugin(allowed: list[str], group: str, what: str):
    """A built-in name, an entry-point name of `group`, or package.module:Class."""
    from mjcable.plugins import is_known

    def parse(text: str) -> str:
        name = text.strip()
        if not is_known(name, dict.fromkeys(allowed, ""), group):
            raise argparse.ArgumentTypeError(
                f"unknown {what} {text!r}; expected one of {', '.join(allowed)} "
                "or package.module:Class"
            )
        return name

    parse.__name__ = what
    return parse


def _names(allowed: list[str], what: str, group: str = ""):
    from mjcable.plugins import is_known

    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        bad = [n for n in names if not is_known(n, dict.fromkeys(allowed, ""), group)]
        if bad or not names:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(map(repr, bad)) or repr(text)}; "
                f"expected a comma-separated list of {', '.join(allowed)}"
                + (" (or package.module:Class)" if group else "")
            )
        return names

    parse.__name__ = what
    return parse


def _number_list(minimum: float, name: str, whole: bool = False):
    """A comma-separated list of numbers >= minimum (whole numbers with `whole`)."""

    def parse(text: str) -> list:
        values = []
        for part in text.split(","):
            try:
                value = int(part) if whole else float(part)
            except ValueError:
                value = None
            if value is None or not math.isfinite(value) or value < minimum:
                kind = "whole numbers" if whole else "numbers"
                raise argparse.ArgumentTypeError(
                    f"expected comma-separated {kind} >= {minimum:g}, got {text!r}"
                )
            values.append(value)
        return sorted(set(values))

    parse.__name__ = name
    return parse


def _key_value(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except ValueError:
        value = raw
    except RecursionError:
        raise argparse.ArgumentTypeError(f"{key.strip()}: value nested too deeply") from None
    return key.strip(), value


def _add_run_options(
    p: argparse.ArgumentParser, mismatch: bool = True, perception: bool = True
) -> None:
    if mismatch:
        p.add_argument(
            "--mismatch-seed",
            type=_seed,
            default=0,
            help="seed of --mismatch's per-joint stiffness scatter (0)",
        )
    p.add_argument(
        "--lam", type=_positive("lam"), help="Algorithm 1's lambda in m (default 0.5 l_s)"
    )
    p.add_argument("--dt", type=_positive("dt"), default=0.01, help="control period, s (0.01)")
    p.add_argument("--settle", type=_non_negative, default=1.0, help="final settle time, s (1.0)")
    p.add_argument(
        "--max-sim-time",
        type=_positive("max-sim-time"),
        default=600.0,
        help="give up after this much simulated time, s (600)",
    )
    p.add_argument(
        "--max-wall-time",
        type=_positive("max-wall-time"),
        default=900.0,
        help="give up after this much wall time, s (900)",
    )
    p.add_argument("--segments", type=_count, help="MuJoCo chain segments (default 20)")
    p.add_argument("--solver", choices=["banded", "cg"], help="mass-spring linear solver")
    p.add_argument(
        "--plant-option",
        type=_key_value,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra keyword for the plant (repeatable)",
    )
    if perception:
        p.add_argument(
            "--noise-mm",
            type=_non_negative,
            default=0.0,
            help="Gaussian noise (sigma, mm) on every point the planner sees (0)",
        )
        p.add_argument(
            "--occluded",
            type=_seed,
            default=0,
            help="interior points missing from every measurement the planner sees (0)",
        )
    p.add_argument(
        "--perception-seed", type=_seed, default=0, help="seed of the noise and occlusion (0)"
    )


def _config_overrides(args) -> dict[str, Any]:
    plant_options: dict[str, Any] = dict(args.plant_option)
    if args.segments is not None:
        plant_options["segments"] = args.segments
    if args.solver is not None:
        plant_options["solver"] = args.solver
    from mjcable.perception import Perception

    return {
        "lam": args.lam,
        "dt": args.dt,
        "settle_s": args.settle,
        "max_sim_s": args.max_sim_time,
        "max_wall_s": args.max_wall_time,
        "plant_options": plant_options,
        "perception": Perception(
            getattr(args, "noise_mm", 0.0), getattr(args, "occluded", 0), args.perception_seed
        ),
    }


def _check_plugins(models: list[str], planners: list[str]) -> None:
    """Import every named plant and planner class before anything runs (one line if bad)."""
    from mjcable.planners import PLANNERS
    from mjcable.planners.base import Planner
    from mjcable.plants import PLANTS
    from mjcable.plugins import resolve

    for name in models:
        resolve(name, PLANTS, "mjcable.plants", "--model")
    for name in planners:
        resolve(name, PLANNERS, "mjcable.planners", "--planner", Planner)


def _check_plant_options(models: list[str], options: dict[str, Any]) -> None:
    if "segments" in options and all(m == "mass-spring" for m in models):
        raise ConfigError("--segments: only the MuJoCo models have segments")
    if "solver" in options and any(m != "mass-spring" for m in models):
        raise ConfigError("--solver: only the mass-spring model has a linear solver option")


def build_parser() -> argparse.ArgumentParser:
    from mjcable.planners import planner_names
    from mjcable.plants import plant_names

    parser = _Parser(prog="mjcable", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="run one task")
    p.add_argument("task", type=Path, help="task file (TOML)")
    p.add_argument(
        "--model", type=_plugin(plant_names(), "mjcable.plants", "model"), default="mass-spring"
    )
    p.add_argument(
        "--planner",
        type=_plugin(planner_names(), "mjcable.planners", "planner"),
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
    _add_run_options(p)

    for name, help_text in (
        ("reproduce", "every task with both planners on one model"),
        ("compare", "every task on every model, side by side"),
    ):
        p = sub.add_parser(name, help=help_text)
        if name == "reproduce":
            p.add_argument(
                "--model",
                type=_plugin(plant_names(), "mjcable.plants", "model"),
                default="mass-spring",
            )
        else:
            p.add_argument(
                "--models",
                type=_names(plant_names(), "models", "mjcable.plants"),
                default=plant_names(),
            )
        p.add_argument(
            "--planners",
            type=_names(planner_names(), "planners", "mjcable.planners"),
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
            type=_count,
            default=min(2, os.cpu_count() or 1),
            help="worker processes (default: up to 2)",
        )
        p.add_argument("--resume", action="store_true", help="skip jobs already done in --out")
        p.add_argument("--no-plots", action="store_true", help="skip per-run figures")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        _add_run_options(p)

    p = sub.add_parser("benchmark", help="every generated task x model x planner, with a report")
    p.add_argument("--tasks", type=Path, required=True, help="folder of task files")
    p.add_argument(
        "--models", type=_names(plant_names(), "models", "mjcable.plants"), default=plant_names()
    )
    p.add_argument(
        "--planners",
        type=_names(planner_names(), "planners", "mjcable.planners"),
        default=planner_names(),
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--jobs",
        type=_count,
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
        type=_number_list(0.0, "noise-levels"),
        default=[0.0],
        help="comma-separated perception noise sigmas in mm, each a run (default 0)",
    )
    p.add_argument(
        "--occlusion-levels",
        type=_number_list(0, "occlusion-levels", whole=True),
        default=[0],
        help="comma-separated counts of hidden interior points, each a run (default 0)",
    )
    p.add_argument(
        "--mismatch-scatter",
        type=_number_list(0.0, "mismatch-scatter"),
        help="run on the --mismatch plant instead, with these +- stiffness scatter fractions "
        "(comma-separated, e.g. 0,0.1,0.2,0.3)",
    )
    p.add_argument(
        "--mismatch-seeds",
        type=_number_list(0, "mismatch-seeds", whole=True),
        default=[0],
        help="scatter draws for --mismatch-scatter (comma-separated, default 0)",
    )
    _add_run_options(p, mismatch=False, perception=False)

    p = sub.add_parser("validate", help="physics validation of every cable model")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--quick", action="store_true", help="fewer resolutions (what the tests run)")

    p = sub.add_parser("bench", help="speed benchmarks (print figures)")
    p.add_argument(
        "what",
        nargs="*",
        default=["mass-spring", "reproduce"],
        choices=["mass-spring", "mujoco", "planner", "reproduce", "engines", "all"],
    )

    from mjcable.resources import tasks_dir

    p = sub.add_parser("make-tasks", help="rewrite the shipped task files")
    p.add_argument(
        "--out", type=Path, default=tasks_dir(), help="folder (default: the package's tasks)"
    )

    from mjcable.core.task import SETUPS
    from mjcable.experiments.benchgen import FAMILIES, MODELS

    p = sub.add_parser("make-benchmark", help="generate tasks reachable by construction")
    p.add_argument("--out", type=Path, required=True, help="folder for the task files")
    p.add_argument("--count", type=_count, required=True, help="number of tasks")
    p.add_argument("--seed", type=_seed, required=True, help="benchmark seed (>= 0)")
    p.add_argument("--setups", type=_names(list(SETUPS), "setups"), default=list(SETUPS))
    p.add_argument("--families", type=_names(list(FAMILIES), "families"), default=list(FAMILIES))
    p.add_argument("--model", choices=MODELS, default="mass-spring", help="statics to use")

    p = sub.add_parser("check", help="validate task files")
    p.add_argument("tasks", type=Path, nargs="+")

    shipped = "a task file, or the name of a shipped task (e.g. bideform-tc1)"
    p = sub.add_parser("export-scene", help="write a task's mujoco-iiwa scene as standalone MJCF")
    p.add_argument("task", help=shipped)
    p.add_argument("--out", type=Path, required=True, help="folder for scene.xml and assets/")

    p = sub.add_parser("view", help="open the MuJoCo viewer on the work cell (needs a display)")
    p.add_argument("task", nargs="?", help=f"{shipped}; default: the cell's demo cable")
    return parser


def _terminate(signum: int, frame: Any) -> None:
    """SIGTERM ends the command as Ctrl-C does, so a batch stops its workers on the way out."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return COMMANDS[args.command](args)
    except MjcableError as exc:
        sys.stderr.write(f"mjcable {args.command}: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        resumable = args.command in ("reproduce", "compare", "benchmark")
        hint = "finished results are kept (rerun with --resume)" if resumable else "stopped"
        sys.stderr.write(f"\ninterrupted; {hint}\n")
        return 130
    except BrokenPipeError:
        # the reader went away (`mjcable run ... | head -1`): say nothing more, exit quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (OSError, ValueError):
            pass
        return EXIT_RUN_FAILED
    except OSError as exc:
        # a fault while writing results (a full disk, a folder made read-only meanwhile):
        # the files are written atomically, result.json last, so none is left half-written
        where = f" on {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"mjcable {args.command}: I/O error{where}: {exc.strerror or exc}\n")
        return EXIT_RUN_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


# ---------------------------------------------------------------------------------------------


def cmd_run(args) -> int:
    from mjcable.experiments.outputs import prepare_output_dir, safe_name
    from mjcable.experiments.pipeline import artifacts, execute, store
    from mjcable.runner import RunConfig, check_config

    _check_mismatch_seed(args)
    task = _load_task(args.task)
    if args.mismatch:
        task = task.with_plant(_mismatch(args))
    overrides = _config_overrides(args)
    _check_plugins([args.model], [args.planner])
    _check_plant_options([args.model], overrides["plant_options"])
    config = RunConfig(model=args.model, planner=args.planner, **overrides)
    check_config(config, task)
    if args.video is not None and args.model == "mass-spring":
        raise ConfigError("--video: needs a MuJoCo model (--model mujoco or mujoco-iiwa)")
    # the task file names the default folder only through safe_name: never a path of its own
    default = Path("results") / safe_name(f"{task.name}-{args.model}-{args.planner}")
    out = prepare_output_dir(args.out or default)

    recorder = None
    if args.video is not None:
        from mjcable.tools.video import VideoRecorder

        recorder = VideoRecorder(args.video, fps=30, width=640, height=480)

    def progress(info: dict[str, Any]) -> None:
        if not args.quiet:
            sys.stderr.write(
                f"  stage {info['stage']}/{info['stages']} done at "
                f"t = {info['t']:.1f} s ({info['end']})\n"
            )

    if not args.quiet:
        sys.stderr.write(f"{task.name}: {args.model} / {args.planner}\n")
    try:
        result = execute(
            task, config, progress=progress, frame_sink=recorder.add if recorder else None
        )
    finally:
        if recorder is not None:
            recorder.close()
    summary = result.summary
    title = f"{task.name} - {args.model} - {args.planner}"
    store(out, summary, artifacts(result, title))
    state = "success" if summary["success"] else f"FAILED: {summary['reason']}"
    print(
        f"{task.name} {args.model} {args.planner}: {state}\n"
        f"  e_max {summary['e_max_mm']:.3f} mm  e_mean {summary['e_mean_mm']:.3f} mm  "
        f"e_std {summary['e_std_mm']:.3f} mm  (Euclidean max {summary['e_max_euclid_mm']:.3f})\n"
        f"  {summary['stages']} stages, {summary['sim_time_s']:.1f} s simulated, "
        f"{summary['wall_time_s']:.2f} s wall\n  wrote {out}/result.json, shapes.png, error.png"
        + (f", {args.video}" if args.video else "")
    )
    return EXIT_OK if summary["success"] else EXIT_RUN_FAILED


def _jobs(args, models: list[str]) -> list:
    from mjcable.core.task import find_tasks
    from mjcable.experiments.batch import Job
    from mjcable.experiments.outputs import safe_name
    from mjcable.runner import RunConfig, check_config

    _check_mismatch_seed(args)
    if args.tasks is None:
        from mjcable.resources import default_tasks

        args.tasks = default_tasks()
    paths = find_tasks(args.tasks)
    if not paths:
        raise ConfigError(
            f"--tasks: no *.toml files in {args.tasks} (run from the repository "
            "root or pass --tasks DIR)"
        )
    tasks = [_load_task(path) for path in paths]  # every file checked before anything runs
    seen: dict[str, Path] = {}
    folders: dict[str, Path] = {}
    for path, task in zip(paths, tasks, strict=True):
        if task.name in seen:  # the tables are keyed by task name: one result would vanish
            raise ConfigError(
                f"--tasks: {seen[task.name].name} and {path.name} both have "
                f"name = {task.name!r}; task names must be unique"
            )
        folder = safe_name(path.stem)  # the runs/ folder name (Job.name)
        if folder in folders:
            raise ConfigError(
                f"--tasks: {folders[folder].name} and {path.name} would share the run folder "
                f"{folder!r}; rename one"
            )
        seen[task.name], folders[folder] = path, path
    overrides = _config_overrides(args)
    _check_plugins(models, args.planners)
    _check_plant_options(models, overrides["plant_options"])
    per_model = {}
    for model in models:
        options = dict(overrides)
        if model == "mass-spring":
            options["plant_options"] = {
                k: v for k, v in options["plant_options"].items() if k != "segments"
            }
        per_model[model] = options
        for task in tasks:
            check_config(RunConfig(model=model, **options), task)
    variants = [False, True] if args.mismatch else [False]
    jobs = []
    for path in paths:
        for model in models:
            for planner in args.planners:
                for mismatch in variants:
                    seed = args.mismatch_seed if mismatch else 0
                    jobs.append(Job(str(path), model, planner, mismatch, per_model[model], seed))
    return jobs


def _batch(args, models: list[str], title: str, compare: bool) -> int:
    from mjcable.experiments import batch_report as report
    from mjcable.experiments.batch import crashed, run_batch
    from mjcable.experiments.outputs import prepare_output_dir, write_text_atomic

    jobs = _jobs(args, models)
    prepare_output_dir(args.out)
    start = time.perf_counter()
    results = run_batch(
        jobs,
        args.out,
        workers=args.jobs,
        resume=args.resume,
        plots=not args.no_plots,
        quiet=args.quiet,
    )
    wall = time.perf_counter() - start
    report.write_tables(args.out, results)
    figures = report.figures(args.out, results)
    lines = [
        f"# {title}",
        "",
        f"{len(jobs)} runs ({', '.join(models)}; planners {', '.join(args.planners)}) from "
        f"`{args.tasks}`, in {wall:.1f} s wall with {args.jobs} worker(s). Errors in mm. "
        "Success: e_mean <= 1 mm and Euclidean e_max <= 5 mm after the settle phase.",
        "",
    ]
    for model in models:
        for mismatch in [False, True] if args.mismatch else [False]:
            lines.append(report.paper_tables(results, model, mismatch))
    if compare:
        lines += ["## All runs", "", report.results_table(results)]
        disagreement = report.model_disagreement(results)
        if disagreement:
            lines += [
                "## Where the models disagree",
                "",
                "Largest point distance between the final shapes of two models "
                "(same task, same planner, nominal plant):",
                "",
                disagreement,
            ]
    oracle = report.oracle_table(results)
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
    if args.mismatch:
        lines += [
            "## Mismatched plant: how much the stiffness draw matters",
            "",
            "The oracle's best e_mean (mm) on the mass-spring cable with the same mismatch "
            "and seeds 0-9 (each seed draws another per-joint scatter; a MuJoCo chain draws "
            "one factor per chain joint from the same seed, so another pattern):",
            "",
            report.seed_table(sorted({j.task_path for j in jobs}), _mismatch(args)),
        ]
    lines += ["## Failures", "", report.failures_section(results), "## Figures", ""]
    lines += [f"![{name}]({name})" for name in figures]
    write_text_atomic(args.out / "report.md", "\n".join(lines) + "\n")
    failed = sum(1 for r in results if not r.get("success"))
    broken = sum(1 for r in results if crashed(r))
    print(
        f"{len(results)} runs, {failed} without success, {wall:.1f} s; wrote {args.out}/report.md, "
        "results.csv, results.json"
        + (f"\n{broken} run(s) crashed: see the Failures section of report.md" if broken else "")
    )
    return EXIT_RUN_FAILED if broken else EXIT_OK


def cmd_reproduce(args) -> int:
    return _batch(args, [args.model], f"Reproduction on the `{args.model}` cable", compare=False)


def cmd_compare(args) -> int:
    return _batch(args, args.models, "Comparison across cable models", compare=True)


def cmd_benchmark(args) -> int:
    from mjcable.experiments.benchmark import run_benchmark
    from mjcable.experiments.outputs import prepare_output_dir
    from mjcable.runner import RunConfig

    if args.address is not None and args.engine != "ray":
        raise ConfigError("--address: only with --engine ray")
    from mjcable.perception import Perception

    # The benchmark's own lists first (each task's point count is checked when it is read).
    perceptions = [
        Perception(noise, hidden, args.perception_seed)
        for noise in args.noise_levels
        for hidden in args.occlusion_levels
    ]
    mismatches = None
    if args.mismatch_scatter is not None:
        if any(s >= 1.0 for s in args.mismatch_scatter):
            raise ConfigError("--mismatch-scatter: expected fractions below 1")
        mismatches = [(s, seed) for s in args.mismatch_scatter for seed in args.mismatch_seeds]
    elif args.mismatch_seeds != [0]:
        raise ConfigError("--mismatch-seeds: only with --mismatch-scatter")
    overrides = _config_overrides(args)
    _check_plugins(args.models, args.planners)
    _check_plant_options(args.models, overrides["plant_options"])
    RunConfig(**overrides).validate()
    for model in args.models:  # each plant's own options and resources, before anything runs
        from mjcable.plants import check_plant_options, check_plant_resources

        options = overrides["plant_options"]
        if model == "mass-spring":
            options = {k: v for k, v in options.items() if k != "segments"}
        check_plant_options(model, options)
        check_plant_resources(model)
    out = prepare_output_dir(args.out)
    rows = run_benchmark(
        args.tasks,
        args.models,
        args.planners,
        out,
        overrides,
        jobs=args.jobs,
        engine=args.engine,
        address=args.address,
        resume=args.resume,
        plots=args.plots,
        quiet=args.quiet,
        perceptions=perceptions,
        mismatches=mismatches,
    )
    ok = sum(r["success"] for r in rows)
    crashed = sum(1 for r in rows if str(r.get("reason") or "").startswith(("crashed", "worker")))
    print(f"{len(rows)} runs, {ok} succeeded; wrote {out}/report.md, results.csv, results.json")
    return EXIT_RUN_FAILED if crashed else EXIT_OK


def cmd_validate(args) -> int:
    from mjcable.validation import run_validation

    return run_validation(args.out, quick=args.quick)


def cmd_bench(args) -> int:
    from mjcable.tools.bench import run_benchmarks

    return run_benchmarks(args.what)


def cmd_make_tasks(args) -> int:
    from mjcable.experiments.taskgen import write_tasks

    paths = write_tasks(args.out)
    print(f"wrote {len(paths)} task files to {args.out}")
    return EXIT_OK


def cmd_make_benchmark(args) -> int:
    from mjcable.experiments.benchgen import make_benchmark, stderr_progress, write_benchmark

    tasks, summary = make_benchmark(
        args.count, args.seed, tuple(args.setups), tuple(args.families), args.model, stderr_progress
    )
    paths = write_benchmark(args.out, tasks)
    for line in summary.lines():
        sys.stderr.write(line + "\n")
    print(f"wrote {len(paths)} task files to {args.out}")
    return EXIT_OK


def _task_or_shipped(text: str):
    """The task at path `text`, or else the shipped task of that name."""
    from mjcable.resources import shipped_task

    path = Path(text)
    return _load_task(path if path.exists() or path.suffix else shipped_task(text))


def cmd_export_scene(args) -> int:
    from mjcable.tools.scene import export_scene

    path = export_scene(_task_or_shipped(args.task), args.out)
    print(f"wrote {path}")
    return EXIT_OK


def cmd_view(args) -> int:
    from mjcable.tools.scene import view

    view(None if args.task is None else _task_or_shipped(args.task))
    return EXIT_OK


def cmd_check(args) -> int:
    for path in args.tasks:
        task = _load_task(path)
        print(f"{path}: ok ({task.setup}, N = {task.cable.points}, L = {task.cable.length} m)")
    return EXIT_OK


COMMANDS = {
    "run": cmd_run,
    "reproduce": cmd_reproduce,
    "compare": cmd_compare,
    "benchmark": cmd_benchmark,
    "validate": cmd_validate,
    "bench": cmd_bench,
    "make-tasks": cmd_make_tasks,
    "make-benchmark": cmd_make_benchmark,
    "check": cmd_check,
    "export-scene": cmd_export_scene,
    "view": cmd_view,
}
