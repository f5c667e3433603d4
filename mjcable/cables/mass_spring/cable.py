"""The mass-spring cable itself: :class:`MassSpringCable`, its construction in named steps and its
state (positions, velocities, the commanded poses and the driven points' targets)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjcable.cables.mass_spring.cg import CGMixin
from mjcable.cables.mass_spring.equilibrium import StaticsMixin
from mjcable.cables.mass_spring.evaluation import EvaluationMixin
from mjcable.cables.mass_spring.kernel import KernelMixin
from mjcable.cables.mass_spring.parameters import (
    bending_stiffness,
    check_choices,
    joint_springs,
    stretch_stiffness,
)
from mjcable.cables.mass_spring.stepping import SteppingMixin
from mjcable.core.geometry import poses_from_shape


class MassSpringCable(KernelMixin, SteppingMixin, CGMixin, EvaluationMixin, StaticsMixin):
    """Parameters and state of one mass-spring cable.

    n: number of points N (>= 5); segment_length: l_s; stretch_stiffness: k_l (N/m);
    bending_stiffness: k_b of the N-2 interior joints (scalar or (N-2,), N m/rad); damping: k_d
    (N s/m); masses: (N,) kg (or a scalar for all points); rest_angle: gamma0 of the interior
    joints (scalar or (N-2,), rad); clamp: "paper" | "corrected"; solver: "banded" | "cg";
    h: time step (s); cg_tol: relative residual |b - A x| / |b| for CG (default 1e-6, MATLAB
    pcg's); cg_max_iter: CG iteration cap (default max(100, 20 x free DoFs)); substep_strain,
    max_substep_depth: step splitting (deviation 10; None: the paper's fixed step); held: which
    ends the end-effectors hold (a free end, e.g. for a cantilever, is neither driven nor
    clamped; its pose is ignored).

    The state is at rest, straight along x, until :meth:`set_state`.
    """

    def __init__(
        self,
        n: int,
        segment_length: float,
        *,
        stretch_stiffness: float,
        bending_stiffness: float | np.ndarray,
        damping: float,
        masses: float | np.ndarray,
        rest_angle: float | np.ndarray = 0.0,
        clamp: str = "paper",
        solver: str = "banded",
        h: float = 0.01,
        cg_tol: float = 1e-6,
        cg_max_iter: int | None = None,
        substep_strain: float | None = 0.005,
        max_substep_depth: int = 6,
        held: tuple[bool, bool] = (True, True),
    ):
        check_choices(n, clamp, solver, h)
        self.n = int(n)
        self.l_s = float(segment_length)
        self.k_l = float(stretch_stiffness)
        self.k_d = float(damping)
        self.h = float(h)
        self.clamp = clamp
        self.solver = solver
        self.cg_tol = float(cg_tol)
        self.substep_strain = None if substep_strain is None else float(substep_strain)
        self.max_substep_depth = int(max_substep_depth)
        self.substeps = 0  # steps split in two (deviation 10)
        self.max_depth_seen = 0
        self._init_springs(masses, bending_stiffness, rest_angle, held)
        self.cg_max_iter = (
            int(cg_max_iter)
            if cg_max_iter is not None
            else max(100, 20 * 2 * (self._f1 - self._f0))
        )
        self._init_state()
        self._init_kernel()
        self._init_stepping()
        self._init_cg()
        self._init_statics()
        self.set_state(self._S.T)

    def _init_springs(
        self,
        masses: float | np.ndarray,
        bending_stiffness: float | np.ndarray,
        rest_angle: float | np.ndarray,
        held: tuple[bool, bool],
    ) -> None:
        """Masses, joint springs (deviations 2, 6) and the driven and free points (deviation 5)."""
        N = self.n
        self.masses = np.broadcast_to(np.asarray(masses, float), (N,)).copy()
        self.held = (bool(held[0]), bool(held[1]))
        springs = joint_springs(N, bending_stiffness, rest_angle, self.clamp, self.held)
        self.driven = springs.driven
        springs.stiffness.setflags(write=False)  # fixed at construction (derived constants cached)
        self.masses.setflags(write=False)
        self.joint_stiffness = springs.stiffness
        self.rest_angles = springs.rest_angles
        self._kA, self._kB = springs.kA, springs.kB
        self._f0, self._f1 = (springs.kA, N - springs.kB)  # the free points f0 .. f1-1 (contiguous)
        self._fs = slice(2 * self._f0, 2 * self._f1)  # their DoFs
        self._tsel = springs.targets

    def _init_state(self) -> None:
        """At rest, straight along x; (2, N) arrays, rows x and y."""
        N = self.n
        self._S = np.zeros((2, N))
        self._S[0] = np.arange(N) * self.l_s
        self._V = np.zeros((2, N))
        self._poses = poses_from_shape(self._S.T)
        self._fext: np.ndarray | None = None  # (2, N) or None
        self._fext_il: np.ndarray | None = None  # the same, interleaved
        self._targets = np.zeros((2, self.driven.size))
        self._Tfull = np.zeros((2, N))  # driven targets at their columns
        # the driven columns are the first kA and the last kB: slices, cheaper than fancy indexing
        kA, kB = self._kA, self._kB
        self._TfA, self._TfB = self._Tfull[:, :kA], self._Tfull[:, N - kB :]
        self._tgA, self._tgB = self._targets[:, :kA], self._targets[:, kA:]
        self._Dmask = np.zeros((2, N), bool)
        self._Dmask[:, self.driven] = True
        self.time = 0.0
        self.steps = 0

    # -----------------------------------------------------------------------------------------
    @classmethod
    def from_cable(
        cls,
        cable: Any,
        *,
        bending_law: str = "continuum",
        clamp: str = "paper",
        solver: str = "banded",
        h: float = 0.01,
        joint_factors: np.ndarray | None = None,
        rest_angle: float | np.ndarray = 0.0,
        **options: Any,
    ) -> MassSpringCable:
        """Build from a :class:`mjcable.core.task.Cable`: k_l (eq. 34), k_b (deviation 3) times the
        per-joint ``joint_factors`` (N-2,), lumped masses (deviation 1), k_d = cable.damping."""
        N = cable.points
        l_s = cable.segment_length
        k_b = bending_stiffness(cable, bending_law)
        factors = np.ones(N - 2) if joint_factors is None else np.asarray(joint_factors, float)
        if factors.shape != (N - 2,):
            raise ValueError(f"joint_factors must have shape ({N - 2},), got {factors.shape}")
        masses = np.full(N, cable.linear_density * l_s)
        masses[[0, -1]] *= 0.5
        return cls(
            N,
            l_s,
            stretch_stiffness=stretch_stiffness(cable),
            bending_stiffness=k_b * factors,
            damping=cable.damping,
            masses=masses,
            rest_angle=rest_angle,
            clamp=clamp,
            solver=solver,
            h=h,
            **options,
        )

    # -----------------------------------------------------------------------------------------
    # State

    @property
    def points(self) -> np.ndarray:
        """(N, 2) copy of the positions."""
        return self._S.T.copy()

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) copy of the velocities."""
        return self._V.T.copy()

    @property
    def poses(self) -> np.ndarray:
        """(2, 3) copy of the poses the driven points are held at."""
        return self._poses.copy()

    @property
    def external_force(self) -> np.ndarray | None:
        return None if self._fext is None else self._fext.T.copy()

    def set_external_force(self, force: np.ndarray | None) -> None:
        """Constant point forces (N, 2) in N, or None (deviation 7)."""
        self._fext = None if force is None else self._as_2n(force, "force")
        self._fext_il = None if force is None else self._fext.T.ravel()  # interleaved

    def set_state(
        self,
        points: np.ndarray,
        velocities: np.ndarray | None = None,
        poses: np.ndarray | None = None,
    ) -> None:
        """Set positions (N, 2), velocities (default 0) and poses (default: implied by the
        points, geometry.poses_from_shape). The driven points are not moved to the poses."""
        self._S[:] = self._as_2n(points, "points")
        self._V[:] = 0.0 if velocities is None else self._as_2n(velocities, "velocities")
        p = poses_from_shape(self._S.T) if poses is None else np.array(poses, float)
        if p.shape != (2, 3):
            raise ValueError(f"poses must have shape (2, 3), got {p.shape}")
        self._set_poses(p)
        self._geom_valid = False

    def _as_2n(self, a: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(a, float)
        if a.shape != (self.n, 2):
            raise ValueError(f"{what} must have shape ({self.n}, 2), got {a.shape}")
        return np.ascontiguousarray(a.T)

    def _set_poses(self, poses: np.ndarray) -> None:
        """Store commanded poses, their driven-point targets and the clamp directions."""
        x1, y1, f1, x2, y2, f2 = poses.ravel().tolist()
        c1, s1, c2, s2 = math.cos(f1), math.sin(f1), math.cos(f2), math.sin(f2)
        Dext = self._Dext
        Dext[0, 0], Dext[1, 0], Dext[0, -1], Dext[1, -1] = c1, s1, c2, s2
        if self.clamp == "paper":
            ls = self.l_s
            t = ((x1, x1 + ls * c1, x2 - ls * c2, x2), (y1, y1 + ls * s1, y2 - ls * s2, y2))
        else:
            t = ((x1, x2), (y1, y2))
        if self._tsel is None:
            self._targets[:] = t
        else:
            self._targets[:] = np.array(t)[:, self._tsel]
        self._TfA[:] = self._tgA
        self._TfB[:] = self._tgB
        self._poses = poses

    def driven_targets(self, poses: np.ndarray) -> np.ndarray:
        """(k, 2) positions the driven points take at these poses (k = 4 paper, 2 corrected)."""
        saved = self._poses
        self._set_poses(np.array(poses, float))
        out = self._targets.T.copy()
        self._set_poses(saved)
        return out

    def strain(self) -> np.ndarray:
        """(N-1,) l_i / l_s - 1 of the current state."""
        self._ensure_geometry()
        return self._l / self.l_s - 1.0

    def max_abs_strain(self) -> float:
        """max_i |l_i / l_s - 1| of the current state (NaN if the state is not finite)."""
        self._ensure_geometry()
        ls = self.l_s
        return float(max(self._lmax - ls, ls - self._lmin)) / ls
