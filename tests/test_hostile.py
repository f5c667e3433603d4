"""Hostile input and faults: every bad task file or option ends with exit 0, 1 or 2 and at most
one line on stderr (never a traceback), nothing is written outside the output folder, nothing is
left half-written, and no run claims success for a shape it did not reach.

Hypothesis mutates the shipped task files and the command line of `mjcable run`; `cli.main` runs
in process (the run figures are replaced by stubs: plotting is not what is under test)."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, TASKS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjcable import cli
from mjcable.experiments import outputs
from mjcable.experiments.batch import Job, load_done
from mjcable.experiments.outputs import MAX_NAME_CHARS, safe_name
from mjcable.plants.mass_spring import MassSpringPlant

TASK_TEXTS = {p.name: p.read_text() for p in sorted(TASKS.glob("*.toml"))[:6]}
BASE = TASKS / "bideform-tc1.toml"

#: Names that must never choose where files go.
HOSTILE_NAMES = [
    "../../escaped",
    "/tmp/mjcable-escaped",
    "a/b/c",
    "x" * 5000,
    "a\\u0000b",
    "..",
    ".hidden",
    "~/home",
    "C:\\\\win",
    "",
    " ",
    "*?[]",
    "name\\nline",
]


@pytest.fixture(scope="module")
def parser():
    return cli.build_parser()


@pytest.fixture
def fast_cli(monkeypatch, parser):
    """cli.main with the parser built once and the run figures stubbed out."""
    import mjcable.experiments.plots

    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    for name in ("plot_run_shapes", "plot_run_error"):
        monkeypatch.setattr(
            mjcable.experiments.plots, name, lambda file, *a, **k: file.write(b"png")
        )


def _main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = cli.main(argv)
        except SystemExit as exc:  # argparse's usage errors
            rc = exc.code if isinstance(exc.code, int) else 2
    return rc, out.getvalue(), err.getvalue()


def _problems(rc: int, err: str) -> list[str]:
    """What is wrong with how a command ended (empty: it ended cleanly)."""
    lines = [line for line in err.splitlines() if line.strip() and "Warning" not in line]
    lines = [line for line in lines if not line.startswith("  ax.")]  # matplotlib's warning
    found = []
    if rc not in (0, 1, 2):
        found.append(f"exit code {rc}")
    if "Traceback" in err:
        found.append("traceback")
    if rc == 2 and len(lines) != 1:
        found.append(f"{len(lines)} lines on stderr for a bad input")
    return found


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file() or p.is_fifo()}


def _set_name(text: str, name: str) -> str:
    return re.sub(r'^name = ".*"$', lambda _: f'name = "{name}"', text, count=1, flags=re.M)


# -- the sanitiser ------------------------------------------------------------------------------


@settings(max_examples=1000, deadline=None)
@given(st.one_of(st.sampled_from(HOSTILE_NAMES), st.text(max_size=300)))
def test_safe_name_is_one_bounded_component(name):
    safe = safe_name(name)
    assert safe and len(safe) <= MAX_NAME_CHARS
    assert re.fullmatch(r"[A-Za-z0-9_-][A-Za-z0-9._-]*", safe), safe
    assert Path(safe).name == safe and safe not in (".", "..")
    assert safe_name(name) == safe


def test_safe_name_keeps_plain_names_and_separates_long_ones():
    assert safe_name("bideform-tc1-mass-spring-paper") == "bideform-tc1-mass-spring-paper"
    a, b = safe_name("x" * 5000), safe_name("x" * 4999)
    assert a != b and len(a) == len(b) == MAX_NAME_CHARS


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/mjcable-escaped", "a/b/c", "x" * 5000])
def test_a_task_name_never_chooses_where_files_go(name, tmp_path, monkeypatch, fast_cli):
    work = tmp_path / "work"
    work.mkdir()
    (work / "task.toml").write_text(_set_name(BASE.read_text(), name))
    monkeypatch.chdir(work)
    rc, _, err = _main(["run", "task.toml", "--max-sim-time", "0.01", "--quiet"])
    assert not _problems(rc, err), err
    written = _files(tmp_path) - {work / "task.toml"}
    assert written, "the run wrote nothing"
    folders = {p.relative_to(work / "results").parts[0] for p in written}
    assert len(folders) == 1 and all(p.parent.parent == work / "results" for p in written)
    assert not Path("/tmp/mjcable-escaped-mass-spring-equilibrium").exists()


# -- task files ---------------------------------------------------------------------------------

_VALUES = ["nan", "inf", "-inf", "1e308", "-1", "0", "1e-300", '"x"', "true", "[]", "{}", "1e999"]


@st.composite
def mutated_task(draw) -> bytes:
    text = draw(st.sampled_from(sorted(TASK_TEXTS.values())))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["name", "number", "drop", "dup", "cut", "insert", "nest"]))
        lines = text.splitlines(keepends=True)
        if kind == "name":
            name = draw(st.one_of(st.sampled_from(HOSTILE_NAMES), st.text(max_size=40)))
            text = _set_name(text, name.replace("\\", "\\\\").replace('"', '\\"'))
        elif kind == "number":
            numbers = list(re.finditer(r"-?\d+(\.\d+)?(e-?\d+)?", text))
            if numbers:
                m = draw(st.sampled_from(numbers))
                value = draw(
                    st.one_of(
                        st.sampled_from(_VALUES),
                        st.floats(allow_nan=False, allow_infinity=False).map(repr),
                    )
                )
                text = text[: m.start()] + value + text[m.end() :]
        elif kind == "drop" and lines:
            del lines[draw(st.integers(0, len(lines) - 1))]
            text = "".join(lines)
        elif kind == "dup" and lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(i, lines[i])
            text = "".join(lines)
        elif kind == "cut":
            text = text[: draw(st.integers(0, len(text)))]
        elif kind == "insert":
            at = draw(st.integers(0, len(text)))
            text = text[:at] + draw(st.text(max_size=20)) + text[at:]
        elif kind == "nest":
            depth = draw(st.integers(1, 2000))
            text += f"\ndeep = {'[' * depth}{']' * depth}\n"
    data = text.encode("utf-8", "surrogatepass")
    if draw(st.booleans()) and draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data)))] + b"\xff\xfe" + data[len(data) // 2 :]
    return data


@pytest.mark.slow
@settings(
    max_examples=1500,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=mutated_task())
def test_mutated_task_files_are_checked_cleanly(data, fast_cli):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "task.toml"
        path.write_bytes(data)
        rc, _, err = _main(["check", str(path)])
    assert rc in (0, 2) and not _problems(rc, err), err


def test_a_fifo_and_deep_nesting_are_refused_at_once(tmp_path, fast_cli):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    deep = tmp_path / "deep.toml"
    deep.write_text(f"a = {'[' * 500}{']' * 500}\n")
    for path, message in ((fifo, "not a regular file"), (deep, "nested too deeply")):
        start = time.perf_counter()
        rc, _, err = _main(["check", str(path)])
        assert rc == 2 and message in err and not _problems(rc, err), err
        assert time.perf_counter() - start < 5


# -- the command line ---------------------------------------------------------------------------

_OPTIONS = {
    "--model": ["mass-spring", "mujoco", "rope", "", "json:dumps", "collections:OrderedDict"],
    "--planner": ["paper", "equilibrium", "magic"],
    "--dt": ["0.01", "0.02", "0.004", "1e-9", "1e9", "0", "-1", "nan", "inf", "x", "0.015"],
    "--lam": ["1e-9", "0.02", "nan", "-1", "1e300"],
    "--settle": ["0", "0.1", "-1", "nan", "1e9"],
    "--max-sim-time": ["0.01", "0", "-1", "nan"],
    "--max-wall-time": ["5", "0", "nan"],
    "--segments": ["3", "4", "10", "2000", "-1", "x", "1.5"],
    "--solver": ["banded", "cg", "lu"],
    "--plant-option": [
        "foo=1",
        "h=0.02",
        "h=-1",
        "h=nan",
        "max_strain=true",
        'solver="cg"',
        "segments=5",
        "=1",
        "noequals",
        "h=1e400",
        "clamp=[]",
        "timestep=0.001",
        "planar=false",
        "h=" + "[" * 100000,
    ],
    "--video": ["out.txt", ".", "/dev/null", "sub/", "afile/v.mp4"],
    "--mismatch-seed": ["0", "3", "-1", "x"],
    "--out": ["out", "out/sub", "afile", "afile/sub", "out/../out2"],
}
_FLAGS = ["--mismatch", "--quiet"]
_TASKS = [
    "task.toml",
    "fifo.toml",
    "missing.toml",
    "dir.toml",
    "deep.toml",
    "fold.toml",
    "esc.toml",
]


def _fold(text: str) -> str:
    """The task with its desired shape folded back on itself (the cable on top of itself)."""
    n = int(re.search(r"^points = (\d+)", text, re.M).group(1))
    length = float(re.search(r"^length = ([\d.e-]+)", text, re.M).group(1))
    step = length / (n - 1)
    half = n // 2
    xs = [step * i if i <= half else step * (2 * half - i) for i in range(n)]
    rows = ",\n".join(f"  [{x!r}, 0.0]" for x in xs)
    return re.sub(r"desired = \[.*?\n\]", f"desired = [\n{rows},\n]", text, count=1, flags=re.S)


def _work_folder(root: Path) -> Path:
    work = root / "work"
    work.mkdir()
    text = BASE.read_text()
    (work / "task.toml").write_text(text)
    os.mkfifo(work / "fifo.toml")
    (work / "dir.toml").mkdir()
    (work / "deep.toml").write_text(f"a = {'[' * 800}{']' * 800}\n")
    (work / "fold.toml").write_text(_fold(text))
    (work / "esc.toml").write_text(_set_name(text, "../../escaped"))
    (work / "afile").write_text("not a folder")
    return work


@st.composite
def run_arguments(draw) -> list[str]:
    argv = ["run", draw(st.sampled_from(_TASKS))]
    for flag in draw(st.lists(st.sampled_from(sorted(_OPTIONS) + _FLAGS), max_size=4)):
        argv.append(flag)
        if flag in _OPTIONS:
            argv.append(draw(st.sampled_from(_OPTIONS[flag])))
    # every run stays short; a bad value given above is still parsed and refused
    return argv + ["--max-sim-time", "0.02", "--max-wall-time", "20", "--quiet"]


def _check_run_folder(folder: Path, task_text: str) -> None:
    """A result.json that says success must describe a final shape at the desired one."""
    result = json.loads((folder / "result.json").read_text())
    for name in ("log.npz", "shapes.png", "error.png"):
        assert (folder / name).is_file(), name  # result.json is written last
    if result["success"]:
        desired = re.search(r"desired = (\[.*?\n\])", task_text, re.S).group(1)
        desired = np.array(json.loads(re.sub(r",\s*\]", "]", desired)))
        d = np.linalg.norm(np.array(result["final_shape"]) - desired, axis=1)
        assert d.mean() <= 1e-3 and d.max() <= 5e-3


@settings(
    max_examples=400,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(argv=run_arguments())
def test_mutated_command_lines_end_cleanly(argv, fast_cli, monkeypatch):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        work = _work_folder(root)
        before = _files(root)
        monkeypatch.chdir(work)
        rc, _, err = _main(argv)
        monkeypatch.chdir(REPO)
        assert not _problems(rc, err), (argv, err)
        new = _files(root) - before
        allowed = [work / "out", work / "out2", work / "results"]
        outside = [p for p in new if not any(p.is_relative_to(a) for a in allowed)]
        assert not outside, (argv, outside)
        assert not [p for p in new if p.name.endswith(".tmp")], (argv, new)
        for result in [p for p in new if p.name == "result.json"]:
            source = argv[1] if argv[1] != "esc.toml" else "task.toml"
            _check_run_folder(result.parent, (work / source).read_text())
        if argv[1] == "fold.toml":
            assert rc != 0, "a shape the cable cannot take succeeded"


# -- faults -------------------------------------------------------------------------------------


def test_a_full_disk_leaves_no_success_and_no_half_written_file(tmp_path, monkeypatch, fast_cli):
    real = outputs.os.replace
    calls = []

    def full(src, dst):
        calls.append(dst)
        if len(calls) == 2:  # the second file of the run folder: the disk is full
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", full)
    out = tmp_path / "out"
    rc, _, err = _main(["run", str(BASE), "--out", str(out), "--max-sim-time", "0.01", "--quiet"])
    assert rc == 1 and "No space left" in err and not _problems(rc, err), err
    assert not (out / "result.json").exists()
    assert sorted(p.name for p in out.iterdir()) == ["log.npz"]  # whole, from before the fault


@pytest.mark.parametrize("content", ["[]", "null", "3", '"x"', "{"])
def test_resume_treats_a_result_that_is_not_an_object_as_not_done(tmp_path, content):
    job = Job(str(BASE), "mass-spring", "paper")
    folder = tmp_path / "runs" / job.name
    folder.mkdir(parents=True)
    (folder / "result.json").write_text(content)
    assert load_done(tmp_path, job) is None


def _batch_tasks(tmp_path: Path, names: list[str]) -> Path:
    folder = tmp_path / "tasks"
    folder.mkdir()
    for name in names:
        (folder / f"{name}.toml").write_text((TASKS / f"{name}.toml").read_text())
    return folder


def test_two_task_files_with_one_name_are_refused(tmp_path, fast_cli):
    tasks = _batch_tasks(tmp_path, ["bmdeform-tc5"])
    (tasks / "copy.toml").write_text((tasks / "bmdeform-tc5.toml").read_text())
    rc, _, err = _main(["reproduce", "--tasks", str(tasks), "--out", str(tmp_path / "r")])
    assert rc == 2 and "copy.toml" in err and not _problems(rc, err), err
    assert not (tmp_path / "r").exists()


class CrashingPlant(MassSpringPlant):
    """A plant plugin that crashes when built (a bug in a third-party plant)."""

    def __init__(self, task, **options):
        raise RuntimeError("this plant is broken")


def test_a_batch_with_a_crashed_job_exits_non_zero(tmp_path, fast_cli):
    tasks = _batch_tasks(tmp_path, ["bmdeform-tc5"])
    out = tmp_path / "r"
    argv = ["reproduce", "--tasks", str(tasks), "--out", str(out), "--jobs", "1", "--no-plots"]
    rc, stdout, err = _main([*argv, "--model", "test_hostile:CrashingPlant", "--planners", "paper"])
    assert rc == 1 and "crashed" in stdout, (stdout, err)
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0].startswith("task,task_file,") and ",bmdeform-tc5.toml," in rows[1]


def test_bad_out_is_refused_before_any_simulation(tmp_path, fast_cli):
    (tmp_path / "afile").write_text("x")
    for out in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        start = time.perf_counter()
        rc, _, err = _main(["run", str(BASE), "--out", str(out)])
        assert rc == 2 and "--out" in err and not _problems(rc, err), err
        assert time.perf_counter() - start < 5


@pytest.mark.parametrize(
    "args, message",
    [
        (["--plant-option", "foo=1"], "no option 'foo' (it takes: h, solver"),
        (["--model", "mujoco", "--segments", "3"], "[4, 200]"),
        (["--model", "mujoco", "--segments", "2000"], "[4, 200]"),
        (["--dt", "1e9"], "--dt"),
        (["--dt", "1e-9"], "--dt"),
        (["--dt", "0.004"], "whole number"),
        (["--lam", "1e-9"], "--lam"),
        (["--model", "mujoco", "--video", "out.txt"], "--video"),
        (["--model", "mujoco", "--video", "."], "--video"),
    ],
)
def test_issue_probes_exit_2_with_one_line(args, message, tmp_path, fast_cli):
    start = time.perf_counter()
    rc, _, err = _main(["run", str(BASE), "--out", str(tmp_path / "o"), *args])
    assert rc == 2 and message in err and not _problems(rc, err), err
    assert time.perf_counter() - start < 10


def test_dt_is_the_step_of_the_log(tmp_path, fast_cli):
    out = tmp_path / "o"
    argv = ["run", str(BASE), "--out", str(out), "--dt", "0.02", "--max-sim-time", "0.7"]
    rc, _, err = _main([*argv, "--settle", "0", "--quiet"])
    assert rc == 1 and not _problems(rc, err), err
    with np.load(out / "log.npz") as log:
        steps = np.diff(log["t"])
    assert len(steps) > 3 and np.allclose(steps, 0.02)


def test_run_interrupted_does_not_suggest_resume(monkeypatch, fast_cli):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "run", interrupted)
    rc, _, err = _main(["run", str(BASE)])
    assert rc == 130 and "--resume" not in err


def _children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killing_the_batch_parent_stops_its_workers(sig, tmp_path):
    tasks = _batch_tasks(tmp_path, ["bideform-tc1", "bideform-tc2", "bideform-tc3"])
    proc = subprocess.Popen(
        [sys.executable, "-m", "mjcable", "reproduce", "--tasks", str(tasks), "--out",
         str(tmp_path / "r"), "--jobs", "2", "--no-plots", "--planners", "equilibrium"],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.time() + 60
    workers: list[int] = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = _children(proc.pid)
    assert len(workers) >= 2, "no workers started"
    time.sleep(0.5)
    os.kill(proc.pid, sig)
    proc.wait(timeout=30)
    end = time.time() + 10
    while time.time() < end and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers), "workers outlived their batch"
    assert "Traceback" not in proc.stderr.read()


@pytest.mark.parametrize("broken", ["xml", "meshes"])
def test_a_broken_menagerie_is_one_line(broken, tmp_path, monkeypatch, fast_cli):
    from conftest import SHARED_MENAGERIE

    source = SHARED_MENAGERIE / "kuka_iiwa_14" / "iiwa14.xml"
    if not source.is_file():
        pytest.skip("no Menagerie copy here")
    model = tmp_path / "kuka_iiwa_14" / "iiwa14.xml"
    model.parent.mkdir()
    model.write_text("<mujoco><worldbody" if broken == "xml" else source.read_text())
    monkeypatch.setenv("MJCABLE_MENAGERIE", str(tmp_path))
    rc, _, err = _main(["run", str(BASE), "--model", "mujoco-iiwa", "--out", str(tmp_path / "o")])
    assert rc == 2 and "does not load" in err and not _problems(rc, err), err
    assert not (tmp_path / "o").exists()


def test_a_long_settle_still_stops_at_the_time_limit(tmp_path, fast_cli):
    text = BASE.read_text()
    initial = re.search(r"initial = (\[.*?\n\])", text, re.S).group(1)
    still = tmp_path / "still.toml"  # desired = initial: the stages end at once
    still.write_text(
        re.sub(r"desired = \[.*?\n\]", lambda _: f"desired = {initial}", text, count=1, flags=re.S)
    )
    start = time.perf_counter()
    argv = ["run", str(still), "--out", str(tmp_path / "o"), "--settle", "1e9", "--quiet"]
    rc, _, err = _main([*argv, "--max-sim-time", "5"])
    assert rc == 1 and not _problems(rc, err), err
    result = json.loads((tmp_path / "o" / "result.json").read_text())
    assert result["reason"].startswith("time limit: 5 s of simulated time"), result["reason"]
    assert result["sim_time_s"] <= 6.5 and time.perf_counter() - start < 30
