"""The route planner's model identification (mjcable.planners.route.identify): joint weights and
rest angles fitted to shapes at rest, checked against a scattered elastica's own equilibria and
end to end on a mismatched mass-spring cable against the oracle."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import REPO, task_dict

from mjcable.cables.shape_model import ElasticaModel
from mjcable.core.task import task_from_dict
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, make_planner
from mjcable.planners.route.identify import fit_joint_model, prediction_error

N, L = 10, 0.6
LS = L / (N - 1)
POSES = [
    np.array([[0.0, 0.0, 0.4], [0.5, 0.05, -0.3]]),
    np.array([[0.0, 0.0, 0.6], [0.45, -0.02, 0.2]]),
    np.array([[0.02, 0.01, -0.2], [0.48, 0.08, -0.6]]),
    np.array([[0.0, -0.03, 0.3], [0.42, 0.0, 0.5]]),  # never fitted: out of sample
]


def _scattered(seed: int = 3) -> ElasticaModel:
    rng = np.random.default_rng(seed)
    weights = rng.uniform(0.7, 1.3, N - 2)
    return ElasticaModel(N, LS, weights / weights.mean(), rng.uniform(-0.04, 0.04, N - 2))


def _equilibria(model: ElasticaModel) -> list:
    return [model.solve(g, np.linspace(g[0, 2], g[1, 2], N - 1)) for g in POSES]


def test_three_rest_shapes_identify_the_weights_and_predict_an_unseen_pose():
    """From three equilibria of a cable with scattered joints the fit finds its weights (up to
    the uniform scale no shape shows), and its equilibrium at a fourth pose is the cable's,
    to 0.05 mm (the prior still leans on what three shapes leave nearly open), where the
    nominal model misses it by millimetres."""
    truth = _scattered()
    eqs = _equilibria(truth)
    fitted = fit_joint_model([eq.points for eq in eqs[:3]], POSES[:3], LS)
    assert fitted is not None
    assert np.abs(fitted.k - truth.k / truth.k.mean()).max() < 1e-3
    unseen = eqs[3]
    predicted = fitted.solve_from_points(unseen.poses, unseen.points).points
    nominal = ElasticaModel(N, LS).solve_from_points(unseen.poses, unseen.points).points
    assert np.linalg.norm(predicted - unseen.points, axis=1).max() < 5e-5
    assert np.linalg.norm(nominal - unseen.points, axis=1).mean() > 1e-3


def test_shapes_of_the_nominal_cable_fit_the_nominal_model():
    eqs = _equilibria(ElasticaModel(N, LS))
    fitted = fit_joint_model([eq.points for eq in eqs], POSES, LS)
    assert np.abs(fitted.k - 1.0).max() < 1e-6
    assert np.abs(fitted.gamma0).max() < 1e-6


def test_prediction_error_is_zero_for_the_cable_itself_and_not_for_another():
    truth = _scattered()
    eqs = _equilibria(truth)
    shapes, poses = [eq.points for eq in eqs], [eq.poses for eq in eqs]
    assert prediction_error(truth, shapes, poses) < 1e-9
    worst = max(
        float(
            np.linalg.norm(
                ElasticaModel(N, LS).solve(g, eq.theta).points - eq.points, axis=1
            ).mean()
        )
        for eq, g in zip(eqs, poses, strict=True)
    )
    assert prediction_error(ElasticaModel(N, LS), shapes, poses) == pytest.approx(worst, rel=1e-6)


def test_a_fit_that_needs_a_vanishing_joint_is_refused():
    """A joint 100 times softer than the others is no cable the fit may steer with."""
    weights = np.ones(N - 2)
    weights[3] = 0.01
    soft = ElasticaModel(N, LS, weights)
    eqs = _equilibria(soft)
    assert fit_joint_model([eq.points for eq in eqs], POSES, LS) is None


@pytest.mark.parametrize("value", [-1, 1.5, True])
def test_bad_identify_rounds_name_the_option(value):
    context = PlannerContext.from_task(task_from_dict(task_dict(), "<t>"))
    with pytest.raises(ConfigError, match="identify_rounds"):
        make_planner("route", context, identify_rounds=value)


def test_identification_brings_route_to_the_oracle_on_a_scattered_mass_spring_cable():
    """A benchmark C-to-S on the mass-spring cable with +-30 % stiffness scatter (seed 4), where
    the nominal model's closed loop stops 0.5 mm above the oracle's best on the plant's own
    statics (measured: 2.48 against 1.95 mm): with identification a fit is kept, the run ends by
    the runner's rules (not the stage timeout), within 0.2 mm of the oracle."""
    from mjcable.cables.statics import plant_statics
    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.experiments.oracle import best_error
    from mjcable.runner import RunConfig, run_task

    path = REPO / "benchmarks/reconfig-mass-spring/tasks/bench-bideform-c-to-s-005.toml"
    task = load_task(path).with_mismatch(mismatch_with_seed(4, 0.3))
    oracle = best_error(task, plant_statics(task))["e_mean_mm"]
    config = RunConfig(model="mass-spring", planner="route", planner_options={"identify_rounds": 4})
    summary = run_task(task, config).summary
    assert any(entry["kept"] for entry in summary["route_identified"])
    assert summary["stage_ends"][-1]["end"] != "timeout"
    assert summary["e_mean_mm"] <= oracle + 0.2


def test_a_cable_that_never_rests_ends_the_identification_after_two_holds():
    """A quasi-static cable with scattered joints, measured with 0.02 mm noise: its end chords
    are on the grippers (to the noise), its loop stalls above 0.05 mm, but the shape never
    stands still to 0.01 mm: the first hold lasts its 4 s and fits nothing, the loop goes on,
    the next stall's hold does the same, and no third round is tried though one is left; the
    run still ends by the runner's rules."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.perception import Perception
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bideform-tc3.toml").with_mismatch(mismatch_with_seed(0))
    config = RunConfig(
        model=QUASI_STATIC,
        planner="route",
        planner_options={"identify_rounds": 3},
        perception=Perception(noise_mm=0.02, seed=1),
    )
    summary = run_task(task, config).summary
    assert summary["route_identified"] == 2 * [
        {"shapes": 1, "kept": False, "hold_s": 4.0, "reason": "not at rest"}
    ]
    assert summary["stage_ends"][-1]["end"] != "timeout"


def test_a_cable_whose_end_chords_leave_the_grippers_is_not_identified():
    """The fit assumes the model's clamp; a measured shape whose end chord is 0.05 rad off its
    gripper's phi (as a chain measured between its nodes) turns the identification off."""
    from mjcable.planners.route.identify import CLAMP_TOLERANCE, clamp_mismatch

    context = PlannerContext(n=N, l_s=LS, dof=np.ones((2, 3), bool))
    eq = ElasticaModel(N, LS).solve(POSES[0], np.linspace(0.4, -0.3, N - 1))
    on = make_planner("route", context)
    on.reset(eq.points, eq.poses)
    assert clamp_mismatch(eq.points, eq.poses) < 1e-12
    assert on.diagnostics()["route_identified"] == []
    turned = eq.poses.copy()
    turned[1, 2] += 0.05
    assert clamp_mismatch(eq.points, turned) == pytest.approx(0.05) and 0.05 > CLAMP_TOLERANCE
    off = make_planner("route", context)
    off.reset(eq.points, turned)
    (entry,) = off.diagnostics()["route_identified"]
    assert not entry["kept"] and "0.050 rad off" in entry["reason"]


def test_hidden_points_are_not_fitted():
    """With a point occluded the shapes the planner sees are partly its own model's: the
    identification ends at its first hold, fitting nothing."""
    from conftest import QUASI_STATIC, TASKS

    from mjcable.core.task import load_task
    from mjcable.experiments.batch import mismatch_with_seed
    from mjcable.perception import Perception
    from mjcable.runner import RunConfig, run_task

    task = load_task(TASKS / "bideform-tc3.toml").with_mismatch(mismatch_with_seed(0))
    config = RunConfig(
        model=QUASI_STATIC, planner="route", perception=Perception(occluded=1, seed=1)
    )
    entries = run_task(task, config).summary["route_identified"]
    assert entries and not any(entry["kept"] for entry in entries)
    assert entries[-1]["reason"] == "hidden points"


def test_one_hold_without_rest_leaves_the_next_stall_its_round():
    """A hold through which the cable moves (drifting 0.1 mm/s) fits nothing, and the next
    stall's hold still fits the shapes; only two such holds in a row end the identification
    with rounds left. The holds are driven with measured shapes given here."""
    eqs = _equilibria(_scattered())
    context = PlannerContext(n=N, l_s=LS, dof=np.ones((2, 3), bool))
    planner = make_planner("route", context, identify_rounds=5)
    planner.reset(eqs[0].points, eqs[0].poses)
    frames = round(4.0 / context.dt) + 1  # more than the longest hold

    def hold(eq, drift_m_per_s: float) -> dict:
        shapes = (eq.points + [drift_m_per_s * k * context.dt, 0.0] for k in range(frames))
        manoeuvre = planner._rest_then_identify(next(shapes), eq.poses)
        assert np.array_equal(next(manoeuvre), eq.poses)  # the grippers hold still
        with pytest.raises(StopIteration):
            for shape in shapes:
                manoeuvre.send(shape)
        return planner.diagnostics()["route_identified"][-1]

    assert hold(eqs[1], 1e-4)["reason"] == "not at rest"
    assert planner._rounds_left == 4
    rested = hold(eqs[1], 0.0)
    assert rested["kept"] and rested["shapes"] == 2
    assert hold(eqs[2], 1e-4)["reason"] == "not at rest"
    assert planner._rounds_left == 2  # one without rest alone: the rounds go on
    assert hold(eqs[2], 1e-4)["reason"] == "not at rest"
    assert planner._rounds_left == 0  # two in a row: the identification ends
