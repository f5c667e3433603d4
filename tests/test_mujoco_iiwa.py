"""The `mujoco-iiwa` plant: two KUKA iiwa 14 arms (MuJoCo Menagerie) holding the cable chain.

The arm tests need the Menagerie's iiwa 14 model: ``$MJCABLE_MENAGERIE`` or, when unset,
``<repo>/../shared/menagerie``, or robot_descriptions' download. Without any of them they are
skipped, or fail when the environment variable CI is set. The video tests need no Menagerie.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import require_menagerie

from mjcable import menagerie
from mjcable.cables.twist import twist_actuator_ids
from mjcable.core import workspace
from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import load_task
from mjcable.errors import ConfigError, MenagerieNotFound, PlantFailure
from mjcable.tools.video import MARKER_COLOURS, VideoRecorder, add_markers

REPO = Path(__file__).resolve().parents[1]
SHARED_MENAGERIE = REPO.parent / "shared" / "menagerie"


@pytest.fixture(scope="module")
def iiwa_xml() -> Path:
    """The Menagerie iiwa14.xml, or skip (fail under CI) with the fixing hint."""
    if SHARED_MENAGERIE.is_dir():
        os.environ.setdefault(menagerie.ENV_VAR, str(SHARED_MENAGERIE))
    return require_menagerie()


@pytest.fixture(scope="module")
def iiwa(iiwa_xml):
    """The plant module (imported once the Menagerie is known to be there)."""
    from mjcable.plants import mujoco_iiwa

    return mujoco_iiwa


@pytest.fixture(scope="module")
def ik(iiwa):
    from mjcable.plants.iiwa.ik import DualArmIK, build_ik_model

    return DualArmIK(build_ik_model())


def _plant(iiwa, task=None, **options):
    from mjcable.plants.iiwa.demo import demo_task

    return iiwa.MujocoIiwaPlant(task or demo_task(), **options)


def _ramp(plant, target, seconds, step=0.05):
    """Move like the runner does: many short linear moves towards `target`."""
    start = plant.commanded()
    n = max(1, round(seconds / step))
    for k in range(1, n + 1):
        plant.move(start + (k / n) * (np.asarray(target) - start), seconds / n)


# ---------------------------------------------------------------------------------------------
# Scene


@pytest.mark.iiwa
def test_scene_builds(iiwa):
    plant = _plant(iiwa)
    m = plant.model
    names = {m.joint(j).name for j in range(m.njnt)}
    for arm in iiwa.ARMS:
        assert {f"{arm}/joint{i}" for i in range(1, 8)} <= names
        assert m.site(f"{arm}/tcp").id >= 0
        assert m.site(f"{arm}/attachment_site").id >= 0
    # The Menagerie's position actuators, 7 per arm, then one twist spring per ball joint.
    arm_actuators = [m.actuator(f"{arm}/{a}").id for arm in iiwa.ARMS for a in iiwa.ACTUATORS]
    assert arm_actuators == list(range(14))
    springs = twist_actuator_ids(m, plant.handles.joints)
    assert m.nu == 14 + len(springs) == 14 + 19
    k_j, k_t = plant.params.joint_stiffness, plant.params.twist_stiffness
    np.testing.assert_allclose(m.actuator_biasprm[springs, 1], k_j - k_t, rtol=1e-12)
    # The default cable: ball joints, lying on the table (gravity, no compensation), node
    # spheres touching the table, half-length end capsules ("corrected" ends).
    ball = mujoco.mjtJoint.mjJNT_BALL
    assert all(m.jnt_type[m.joint(j).id] == ball for j in plant.handles.joints)
    assert m.opt.gravity[2] < 0 and m.body_gravcomp[m.body("arm1/link4").id] == 1.0
    assert len(plant.handles.bodies) == 20
    cable = [m.body(b).id for b in plant.handles.bodies]
    assert all(m.body_gravcomp[b] == 0.0 for b in cable)
    table = m.geom("table").id
    touching = [
        g
        for g in range(m.ngeom)
        if m.geom_contype[g] & m.geom_conaffinity[table] and m.geom_bodyid[g] in cable
    ]
    sphere = mujoco.mjtGeom.mjGEOM_SPHERE
    assert [int(m.geom_bodyid[g]) for g in touching] == cable[2:-1]  # nodes 2 .. M - 2
    assert all(m.geom_type[g] == sphere for g in touching)
    length = plant.task.cable.length
    full = length / 19  # corrected ends: L / (M - 1) between joints, half of it at each end
    capsules = [m.geom(f"cable_g{k}").id for k in range(20)]
    half_lengths = m.geom_size[capsules, 1]  # a capsule's size[1] is half its length
    np.testing.assert_allclose(half_lengths[[0, -1]], full / 4, rtol=1e-9)
    np.testing.assert_allclose(half_lengths[1:-1], full / 2, rtol=1e-9)
    assert sum(2 * half_lengths) == pytest.approx(length)
    # The cable ends are held at the tcps: root in arm 1's gripper, tip welded to arm 2's.
    pts = plant.measure()
    assert np.allclose(pts[[0, -1]], plant.task.initial[[0, -1]], atol=1e-6)
    d = plant.diagnostics()
    assert d["max_end_gap_m"] < 1e-6 and d["min_arm_distance_m"] > 0.02


@pytest.mark.iiwa
def test_viewer_demo_scene_holds(iiwa):
    """models/scene.xml with demo.xml (what `mjcable view` opens) compiles with the Menagerie
    path resolved, and its keyframe "hold" holds the default cable: welds satisfied, at rest
    for a second."""
    from mjcable.plants.iiwa.scene import scene_xml

    m = mujoco.MjModel.from_xml_string(scene_xml(demo=True))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("hold").id)
    mujoco.mj_forward(m, d)
    eq = d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq.sum() == 18 and np.abs(d.efc_pos[: d.nefc][eq]).max() < 1e-6
    grips = [m.body(n).id for n in ("demo_grip1", "demo_grip2")]
    start = d.xpos[grips].copy()
    mujoco.mj_step(m, d, nstep=500)
    assert np.linalg.norm(d.xpos[grips] - start, axis=1).max() < 1e-3


# ---------------------------------------------------------------------------------------------
# Workspace


@pytest.mark.iiwa
def test_both_arms_reach_the_box_corners(ik):
    """Backs mjcable.core.workspace.BOX: each arm reaches every corner with the tool down, for cable
    directions all round (the analytic seed: exact, within the joint limits less the IK's
    margin), and tracks there from its usual posture with differential IK (|phi| <= 90 deg)."""
    x0, x1, y0, y1 = workspace.BOX
    corners = [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]
    nominal = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]])
    margin = ik.settings.limit_margin
    for arm in (0, 1):
        for cx, cy in corners:
            for phi in (0.0, math.pi / 2, -math.pi / 2, math.pi):
                poses = nominal.copy()
                poses[arm] = (cx, cy, phi)
                q = ik.seed(poses, near=ik.nominal)
                ik.reset(q)
                ik.set_targets(poses)
                res = ik.residuals()[arm]
                where = f"arm {arm + 1}, corner ({cx}, {cy}), phi {phi:.2f} of BOX {workspace.BOX}"
                assert res[0] < 1e-9 and res[1] < 1e-6, f"out of reach: {where}, residual {res}"
                assert ik.limit_margin(q) >= margin - 1e-9, f"past a joint limit: {where}"
            for phi in (0.0, math.pi / 2, -math.pi / 2):
                ik.reset(ik.nominal)
                goal = np.array([cx, cy, phi])
                n = 300
                for k in range(1, n + 60):
                    poses = nominal.copy()
                    poses[arm] = nominal[arm] + min(1.0, k / n) * (goal - nominal[arm])
                    ik.set_targets(poses)
                    ik.step()
                res = ik.residuals()[arm]
                assert res[0] < 1e-3 and res[1] < 1e-2, (arm + 1, cx, cy, phi, res)
                assert ik.limit_margin() > 0.0


@pytest.mark.iiwa
def test_box_interior_reachable(ik):
    """A grid over BOX, both arms, |phi| <= 90 deg: the analytic seed is exact and in limits."""
    x0, x1, y0, y1 = workspace.BOX
    nominal = np.array([[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]])
    for x in np.linspace(x0, x1, 9):
        for y in np.linspace(y0, y1, 7):
            for phi in np.linspace(-math.pi / 2, math.pi / 2, 5):
                for arm in (0, 1):
                    poses = nominal.copy()
                    poses[arm] = (x, y, phi)
                    q = ik.seed(poses, near=ik.nominal)
                    ik.reset(q)
                    ik.set_targets(poses)
                    assert ik.residuals()[arm].max() < 1e-6, (arm + 1, x, y, phi)
                    assert ik.limit_margin(q) > 0.0, (arm + 1, x, y, phi)


# ---------------------------------------------------------------------------------------------
# Holding and moving


@pytest.mark.iiwa
def test_hold_initial_shape_ends_at_commanded_poses(iiwa):
    task = load_task(REPO / "tasks" / "bideform-tc1.toml")
    plant = _plant(iiwa, task)
    commanded = poses_from_shape(task.initial)
    plant.move(commanded, 1.0)
    assert plant.time == pytest.approx(1.0)
    poses = plant.poses()
    assert np.abs(poses[:, :2] - commanded[:, :2]).max() < 1e-3
    assert np.abs(poses[:, 2] - commanded[:, 2]).max() < 2e-3
    ends = plant.measure()[[0, -1]]
    assert np.linalg.norm(ends - commanded[:, :2], axis=1).max() < 1e-3
    d = plant.diagnostics()
    assert d["min_joint_limit_margin_rad"] > 0.0
    assert d["max_plane_deviation_m"] < 1e-3
    assert d["ik_steps"] >= 100 and d["steps"] == 500


@pytest.mark.iiwa
def test_ball_joint_chain_holds_too(iiwa):
    """planar=False keeps mjchain's ball joints: the cable may leave the plane, but held still
    it sits in it with its ends at the commanded poses."""
    plant = _plant(iiwa, planar=False)
    m = plant.model
    assert m.jnt_type[m.joint(plant.handles.joints[0]).id] == mujoco.mjtJoint.mjJNT_BALL
    commanded = plant.commanded()
    plant.move(commanded, 0.5)
    ends = plant.measure()[[0, -1]]
    assert np.linalg.norm(ends - commanded[:, :2], axis=1).max() < 1e-3
    d = plant.diagnostics()
    assert d["planar"] is False and d["max_plane_deviation_m"] < 1e-3


@pytest.mark.iiwa
def test_small_move_tracks_within_limits_arms_apart(iiwa):
    plant = _plant(iiwa)
    target = plant.commanded() + np.array([[0.02, -0.01, 0.05], [-0.03, 0.02, -0.1]])
    _ramp(plant, target, 2.0)
    plant.move(target, 0.5)
    poses = plant.poses()
    assert np.abs(poses[:, :2] - target[:, :2]).max() < 1e-3
    assert np.abs(poses[:, 2] - target[:, 2]).max() < 2e-3
    ends = plant.measure()[[0, -1]]
    assert np.linalg.norm(ends - target[:, :2], axis=1).max() < 1e-3
    d = plant.diagnostics()
    assert d["max_tracking_error_m"] < 2e-3  # during the motion, against the ramped command
    assert d["max_ik_residual_m"] < 1e-3
    assert d["min_joint_limit_margin_rad"] > 0.0  # no joint limit ever exceeded
    assert d["min_arm_distance_m"] > 0.0  # the arms never touched
    assert d["ik_solve_ms_mean"] > 0.0


@pytest.mark.iiwa
def test_unreachable_target_raises(iiwa):
    """Carry the whole cable along +x at 0.1 m/s: end 2 leaves arm 2's reach (~0.69 m from
    its base at x = 0.5) first, well before end 1 leaves arm 1's."""
    plant = _plant(iiwa, planar=True, on_table=False)  # no table to drag the cable over
    target = plant.commanded() + np.array([[0.8, 0.0, 0.0], [0.8, 0.0, 0.0]])
    with pytest.raises(PlantFailure, match=r"unreachable: end 2 target .*residual") as info:
        _ramp(plant, target, 8.0)
    assert 4.0 < plant.time < 7.0, str(info.value)


@pytest.mark.iiwa
def test_options_are_checked(iiwa):
    with pytest.raises(ConfigError, match="ik_rate"):
        _plant(iiwa, ik_rate=50.0)
    with pytest.raises(ConfigError, match="whole number"):
        _plant(iiwa, ik_rate=150.0)
    with pytest.raises(ConfigError, match="unknown option"):
        _plant(iiwa, wobble=1)


# ---------------------------------------------------------------------------------------------
# Missing Menagerie


def test_missing_menagerie_says_how_to_fix(monkeypatch, tmp_path):
    monkeypatch.setenv(menagerie.ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(MenagerieNotFound, match=r"MJCABLE_MENAGERIE.*\.\./shared/menagerie"):
        menagerie.iiwa14_xml()

    monkeypatch.delenv(menagerie.ENV_VAR)

    def offline(name, *args, **kwargs):
        if name.startswith("robot_descriptions"):
            raise ImportError("git clone failed: Could not resolve host: github.com")
        return real_import(name, *args, **kwargs)

    import builtins

    real_import = builtins.__import__
    monkeypatch.setattr(builtins, "__import__", offline)
    with pytest.raises(MenagerieNotFound) as info:
        menagerie.iiwa14_xml()
    message = str(info.value)
    assert "\n" not in message and "robot_descriptions" in message
    assert "set MJCABLE_MENAGERIE" in message


# ---------------------------------------------------------------------------------------------
# Rendering and video

_RENDER = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    import mujoco
    from mjcable.plants import mujoco_iiwa
    from mjcable.plants.iiwa.demo import demo_task

    plant = mujoco_iiwa.MujocoIiwaPlant(demo_task())
    task = plant.task
    w, h = 320, 240
    try:
        markers = {"desired": task.desired + [0.0, 0.12], "profile": task.initial + [0.0, 0.24]}
        img = plant.render(w, h, markers)
    except Exception as exc:  # no usable OpenGL
        print(json.dumps({"gl_error": f"{type(exc).__name__}: {exc}"}))
        sys.exit(0)
    m, d = plant.model, plant.data
    cam = m.camera(plant.camera).id
    pos, rot = d.cam_xpos[cam], d.cam_xmat[cam].reshape(3, 3)
    f = 0.5 * h / np.tan(np.radians(m.cam_fovy[cam]) / 2)
    pix = []
    for p in d.site_xpos[plant._node_ids]:
        c = rot.T @ (p - pos)
        pix.append([w / 2 + f * c[0] / -c[2], h / 2 - f * c[1] / -c[2]])
    np.save(sys.argv[1], img)
    print(json.dumps({"cable_px": pix}))
    """
)


@pytest.mark.iiwa
def test_render_offscreen_shows_arms_and_cable(iiwa, tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")
    out = tmp_path / "frame.npy"
    proc = subprocess.run(
        [sys.executable, "-c", _RENDER, str(out)],
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    if "gl_error" in info:
        pytest.skip(f"no off-screen OpenGL (MUJOCO_GL=egl): {info['gl_error']}")
    img = np.load(out).astype(float)
    assert img.shape == (240, 320, 3)
    assert img.std() > 20  # not blank
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 150) & (g > 40) & (g < 150) & (b < 70)
    grey = (np.abs(r - g) < 12) & (np.abs(g - b) < 12) & (r > 60) & (r < 170)
    assert orange.sum() > 200, "no orange arm links in view"
    assert grey.sum() > 2000, "no grey arm links in view"
    green = (g > 120) & (r < 110) & (b < 120)
    cyan = (g > 120) & (b > 120) & (r < 90)
    assert green.sum() > 20 and cyan.sum() > 20, "markers missing"
    red = (r > 90) & (r > 1.6 * g) & (r > 1.6 * b)
    hits = 0
    px = np.array(info["cable_px"])
    for u, v in px:
        i, j = int(round(v)), int(round(u))
        if (
            0 <= i < 240
            and 0 <= j < 320
            and red[max(0, i - 2) : i + 3, max(0, j - 2) : j + 3].any()
        ):
            hits += 1
    assert hits >= 0.6 * len(px), f"cable colour at {hits} of {len(px)} projected nodes"


def test_video_recorder_writes_mp4(tmp_path):
    path = tmp_path / "sub" / "clip.mp4"
    frames = [np.full((48, 64, 3), 40 * k, dtype=np.uint8) for k in range(6)]
    with VideoRecorder(path, fps=10, width=64, height=48) as video:
        for frame in frames:
            video.add(frame)
        with pytest.raises(ValueError, match="64"):
            video.add(np.zeros((48, 32, 3), dtype=np.uint8))
    assert video.frames == 6 and path.stat().st_size > 0
    import imageio.v2 as imageio

    back = imageio.mimread(path)
    assert len(back) == 6 and back[0].shape == (48, 64, 3)
    with pytest.raises(ConfigError, match="even"):
        VideoRecorder(tmp_path / "x.mp4", width=63)


def test_add_markers_draws_decor_geoms():
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    d = mujoco.MjData(m)
    scene = mujoco.MjvScene(m, maxgeom=100)
    mujoco.mjv_updateScene(
        m, d, mujoco.MjvOption(), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, scene
    )
    before = scene.ngeom
    pts = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.05]])
    added = add_markers(scene, {"desired": pts, "profile": pts}, z=0.5)
    assert added == 2 * (3 + 2) and scene.ngeom == before + added
    g = scene.geoms[before]
    assert np.allclose(g.rgba, MARKER_COLOURS["desired"], atol=1e-6) and g.pos[2] > 0.5
    assert np.allclose(scene.geoms[before + 5].rgba, MARKER_COLOURS["profile"], atol=1e-6)
    assert add_markers(scene, {"x": np.zeros((200, 2))}, z=0.0) < 400  # stops when full
    assert scene.ngeom == scene.maxgeom
