"""`mjcable benchmark`: rows, report, the Wilson interval, and the Ray engine (identical numbers
to the local engine; a batch whose worker is killed still completes)."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from pathlib import Path

import pytest
from conftest import TASKS

from mjcable.cli import main
from mjcable.experiments.batch import Job, run_batch
from mjcable.experiments.benchmark import wilson_interval

TESTS = Path(__file__).resolve().parent
SMALL = ["bideform-tc1", "uideform-tc2"]


def _small_tasks(tmp_path: Path) -> Path:
    folder = tmp_path / "tasks"
    folder.mkdir()
    for name in SMALL:
        shutil.copy(TASKS / f"{name}.toml", folder)
    return folder


def test_wilson_interval_matches_hand_computed_values():
    # 8 of 10, z = 1.96: centre (0.8 + 0.19208) / 1.38416, half-width
    # 1.96 / 1.38416 * sqrt(0.016 + 0.009604): (0.4902, 0.9433), the textbook figures.
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    lo, hi = wilson_interval(0, 20)  # 0 of 20: upper bound z^2 / (n + z^2) = 0.1611
    assert lo == 0.0 and hi == pytest.approx(3.8416 / 23.8416, abs=1e-6)
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.slow
def test_benchmark_writes_one_row_per_run_and_a_report(tmp_path):
    tasks = _small_tasks(tmp_path)
    out = tmp_path / "out"
    code = main(
        [
            "benchmark",
            "--tasks",
            str(tasks),
            "--models",
            "mass-spring",
            "--planners",
            "equilibrium,paper",
            "--out",
            str(out),
            "--jobs",
            "1",
            "--quiet",
        ]
    )
    assert code == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == len(SMALL) * 2
    by = {(r["task"], r["planner"]): r for r in rows}
    tc1 = by[("bideform-tc1", "equilibrium")]
    assert tc1["success"] == "True" and float(tc1["e_mean_mm"]) < 1.0
    # The oracle on the planner's own model reaches an equilibrium desired shape exactly.
    assert float(tc1["oracle_e_mean_mm"]) < 1e-3
    gap = float(tc1["gap_to_oracle_mm"])
    assert gap == pytest.approx(float(tc1["e_mean_mm"]) - float(tc1["oracle_e_mean_mm"]))
    # uideform-tc2 breaks the one-arm clamp: it fails, and no planner beats the oracle by much.
    tc2 = by[("uideform-tc2", "equilibrium")]
    assert tc2["success"] == "False" and float(tc2["e_mean_mm"]) > 5.0
    report = (out / "report.md").read_text()
    assert "| mass-spring | equilibrium | 1/2 (50 %, 9-91) |" in report
    assert "## The ten worst runs" in report and "uideform-tc2" in report
    assert (out / "e_mean_cdf.png").stat().st_size > 1000
    assert len(list((out / "worst").glob("*.png"))) == len(SMALL) * 2


def test_benchmark_rejects_bad_flags(tmp_path, capsys):
    assert main(["benchmark", "--tasks", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "--tasks: no *.toml files" in capsys.readouterr().err
    tasks = _small_tasks(tmp_path)
    code = main(
        ["benchmark", "--tasks", str(tasks), "--out", str(tmp_path / "o"), "--address", "auto"]
    )
    assert code == 2 and "--address: only with --engine ray" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["benchmark", "--tasks", str(tasks), "--out", "o", "--engine", "spark"])
    assert exc.value.code == 2


ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def ray_cluster():
    """A private local Ray instance with 2 CPUs; workers find the test plant on PYTHONPATH."""
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(TESTS), old) if p)
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        configure_logging=False,
        runtime_env={"env_vars": {"PYTHONPATH": os.environ["PYTHONPATH"]}},
    )
    yield
    ray.shutdown()
    if old is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = old


def _numbers(summary: dict) -> dict:
    """A result without its wall-clock figures."""
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "diagnostics")}


@pytest.mark.slow
def test_ray_engine_gives_the_local_engine_numbers(tmp_path, ray_cluster):
    jobs = [
        Job(str(TASKS / f"{n}.toml"), "mass-spring", p)
        for n in SMALL
        for p in ("equilibrium", "paper")
    ]
    local = run_batch(jobs, tmp_path / "local", workers=1, plots=False, quiet=True)
    remote = run_batch(jobs, tmp_path / "ray", workers=2, plots=False, quiet=True, engine="ray")
    assert [_numbers(s) for s in remote] == [_numbers(s) for s in local]
    for job in jobs:  # the driver wrote every folder, the same way as the local engine
        a = json.loads((tmp_path / "local" / "runs" / job.name / "result.json").read_text())
        b = json.loads((tmp_path / "ray" / "runs" / job.name / "result.json").read_text())
        assert _numbers(a) == _numbers(b)
        assert (tmp_path / "ray" / "runs" / job.name / "log.npz").exists()


@pytest.mark.slow
def test_a_ray_batch_whose_worker_is_killed_still_completes(tmp_path, ray_cluster, monkeypatch):
    marker = tmp_path / "killed"
    monkeypatch.setenv("MJCABLE_TEST_KILL_MARKER", str(marker))
    ray.shutdown()  # restart so that the workers see the marker variable
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        configure_logging=False,
        runtime_env={
            "env_vars": {
                "PYTHONPATH": os.environ["PYTHONPATH"],
                "MJCABLE_TEST_KILL_MARKER": str(marker),
            }
        },
    )
    task = str(TASKS / "bideform-tc1.toml")
    jobs = [
        Job(task, "killed_once_plant:KilledOncePlant", "equilibrium"),
        Job(task, "mass-spring", "equilibrium"),
    ]
    results = run_batch(jobs, tmp_path / "out", workers=2, plots=False, quiet=True, engine="ray")
    assert marker.exists()  # a worker really was killed
    assert all(r["success"] for r in results), [r.get("reason") for r in results]
    # The redone run equals an undisturbed one on the same cable.
    assert math.isclose(results[0]["e_mean_mm"], results[1]["e_mean_mm"], rel_tol=0, abs_tol=0)


def test_benchmark_lists_are_checked_first_and_named(tmp_path, capsys):
    tasks = _small_tasks(tmp_path)
    out = str(tmp_path / "o")
    base = ["benchmark", "--tasks", str(tasks), "--out", out, "--models", "mass-spring"]
    assert main([*base, "--occlusion-levels", "20"]) == 2
    err = capsys.readouterr().err
    assert "--occlusion-levels: expected 0 to 8 (the interior points of a 10-point cable)" in err
    assert main([*base, "--mismatch-scatter", "1.5"]) == 2
    assert "--mismatch-scatter: expected fractions below 1" in capsys.readouterr().err
    assert main([*base, "--mismatch-seeds", "1"]) == 2
    assert "--mismatch-seeds: only with --mismatch-scatter" in capsys.readouterr().err


def test_a_plant_without_statics_gets_no_oracle():
    # Another model's optimum is no bound for this plant: the oracle says so instead of a number.
    from mjcable.core.task import load_task
    from mjcable.experiments.pipeline import execute
    from mjcable.runner import RunConfig

    task = load_task(TASKS / "bideform-tc1.toml")
    with_statics = execute(task, RunConfig(model="mass-spring"), oracle=True)
    assert with_statics.summary["oracle_best"]["e_mean_mm"] < 0.01
    without = execute(task, RunConfig(model="qs_plant:NoStaticsPlant"), oracle=True).summary
    assert math.isnan(without["oracle_best"]["e_mean_mm"])
    assert "has no quasi-static model" in without["oracle_best"]["reason"]
    assert without["success"] and without["success_rule"] == "absolute"
