"""Task loading: every way a file can be wrong gets a TaskError naming the file and the field."""

from __future__ import annotations

import copy
import math
import sys

import numpy as np
import pytest
from conftest import TASKS, straight, task_dict
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjcable.cables.statics import chain_statics
from mjcable.core.shape_rules import START_TANGENT_ATOL, shortest_chord, start_tangent
from mjcable.core.task import (
    Cable,
    Task,
    find_tasks,
    load_task,
    task_from_dict,
    task_to_toml,
)
from mjcable.errors import TaskError
from mjcable.experiments.oracle import arclength_weights

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _write(tmp_path, text: str, name="t.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _bad(data, field_text: str, message_part: str = ""):
    with pytest.raises(TaskError) as info:
        task_from_dict(data, "x.toml")
    msg = str(info.value)
    assert msg.startswith("x.toml: "), msg
    assert field_text in msg, msg
    assert message_part in msg, msg
    assert "\n" not in msg
    return msg


def test_shipped_tasks_load_and_cover_the_paper():
    paths = find_tasks(TASKS)
    names = sorted(p.stem for p in paths)
    expected = sorted(
        f"{s}-tc{i}" for s in ("uideform", "bideform", "bmdeform") for i in range(1, 7)
    )
    assert names == expected
    for path in paths:
        task = load_task(path)
        assert task.name == path.stem
        assert task.cable.length == (0.5 if task.setup == "BMDeform" else 0.7)
        # UIDeform TC2/4/6 break the clamp on purpose; TC1/3/5 must not.
        tc = int(task.name[-1])
        assert task.expect_unreachable == (task.setup == "UIDeform" and tc % 2 == 0)


def test_round_trip_through_toml(tmp_path, straight_task):
    path = _write(tmp_path, task_to_toml(straight_task))
    again = load_task(path)
    assert np.array_equal(again.initial, straight_task.initial)
    assert np.array_equal(again.desired, straight_task.desired)
    assert again.cable == straight_task.cable


def test_bad_toml_syntax(tmp_path):
    path = _write(tmp_path, "name = 'x\n[cable\n")
    with pytest.raises(TaskError, match=r"t\.toml: invalid TOML"):
        load_task(path)


def test_missing_file(tmp_path):
    with pytest.raises(TaskError, match="no such file"):
        load_task(tmp_path / "nope.toml")


def test_not_utf8(tmp_path):
    path = tmp_path / "b.toml"
    path.write_bytes(b'name = "\xff"\n')
    with pytest.raises(TaskError, match="not UTF-8"):
        load_task(path)


@pytest.mark.parametrize("key", ["name", "setup"])
def test_missing_top_field(key):
    data = task_dict()
    del data[key]
    _bad(data, key, "missing")


@pytest.mark.parametrize("key", ["cable", "shape"])
def test_missing_table(key):
    data = task_dict()
    del data[key]
    _bad(data, key, "missing table")


@pytest.mark.parametrize(
    "key", ["length", "points", "diameter", "youngs_modulus", "damping", "linear_density"]
)
def test_missing_cable_field(key):
    data = task_dict()
    del data["cable"][key]
    _bad(data, f"cable.{key}", "missing")


def test_unknown_top_field():
    _bad(task_dict(colour="red"), "colour", "unknown field")


def test_unknown_cable_field():
    data = task_dict()
    data["cable"]["lenght"] = 0.7
    _bad(data, "cable.lenght", "unknown field")


def test_unknown_plant_field():
    _bad(task_dict(plant={"bending": 2.0}), "plant.bending", "unknown field")


def test_bad_setup():
    _bad(task_dict(setup="TriDeform"), "setup", "UIDeform, BIDeform, BMDeform")


def test_wrong_type_string_for_number():
    data = task_dict()
    data["cable"]["length"] = "0.7"
    _bad(data, "cable.length", "expected a number")


def test_wrong_type_bool_for_number():
    data = task_dict()
    data["cable"]["diameter"] = True
    _bad(data, "cable.diameter", "expected a number")


def test_points_must_be_an_integer():
    data = task_dict()
    data["cable"]["points"] = 10.0
    _bad(data, "cable.points", "expected an integer")


def test_name_must_be_a_string():
    _bad(task_dict(name=3), "name", "expected a string")


@pytest.mark.parametrize("key", ["length", "diameter", "youngs_modulus", "linear_density"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_physical_values(key, value):
    data = task_dict()
    data["cable"][key] = value
    _bad(data, f"cable.{key}", "> 0")


def test_negative_damping():
    data = task_dict()
    data["cable"]["damping"] = -1.0
    _bad(data, "cable.damping", ">= 0")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_cable_value(value):
    data = task_dict()
    data["cable"]["youngs_modulus"] = value
    _bad(data, "cable.youngs_modulus", "finite")


def test_nan_in_shape():
    data = task_dict()
    data["shape"]["desired"][3][1] = math.nan
    _bad(data, "shape.desired[3][1]", "finite")


def test_wrong_number_of_rows():
    data = task_dict()
    data["shape"]["initial"] = data["shape"]["initial"][:-1]
    _bad(data, "shape.initial", "expected 10 rows")


def test_row_with_three_numbers():
    data = task_dict()
    data["shape"]["initial"][2] = [0.1, 0.0, 0.0]
    _bad(data, "shape.initial[2]", "[x, y]")


def test_shape_not_an_array():
    data = task_dict()
    data["shape"]["initial"] = "straight"
    _bad(data, "shape.initial", "expected an array")


def test_points_not_evenly_spaced():
    data = task_dict()
    data["shape"]["desired"][4][0] += 0.01
    msg = _bad(data, "shape.desired", "apart")
    assert "0.5%" in msg  # the tolerance is stated


def test_too_few_points():
    data = task_dict()
    data["cable"]["points"] = 4
    data["shape"] = {"initial": straight(4, 0.7), "desired": straight(4, 0.7, 0.01)}
    _bad(data, "cable.points", ">= 5")


def test_diameter_larger_than_segment():
    data = task_dict()
    data["cable"]["diameter"] = 0.1
    _bad(data, "cable.diameter", "segment length")


def test_uideform_desired_breaks_the_clamp():
    data = task_dict(setup="UIDeform")
    desired = np.array(straight(10, 0.7))
    angle = 0.2  # rotate about c1: c1 kept, c2 moves
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    data["shape"]["desired"] = (desired @ rot.T).tolist()
    _bad(data, "shape.desired[1]", "expect_unreachable")
    data["expect_unreachable"] = True
    assert task_from_dict(data, "x.toml").expect_unreachable


@pytest.mark.parametrize("setup", ["UIDeform", "BIDeform"])
def test_clamped_first_point_must_stay(setup):
    data = task_dict(setup=setup)  # desired is shifted by 1 cm in y, c1 included
    _bad(data, "shape.desired[0]", "clamps the first cable point")


def test_a_shape_outside_the_arms_workspace_is_refused_by_the_arms_only():
    from mjcable.runner import RunConfig, check_config

    data = task_dict()
    data["shape"]["desired"] = straight(10, 0.7, 2.0)  # y = 2 m: beyond both arms
    task = task_from_dict(data, "x.toml")  # a task is plain data: any plane position loads
    check_config(RunConfig(model="mass-spring"), task)
    with pytest.raises(TaskError, match=r"x.toml: shape.desired\[0\]: .* outside the arms' "):
        check_config(RunConfig(model="mujoco-iiwa"), task)


def test_plant_values_are_checked():
    _bad(task_dict(plant={"stiffness_scatter": 1.5}), "plant.stiffness_scatter", "< 1")
    _bad(task_dict(plant={"bending_scale": 0}), "plant.bending_scale", "> 0")
    _bad(task_dict(plant={"seed": -1}), "plant.seed", ">= 0")
    _bad(task_dict(plant={"natural_curvature": 2.0}), "plant.natural_curvature", "pi/2")


def test_plant_table_is_read():
    task = task_from_dict(
        task_dict(
            plant={
                "bending_scale": 1.5,
                "natural_curvature": 0.03,
                "stiffness_scatter": 0.3,
                "seed": 7,
            }
        ),
        "x.toml",
    )
    f = task.mismatch.joint_factors(8)
    assert np.all((f >= 1.5 * 0.7) & (f <= 1.5 * 1.3)) and np.ptp(f) > 0
    assert np.array_equal(f, task.mismatch.joint_factors(8))  # seeded


# --- shapes from a cable finer than N points ------------------------------------------------


def _chain_shape(segments: int, poses, length: float = 0.7, n: int = 10) -> np.ndarray:
    """The N points, evenly spaced by arc length, of a `segments`-capsule chain's equilibrium."""
    data = task_dict()
    data["cable"]["length"], data["cable"]["points"] = length, n
    data["shape"] = {"initial": straight(n, length), "desired": straight(n, length, 0.01)}
    statics = chain_statics(task_from_dict(data, "<chain>"), segments)
    poses = np.array(poses, float)
    theta0 = np.linspace(poses[0, 2], poses[1, 2], segments)
    eq = statics.solve(poses, theta0)
    assert eq.stable
    return arclength_weights(segments + 1, n) @ eq.points


def _chords(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(points, axis=0), axis=1) / (0.7 / 9)


@pytest.mark.parametrize("segments", [20, 40])
def test_shapes_from_a_finer_cable_pass(segments):
    """Sampled by arc length from a strongly bent 20- or 40-capsule chain, chords are up to 5 %
    short, and a UIDeform desired shape's second point moves: both are accepted."""
    start = [[0.0, 0.0, 0.3], [0.62, 0.0, -0.3]]
    bent = [[0.0, 0.0, 0.3], [0.2, 0.1, -2.9]]  # a hairpin: 5.7 % (20) and 4.4 % (40) short
    initial, desired = _chain_shape(segments, start), _chain_shape(segments, bent)
    assert _chords(desired).min() < 0.96
    for setup in ("BIDeform", "UIDeform"):
        data = task_dict(setup=setup)
        data["shape"] = {"initial": initial.tolist(), "desired": desired.tolist()}
        assert np.linalg.norm(desired[1] - initial[1]) > 5e-3
        task = task_from_dict(data, "x.toml")
        assert not task.expect_unreachable


def test_a_finer_cable_with_its_clamp_turned_is_refused():
    start = [[0.0, 0.0, 0.3], [0.62, 0.0, -0.3]]
    turned = [[0.0, 0.0, 0.3 + 2 * START_TANGENT_ATOL], [0.62, 0.0, -0.3]]
    data = task_dict(setup="UIDeform")
    data["shape"] = {
        "initial": _chain_shape(20, start).tolist(),
        "desired": _chain_shape(20, turned).tolist(),
    }
    _bad(data, "shape.desired[1]", "turned by")
    data["expect_unreachable"] = True
    assert task_from_dict(data, "x.toml").expect_unreachable


@pytest.mark.parametrize("tc", [2, 4, 6])
def test_shipped_uideform_tasks_that_turn_end_1_need_expect_unreachable(tc):
    data = tomllib.loads((TASKS / f"uideform-tc{tc}.toml").read_text())
    assert data.pop("expect_unreachable") is True
    _bad(data, "shape.desired[1]", "UIDeform holds end 1 fixed")


def test_start_tangent_is_exact_on_a_circular_arc():
    kappa, l_s, phi = 9.0, 0.7 / 9, 0.4
    s = l_s * np.arange(10)
    arc = np.c_[np.sin(phi + kappa * s) - np.sin(phi), np.cos(phi) - np.cos(phi + kappa * s)]
    assert start_tangent(arc / kappa) == pytest.approx(phi, abs=1e-12)


def test_shortest_chord_is_the_chord_of_the_tightest_allowed_arc():
    # A quarter turn per chord binds for the shipped cables: 2 sin(pi/4) / (pi / 2) of l_s.
    for length in (0.7, 0.5):
        cable = Cable(length, 10, 0.004, 1e8, 25.0, 0.02)
        ratio = shortest_chord(cable) / cable.segment_length
        assert ratio == pytest.approx(2.0 * math.sqrt(2.0) / math.pi, rel=1e-12)
    # A thick cable: its radius of 5 diameters (0.1 m) binds instead.
    thick = Cable(0.7, 10, 0.02, 1e8, 25.0, 0.02)
    assert shortest_chord(thick) == pytest.approx(0.2 * math.sin(0.7 / 9 / 0.2), rel=1e-12)


def test_a_chord_too_short_for_any_bending_is_refused():
    data = task_dict()
    l_s = 0.7 / 9
    steps = [l_s] * 9
    steps[4] = 0.88 * l_s  # shorter than the 90.0 % a quarter turn per chord allows
    data["shape"]["desired"] = [[x, 0.01] for x in np.concatenate([[0.0], np.cumsum(steps)])]
    msg = _bad(data, "shape.desired", "points 4 and 5")
    assert "at least 70.025 mm" in msg
    steps[4] = 0.91 * l_s  # within the bound: accepted
    data["shape"]["desired"] = [[x, 0.01] for x in np.concatenate([[0.0], np.cumsum(steps)])]
    task_from_dict(data, "x.toml")


def test_a_cable_crossing_itself_is_refused():
    """Chords of exactly l_s turning 80 degrees each: spacing is fine, but it loops over itself."""
    data = task_dict()
    l_s = 0.7 / 9
    angles = np.radians(80.0) * np.arange(9)
    loop = np.vstack([[0.0, 0.0], np.cumsum(l_s * np.c_[np.cos(angles), np.sin(angles)], 0)])
    data["shape"]["desired"] = (loop + [0.3, 0.0]).tolist()
    _bad(data, "shape.desired", "crosses itself")


# --- the [benchmark] table and shape.initial_poses ---------------------------------------------


def _benchmark(**changes) -> dict:
    table = {
        "family": "gentle",
        "model": "mass-spring",
        "seed": 17,
        "path_length_m": 0.02,
        "path_length_rad": 0.0,
        "max_joint_bend": 0.0,
        "min_slack": 0.005,
        "generating_poses": [[0.0, 0.0, 0.0, 0.7, 0.0, 0.0], [0.0, 0.01, 0.0, 0.7, 0.01, 0.0]],
    }
    table.update(changes)
    return table


def test_benchmark_table_round_trip(tmp_path):
    data = task_dict(benchmark=_benchmark())
    data["shape"]["initial_poses"] = [[0.0, 0.0, 0.01], [0.7, 0.0, -0.02]]
    task = task_from_dict(data, "x.toml")
    again = load_task(_write(tmp_path, task_to_toml(task)))
    assert again.benchmark.to_dict() == task.benchmark.to_dict() == _benchmark()
    assert np.array_equal(again.initial_poses, task.initial_poses)
    assert np.array_equal(again.grasp_poses(), [[0.0, 0.0, 0.01], [0.7, 0.0, -0.02]])
    assert task_from_dict(task_dict(), "x.toml").benchmark is None


@pytest.mark.parametrize(
    "changes, field_text, part",
    [
        ({"model": "rubber"}, "benchmark.model", "mass-spring, mujoco"),
        ({"family": ""}, "benchmark.family", "non-empty"),
        ({"seed": -2}, "benchmark.seed", ">= 0"),
        ({"min_slack": 1.0}, "benchmark.min_slack", "< 1"),
        ({"path_length_m": -0.1}, "benchmark.path_length_m", ">= 0"),
        ({"colour": 1}, "benchmark.colour", "unknown field"),
        ({"generating_poses": [[0.0] * 6]}, "benchmark.generating_poses", "at least 2 rows"),
        ({"generating_poses": [[0.0] * 5] * 2}, "benchmark.generating_poses[0]", "6 numbers"),
        (
            {"generating_poses": [[0.0, 0.0, 0.0, 0.7, 0.0, 0.0]] * 2},
            "benchmark.generating_poses[1]",
            "desired shape's end",
        ),
    ],
)
def test_benchmark_table_is_checked(changes, field_text, part):
    _bad(task_dict(benchmark=_benchmark(**changes)), field_text, part)


def test_generating_poses_may_not_move_a_held_coordinate():
    data = task_dict(setup="BIDeform", benchmark=_benchmark())
    data["shape"]["desired"] = straight(10, 0.7)
    data["shape"]["desired"][-1][1] = data["shape"]["desired"][-1][1]  # end 2 may move
    data["benchmark"]["generating_poses"] = [
        [0.0, 0.0, 0.0, 0.7, 0.0, 0.0],
        [0.0, 0.0, 0.1, 0.7, 0.0, 0.0],  # phi1 may turn
    ]
    task_from_dict(data, "x.toml")
    data["benchmark"]["generating_poses"].insert(1, [0.01, 0.0, 0.0, 0.7, 0.0, 0.0])
    _bad(data, "benchmark.generating_poses[1]", "holds fixed")


def test_initial_poses_must_hold_the_initial_shape():
    data = task_dict()
    data["shape"]["initial_poses"] = [[0.0, 0.001, 0.0], [0.7, 0.0, 0.0]]
    _bad(data, "shape.initial_poses[0]", "does not hold")
    data["shape"]["initial_poses"] = [[0.0, 0.0, 0.0], [0.7, 0.0, 0.8]]  # a quarter turn is
    _bad(data, "shape.initial_poses[1][2]", "0.785 rad")  # pi/4 from the chord at most
    data["shape"]["initial_poses"] = [[0.0, 0.0, 0.0]]
    _bad(data, "shape.initial_poses", "2 rows")


def test_cli_bad_task_exits_2_with_one_line(tmp_path, capsys):
    from mjcable.cli import main

    data = task_dict()
    data["cable"]["length"] = -1.0
    path = _write(tmp_path, task_to_toml_dict(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cable.length" in err and str(path) in err


def task_to_toml_dict(data: dict) -> str:
    """Write a dict as TOML without validating it (to test the loader on bad values)."""
    lines = []
    for key, value in data.items():
        if not isinstance(value, dict):
            lines.append(f"{key} = {_toml(value)}")
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{k} = {_toml(v)}" for k, v in value.items()]
    return "\n".join(lines) + "\n"


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return repr(value)


# --- property-based: the loader returns a Task or raises TaskError, never anything else --------

_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 50), st.floats(allow_nan=True), st.text(max_size=5)
)
_value = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=12), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=30,
)


@st.composite
def _mutated(draw):
    data = copy.deepcopy(task_dict(benchmark=_benchmark()) if draw(st.booleans()) else task_dict())
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from([None, "cable", "shape", "benchmark"]))
        target = data if table is None else data.get(table, data)
        if not isinstance(target, dict):
            target = data
        keys = list(target) + ["extra"]
        key = draw(st.sampled_from(keys))
        if draw(st.booleans()) and key in target:
            del target[key]
        else:
            target[key] = draw(_value)
    if draw(st.booleans()):
        rows = data.get("shape", {}).get("initial") if isinstance(data.get("shape"), dict) else None
        if isinstance(rows, list) and rows and isinstance(rows[0], list):
            i = draw(st.integers(0, len(rows) - 1))
            rows[i] = [draw(_leaf), draw(_leaf)]
    return data


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_loader_never_raises_anything_else(data):
    try:
        task = task_from_dict(data, "fuzz.toml")
    except TaskError as exc:
        assert str(exc).startswith("fuzz.toml")
    else:
        assert isinstance(task, Task)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200))
def test_loader_on_random_bytes(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("fuzz") / "f.toml"
    path.write_bytes(blob)
    with pytest.raises(TaskError):
        load_task(path)
