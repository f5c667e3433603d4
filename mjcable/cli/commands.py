"""The `mjcable` commands: each turns parsed arguments into calls of the library and prints what
it did. Every input is checked before anything runs (one line naming the flag or field)."""

from __future__ import annotations

import stat
import sys
import time
from pathlib import Path
from typing import Any

from mjcable.cli.arguments import EXIT_OK, EXIT_RUN_FAILED
from mjcable.errors import ConfigError
from mjcable.plants import (
    check_options_for_plants,
    check_plant_resources,
    plant_names,
    plant_options_for,
    plant_renders,
)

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
        "planner_options": dict(args.planner_option),
        "perception": Perception(
            getattr(args, "noise_mm", 0.0), getattr(args, "occluded", 0), args.perception_seed
        ),
    }


def _check_plugins(
    models: list[str], planners: list[str], planner_options: dict[str, Any] | None = None
) -> None:
    """Import every named plant and planner class, and build each planner with
    `planner_options`, before anything runs (one line if bad)."""
    from mjcable.planners import PLANNERS, check_planner_options
    from mjcable.planners.base import Planner
    from mjcable.plants import PLANTS
    from mjcable.plugins import resolve

    for name in models:
        resolve(name, PLANTS, "mjcable.plants", "--model")
    for name in planners:
        resolve(name, PLANNERS, "mjcable.planners", "--planner", Planner)
        check_planner_options(name, planner_options or {})


def cmd_run(args) -> int:
    from mjcable.experiments.outputs import prepare_output_dir, safe_name
    from mjcable.experiments.pipeline import artifacts, execute, store
    from mjcable.runner import RunConfig, check_config

    _check_mismatch_seed(args)
    task = _load_task(args.task)
    if args.mismatch:
        task = task.with_mismatch(_mismatch(args))
    overrides = _config_overrides(args)
    _check_plugins([args.model], [args.planner], overrides["planner_options"])
    check_options_for_plants([args.model], overrides["plant_options"])
    config = RunConfig(model=args.model, planner=args.planner, **overrides)
    check_config(config, task)
    if args.video is not None and not plant_renders(args.model):
        renders = ", ".join(name for name in plant_names() if plant_renders(name))
        raise ConfigError(f"--video: the {args.model} model cannot render (these can: {renders})")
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
    _check_plugins(models, args.planners, overrides["planner_options"])
    check_options_for_plants(models, overrides["plant_options"])
    per_model = {}
    for model in models:
        options = dict(overrides)
        options["plant_options"] = plant_options_for(model, options["plant_options"])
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
    markdown = report.batch_markdown(
        title,
        results,
        models,
        args.planners,
        report.BatchInfo(
            args.tasks,
            tuple(sorted({job.task_path for job in jobs})),
            wall,
            args.jobs,
            _mismatch(args) if args.mismatch else None,
            compare,
        ),
        figures=report.figures(args.out, results, args.jobs),
    )
    write_text_atomic(args.out / "report.md", markdown)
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
    _check_plugins(args.models, args.planners, overrides["planner_options"])
    check_options_for_plants(args.models, overrides["plant_options"])
    RunConfig(**overrides).validate()
    for model in args.models:  # each plant's resources, before anything runs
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


def cmd_friction_study(args) -> int:
    from mjcable.experiments.friction_study import run_study, sample_tasks
    from mjcable.experiments.outputs import prepare_output_dir
    from mjcable.plants import plant_class

    planner_options = dict(args.planner_option)
    _check_plugins(args.models, args.planners, planner_options)
    for model in args.models:
        declared = plant_class(model).OPTIONS or {}
        if "friction" not in declared:
            raise ConfigError(f"--models: the {model} plant has no friction option")
        check_plant_resources(model)
    paths = sample_tasks(args.tasks or args.default_task_folders, args.sample)
    for path in paths:  # every file valid before anything runs
        _load_task(path)
    out = prepare_output_dir(args.out)
    result = run_study(
        paths,
        args.models,
        args.planners,
        args.frictions,
        out,
        jobs=args.jobs,
        quiet=args.quiet,
        resume=args.resume,
        planner_options=planner_options,
    )
    ok = sum(bool(r["success"]) for r in result["runs"])
    print(
        f"{len(result['runs'])} runs, {ok} succeeded, {len(result['hysteresis'])} two-sided "
        f"approaches; wrote {out}/report.md, results.json, friction_study.png"
    )
    return EXIT_OK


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
    "friction-study": cmd_friction_study,
    "validate": cmd_validate,
    "bench": cmd_bench,
    "make-tasks": cmd_make_tasks,
    "make-benchmark": cmd_make_benchmark,
    "check": cmd_check,
    "export-scene": cmd_export_scene,
    "view": cmd_view,
}
