"""The planner's shape model: equilibria, exact Jacobians, branch continuation."""

from __future__ import annotations

import numpy as np
import pytest

from mjcable.cables.shape_model import ElasticaModel, EquilibriumNotFound

N, L = 10, 0.7
LS = L / (N - 1)


def _bent():
    model = ElasticaModel(N, LS)
    poses = np.array([[0.0, 0.0, 0.3], [0.55, 0.1, -0.2]])
    guess = np.linspace(0.6, -0.6, N - 1)
    return model, model.solve(poses, guess)


def test_equilibrium_is_stationary_and_inextensible():
    """Checked from the definitions, not with the model's own residual: the points are the
    chain of the angles theta; theta_0 and theta_{N-2} are the clamp angles; the energy
    gradient dE/du (E = 1/2 sum (theta_j - theta_{j-1})^2, u = theta_1..theta_{N-3}) lies in
    the span of the end-point constraint's gradients (Lagrange), and the Hessian of the
    Lagrangian is positive definite on the feasible directions (a stable minimum)."""
    model, eq = _bent()
    theta = eq.theta
    gaps = np.linalg.norm(np.diff(eq.points, axis=0), axis=1)
    assert np.allclose(gaps, LS, rtol=0, atol=1e-12)
    assert np.allclose(eq.points[0], [0, 0]) and np.allclose(eq.points[-1], [0.55, 0.1], atol=1e-9)
    chained = np.vstack([[0.0, 0.0], np.cumsum(LS * np.c_[np.cos(theta), np.sin(theta)], axis=0)])
    assert np.allclose(eq.points, chained, rtol=0, atol=1e-14)
    assert theta[0] == pytest.approx(0.3, abs=1e-15) and theta[-1] == pytest.approx(-0.2, abs=1e-15)
    # dE/dtheta_i = (theta_i - theta_{i-1}) - (theta_{i+1} - theta_i), the free entries only.
    bend = np.diff(theta)
    grad = np.zeros(N - 1)
    grad[1:] += bend
    grad[:-1] -= bend
    grad = grad[1:-1]
    # The end point c_N = c_1 + l_s sum e(theta_i): d c_N / d theta_i = l_s (-sin, cos).
    free = theta[1:-1]
    a = LS * np.vstack([-np.sin(free), np.cos(free)])  # (2, N-3)
    mu = np.linalg.lstsq(a.T, -grad, rcond=None)[0]
    assert np.abs(grad).max() > 0.1  # a bent cable: the clamps do push on it
    assert np.abs(grad + a.T @ mu).max() < 1e-10  # stationary under the constraint
    assert np.allclose(eq.mu, mu, rtol=1e-8, atol=0)  # the gripper force it reports
    # Hessian of E + mu . h in u: the bending tridiagonal plus the constraint's curvature.
    hess = 2.0 * np.eye(N - 3) - np.eye(N - 3, k=1) - np.eye(N - 3, k=-1)
    hess -= np.diag(LS * (mu[0] * np.cos(free) + mu[1] * np.sin(free)))
    basis = np.linalg.qr(a.T, mode="complete")[0][:, 2:]  # the feasible directions
    assert np.linalg.eigvalsh(basis.T @ hess @ basis).min() > 0.1
    assert eq.stable


def test_jacobian_matches_finite_differences():
    model, eq = _bent()
    jac, dstretch = model.jacobian(eq, with_stretch=True)
    step = 1e-6
    fd = np.zeros_like(jac)
    fd_s = np.zeros(6)
    for k in range(6):
        dp = np.zeros(6)
        dp[k] = step
        plus = model.solve(eq.poses + dp.reshape(2, 3), eq.theta, eq.mu)
        minus = model.solve(eq.poses - dp.reshape(2, 3), eq.theta, eq.mu)
        fd[:, k] = (plus.points - minus.points).ravel() / (2 * step)
        fd_s[k] = (model.stretch(plus) - model.stretch(minus)) / (2 * step)
    assert np.abs(jac - fd).max() / np.abs(jac).max() < 1e-6
    assert np.abs(dstretch - fd_s).max() <= 1e-6 * max(1e-12, np.abs(fd_s).max()) + 1e-12


def test_shape_does_not_depend_on_stiffness_magnitude():
    model, eq = _bent()
    stiff = ElasticaModel(N, LS, weights=np.full(N - 2, 37.0))
    eq2 = stiff.solve(eq.poses, eq.theta)
    assert np.allclose(eq.points, eq2.points, atol=1e-10)


def test_uniform_natural_curvature_does_not_change_a_clamped_shape():
    # sum of joint angles is fixed by the clamps, so a uniform rest angle only adds a constant.
    model, eq = _bent()
    curved = ElasticaModel(N, LS, rest_angles=np.full(N - 2, 0.03))
    eq2 = curved.solve(eq.poses, eq.theta)
    assert np.allclose(eq.points, eq2.points, atol=1e-10)


def test_buckled_clamped_cable_is_symmetric_and_stable():
    model = ElasticaModel(N, LS)
    poses = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0]])
    bump = 0.3 * np.sin(2 * np.pi * np.linspace(0, 1, N - 1))
    eq = model.solve(poses, bump)
    assert eq.stable
    mirrored = eq.points[::-1].copy()
    mirrored[:, 0] = 0.6 - mirrored[:, 0]
    assert np.allclose(eq.points, mirrored, atol=1e-6)  # the stiff end spring: ~0.5 um


def test_a_straight_cable_pushed_together_buckles():
    """From a straight warm start Newton alone would stay on the unstable straight branch; the
    solver must step off the saddle and return the stable buckled shape."""
    model = ElasticaModel(N, LS)
    poses = np.array([[0.0, 0.0, 0.0], [0.69, 0.0, 0.0]])
    buckled = model.solve(poses, np.zeros(N - 1))
    assert buckled.stable and model.softest_mode(buckled) > 0
    assert np.abs(buckled.points[:, 1]).max() > 0.01
    f, _ = model._residual(buckled.theta, buckled.mu, poses)
    assert np.abs(f).max() < 1e-9


def test_continuation_follows_a_branch_and_out_of_reach_shows_as_stretch():
    model, eq = _bent()
    far = eq.poses.copy()
    far[1, :2] = [0.62, 0.2]
    eq2 = model.continue_to(eq, far)
    assert np.allclose(eq2.points[-1], [0.62, 0.2], atol=1e-6)
    assert abs(model.stretch(eq2)) < 1e-6
    pulled = model.continue_to(eq, np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]))
    assert model.stretch(pulled) == pytest.approx(2.0 - L, rel=1e-6)


def test_newton_failure_is_reported():
    model, eq = _bent()
    with pytest.raises(EquilibriumNotFound):
        model.solve(np.full((2, 3), np.nan), eq.theta)


def test_taut_cable_pulled_reports_stretch():
    model = ElasticaModel(N, LS)
    taut = model.solve(np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0]]), np.zeros(N - 1))
    assert abs(model.stretch(taut)) < 1e-12
    pulled = model.solve(np.array([[0.0, 0.0, 0.0], [L + 1e-4, 0.0, 0.0]]), taut.theta)
    assert model.stretch(pulled) == pytest.approx(1e-4, rel=1e-6)


def test_kkt_system_with_weights_and_rest_angles_matches_its_definition(rng):
    # Non-unit weights and rest angles take the general path; F is checked against the energy
    # gradient written out with the difference operator, K against finite differences of F.
    k = rng.uniform(0.5, 2.0, N - 2)
    gamma0 = rng.normal(scale=0.05, size=N - 2)
    model = ElasticaModel(N, LS, weights=k, rest_angles=gamma0)
    theta = rng.normal(scale=0.3, size=N - 1)
    mu = rng.normal(size=2)
    poses = np.array([[0.01, -0.02, theta[0]], [0.5, 0.1, theta[-1]]])
    f, kkt = model._residual(theta, mu, poses)
    d = np.diff(np.eye(N - 1), axis=0)  # (N-2, N-1): (D theta)_j = theta_{j+1} - theta_j
    grad = d.T @ (k * (d @ theta - gamma0))
    expect = grad[1:-1] + LS * (np.cos(theta[1:-1]) * mu[1] - np.sin(theta[1:-1]) * mu[0])
    assert np.allclose(f[: N - 3], expect, rtol=0, atol=1e-14)
    h = LS * np.array([np.cos(theta).sum(), np.sin(theta).sum()]) - (poses[1, :2] - poses[0, :2])
    assert np.allclose(f[N - 3 :], h - model.compliance * mu, rtol=0, atol=1e-14)
    z = np.concatenate([theta[1:-1], mu])
    fd = np.zeros_like(kkt)
    for j in range(z.size):
        dz = np.zeros(z.size)
        dz[j] = 1e-6
        out = []
        for sign in (1.0, -1.0):
            zz = z + sign * dz
            th = theta.copy()
            th[1:-1] = zz[: N - 3]
            out.append(model._residual(th, zz[N - 3 :], poses)[0])
        fd[:, j] = (out[0] - out[1]) / 2e-6
    assert np.abs(fd - kkt).max() < 1e-7


def test_jacobian_is_the_same_with_or_without_the_kept_kkt_matrix():
    model, eq = _bent()
    kept = model.jacobian(eq, with_stretch=True)  # right after solve: the kept KKT matrix
    other = model.solve(eq.poses + np.array([[0, 0, 0], [0.01, 0, 0]]), eq.theta)
    model.jacobian(other)
    rebuilt = model.jacobian(eq, with_stretch=True)  # built again from eq.theta and eq.mu
    fresh = ElasticaModel(N, LS).jacobian(eq, with_stretch=True)
    for a, b in ((kept, rebuilt), (kept, fresh)):
        assert np.allclose(a[0], b[0], rtol=0, atol=1e-13)
        assert np.allclose(a[1], b[1], rtol=0, atol=1e-13)


def test_continuation_with_warm_multipliers_lands_on_the_cold_start_equilibrium():
    model, eq = _bent()
    target = eq.poses + np.array([[0.0, 0.002, 0.01], [-0.003, 0.001, -0.02]])
    warm = model.continue_to(eq, target)
    cold = model.solve(target, eq.theta)  # mu starts at zero
    assert warm.stable and cold.stable
    assert np.abs(warm.theta - cold.theta).max() < 1e-10
    assert np.abs(warm.mu - cold.mu).max() < 1e-6 * max(1.0, np.abs(cold.mu).max())


def test_values_kept_from_the_last_solve_are_the_recomputed_ones_to_the_bit():
    """points, the stability check, jacobian and stretch reuse the sines, cosines and KKT
    matrix of the solve that made the equilibrium; a fresh model recomputes them all."""
    model, eq = _bent()
    fresh = ElasticaModel(N, LS)
    assert np.array_equal(eq.points, fresh.points(eq.theta, eq.poses[0, :2]))
    assert model._stable(eq.theta, eq.mu) and fresh._stable(eq.theta, eq.mu)
    jac, grad = model.jacobian(eq, with_stretch=True)
    jac_f, grad_f = fresh.jacobian(eq, with_stretch=True)
    assert np.array_equal(jac, jac_f) and np.array_equal(grad, grad_f)
    assert model.stretch(eq) == ElasticaModel(N, LS).stretch(eq)
