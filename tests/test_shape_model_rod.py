"""The shape model's "rod" clamp (end tangents along phi): closed forms, convergence to the
continuous elastica, Jacobian, models finer than the measured points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from mjcable.cables.shape_model import ElasticaModel, Equilibrium

N, L = 10, 0.7
LS = L / (N - 1)


def _arc_poses(alpha: float, n: int) -> tuple[np.ndarray, float, float]:
    """Poses whose discrete rod equilibrium is a polygon inscribed in a circle: end tangents
    +-alpha, every segment turning by 2 alpha / (n - 1) (the end joints turn half as much, over
    half a cell). Returns the poses, the circle's radius and the turning per segment."""
    turn = 2.0 * alpha / (n - 1)
    radius = (L / (n - 1)) / (2.0 * math.sin(0.5 * turn))
    chord = 2.0 * radius * math.sin(alpha)
    return np.array([[0.0, 0.0, alpha], [chord, 0.0, -alpha]]), radius, turn


def test_a_pure_moment_bends_the_rod_into_a_circle():
    """Equal and opposite end tangents at the arc's own chord: a constant bending moment and no
    end force, so every joint turns alike and the points lie on one circle (its centre below
    the chord's middle), with the first segment alpha - turn / 2 off the x axis. The paper's
    clamp at the same poses holds its end segments along +-alpha instead."""
    alpha = 0.6
    poses, radius, turn = _arc_poses(alpha, N)
    rod = ElasticaModel(N, LS, ends="rod")
    eq = rod.solve(poses, rod.angles(np.c_[np.linspace(0, poses[1, 0], N), np.zeros(N)]))
    centre = np.array([0.5 * poses[1, 0], -radius * math.cos(alpha)])
    assert np.abs(np.linalg.norm(eq.points - centre, axis=1) - radius).max() < 1e-9
    segments = eq.theta[1:-1]
    assert segments[0] == pytest.approx(alpha - 0.5 * turn, abs=1e-9)
    assert np.allclose(np.diff(segments), -turn, atol=1e-9)
    assert np.abs(eq.mu).max() < 1e-6  # no end force, a pure moment
    assert eq.theta[0] == alpha and eq.theta[-1] == -alpha and eq.stable
    paper = ElasticaModel(N, LS).solve(poses, np.linspace(alpha, -alpha, N - 1))
    assert paper.theta[0] == alpha
    assert np.abs(np.linalg.norm(paper.points - centre, axis=1) - radius).max() > 1e-3


def _continuum(poses: np.ndarray, warm: Equilibrium, s: np.ndarray) -> np.ndarray:
    """The clamped continuous elastica through `poses` (scipy's collocation on x' = cos t,
    y' = sin t, t' = k, k' = f_x sin t - f_y cos t with the end force unknown; positions and
    tangents at both ends), from the warm start `warm` (a fine model's equilibrium: it picks
    the branch, the equations fix the answer), at arc lengths `s`."""
    fine_s = np.linspace(0.0, L, warm.points.shape[0])
    angles = np.interp(fine_s, 0.5 * (fine_s[:-1] + fine_s[1:]), warm.theta[1:-1])
    angles[0], angles[-1] = poses[0, 2], poses[1, 2]
    start = np.vstack([warm.points.T, angles, np.gradient(angles, fine_s)])

    def rhs(_, z, force):
        return np.vstack(
            [
                np.cos(z[2]),
                np.sin(z[2]),
                z[3],
                force[0] * np.sin(z[2]) - force[1] * np.cos(z[2]),
            ]
        )

    def ends(a, b, _):
        return np.array([a[0], a[1], a[2], b[0], b[1], b[2]]) - poses.ravel()

    sol = solve_bvp(rhs, ends, fine_s, start, p=np.zeros(2), tol=1e-10, max_nodes=100000)
    assert sol.success, sol.message
    return sol.sol(s)[:2].T


@pytest.mark.parametrize(
    "poses",
    [
        [[0.0, 0.0, 0.5], [0.55, 0.05, -0.4]],
        [[0.0, 0.0, -0.3], [0.45, 0.12, 0.9]],  # an S
    ],
)
def test_the_rod_clamp_converges_to_the_continuum_at_second_order(poses):
    """Against the continuous elastica with the same clamps: halving the spacing divides the rod
    clamp's largest point error by about 4, the paper clamp's by about 2; at N = 10 the rod
    clamp is several times closer."""
    poses = np.array(poses)
    fine = ElasticaModel(145, L / 144, ends="rod")
    guess = np.c_[np.linspace(0, poses[1, 0], 145), 0.1 * np.sin(np.linspace(0, np.pi, 145))]
    if poses[0, 2] < 0:
        guess[:, 1] = np.linspace(0, poses[1, 1], 145) + 0.06 * np.sin(
            np.linspace(0, 2 * np.pi, 145)
        )
    warm = fine.solve_from_points(poses, guess)
    errors = {}
    for ends in ("rod", "paper"):
        errors[ends] = []
        for n in (10, 19, 37):
            eq = ElasticaModel(n, L / (n - 1), ends=ends).solve_from_points(
                poses, warm.points[:: 144 // (n - 1)]
            )
            reference = _continuum(poses, warm, np.linspace(0.0, L, n))
            errors[ends].append(float(np.linalg.norm(eq.points - reference, axis=1).max()))
    rod, paper = errors["rod"], errors["paper"]
    for coarse, fine_error in zip(rod, rod[1:], strict=False):
        assert 3.5 < coarse / fine_error < 4.5
    for coarse, fine_error in zip(paper, paper[1:], strict=False):
        assert 1.7 < coarse / fine_error < 2.6
    assert rod[0] < 0.3 * paper[0]


def test_rod_jacobian_matches_finite_differences():
    rod = ElasticaModel(N, LS, ends="rod")
    poses = np.array([[0.0, 0.0, 0.3], [0.55, 0.1, -0.2]])
    eq = rod.solve(poses, np.linspace(0.6, -0.6, N + 1))
    jac, dstretch = rod.jacobian(eq, with_stretch=True)
    step = 1e-6
    fd = np.zeros_like(jac)
    fd_stretch = np.zeros(6)
    for j in range(6):
        up, down = poses.copy().ravel(), poses.copy().ravel()
        up[j] += step
        down[j] -= step
        a = rod.solve(up.reshape(2, 3), eq.theta, eq.mu)
        b = rod.solve(down.reshape(2, 3), eq.theta, eq.mu)
        fd[:, j] = (a.points - b.points).ravel() / (2 * step)
        fd_stretch[j] = (rod.stretch(a) - rod.stretch(b)) / (2 * step)
    assert np.abs(jac - fd).max() < 1e-7
    assert np.abs(jac[:, 2]).max() > 0.01 and np.abs(jac[:, 5]).max() > 0.01  # phi matters
    assert np.abs(dstretch - fd_stretch).max() < 1e-9


def test_rod_angles_and_split_angles_keep_the_grippers_entries():
    rod = ElasticaModel(N, LS, ends="rod")
    points = np.c_[np.linspace(0, 0.6, N), 0.05 * np.sin(np.linspace(0, np.pi, N))]
    theta = rod.angles(points)
    assert theta.shape == (N + 1,) and rod.angle_count == N + 1
    chords = np.arctan2(np.diff(points[:, 1]), np.diff(points[:, 0]))
    assert np.allclose(theta[1:-1], chords) and theta[0] == chords[0]
    fine = rod.split_angles(theta, 2)
    assert (
        fine.shape
        == (2 * (N - 1) + 2,)
        == (ElasticaModel(2 * N - 1, LS / 2, ends="rod").angle_count,)
    )
    assert fine[0] == theta[0] and fine[-1] == theta[-1]
    assert np.array_equal(fine[1:-1:2], theta[1:-1]) and np.array_equal(fine[2:-1:2], theta[1:-1])


def test_bad_clamp_names_the_option():
    with pytest.raises(ValueError, match="ends"):
        ElasticaModel(N, LS, ends="clamped")


@pytest.mark.parametrize("ends", ["rod", "paper"])
def test_a_finer_model_reports_its_observed_points(ends):
    """n = 3 (N - 1) + 1 points, N observed: the equilibrium is the full model's (the same
    theta), its points every third of the full model's, its Jacobian their rows (checked by
    finite differences), and a warm start from the N observed points lands on it."""
    n = 3 * (N - 1) + 1
    full = ElasticaModel(n, L / (n - 1), ends=ends)
    seen = ElasticaModel(n, L / (n - 1), ends=ends, observed=N)
    poses = np.array([[0.0, 0.0, 0.4], [0.5, 0.1, -0.3]])
    guess = np.c_[np.linspace(0, 0.5, n), 0.08 * np.sin(np.linspace(0, np.pi, n))]
    a = full.solve_from_points(poses, guess)
    b = seen.solve_from_points(poses, guess[::3])
    assert b.points.shape == (N, 2) and a.points.shape == (n, 2)
    assert np.abs(a.theta - b.theta).max() < 1e-9
    assert np.abs(a.points[::3] - b.points).max() < 1e-12
    jac = seen.jacobian(b)
    assert jac.shape == (2 * N, 6)
    assert np.abs(jac - full.jacobian(a).reshape(n, 2, 6)[::3].reshape(-1, 6)).max() < 1e-9
    step = 1e-6
    for j in range(6):
        up, down = poses.ravel().copy(), poses.ravel().copy()
        up[j] += step
        down[j] -= step
        fd = (
            seen.solve(up.reshape(2, 3), b.theta, b.mu).points
            - seen.solve(down.reshape(2, 3), b.theta, b.mu).points
        ).ravel() / (2 * step)
        assert np.abs(jac[:, j] - fd).max() < 1e-7


def test_observed_points_must_be_every_kth():
    with pytest.raises(ValueError, match="observed"):
        ElasticaModel(20, L / 19, observed=10)
