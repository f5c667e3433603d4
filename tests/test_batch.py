"""Batches: a killed batch resumes and ends equal to an uninterrupted one; failures are kept."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest
from conftest import REPO, TASKS

from mjcable.experiments.batch import Job, load_done, run_batch

TIMING_KEYS = {"wall_time_s", "job_key", "traceback"}


def _numbers(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def _tasks(tmp_path, names):
    folder = tmp_path / "tasks"
    folder.mkdir()
    for name in names:
        shutil.copy(TASKS / f"{name}.toml", folder / f"{name}.toml")
    return folder


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "mjcable", *args],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def test_kill_and_resume_equals_an_uninterrupted_batch(tmp_path):
    tasks = _tasks(tmp_path, ["uideform-tc1", "bideform-tc1", "uideform-tc5", "bideform-tc5"])
    common = [
        "reproduce",
        "--tasks",
        str(tasks),
        "--planners",
        "equilibrium",
        "--jobs",
        "1",
        "--no-plots",
    ]
    killed = tmp_path / "killed"
    proc = _cli(*common, "--out", str(killed), start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        done = list((killed / "runs").glob("*/result.json")) if killed.exists() else []
        if done:
            break
        time.sleep(0.05)
    assert done, "the batch wrote nothing within 120 s"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished_before = {p.parent.name for p in (killed / "runs").glob("*/result.json")}
    assert 1 <= len(finished_before) < 4  # killed mid-batch

    resumed = _cli(*common, "--out", str(killed), "--resume")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert "resuming:" in err

    clean = tmp_path / "clean"
    fresh = _cli(*common, "--out", str(clean))
    _, err = fresh.communicate(timeout=300)
    assert fresh.returncode == 0, err
    a = json.loads((killed / "results.json").read_text())
    b = json.loads((clean / "results.json").read_text())
    assert [_numbers(r) for r in a] == [_numbers(r) for r in b]
    assert (killed / "report.md").read_text().count("|") == (clean / "report.md").read_text().count(
        "|"
    )


def test_a_crashing_job_does_not_stop_the_others(tmp_path):
    good = str(TASKS / "uideform-tc1.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("this is not toml [")
    jobs = [Job(str(bad), "mass-spring", "equilibrium"), Job(good, "mass-spring", "equilibrium")]
    results = run_batch(jobs, tmp_path / "out", workers=1, plots=False, quiet=True)
    assert results[0]["success"] is False and "invalid TOML" in results[0]["reason"]
    assert results[1]["success"] is True
    # Each result is on disk, keyed by its job, so --resume skips exactly these.
    assert load_done(tmp_path / "out", jobs[1])["e_mean_mm"] == results[1]["e_mean_mm"]
    changed = Job(good, "mass-spring", "equilibrium", config={"settle_s": 0.5})
    assert load_done(tmp_path / "out", changed) is None


def test_reproduce_writes_the_report(tmp_path):
    tasks = _tasks(tmp_path, ["uideform-tc2", "bideform-tc2"])
    proc = _cli("reproduce", "--tasks", str(tasks), "--out", str(tmp_path / "r"), "--jobs", "2")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    out = tmp_path / "r"
    for name in (
        "results.csv",
        "results.json",
        "report.md",
        "box_fig7_mass-spring_paper.png",
        "shapes_bideform.png",
    ):
        assert (out / name).exists(), name
    report = (out / "report.md").read_text()
    assert "Table 2" in report and "(53.2)" in report  # the paper's UIDeform TC2 e_max beside ours
    results = json.loads((out / "results.json").read_text())
    ui = [r for r in results if r["task"] == "uideform-tc2"]
    assert all(not r["success"] and r["best_reachable"]["e_mean_mm"] > 10 for r in ui)
    assert "expected: the desired shape breaks the setup's clamp" in report


@pytest.mark.parametrize(
    "args",
    [
        ["reproduce", "--out", "x", "--jobs", "0"],
        ["reproduce", "--out", "x", "--planners", "magic"],
        ["run", "tasks/bideform-tc1.toml", "--dt", "-1"],
        ["run", "tasks/bideform-tc1.toml", "--model", "rope"],
        ["run", "tasks/bideform-tc1.toml", "--segments", "12"],
        ["run", "tasks/no-such-task.toml"],
        ["run", "tasks/bideform-tc1.toml", "--video", "x.mp4"],
        ["run", "tasks/bideform-tc1.toml", "--mismatch", "--mismatch-seed", "-1"],
        ["run", "tasks/bideform-tc1.toml", "--mismatch-seed", "3"],
    ],
)
def test_bad_command_line_values_exit_2_with_one_line(args, tmp_path):
    proc = _cli(*args)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, (out, err)
    assert err.strip().count("\n") == 0 and "Traceback" not in err, err


def test_mismatch_seed_draws_another_scatter_and_reports_the_draws(tmp_path):
    tasks = _tasks(tmp_path, ["bmdeform-tc5"])
    proc = _cli(
        "reproduce", "--tasks", str(tasks), "--out", str(tmp_path / "r"), "--planners",
        "equilibrium", "--mismatch", "--mismatch-seed", "9", "--no-plots",
    )  # fmt: skip
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    mismatched = [r for r in results if r.get("mismatch")]
    assert [r["plant_mismatch"]["seed"] for r in mismatched] == [9]
    assert mismatched[0]["oracle_best"]["e_mean_mm"] <= mismatched[0]["e_mean_mm"] + 0.05
    report = (tmp_path / "r" / "report.md").read_text()
    assert "how much the stiffness draw matters" in report
    assert "seed 9 (the mass-spring runs')" in report


def test_a_changed_task_file_is_not_resumed(tmp_path):
    tasks = _tasks(tmp_path, ["bmdeform-tc5"])
    job = Job(str(tasks / "bmdeform-tc5.toml"), "mass-spring", "paper", True, {}, 9)
    assert job.name.endswith("__mismatch-seed9")
    folder = tmp_path / "out" / "runs" / job.name
    folder.mkdir(parents=True)
    (folder / "result.json").write_text(json.dumps({"job_key": job.key(), "success": True}))
    assert load_done(tmp_path / "out", job) is not None
    path = tasks / "bmdeform-tc5.toml"
    path.write_text(path.read_text().replace("Fig. 9 TC5", "Fig. 9 TC5 (edited)"))
    assert load_done(tmp_path / "out", job) is None
