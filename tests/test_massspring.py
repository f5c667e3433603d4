"""The mass-spring cable (mjcable.cables.mass_spring) and its plant (mjcable.plants.mass_spring)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjcable.cables.mass_spring import MassSpringCable, SolveFailure, bending_stiffness
from mjcable.core.geometry import poses_from_shape
from mjcable.core.task import Cable, task_from_dict
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import Plant, make_plant
from mjcable.plants.mass_spring import MassSpringPlant
from mjcable.tools.bench_mass_spring import format_table, step_times

N = 10
L = 0.7
LS = L / (N - 1)
CABLE = Cable(
    length=L, points=N, diameter=0.004, youngs_modulus=100e6, damping=25.0, linear_density=0.02
)
K_L = 100e6 * math.pi * 0.004**2 / 4 / LS
K_B = bending_stiffness(CABLE)


def chain(angles: np.ndarray, lengths: np.ndarray | float = LS, start=(0.0, 0.0)) -> np.ndarray:
    """Points of a polyline with these segment directions and lengths."""
    angles = np.asarray(angles, float)
    d = np.asarray(lengths, float)[..., None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return np.vstack([start, np.asarray(start) + np.cumsum(d, axis=0)])


def straight(n: int = N, length: float = L, y: float = 0.0) -> list[list[float]]:
    return [[length * i / (n - 1), y] for i in range(n)]


def make_task(initial=None, desired=None, plant=None, n: int = N, setup="BMDeform"):
    data = {
        "name": "t",
        "setup": setup,
        "cable": {
            "length": L,
            "points": n,
            "diameter": 0.004,
            "youngs_modulus": 100e6,
            "damping": 25.0,
            "linear_density": 0.02,
        },
        "shape": {
            "initial": straight(n) if initial is None else np.asarray(initial).tolist(),
            "desired": straight(n) if desired is None else np.asarray(desired).tolist(),
        },
    }
    if plant:
        data["plant"] = plant
    return task_from_dict(data)


def model(*, kl=K_L, kb=K_B, kd=25.0, clamp="paper", rest=0.0, scatter=0.0, **kw):
    rng = np.random.default_rng(7)
    k = kb * (1.0 + scatter * rng.uniform(-1, 1, N - 2))
    g0 = rest + 0.0 * k if np.isscalar(rest) else rest
    masses = np.full(N, 0.02 * LS)
    masses[[0, -1]] /= 2
    return MassSpringCable(
        N,
        LS,
        stretch_stiffness=kl,
        bending_stiffness=k,
        damping=kd,
        masses=masses,
        rest_angle=g0,
        clamp=clamp,
        **kw,
    )


def random_state(kind: str, seed: int = 0):
    """(c, v, poses): a stretched/compressed, bent configuration with random velocities."""
    rng = np.random.default_rng(seed)
    if kind == "straight":
        ang = np.zeros(N - 1)
    elif kind == "near-straight":
        ang = 1e-7 * rng.standard_normal(N - 1)
    elif kind == "bent":
        ang = np.cumsum(rng.uniform(-0.6, 0.6, N - 1))
    elif kind == "past-90":
        ang = np.cumsum(np.r_[0.0, 2.0, -2.2, 1.9, 0.1, -1.8, 0.3, 2.1, 0.0][: N - 1])
    else:
        raise ValueError(kind)
    lengths = LS * (1.0 + 0.03 * rng.uniform(-1, 1, N - 1))
    c = chain(ang, lengths) + np.array([0.1, -0.05])
    v = 0.2 * rng.standard_normal((N, 2))
    poses = poses_from_shape(c) + np.array([[0, 0, 0.3], [0, 0, -0.25]])
    return c, v, poses


def fd_jacobian(fun, x: np.ndarray, eps: float) -> np.ndarray:
    """Central differences of fun: (N, 2) -> (N, 2), as (2N, 2N) in interleaved DoF order."""
    cols = []
    for k in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp.flat[k] += eps
        xm.flat[k] -= eps
        cols.append(((fun(xp) - fun(xm)) / (2 * eps)).ravel())
    return np.array(cols).T


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


EPS_C = 1e-7 * LS  # position step: central-difference truncation ~ eps^2, round-off ~ 1/eps


# ---------------------------------------------------------------------------------------------
# Forces and Jacobians against finite differences


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
@pytest.mark.parametrize("kind", ["near-straight", "bent", "past-90"])
def test_forces_are_minus_energy_gradient(clamp, kind):
    m = model(clamp=clamp, rest=0.05, scatter=0.3)
    c, _, poses = random_state(kind)
    f = m.forces(c, np.zeros((N, 2)), poses)
    grad = fd_jacobian(lambda x: np.array([m.potential_energy(x, poses)]), c, EPS_C).reshape(N, 2)
    assert rel_err(-grad, f) <= 1e-6
    assert np.allclose(m.energy_gradient(c, poses), -f, rtol=0, atol=1e-12 * np.abs(f).max())


PARTS = {
    "stretch": dict(kb=0.0, kd=0.0),
    "bending": dict(kl=0.0, kd=0.0),
    "damping": dict(kl=0.0, kb=0.0),
    "all": dict(),
}


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
@pytest.mark.parametrize("kind", ["straight", "near-straight", "bent", "past-90"])
@pytest.mark.parametrize("part", list(PARTS))
def test_jacobians_match_finite_differences(part, kind, clamp):
    m = model(clamp=clamp, rest=0.05, scatter=0.3, **PARTS[part])
    c, v, poses = random_state(kind, seed=3)
    dfdc, dfdv = m.jacobians(c, v, poses)
    fd_c = fd_jacobian(lambda x: m.forces(x, v, poses), c, EPS_C)
    assert rel_err(dfdc, fd_c) <= 1e-6
    if part in ("damping", "all"):
        fd_v = fd_jacobian(lambda x: m.forces(c, x, poses), v, 1e-3)
        assert rel_err(dfdv, fd_v) <= 1e-6
    else:
        assert np.abs(dfdv).max() == 0.0
    # the structure is block-pentadiagonal (points i +- 2)
    i, j = np.indices(dfdc.shape)
    assert np.all(dfdc[np.abs(i // 2 - j // 2) > 2] == 0.0)


def test_damping_jacobian_is_not_symmetric_and_stiffness_is():
    m = model()
    c, v, poses = random_state("bent")
    dfdc, dfdv = m.jacobians(c, v, poses)
    assert np.allclose(dfdv, dfdv.T)
    assert np.abs(dfdc - dfdc.T).max() > 1e-6 * np.abs(dfdc).max()  # df_d/dc
    dfdc0, _ = m.jacobians(c, np.zeros_like(v), poses)
    assert np.allclose(dfdc0, dfdc0.T, rtol=0, atol=1e-12 * np.abs(dfdc0).max())


def test_signed_bending_angle_past_90_degrees():
    """The bending energy follows the signed angle, also past 90 degrees (eq. 25 does not)."""
    m = model(kl=0.0, kd=0.0)
    for gamma in (0.3, 1.2, 2.0, -2.5):
        c = chain(np.r_[np.zeros(4), np.full(N - 5, gamma)])
        e = m.potential_energy(c)
        assert math.isclose(e, 0.5 * K_B * gamma**2, rel_tol=1e-12)


def test_bending_law_factor():
    k_cont = bending_stiffness(CABLE, "continuum")
    assert math.isclose(k_cont, CABLE.bending_rigidity / LS)
    assert math.isclose(bending_stiffness(CABLE, "paper"), 3.0 * k_cont)
    with pytest.raises(ValueError):
        bending_stiffness(CABLE, "other")


def test_masses_and_stiffness_from_cable():
    m = MassSpringCable.from_cable(CABLE)
    assert math.isclose(m.masses.sum(), 0.02 * L)
    assert math.isclose(m.masses[0], 0.02 * LS / 2) and math.isclose(m.masses[1], 0.02 * LS)
    assert math.isclose(m.k_l, K_L)
    assert np.allclose(m.joint_stiffness[1:-1], K_B) and m.joint_stiffness[0] == 0.0
    mc = MassSpringCable.from_cable(CABLE, clamp="corrected", rest_angle=0.1)
    assert np.allclose(mc.joint_stiffness[[0, -1]], 2 * K_B)
    assert np.allclose(mc.rest_angles[[0, -1]], 0.05)


# ---------------------------------------------------------------------------------------------
# Time stepping


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_step_solves_the_dirichlet_system(clamp):
    """One banded step equals a dense solve of eq. 17 with the driven DoFs eliminated."""
    m = model(clamp=clamp, rest=0.05, scatter=0.3)
    c, v, poses = random_state("bent", seed=5)
    m.set_external_force(np.full((N, 2), 0.01))
    m.substep_strain = None  # the plain eq. 17 step (this state is violently out of balance)
    new_poses = poses + np.array([[0.002, -0.001, 0.01], [0.001, 0.003, -0.02]])
    # the clamp springs (clamp="corrected") act with the commanded angles at t + h
    A, b = m.system(c, v, new_poses)
    drv = m.driven
    targets = m.driven_targets(new_poses)
    x = np.zeros((N, 2))
    x[drv] = (targets - c[drv]) / m.h - v[drv]
    x = x.ravel()
    dd = np.sort(np.r_[2 * drv, 2 * drv + 1])
    free = np.setdiff1d(np.arange(2 * N), dd)
    x[free] = np.linalg.solve(A[np.ix_(free, free)], b[free] - A[np.ix_(free, dd)] @ x[dd])
    v_new = v + x.reshape(N, 2)
    c_new = c + m.h * v_new
    m.set_state(c, v, poses)
    m.step(new_poses)
    assert rel_err(m.velocities, v_new) < 1e-10
    assert rel_err(m.points, c_new) < 1e-11  # h times the velocities' rounding error
    assert np.array_equal(m.points[drv], targets)
    assert math.isclose(m.time, m.h) and m.steps == 1


def test_system_matrix_is_eq_18():
    m = model()
    c, v, poses = random_state("bent")
    A, _ = m.system(c, v, poses)
    dfdc, dfdv = m.jacobians(c, v, poses)
    M = np.diag(np.repeat(m.masses, 2))
    assert np.allclose(A, M - m.h * dfdv - m.h**2 * dfdc, rtol=0, atol=1e-12 * np.abs(A).max())


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_straight_cable_at_rest_stays_at_rest(clamp):
    m = MassSpringCable.from_cable(CABLE, clamp=clamp)
    c = np.array(straight(), float) + np.array([0.1, 0.2])
    m.set_state(c)
    for _ in range(50):
        m.step()
    assert np.abs(m.points - c).max() < 1e-15
    assert np.abs(m.velocities).max() < 1e-12


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_released_damped_cable_loses_energy_monotonically(clamp):
    """Held at fixed poses (no work done on it), released at rest from a bent shape (0.3 rad
    kinks, not an equilibrium): total energy decreases step by step (up to round-off).

    With much larger imbalances (0.9 rad kinks at h = 0.01 s) the first linearised step can gain
    a few per cent of energy: eq. 14 is one Newton step of backward Euler, not its solution."""
    m = MassSpringCable.from_cable(CABLE, clamp=clamp)
    c = chain(0.3 * np.r_[0, 0, 1, 1, 1, 0.2, 0.2, 0, 0])
    m.set_state(c)
    e = [m.energy()]
    for _ in range(300):
        m.step()
        e.append(m.energy())
    e = np.array(e)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert e[-1] < 0.7 * e[0]


def _rigid_motion(clamp: str, duration: float) -> float:
    m = MassSpringCable.from_cable(CABLE, clamp=clamp)
    c0 = chain(0.3 * np.sin(np.linspace(0, np.pi, N - 1)))
    p0 = poses_from_shape(c0)
    ceq = m.equilibrium(c0, p0)
    m.set_state(ceq, None, p0)
    angle, centre, shift = 0.3, np.array([0.35, 0.1]), np.array([0.05, -0.03])

    def rigid(x, a, s):
        r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return (x - centre) @ r.T + centre + s

    n = round(duration / m.h)
    for k in range(1, n + 1):
        p = p0.copy()
        p[:, :2] = rigid(p0[:, :2], angle * k / n, shift * k / n)
        p[:, 2] += angle * k / n
        m.step(p)
    return float(np.abs(m.points - rigid(ceq, angle, shift)).max())


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_rigid_motion_of_clamped_cable_is_rigid_in_the_slow_limit(clamp):
    fast, slow = _rigid_motion(clamp, 1.0), _rigid_motion(clamp, 6.0)
    assert slow < 0.5 * fast
    assert slow < (1e-5 if clamp == "paper" else 1e-3)


def test_external_force_tip_load_bends_down():
    m = MassSpringCable.from_cable(CABLE, clamp="corrected")
    f = np.zeros((N, 2))
    f[-2, 1] = -1e-3
    m.set_external_force(f)
    m.set_state(np.array(straight(), float))
    for _ in range(20):
        m.step()
    assert m.points[-2, 1] < -1e-5
    assert np.array_equal(m.external_force, f)


# ---------------------------------------------------------------------------------------------
# Solvers


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_banded_and_cg_give_the_same_step(clamp):
    c = chain(0.2 * np.arange(N - 1) / N)  # stretched nowhere, gently bent
    rng = np.random.default_rng(2)
    v = 0.01 * rng.standard_normal((N, 2))
    p = poses_from_shape(c) + 1e-3
    out = {}
    for solver in ("banded", "cg"):
        m = MassSpringCable.from_cable(CABLE, clamp=clamp, solver=solver, cg_tol=1e-12)
        m.set_state(c, v)
        for _ in range(3):
            m.step(p)
        out[solver] = m.points
        if solver == "cg":
            assert m.cg_solves == 3 and m.cg_iterations > 0
    assert np.abs(out["cg"] - out["banded"]).max() < 1e-11


def test_cg_failures_are_reported():
    c = chain(0.2 * np.arange(N - 1) / N)
    m = MassSpringCable.from_cable(CABLE, solver="cg", cg_tol=1e-12, cg_max_iter=3)
    m.set_state(c, 0.01 * np.ones((N, 2)))
    with pytest.raises(SolveFailure, match="did not converge in 3 iterations") as info:
        m.step(poses_from_shape(c) + 1e-3)
    assert info.value.iterations == 3 and info.value.residual > 1e-12
    # compressed springs: A is indefinite and CG breaks down
    m = model(solver="cg")
    rng = np.random.default_rng(1)
    cc = chain(0.2 * np.ones(N - 1)) + 1e-3 * rng.standard_normal((N, 2))
    m.set_state(cc, 0.01 * rng.standard_normal((N, 2)))
    with pytest.raises(SolveFailure, match="broke down"):
        m.step()


def test_cg_failure_in_the_plant_is_a_plant_failure():
    plant = MassSpringPlant(make_task(), solver="cg")
    plant.model.cg_max_iter = 1
    plant.model.cg_tol = 1e-14
    target = plant.poses()
    target[1, 1] += 0.01
    with pytest.raises(PlantFailure, match="solver failed: conjugate gradient"):
        plant.move(target, 0.05)


# ---------------------------------------------------------------------------------------------
# Statics


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_equilibrium_of_aligned_clamps_is_straight(clamp):
    m = MassSpringCable.from_cable(CABLE, clamp=clamp)
    line = np.array(straight(), float)
    bump = line + np.c_[np.zeros(N), 0.03 * np.sin(np.linspace(0, np.pi, N))]
    c, info = m.equilibrium(bump, poses_from_shape(line), return_info=True)
    assert np.abs(c - line).max() < 1e-9
    assert info["gradient_norm"] < 1e-9
    free = slice(2, N - 2) if clamp == "paper" else slice(1, N - 1)
    assert np.abs(m.energy_gradient(c)[free]).max() < 1e-9


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_equilibrium_buckled_and_loaded(clamp):
    m = MassSpringCable.from_cable(CABLE, clamp=clamp, rest_angle=0.02)
    c0 = chain(0.4 * np.sin(np.linspace(0, np.pi, N - 1)))
    poses = poses_from_shape(c0)
    poses[1, :2] -= [0.02, 0.01]
    poses[1, 2] -= 0.2
    f = np.zeros((N, 2))
    f[N // 2] = [0.0, -0.002]
    c, info = m.equilibrium(c0, poses, f, substeps=4, return_info=True)
    free = slice(2, N - 2) if clamp == "paper" else slice(1, N - 1)
    g = m.energy_gradient(c, poses, f)
    assert np.abs(g[free]).max() < 1e-9
    assert np.allclose(c[m.driven], m.driven_targets(poses), rtol=0, atol=1e-15)
    # a minimum: the energy rises in every direction of the free points
    e = m.potential_energy(c, poses, f)
    rng = np.random.default_rng(0)
    for _ in range(5):
        d = np.zeros((N, 2))
        d[free] = rng.standard_normal(d[free].shape)
        assert m.potential_energy(c + 1e-5 * d, poses, f) > e


def _cantilever_error(clamp: str, n: int) -> float:
    cable = Cable(
        length=L, points=n, diameter=0.002, youngs_modulus=100e6, damping=25.0, linear_density=0.02
    )
    m = MassSpringCable.from_cable(cable, clamp=clamp, held=(True, False))
    ei = cable.bending_rigidity
    load = 1e-3 * ei / L**2  # small: linear beam theory holds to ~1e-7
    c = np.c_[np.linspace(0.0, L, n), np.zeros(n)]
    f = np.zeros((n, 2))
    f[-1, 1] = -load
    tip = -m.equilibrium(c, poses_from_shape(c), f)[-1, 1]
    return tip / (load * L**3 / (3 * ei)) - 1.0


def test_cantilever_tip_deflection_converges_first_and_second_order():
    """Tip-loaded cantilever (end 2 free): the paper clamp (c2 driven, so the clamp sits
    effectively l_s/2 too far out) converges at first order, the corrected one at second."""
    for clamp, order, tol in (("paper", 2.0, 0.05), ("corrected", 4.0, 0.01)):
        errors = [_cantilever_error(clamp, n) for n in (11, 21, 41)]
        ratios = np.array(errors[:-1]) / np.array(errors[1:])
        assert np.allclose(ratios, order, rtol=tol), (clamp, errors)
    assert abs(_cantilever_error("corrected", 21)) < 2e-3


def test_free_end_is_not_driven():
    m = MassSpringCable.from_cable(CABLE, clamp="corrected", held=(True, False))
    assert list(m.driven) == [0] and m.joint_stiffness[-1] == 0.0
    c = np.array(straight(), float)
    m.set_state(c, np.c_[np.zeros(N), np.linspace(0, 0.1, N)])  # the free end swings
    m.step()
    assert m.points[-1, 1] > 0 and np.array_equal(m.points[0], c[0])


def test_equilibrium_is_a_rest_state_of_the_dynamics():
    m = MassSpringCable.from_cable(CABLE, clamp="corrected", joint_factors=np.linspace(0.5, 2, 8))
    c0 = chain(0.3 * np.sin(np.linspace(0, np.pi, N - 1)))
    p = poses_from_shape(c0)
    c = m.equilibrium(c0, p)
    m.set_state(c, None, p)
    for _ in range(30):
        m.step()
    assert np.abs(m.points - c).max() < 1e-12


# ---------------------------------------------------------------------------------------------
# The plant


def test_plant_protocol_and_basics():
    task = make_task()
    plant = make_plant("mass-spring", task)
    assert isinstance(plant, Plant) and isinstance(plant, MassSpringPlant)
    assert np.array_equal(plant.measure(), task.initial)
    assert np.allclose(plant.poses(), poses_from_shape(task.initial))
    assert plant.time == 0.0
    m = plant.measure()
    m[0] = 99.0
    assert plant.measure()[0, 0] != 99.0
    target = plant.poses()
    target[1, :] += [-0.01, 0.02, 0.1]
    plant.move(target, 0.1)
    assert math.isclose(plant.time, 0.1)
    assert np.array_equal(plant.poses(), target)
    pts = plant.measure()
    assert np.allclose(pts[-1], target[1, :2], atol=1e-15)
    assert np.allclose(pts[-2], target[1, :2] - LS * np.array([np.cos(0.1), np.sin(0.1)]))
    plant.move(target, 0.0)  # at least one step
    plant.move(target, 0.026)  # rounds to 3 steps
    d = plant.diagnostics()
    assert d["steps"] == 14 and math.isclose(d["time"], 0.14)
    assert d["solver"] == "banded" and d["clamp"] == "paper" and d["failure"] is None
    assert 0 < d["max_strain"] < 0.01
    assert all(isinstance(v, (int, float, str, type(None))) for v in d.values())


def test_plant_is_deterministic_and_applies_mismatch():
    mismatch = {"bending_scale": 1.5, "natural_curvature": 0.05, "stiffness_scatter": 0.2}
    task = make_task(plant={**mismatch, "seed": 3})
    a, b = MassSpringPlant(task), MassSpringPlant(task)
    factors = task.mismatch.joint_factors(N - 2)
    assert np.allclose(a.model.joint_stiffness[1:-1], K_B * factors)
    assert np.allclose(a.model.rest_angles[1:-1], 0.05)
    target = a.poses() + np.array([[0, 0, 0], [-0.02, 0.01, 0.2]])
    for p in (a, b):
        p.move(target, 0.5)
    assert np.array_equal(a.measure(), b.measure())
    # A uniform rest angle adds -k gamma0 sum(gamma_i) to the energy, and the joint angles of a
    # cable held at both ends sum to phi2 - phi1 (with either clamp): it changes nothing, as for
    # a continuum rod in the plane. With scattered stiffness it does.
    for clamp in ("paper", "corrected"):
        plants = [
            MassSpringPlant(make_task(plant=mm), clamp=clamp)
            for mm in (
                None,
                {"natural_curvature": 0.05},
                {"stiffness_scatter": 0.5},
                {"natural_curvature": 0.05, "stiffness_scatter": 0.5},
            )
        ]
        for p in plants:
            p.move(target, 1.0)
        nominal, curved, scattered, both = (p.measure() for p in plants)
        assert np.abs(nominal - curved).max() < 1e-12
        assert np.abs(scattered - both).max() > 1e-4


def test_plant_moves_the_short_way_round():
    c = chain(np.full(N - 1, np.pi * 0.999))  # pointing left, phi near pi
    c += np.array([0.72, 0.0]) - c[0]
    plant = MassSpringPlant(make_task(initial=c, desired=c))
    target = plant.poses()
    target[:, 2] -= 2 * np.pi  # the same directions, written differently
    plant.move(target, 0.05)
    assert np.abs(plant.measure() - c).max() < 1e-6
    assert np.array_equal(plant.poses(), target)


def test_plant_overstretch_is_a_clear_failure():
    plant = MassSpringPlant(make_task())
    target = plant.poses()
    target[1, 0] += 0.2 * L  # pull the ends apart by 20 %
    with pytest.raises(PlantFailure, match=r"overstretched: strain \+0\.\d+ at segment \d") as e:
        plant.move(target, 0.05)
    assert "limit 0.05" in e.value.reason
    d = plant.diagnostics()
    assert d["failure"] == e.value.reason and d["max_strain"] > 0.05
    with pytest.raises(PlantFailure, match="overstretched"):
        plant.move(plant.poses(), 0.01)


def test_plant_reports_divergence():
    plant = MassSpringPlant(make_task())
    c = plant.measure()
    c[4, 1] = np.nan
    plant.model.set_state(c, None, plant.poses())
    with pytest.raises(PlantFailure, match=r"diverged: non-finite cable state at t = 0.010 s"):
        plant.move(plant.poses(), 0.01)


def test_plant_rejects_non_finite_targets_and_bad_options():
    plant = MassSpringPlant(make_task())
    target = plant.poses()
    target[0, 0] = np.nan
    with pytest.raises(PlantFailure, match="diverged: non-finite target"):
        plant.move(target, 0.01)
    for bad in (dict(solver="lu"), dict(clamp="x"), dict(bending_law="y"), dict(h=0.0)):
        with pytest.raises(ConfigError):
            MassSpringPlant(make_task(), **bad)


@pytest.mark.parametrize("options", [dict(clamp="corrected"), dict(bending_law="paper")])
def test_plant_options(options):
    plant = MassSpringPlant(make_task(), **options)
    target = plant.poses() + np.array([[0, 0, 0], [-0.03, 0.02, 0.3]])
    plant.move(target, 1.0)
    pts = plant.measure()
    assert np.isfinite(pts).all() and plant.diagnostics()["max_strain"] < 0.01


# ---------------------------------------------------------------------------------------------


def test_benchmark_records():
    records = step_times(ns=(6, 12), steps=5, repeats=1)
    assert [(r["n"], r["solver"]) for r in records] == [
        (6, "banded"),
        (6, "cg"),
        (12, "banded"),
        (12, "cg"),
    ]
    for r in records:
        assert r["step_ms"] > 0 and r["move_ms"] > 0
    assert "cg_iterations_mean" in records[1]
    assert "banded" in format_table(records)


def test_cg_at_rest_and_after_motion_stops():
    m = MassSpringCable.from_cable(CABLE, solver="cg")
    c = np.array(straight(), float)
    m.set_state(c)
    for _ in range(3):
        m.step()
    assert np.abs(m.points - c).max() < 1e-15
    p = m.poses
    p[1, 1] += 0.002
    m.step(p)
    for _ in range(20):
        m.step()  # held still again: converges from the warm start
    assert m.cg_solves == 24


@pytest.mark.parametrize("clamp", ["paper", "corrected"])
def test_step_assembly_makes_the_dirichlet_rows_and_keeps_every_other_entry(clamp):
    """The step's band matrix (Dirichlet rows made in the assembly) is the full one with the
    driven DoFs' rows set to identity rows afterwards, to the bit."""
    m = model(clamp=clamp, scatter=0.3, rest=0.05)
    rng = np.random.default_rng(3)
    c = m.points + rng.normal(0.0, 0.002, (N, 2))
    m.set_state(c, rng.normal(0.0, 0.05, (N, 2)), m.poses)
    h = m.h
    full = m._kernel(1.0, h, h * h, h, True).copy()
    full[m._drow_idx] = 0.0
    full[m._ddiag_idx] = 1.0
    step = m._kernel(1.0, h, h * h, h, True, dirichlet=True)
    assert np.array_equal(full, step)
