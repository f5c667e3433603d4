"""Batches: a killed batch resumes and ends equal to an uninterrupted one; failures are kept."""

from __future__ import annotations

import csv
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


def _csv_rows(out) -> list[dict]:
    """results.csv as dicts, the wall-time column dropped."""
    with open(out / "results.csv", newline="") as handle:
        return [
            {k: v for k, v in row.items() if k != "wall_time_s"} for row in csv.DictReader(handle)
        ]


def _markdown_tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table in `text`: its rows (header first, the |---| rule dropped) as lists
    of stripped cell texts."""
    tables, rows = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            cells = [cell.strip() for cell in line.strip()[1:-1].split("|")]
            if not all(cell and set(cell) <= set("-:") for cell in cells):
                rows.append(cells)
        elif rows:
            tables.append(rows)
            rows = []
    return tables


TASK_NAMES = ["uideform-tc1", "bideform-tc1", "uideform-tc5", "bideform-tc5"]


@pytest.mark.slow
def test_kill_and_resume_equals_an_uninterrupted_batch(tmp_path):
    tasks = _tasks(tmp_path, TASK_NAMES)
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
    assert sorted(r["task"] for r in b) == sorted(TASK_NAMES)

    # results.csv: the same rows, value for value (timing aside), and they are results.json's.
    rows_a, rows_b = _csv_rows(killed), _csv_rows(clean)
    assert rows_a == rows_b and len(rows_b) == 4
    for row, r in zip(rows_b, b, strict=True):
        assert (row["task"], row["model"], row["planner"]) == (
            r["task"],
            "mass-spring",
            "equilibrium",
        )
        assert row["success"] == str(r["success"])
        for key in ("e_max_mm", "e_mean_mm", "e_std_mm", "sim_time_s"):
            assert float(row[key]) == r[key], key

    # report.md: every table the same cell for cell, and Table 2 shows the runs' own numbers.
    tables_a = _markdown_tables((killed / "report.md").read_text())
    tables_b = _markdown_tables((clean / "report.md").read_text())
    assert tables_a == tables_b
    table2 = next(t for t in tables_b if t[0][:3] == ["TC", "UI e_max", "UI e_mean"])
    header, body = table2[0], {row[0]: dict(zip(table2[0], row, strict=True)) for row in table2[1:]}
    assert len(header) == 10 and sorted(body) == ["TC1", "TC5"]
    for r in b:
        tc = "TC" + r["task"].rsplit("tc", 1)[1]
        side = "UI" if r["task"].startswith("uideform") else "BI"
        cells = body[tc]
        for metric in ("e_max", "e_mean", "e_std"):
            ours = float(cells[f"{side} {metric}"].split()[0])  # "1.23 (2.1)": ours (paper)
            assert abs(ours - r[f"{metric}_mm"]) <= 0.005 + 1e-12, (tc, side, metric)
        assert cells[f"{side} ok"] == ("yes" if r["success"] else "**no**")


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


@pytest.mark.slow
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
    # The report's figures, drawn by two forked workers, are the bytes one process draws.
    from mjcable.experiments.batch_report import figures

    drawn = {path.name: path.read_bytes() for path in out.glob("*.png")}
    names = figures(out, results, workers=1)
    assert len(names) >= 4 and all((out / name).read_bytes() == drawn[name] for name in names)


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
