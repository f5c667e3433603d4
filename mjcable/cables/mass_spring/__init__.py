"""The paper's planar mass-spring cable (Section 4, eqs. 11-35): physics only, no plant logic.

N point masses c_1..c_N in the plane, joined by N-1 stretch springs and N-2 torsion springs at
the interior points, with damping along each spring (eq. 31), advanced by linearised backward
Euler (eqs. 17-21). Two end-effectors hold the ends; their poses g = (x, y, phi) drive some points
kinematically. :class:`MassSpringCable` holds the parameters and the state and offers
:meth:`~MassSpringCable.step`, :meth:`~MassSpringCable.equilibrium`,
:meth:`~MassSpringCable.forces`, :meth:`~MassSpringCable.jacobians` and
:meth:`~MassSpringCable.energy`.

Formulation
-----------
Every internal force depends on the points only through the segment vectors d_j = c_{j+1} - c_j
(j = 0..N-2), so with the difference operator D (d = D c) the forces are f = -D^T s and every
Jacobian is D^T B D with B block-tridiagonal in segment blocks (bending couples neighbouring
segments). In point blocks that is block-pentadiagonal (eq. 30), i.e. 5 scalar diagonals on each
side of the 2N x 2N system with the DoFs ordered (x_1, y_1, x_2, y_2, ...). The segment blocks
are computed vectorised over segments (about 80 small ufunc calls with preallocated outputs and
precomputed views, no Python loop over points) and summed into LAPACK band storage by one
weighted ``bincount`` with precomputed indices; the band system is solved by LAPACK directly
(``dgbsv``, not the ``solve_banded`` wrapper, whose checks cost more than the solve at N = 10).
Measured with :mod:`mjcable.tools.bench_mass_spring`.

Deviations from the paper (each one is made where the code says so)
--------------------------------------------------------------------
1. Masses. The paper gives none. Lumped masses from the linear density rho: rho*l_s for interior
   points and rho*l_s/2 at the ends, total rho*L (:meth:`MassSpringCable.from_cable`).
2. Bending angle. Eq. 25's gamma = atan(|a x b| / a.b) is unsigned, wrong past 90 degrees and its
   gradient (eqs. 28-29) is 0/0 for a straight cable. We use the signed angle
   gamma_i = atan2(beta_i x alpha_i, beta_i . alpha_i) (beta_i = c_i - c_{i-1},
   alpha_i = c_{i+1} - c_i), i.e. the difference of the segment directions theta, with exact
   gradient (d theta / d d = perp(d) / |d|^2) and exact Hessian. The energy is
   sum_i k_i/2 (gamma_i - gamma0_i)^2 with per-joint stiffness k_i and rest angle gamma0_i (the
   paper has one k_b and gamma0 = 0; both are kept general for plant mismatch).
3. Bending stiffness. ``bending_law="continuum"`` (default) uses k_b = E I / l_s, the stiffness
   for which the discrete energy converges to the continuum (E I / 2) int kappa^2 ds;
   ``"paper"`` uses eq. 35's k_b = 3 E I / l_s. Clamped shapes do not depend on the factor, time
   scales and reaction forces do.
4. Eq. 19 says df/dc "at v(t)"; it is evaluated at c(t). Eqs. 24 and 30 are block-tri- and
   block-pentadiagonal (not diagonal); eq. 33's first rows mean d/dv. All Jacobians are exact,
   including df_d/dc, which makes A non-symmetric.
5. Driven points. The paper does not say how the grippers enter eq. 17. Here they are Dirichlet
   conditions: their velocity change over the step is known from the commanded poses at t + h,
   so their rows of A dv = b are replaced by identity rows with that known dv (their columns
   stay, so they act on their neighbours through the implicit coupling), and after the step
   they sit exactly at the commanded positions. Their forces (reactions) are not needed. With
   ``held=(True, False)`` (etc.) an end is free: neither driven nor clamped (cantilevers).
6. Clamping. ``clamp="paper"`` (default): eqs. 6-7, the poses drive c_1, c_2 = c_1 + l_s e(phi1),
   c_{N-1} = c_N - l_s e(phi2) and c_N. ``clamp="corrected"``: only c_1 and c_N are driven; the
   clamp direction acts on the first (last) segment through a bending spring at the end point,
   gamma_1 = angle from e(phi1) to d_1, gamma_N = angle from d_{N-1} to e(phi2), with stiffness
   2 k (the end vertex carries half a Voronoi length: kappa ~ 2 gamma / l_s over l_s / 2) and rest
   angle gamma0 / 2 (the chord of a naturally curved cable turns by half a joint angle from the
   tangent at its end). These end springs take the stiffness factor of the adjacent interior
   joint (plant scatter is drawn per interior joint only). Within a step the clamp angle is the
   commanded one at t + h (the spring force is evaluated at (c(t), phi(t + h)) and linearised in
   c), so a rotating clamp acts at once, like the kinematic points of the paper clamp.
7. External point forces (N, 2) are optional (tip loads for validation, gravity if wanted); the
   default is none, as in the paper (a horizontal plane without gravity or friction).
8. Solvers. ``solver="banded"`` (default) solves eq. 17 directly with LAPACK's banded LU
   (dgbsv, 5 sub- and 5 super-diagonals, partial pivoting), exact and much faster than
   iterating. ``solver="cg"`` is the paper's conjugate gradient on the free DoFs (the driven
   ones eliminated into the right-hand side), unpreconditioned, warm-started from the previous
   step's dv, stopping at |b - A x| <= cg_tol |b| (default 1e-6, MATLAB pcg's default; on the
   benchmark motion the result then differs from the banded one by ~1e-11 m) or raising after
   cg_max_iter iterations. A is not symmetric (df_d/dc) and becomes indefinite when springs are
   compressed by ~1 %, so CG is not guaranteed to converge: when it breaks down (p.Ap <= 0) or
   misses the tolerance within the cap, :class:`SolveFailure` is raised with the iteration count
   and residual; nothing is returned silently. Iterations grow faster than N (~30 at N = 10,
   ~1900 at N = 200 on the benchmark motion; h^2 k_l / m is ~10^3 to ~10^6 there).
9. Statics. :meth:`MassSpringCable.equilibrium` (not in the paper) finds a static equilibrium by
   Newton's method on the total potential energy (stretch + bending - f_ext . c) over the free
   points: exact banded Hessian and banded Cholesky; if that fails (not positive definite), the
   Hessian without the negative transverse stiffness of compressed springs; if that fails too,
   a Levenberg shift. Armijo backtracking with a round-off slack (the energy decrease near
   convergence is below round-off), trying each trial point first projected onto the segment
   lengths the linearised step predicts (a second-order correction: stiff springs that must
   turn otherwise limit Newton to mm steps). Equilibria have branches: a large pose change in
   one solve can land on another (e.g. a looped cable); ``substeps`` continues along the path.
10. Step control. The paper's fixed step can fail as a linearisation: under compression A is
   indefinite and one linearised step can throw points sideways (10 % strain in one 0.01 s step
   for a 2 cm / 0.1 s end move that at h = 1 ms strains 0.3 %). A step in which the longest
   segment grows, or the shortest shrinks, by more than ``substep_strain`` (0.5 %) of l_s is
   redone as two half steps with the poses interpolated, recursively up to
   2^``max_substep_depth`` pieces; a legitimate step changes lengths by ~1e-5 l_s, so this costs
   nothing in normal runs. ``substep_strain=None`` gives the paper's fixed step.

Not in the paper but worth knowing: for a cable held at both ends (either clamp), a uniform rest
angle gamma0 and a uniform stiffness factor change no equilibrium shape. The joint angles sum to
phi2 - phi1, so sum k/2 (gamma_i - gamma0)^2 differs from sum k/2 gamma_i^2 by a constant (as for
a planar continuum rod, int kappa ds is fixed by the clamps). Only non-uniform stiffness
(``stiffness_scatter``) or a free end makes such plant mismatch visible in statics.

Modules
-------
:mod:`.parameters` (named choices, stiffness laws, joint springs and driven points),
:mod:`.errors` (:class:`SolveFailure`), :mod:`.band` (LAPACK band layout and assembly indices),
:mod:`.kernel` (forces, right-hand side and band matrix), :mod:`.stepping` (eqs. 17-21 with step
control), :mod:`.cg` (the paper's conjugate gradient), :mod:`.evaluation` (forces, Jacobians and
energies at any state), :mod:`.equilibrium` (statics) and :mod:`.cable` (:class:`MassSpringCable`:
construction and state).
"""

from mjcable.cables.mass_spring.cable import MassSpringCable
from mjcable.cables.mass_spring.errors import SolveFailure
from mjcable.cables.mass_spring.parameters import (
    BENDING_LAWS,
    CLAMPS,
    SOLVERS,
    bending_stiffness,
    stretch_stiffness,
)

__all__ = [
    "BENDING_LAWS",
    "CLAMPS",
    "SOLVERS",
    "MassSpringCable",
    "SolveFailure",
    "bending_stiffness",
    "stretch_stiffness",
]
