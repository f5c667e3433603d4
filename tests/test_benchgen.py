"""The benchmark generator (mjcable.experiments.benchgen, `mjcable make-benchmark`) and its geometry
check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcable.cli import main
from mjcable.core import workspace
from mjcable.core.geometry import resample_by_arclength, segment_angles, self_intersects
from mjcable.core.task import SETUP_DOF, SETUPS, find_tasks, load_task, task_to_toml
from mjcable.experiments import benchgen
from mjcable.experiments.benchgen import PathRejected
from mjcable.experiments.oracle import arclength_weights

#: Every (setup, family) pair once: 3 UIDeform + 4 BIDeform + 6 BMDeform.
ALL_PAIRS = 13


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A small benchmark per model, written and read back: {model: [Task, ...]}."""
    out = {}
    for model, count in (("mass-spring", ALL_PAIRS), ("mujoco", ALL_PAIRS)):
        folder = tmp_path_factory.mktemp(model)
        tasks, _ = benchgen.make_benchmark(count, 5, model=model)
        benchgen.write_benchmark(folder, tasks)
        out[model] = [load_task(path) for path in find_tasks(folder)]
    return out


def _all(generated):
    return [task for tasks in generated.values() for task in tasks]


# ---------------------------------------------------------------------------------------------
# (a) every generated task is a valid task file, covering every setup and family


def test_generated_tasks_load_and_cover_every_setup_and_family(generated):
    for model, tasks in generated.items():
        assert len(tasks) == ALL_PAIRS
        pairs = {(t.setup, t.benchmark.family) for t in tasks}
        assert pairs == set(benchgen.combos(SETUPS, benchgen.FAMILIES))
        for task in tasks:
            assert task.benchmark.model == model
            assert (
                task.name
                == f"bench-{task.setup.lower()}-{task.benchmark.family}-"
                + (task.name.rsplit("-", 1)[1])
            )
            poses = task.benchmark.generating_poses.reshape(-1, 2, 3)
            fixed = ~SETUP_DOF[task.setup]
            assert np.all(poses[:, fixed] == poses[0, fixed])  # only free coordinates move
            assert np.array_equal(poses[0], task.initial_poses)


def test_difficulty_figures_are_what_the_path_did(generated):
    for task in _all(generated):
        info = task.benchmark
        poses = info.generating_poses.reshape(-1, 2, 3)
        moves = np.diff(poses, axis=0)
        assert info.path_length_m == pytest.approx(
            sum(math.hypot(*m[e, :2]) for m in moves for e in (0, 1)), rel=1e-12
        )
        assert info.path_length_rad == pytest.approx(np.abs(moves[:, :, 2]).sum(), rel=1e-12)
        for shape in (task.initial, task.desired):  # the path's ends are among its states
            assert info.max_joint_bend >= np.abs(np.diff(segment_angles(shape))).max() - 1e-12
        ends = [np.linalg.norm(p[1, :2] - p[0, :2]) for p in poses]
        assert info.min_slack <= 1.0 - max(ends) / task.cable.length + 1e-12
        assert 1.0 - benchgen.TAUT_FRACTION <= info.min_slack < 0.35


def test_families_do_what_they_promise(generated):
    """Checked from the shapes and poses, independently of the generator's own checks."""
    for task in _all(generated):
        family = task.benchmark.family
        poses = task.benchmark.generating_poses.reshape(-1, 2, 3)

        def chord(p):
            return p[1, :2] - p[0, :2]

        def mean_offset(shape):  # signed mean distance of the interior from the chord
            c = shape[-1] - shape[0]
            n = np.array([-c[1], c[0]]) / np.linalg.norm(c)
            return float(np.mean((shape[1:-1] - shape[0]) @ n))

        change = np.linalg.norm(task.desired - task.initial, axis=1).mean()
        assert change * 1e3 >= benchgen.MIN_CHANGE_MM[family]
        if family == "inversion":
            assert mean_offset(task.initial) * mean_offset(task.desired) < 0.0
        if family == "rotation":
            a, b = chord(poses[0]), chord(poses[-1])
            turn = abs(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b))
            assert math.radians(30) - 1e-9 <= turn <= math.radians(90) + 1e-9
        if family == "translation":
            shift = poses[-1, :, :2].mean(axis=0) - poses[0, :, :2].mean(axis=0)
            assert 0.1 - 1e-9 <= np.linalg.norm(shift) <= 0.3 + 1e-9
        if family == "end-rotation":
            assert 0.8 - 1e-9 <= np.abs(poses[-1, :, 2] - poses[0, :, 2]).max() <= 1.5 + 1e-9


# ---------------------------------------------------------------------------------------------
# (b) the shapes are equilibria of their model; (c) the path replays without a snap


def test_generated_shapes_are_equilibria_of_their_model(generated):
    """Newton from each shape itself at its poses stays within 0.01 mm of it."""
    for model, tasks in generated.items():
        for task in tasks[::2]:
            statics = benchgen.statics_for(task.cable, model)
            poses = task.benchmark.generating_poses.reshape(-1, 2, 3)
            for shape, at in ((task.initial, poses[0]), (task.desired, poses[-1])):
                n = statics.model.n
                fine = shape if model == "mass-spring" else resample_by_arclength(shape, n)
                eq = statics.model.solve(at, segment_angles(fine))
                seen = eq.points
                if model != "mass-spring":
                    seen = arclength_weights(n, task.cable.points) @ eq.points
                assert eq.stable
                assert np.linalg.norm(seen - shape, axis=1).max() < 1e-5, task.name


def test_replaying_the_generating_path_never_snaps(generated):
    for task in _all(generated):
        trace = benchgen.replay(task)  # raises PathRejected on a snap or any other check
        final = benchgen.statics_for(task.cable, task.benchmark.model).observe(trace.final)
        assert np.linalg.norm(final - task.desired, axis=1).max() < 1e-5, task.name


def _arch_poses(a1: float, a2: float, dist: float) -> np.ndarray:
    return np.array([[0.02, 0.0, a1], [0.02 + dist, 0.0, a2]])


def test_a_chain_task_is_at_rest_on_the_default_mujoco_plant(generated):
    """Tasks made with --model mujoco are equilibria of the plants' default chain (corrected
    ends): on a frictionless table it settles onto each initial shape at its grasp poses."""
    from mjcable.plants import make_plant

    for task in generated["mujoco"][:3]:
        plant = make_plant("mujoco", task, friction=0.0)
        plant.move(task.grasp_poses(), 3.0)
        assert np.linalg.norm(plant.measure() - task.initial, axis=1).max() < 5e-5, task.name


def test_the_snap_detector_catches_a_snap_through(monkeypatch):
    """Turning end 1 of an arch hard against its bulge snaps it through; with the fold margin
    switched off, the jump itself is caught."""
    statics = benchgen.statics_for(benchgen.cable_for("BIDeform"), "mass-spring")
    start = _arch_poses(0.5, -0.5, 0.56)
    end = _arch_poses(-1.2, -0.5, 0.56)
    with pytest.raises(PathRejected) as info:
        benchgen.follow(statics, benchgen.start(statics, start), np.array([start, end]))
    assert info.value.reason == "fold"
    monkeypatch.setattr(benchgen.paths, "MIN_SOFTEST_MODE", -math.inf)
    with pytest.raises(PathRejected) as info:
        benchgen.follow(statics, benchgen.start(statics, start), np.array([start, end]))
    assert info.value.reason == "snap"


@pytest.mark.parametrize(
    "end, reason",
    [
        (_arch_poses(0.1, -0.1, 0.699), "taut"),
        (_arch_poses(1.2, -1.2, 0.28), "grippers close"),
        (_arch_poses(0.5, -0.5, 0.56) + [[0.0, 0.3, 0.0], [0.0, 0.3, 0.0]], "workspace"),
        (_arch_poses(0.5, -2.1, 0.56), "arm reach"),
    ],
)
def test_paths_that_break_a_limit_are_rejected(end, reason):
    statics = benchgen.statics_for(benchgen.cable_for("BIDeform"), "mass-spring")
    start = _arch_poses(0.5, -0.5, 0.56)
    with pytest.raises(PathRejected) as info:
        benchgen.follow(statics, benchgen.start(statics, start), np.array([start, end]))
    assert info.value.reason == reason


def test_a_path_must_start_with_each_gripper_on_its_arms_side():
    statics = benchgen.statics_for(benchgen.cable_for("BMDeform"), "mass-spring")
    with pytest.raises(PathRejected) as info:
        benchgen.start(statics, np.array([[0.25, 0.0, 0.3], [0.65, 0.0, -0.3]]))
    assert info.value.reason == "arm reach"
    benchgen.start(statics, np.array([[0.15, 0.0, 0.3], [0.55, 0.0, -0.3]]))


# ---------------------------------------------------------------------------------------------
# (d) determinism, (e) the command line


def test_same_seed_same_bytes_and_each_task_from_its_own_seed(tmp_path):
    args = ["make-benchmark", "--count", "4", "--setups", "BIDeform,BMDeform"]
    assert main([*args, "--out", str(tmp_path / "a"), "--seed", "9"]) == 0
    assert main([*args, "--out", str(tmp_path / "b"), "--seed", "9"]) == 0
    assert main([*args, "--out", str(tmp_path / "c"), "--seed", "10"]) == 0
    a, b, c = (sorted((tmp_path / x).glob("*.toml")) for x in "abc")
    assert [p.name for p in a] == [p.name for p in b] and len(a) == 4
    assert all(p.read_bytes() == q.read_bytes() for p, q in zip(a, b, strict=True))
    assert any(p.read_bytes() != q.read_bytes() for p, q in zip(a, c, strict=True))
    task = load_task(a[1])
    again = benchgen.make_task(
        task.name, task.setup, task.benchmark.family, task.benchmark.model, task.benchmark.seed
    ).task
    assert task_to_toml(again) == task_to_toml(task)


@pytest.mark.parametrize(
    "flags, named",
    [
        (["--count", "0"], "--count"),
        (["--seed", "-1"], "--seed"),
        (["--setups", "TriDeform"], "--setups"),
        (["--families", "twist"], "--families"),
        (["--model", "rubber"], "--model"),
        (["--setups", "UIDeform", "--families", "rotation"], "--families"),
    ],
)
def test_bad_flags_exit_2_with_one_line(tmp_path, capsys, flags, named):
    base = {"--out": str(tmp_path / "x"), "--count": "2", "--seed": "1"}
    argv = ["make-benchmark"]
    for key, value in base.items():
        if key not in flags:
            argv += [key, value]
    try:
        code = main(argv + flags)
    except SystemExit as exc:  # argparse's errors
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and named in err, err
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------------
# geometry.self_intersects


def test_self_intersects():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert not self_intersects(square)
    assert self_intersects(np.vstack([square, [[0.5, -0.5]]]))  # the last chord crosses the first
    assert self_intersects(np.vstack([square, [[0.0, 0.0]]]))  # closed: the ends touch
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    assert not self_intersects(line)  # adjacent chords only meet at their shared point
    assert self_intersects(np.vstack([line, [[1.5, 0.0]]]))  # folds back onto itself
    assert not self_intersects(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.5]]))


# ---------------------------------------------------------------------------------------------
# workspace: the poses the arms can hold


def test_pose_rules():
    assert workspace.pose_reachable(0, [0.0, 0.0, 0.0])
    assert not workspace.pose_reachable(0, [0.0, 0.36, 0.0])  # outside the box
    assert workspace.pose_reachable(1, [0.6, 0.0, 2.0 - 2 * math.pi])  # phi is wrapped
    assert not workspace.pose_reachable(1, [0.6, 0.0, 2.1])
    assert workspace.pose_reachable(0, [0.3, 0.0, 0.0])  # beyond its base: later, not first
    assert not workspace.pose_reachable(0, [0.3, 0.0, 0.0], start=True)
    assert not workspace.pose_reachable(1, [0.45, 0.0, 0.0], start=True)
    assert workspace.poses_reachable([[0.1, 0.0, 0.0], [0.5, 0.0, 0.0]], start=True)
    assert not workspace.poses_reachable([[0.2, 0.0, 0.0], [0.49, 0.0, 0.0]])  # 0.29 m apart


def _ik_worst_residual(path: np.ndarray) -> float:
    """Largest IK position residual (m) driving the real arms' IK along straight legs through
    `path` (K, 2, 3) at the planners' speed limits, started as the plant starts it."""
    from mjcable.errors import MenagerieNotFound
    from mjcable.plants.iiwa.ik import DualArmIK, build_ik_model

    try:
        ik = DualArmIK(build_ik_model())
    except MenagerieNotFound:
        pytest.skip("no Menagerie")
    ik.reset(ik.seed(path[0], near=ik.nominal))
    ik.converge(path[0])
    ik.reset(ik.q)
    step = np.array([0.03, 0.03, 0.08]) * 0.01
    worst = 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        count = int(np.ceil(np.max(np.abs(b - a) / step)))
        for k in range(1, count + 1):
            ik.set_targets(a + (b - a) * k / count)
            ik.step()
            worst = max(worst, float(ik.residuals()[:, 0].max()))
    return worst


def test_the_arms_hold_what_the_rules_allow_and_miss_what_they_forbid():
    """workspace.py's figures on the real arms: grippers brought to 0.30 m apart follow; to
    0.15 m they do not; started beyond its base, arm 1 misses even 0.36 m from arm 2."""
    home = np.array([[0.05, 0.0, 0.3], [0.65, 0.0, -0.3]])
    near = np.array([[0.2, 0.0, 0.3], [0.5, 0.0, -0.3]])
    assert _ik_worst_residual(np.array([home, near])) < 1e-4
    closer = np.array([[0.275, 0.0, 0.3], [0.425, 0.0, -0.3]])
    assert _ik_worst_residual(np.array([home, near, closer])) > 1e-3
    beyond = np.array([[0.294, -0.059, -0.6], [0.65, 0.0, 0.0]])
    assert not workspace.poses_reachable(beyond, start=True)
    assert _ik_worst_residual(np.array([beyond, beyond + [[0.01, 0, 0], [-0.01, 0, 0]]])) > 1e-3
