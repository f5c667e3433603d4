"""The `route` planner: it plans through the cable's equilibria and reaches what `equilibrium`
cannot (an arch turned into a U), its plans pass the generator's checks, its profiles are
equilibria, and it replans when the cable leaves the planned branch.

Every task here is built by continuation on the shape model along a pose path that never snaps
(the way the benchmark's tasks are made), checked by code independent of the planner."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import task_dict
from qs_plant import QuasiStaticPlant

from mjcable.cables.shape_model import ElasticaModel
from mjcable.core import workspace
from mjcable.core.geometry import poses_from_shape, segment_angles
from mjcable.core.task import task_from_dict
from mjcable.errors import ConfigError
from mjcable.planners import PlannerContext, make_planner
from mjcable.runner import RunConfig, run_task

N = 10


# ---------------------------------------------------------------------------------------------
# Independent checks and task building


def _crosses(points: np.ndarray) -> bool:
    """Two non-adjacent segments intersect (plain loops, not the planner's code)."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(len(points) - 1):
        for j in range(i + 2, len(points) - 1):
            a, b, c, d = points[i], points[i + 1], points[j], points[j + 1]
            if orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0:
                return True
    return False


def _walk(model, eq, legs, *, slack=0.995, stretch=1e-5, gap=0.12, step_m=0.002, step_rad=0.005):
    """Continue `eq` along straight pose legs in fine steps, asserting the generator's checks
    at every step: no jump (a step moving a point more than 3x the previous step plus 2 mm),
    stable, end distance <= slack * L and not pulled taut (model stretch <= stretch * L),
    grippers >= `gap` apart and turned by no more than workspace.MAX_ABS_PHI, inside the
    workspace, no self-crossing. Returns the equilibria at the end of each leg."""
    length = model.l_s * (model.n - 1)
    ends = []
    for leg in legs:
        leg = np.asarray(leg, float)
        start = eq.poses.copy()
        change = leg - start
        count = int(
            max(np.abs(change[:, :2]).max() / step_m, np.abs(change[:, 2]).max() / step_rad, 1)
        )
        last = 0.005
        for k in range(1, count + 1):
            new = model.solve(start + change * (k / count), eq.theta, eq.mu)
            move = float(np.abs(new.points - eq.points).max())
            assert move <= 3 * last + 0.002, f"jump of {move * 1e3:.1f} mm at {new.poses}"
            last = move
            chord = float(np.linalg.norm(new.poses[1, :2] - new.poses[0, :2]))
            assert model.softest_mode(new) > 0, f"unstable at {new.poses}"
            assert gap <= chord <= slack * length + 1e-12, f"end distance {chord}"
            wrapped = np.remainder(new.poses[:, 2] + np.pi, 2 * np.pi) - np.pi
            assert np.all(np.abs(wrapped) <= workspace.MAX_ABS_PHI + 1e-12)
            assert model.stretch(new) <= stretch * length, f"pulled taut at {new.poses}"
            assert workspace.first_point_outside(new.points) is None
            assert not _crosses(new.points)
            eq = new
        ends.append(eq)
    return ends


def _task(name, setup, length, start, legs):
    """A task whose desired shape is reached from the start poses' equilibrium along `legs`."""
    model = ElasticaModel(N, length / (N - 1))
    start = np.asarray(start, float)
    eq = model.solve(start, np.linspace(start[0, 2], start[1, 2], N - 1))
    final = _walk(model, eq, legs)[-1]
    data = task_dict(name=name, setup=setup)
    data["cable"]["length"] = length
    data["shape"] = {"initial": eq.points.tolist(), "desired": final.points.tolist()}
    return task_from_dict(data, f"<{name}>")


def arch_to_u(setup="BMDeform"):
    """An arch (phi1 = +0.6, phi2 = -0.6, bulging up) made a U (-0.6, +0.6, bulging down):
    end 1 turned first, then end 2, the ends 0.95 L apart."""
    length, x2, a = 0.6, 0.1 + 0.95 * 0.6, 0.6
    return _task(
        f"arch-to-u-{setup}",
        setup,
        length,
        [[0.1, 0.0, a], [x2, 0.0, -a]],
        [[[0.1, 0.0, -a], [x2, 0.0, -a]], [[0.1, 0.0, -a], [x2, 0.0, a]]],
    )


def arch_to_u_pulled(setup="BIDeform"):
    """The same inversion from 0.8 L apart: pulled to 0.95 L, the ends turned one after the
    other, then let back to 0.8 L (no straight line in pose space gets there)."""
    length, a, c0, c1 = 0.7, 0.6, 0.8 * 0.7, 0.95 * 0.7
    return _task(
        f"arch-to-u-pulled-{setup}",
        setup,
        length,
        [[0.0, 0.0, a], [c0, 0.0, -a]],
        [
            [[0.0, 0.0, a], [c1, 0.0, -a]],
            [[0.0, 0.0, -a], [c1, 0.0, -a]],
            [[0.0, 0.0, -a], [c1, 0.0, a]],
            [[0.0, 0.0, -a], [c0, 0.03, a]],
        ],
    )


def rotation_60():
    """A gently bent cable (BMDeform, 0.5 m) turned by 60 degrees as a whole, and bent more."""
    g0 = np.array([[0.15, -0.2, 0.3], [0.6, -0.2, -0.3]])
    ang, centre = np.pi / 3, np.array([0.375, -0.05])
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    g1 = g0.copy()
    g1[:, :2] = (g0[:, :2] - centre) @ rot.T + centre
    g1[:, 2] += ang + np.array([0.3, -0.2])
    return _task("rotation-60", "BMDeform", 0.5, g0, [g1])


def _plan(task, **options):
    """The route planner reset on the task's initial shape, with its profiles."""
    context = PlannerContext.from_task(task)
    planner = make_planner("route", context, **options)
    planner.reset(task.initial, poses_from_shape(task.initial))
    profiles = planner.profiles(task.initial, task.desired, task.cable.segment_length, None)
    return planner, profiles


def _check_run(summary):
    assert summary["success"], summary["reason"]
    assert summary["e_mean_mm"] <= 0.5 and summary["e_max_euclid_mm"] <= 2.0, summary
    assert summary["route_method"] != "fallback", summary["route_failures"]


# ---------------------------------------------------------------------------------------------
# Runs on the mass-spring cable


def test_route_inverts_an_arch_that_equilibrium_cannot():
    task = arch_to_u("BMDeform")
    route = run_task(task, RunConfig(model="mass-spring", planner="route")).summary
    _check_run(route)
    # The test case is hard: Algorithm 1's straight-ish middle profile stalls `equilibrium`.
    other = run_task(task, RunConfig(model="mass-spring", planner="equilibrium")).summary
    assert not other["success"] and other["e_mean_mm"] > 5.0


def test_route_finds_waypoints_for_a_pulled_inversion_and_keeps_the_fixed_coordinates():
    task = arch_to_u_pulled("BIDeform")
    result = run_task(task, RunConfig(model="mass-spring", planner="route"))
    _check_run(result.summary)
    assert result.summary["route_method"] != "direct"  # the straight pose line snaps
    poses = result.log.arrays()["poses"]
    start = poses_from_shape(task.initial).ravel()
    assert np.all(poses[:, :2] == start[:2])  # BIDeform: end 1's position never moves


def test_route_turns_the_whole_cable():
    _check_run(run_task(rotation_60(), RunConfig(model="mass-spring", planner="route")).summary)


# ---------------------------------------------------------------------------------------------
# The plan itself


@pytest.mark.parametrize("make", [arch_to_u, arch_to_u_pulled])
def test_planned_path_passes_the_checks_and_profiles_are_equilibria(make):
    task = make()
    planner, profiles = _plan(task)
    planned = planner.planned()
    assert [p for p, _ in planned] == profiles and profiles[-1] is not None
    assert np.array_equal(profiles[-1], task.desired)
    model = ElasticaModel(N, task.cable.segment_length)
    g0 = poses_from_shape(task.initial)
    start = model.solve(g0, segment_angles(task.initial))
    # These cables turn by less than pi: the planned poses' angles are on the model's sheet.
    # The planner's own limits (0.99 L, 5e-6 L, the arms' gap): replaying checks them too.
    legs = [poses for _, poses in planned]
    limits = {"slack": 0.99 + 1e-9, "stretch": 5e-6 + 1e-12, "gap": workspace.MIN_GRIPPER_GAP}
    ends = _walk(model, start, legs, **limits)
    lam = 0.5 * task.cable.segment_length
    previous = task.initial
    for (profile, poses), eq in zip(planned, ends, strict=True):
        # Each profile is the equilibrium the cable reaches along the path at its poses ...
        assert np.abs(eq.points - profile).max() < 1e-6
        # ... and an equilibrium of the model, re-solved from its own shape.
        again = model.solve(poses, segment_angles(profile))
        assert np.abs(again.points - profile).max() < 1e-6
        assert np.abs(profile - previous).max() < 2.5 * lam  # spaced by about lambda
        previous = profile


def test_plans_are_deterministic():
    a = _plan(arch_to_u_pulled())[1]
    b = _plan(arch_to_u_pulled())[1]
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_an_edge_around_a_fold_that_a_finer_cable_crosses_is_refused():
    # End 1 turned by 1 rad while end 2 moves out, near a cusp of the fold set: the N-point model
    # passes around the fold (softest mode above 0.1), the same cable in twice the segments
    # (closer to a continuous one) crosses it and snaps.
    length, poses0 = 0.7, np.array([[0.048, 0.058, -0.38], [0.649, 0.124, 0.598]])
    target = np.array([[0.048, 0.058, 0.611], [0.695, 0.129, 0.598]])
    coarse = ElasticaModel(N, length / (N - 1))
    fine = ElasticaModel(2 * N - 1, length / (2 * N - 2))
    start = coarse.solve(poses0, np.linspace(-0.38, 0.598, N - 1))
    fine_start = fine.solve(poses0, np.linspace(-0.38, 0.598, 2 * N - 2))

    def largest_jump(model, eq):
        jumps = []
        for k in range(1, 101):
            new = model.continue_to(eq, poses0 + (target - poses0) * (k / 100))
            jumps.append(float(np.abs(new.points - eq.points).max()))
            eq = new
        return max(jumps)

    assert largest_jump(coarse, start) < 0.01 and largest_jump(fine, fine_start) > 0.03
    dof = np.array([[False, False, True], [True, True, True]])
    checks = make_planner("route", PlannerContext(n=N, l_s=length / (N - 1), dof=dof)).checks
    tracked = checks.attach(start)
    assert np.abs(tracked.fine.points - fine_start.points).max() < 1e-6
    _, why = checks.edge(tracked, target, checks.limits(tracked, tracked))
    assert why is not None and "finer model" in why
    checks.use_fine = False  # the model alone accepts the edge
    assert checks.edge(tracked, target, checks.limits(tracked, tracked))[1] is None


def test_a_search_that_fails_falls_back_on_algorithm_1_with_a_reason():
    # Ends kept within their start distance (no pulling apart) and no sampling: nothing
    # reaches the pulled inversion's goal.
    planner, profiles = _plan(arch_to_u_pulled(), max_chord=0.5, max_iterations=0)
    diag = planner.diagnostics()
    assert diag["route_method"] == "fallback" and diag["route_failures"]
    assert planner.planned() == []
    assert len(profiles) > 1


# ---------------------------------------------------------------------------------------------
# Replanning


class KickedPlant(QuasiStaticPlant):
    """A quasi-static cable knocked onto its mirror image (about the chord) at t = 3 s, over
    0.2 s (a push, not an equilibrium in between)."""

    blend = 0  # > 0 while the knock is under way

    def move(self, target, duration):
        super().move(target, duration)
        if self.time >= 3.0 and not hasattr(self, "before"):
            self.before = self.eq.points.copy()
            d = self.g[1, :2] - self.g[0, :2]
            chord = float(np.arctan2(d[1], d[0]))
            self.eq = self.model.solve(self.g, 2 * chord - self.eq.theta)
            self.blend = 1
        elif self.blend:
            self.blend = self.blend + 1 if self.blend < 20 else 0

    def measure(self):
        if self.blend:
            w = self.blend / 20
            return (1 - w) * self.before + w * self.eq.points
        return self.eq.points.copy()


def test_route_replans_when_the_cable_leaves_the_planned_branch():
    """Buckled down between clamps 0.8 L apart, the cable is to be moved up and its ends
    turned; knocked onto the upper branch on the way, it must be turned back through an
    inversion that the first plan knew nothing of."""
    task = _task(
        "kicked",
        "BMDeform",
        0.6,
        [[0.1, 0.0, 0.0], [0.58, 0.0, 0.0]],
        [[[0.1, 0.08, 0.15], [0.58, 0.08, -0.15]]],
    )
    assert task.initial[:, 1].min() < -0.1  # it starts buckled down
    summary = run_task(task, RunConfig(model=f"{__name__}:KickedPlant", planner="route")).summary
    assert summary["route_replans"] >= 1
    assert summary["success"], summary["reason"]
    assert summary["e_mean_mm"] <= 0.5


# ---------------------------------------------------------------------------------------------
# Options


@pytest.mark.parametrize(
    "option, value",
    [
        ("min_mode", -0.1),
        ("max_chord", 1.5),
        ("max_stretch", float("nan")),
        ("min_gap", "wide"),
        ("substep", 0.0),
        ("snap", -1.0),
        ("branch_mm", 0.0),
        ("max_iterations", -1),
        ("seed", 1.5),
        ("max_replans", True),
        ("approach_s", 0.0),
        ("final_options", "fast"),
    ],
)
def test_bad_options_name_the_option(option, value):
    context = PlannerContext.from_task(task_from_dict(task_dict(), "<t>"))
    with pytest.raises(ConfigError, match=option):
        make_planner("route", context, **{option: value})
