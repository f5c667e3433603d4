"""The parameters of the MuJoCo capsule chain (:mod:`mjcable.cables.mjchain`):
:class:`ChainParams`, from a task's cable and its ``[plant]`` mismatch.

Bending stiffness. The joints sit at the nodes between capsules, a distance ``l_j`` apart
(:attr:`ChainParams.joint_spacing`); each joint stands for the bending of the length ``l_j``
around it. With EI = E * pi * d^4 / 64 (Young's modulus E, diameter d) the joint spring is::

    bending_law = "continuum":  k_j = E * pi * d^4 / 64 / l_j        (N m / rad)
    bending_law = "paper":      k_j = 3 * E * pi * d^4 / 64 / l_j    (like eq. 35)

The paper's torsion spring is k_b = 3 * Y * pi * d^4 / 64 / l_s (eq. 35, Y = E, l_s = L/(N-1)
the spacing of its N points); "paper" uses the same factor 3 with the chain's joint spacing in
place of l_s. "continuum" is the discretisation of a continuum rod (moment = EI * curvature,
curvature = joint angle / l_j), so a chain with it converges to the elastica as M grows.
Each joint's k_j is multiplied by ``joint_factors[j]`` (per-joint mismatch).

Torsion. A round rod's twist rigidity is GJ = EI / (1 + nu) (J = 2 I, G = E / (2 (1 + nu))),
so each joint's twist spring is k_t = k_j / (1 + nu), ``poisson_ratio`` nu = 0.3 by default
(PVC and polyethylene cable jackets are 0.3-0.4; an elastomer is near 0.5). MuJoCo's ball-joint
spring is isotropic (the torque is -k times the joint's rotation vector in the child's frame),
so the joints get k_j and :func:`mjcable.cables.twist.add_twist_springs` adds (k_j - k_t)
times the rotation vector's component along the capsule (an actuator per joint, evaluated by
MuJoCo in every step): bending about either axis
resists with k_j and twist with k_t, the diagonal stiffness of a discrete Cosserat rod. In the
plane (hinge chain) there is no twist.

End treatment (where the gripper's clamp sits):

* ``"paper"``: M equal capsules l = L/M; the first and last are rigid in the grippers, like the
  paper's eqs. 6-7. Joints at s = l, 2l, .. L-l: the clamp effectively shortens the free length by
  one joint cell, a first-order (O(l)) error in the shape.
* ``"corrected"``: the first and last capsules are half length, l/2 with l = L/(M-1); joints at
  s = l/2, 3l/2, .. L-l/2, so the joint cells tile [0, L] exactly (midpoint rule) and the clamped
  shape converges at second order.
* ``"grasp"``: each gripper holds ``grasp_length`` of cable rigidly (the planner's eqs. 6-7
  hold c1 and c2, i.e. l_s: the MuJoCo plants set grasp_length = l_s), and the free length
  L - 2 grasp is split into M - 2 equal capsules. The joints at the grippers' edges see only
  half a cell of free cable and get 2 EI / l_j, as in "corrected"; so the free part converges
  at second order to a continuum rod clamped at c2 and c_{N-1}, which is what eqs. 6-7 describe.

Damping, armature, timestep. Joint damping defaults to Kelvin-Voigt b_j = k_j * tau with
tau = sqrt(2) / omega_1 (omega_1: first clamped-clamped bending mode), the fastest uniform
relaxation joint damping can give (every mode decays at >= omega_1 / sqrt(2), ~8/s for the
paper's cable: quasi-static within ~0.5 s). Joint armature defaults to the value that adds 5 %
to that mode's inertia; it dominates the capsules' own rotational inertia (which shrinks as
l_j^3), so the chain's stiffest mode stays near 2 omega_1 / sqrt(0.05) ~ 100 rad/s whatever M,
which keeps explicit joint springs stable at millisecond steps and makes the weld stiff. Use the
``implicitfast`` integrator (damping implicit); 2 ms steps are stable for 10-40 segments.
Dense Jacobians (``opt.jacobian = mjJAC_DENSE``) are faster than sparse for these chains.
Cost: a serial chain's mass matrix is dense, so a step costs O(M^3): about 0.03 / 0.06 / 0.25 ms
per 2 ms step for 10 / 20 / 40 segments on one core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

BENDING_LAWS = ("continuum", "paper")
END_TREATMENTS = ("paper", "corrected", "grasp")
#: Which geoms of the chain touch the table: a sphere of the cable's radius at each free node
#: (nodes 2 .. M - 2; nodes 0, 1, M - 1 and M lie on the held end capsules, which the grippers
#: place), or every capsule (each lies on two contacts, its end caps, so each joint carries two
#: coincident contacts, and the held capsules push on the grippers).
TABLE_CONTACTS = ("nodes", "capsules")

#: Sliding friction between the cable and the table (a PVC or rubber jacket on a wooden or
#: laminate table top is 0.3-0.6; the friction study in the README measures 0 to 0.6).
DEFAULT_FRICTION = 0.3
#: solimp of the cable-table contacts, on both geoms (MuJoCo mixes the two geoms' values).
#: MuJoCo's friction is soft: a resting cable whose elastic forces lean on friction slides,
#: faster the softer the contact. d = 0.99 (MuJoCo's default 0.9-0.95) cut that creep 7x
#: (bideform-tc3, 5 ms steps, MuJoCo's default time constant: 0.16 -> 0.022 mm/s); d = 0.995
#: or 0.999 made it faster (held at their goal poses, 25 tasks), and impratio 10-30 made the
#: Newton solver slow (half the speed).
CONTACT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
#: solref of the cable-table contacts, on both geoms: a time constant below MuJoCo's floor, which
#: raises it to two physics steps (``refsafe``; 6.7 ms on the table's 1/300 s, 4 ms at the arms'
#: 2 ms), the hardest contact MuJoCo allows, as the weld's. With MuJoCo's default 0.02 s a held
#: cable crept up to 0.09 mm/s (25 tasks, friction 0.3, 30 s after a 5 s hold); at two steps
#: with :data:`SOLVER_TOLERANCE` at most 0.038 mm/s, for about 6 % of the speed with ideal
#: grippers and none measured with the arms (scratch probes through the plant API; the README's
#: friction study measures the creep, `mjcable bench mujoco` the speed).
CONTACT_SOLREF = (1e-4, 1.0)
#: The Newton solver's tolerance on the table (MuJoCo's default 1e-8). The creep above is partly
#: the friction solve stopping early: at 1e-8 the two-step contacts still slipped in jumps of
#: 0.1-0.2 mm (four to five of 25 tasks above 0.05 mm/s); at 1e-12 the creep decays smoothly.
#: On a held cable the warm-started solver then takes fewer iterations per step (median 1
#: against 6); in motion it costs a little (the 6 % above).
SOLVER_TOLERANCE = 1e-12
#: Physics steps: on the table 1/300 s, three per 10 ms control period (contacts cost most of a
#: step; the joints' springs, capped at ~100 rad/s by the armature, are stable there). The
#: end-2 weld's time constant is two steps: at 5 ms the table's friction, dragged by a gripper
#: at the planners' speed bounds, opened it to 0.12 % of l_s on bmdeform-tc1 (beyond the 0.1 %
#: the planners' inextensible model allows), at 1/300 s 0.06 %, at 2.5 ms 0.02 % for 30 % less
#: speed. Floating 2 ms.
TABLE_TIMESTEP = 1.0 / 300.0
FLOATING_TIMESTEP = 0.002


def default_timestep(on_table: bool) -> float:
    """The physics step a chain plant takes unless told: TABLE_TIMESTEP or FLOATING_TIMESTEP."""
    return TABLE_TIMESTEP if on_table else FLOATING_TIMESTEP


#: Frequency of the first clamped-clamped bending mode: omega_1 = BETA1**2 sqrt(EI/(rho L^4)).
_BETA1 = 4.730040744862704


@dataclass(frozen=True)
class ChainParams:
    """Everything :func:`~mjcable.cables.mjchain.add_chain` needs. Build it from a task with
    :meth:`from_task` (applies the task's ``[plant]`` table) or from a
    :class:`~mjcable.core.task.Cable` with :meth:`from_cable`.
    """

    length: float  # L, m
    diameter: float  # d, m
    youngs_modulus: float  # E, Pa
    linear_density: float  # rho, kg/m
    segments: int = 20  # M capsules, M - 1 ball joints
    bending_law: str = "continuum"  # "continuum": k = EI/l_j ; "paper": k = 3 EI/l_j
    end_treatment: str = "paper"  # "paper" | "corrected" | "grasp", see the module docstring
    #: With end_treatment "grasp": the length of cable each gripper holds rigidly, m (the
    #: planner's eqs. 6-7 hold l_s = L/(N-1): c1 and c2 both in the gripper). None: L/9.
    grasp_length: float | None = None
    #: Joint damping b (N m s / rad), the same for every joint. None: Kelvin-Voigt damping
    #: b_j = k_j * tau with the retardation time tau = sqrt(2) / omega_1, omega_1 the first
    #: clamped-clamped bending mode (:attr:`first_mode_frequency`); that damps the first mode at
    #: zeta = 1/sqrt(2) and every other mode faster or at the same rate: the fastest relaxation
    #: to equilibrium that joint damping can give (quasi-static cable).
    damping: float | None = None
    #: Joint armature a (kg m^2, each of the ball's 3 dofs). None: the armature that adds
    #: ARMATURE_FRACTION (5 %) to the first bending mode's modal inertia,
    #: a = ARMATURE_FRACTION * rho * L^4 / (beta_1^4 * l_j). It dominates the capsules' own
    #: rotational inertia (which shrinks as l_j^3), capping the chain's highest joint frequency
    #: at about 2 omega_1 / sqrt(ARMATURE_FRACTION) whatever M, so explicit joint springs are
    #: stable at millisecond timesteps, and it makes the weld at end 2 stiff (see
    #: :mod:`mjcable.cables.mjchain`).
    armature: float | None = None
    #: Per-joint stiffness multipliers (M - 1 of them); None means all 1.
    joint_factors: tuple[float, ...] | None = None
    #: Rest angle of each joint about +z, rad (a float applies to all M - 1 joints).
    rest_angles: float | tuple[float, ...] = 0.0
    #: Gravity compensation of the chain's bodies (1: floats, 0: feels gravity).
    gravcomp: float = 1.0
    #: Collision bits of the capsules (0/0: no contacts at all). Capsules never touch each other
    #: when conaffinity is 0.
    contype: int = 0
    conaffinity: int = 0
    friction: float = DEFAULT_FRICTION  # sliding friction of the capsules (used only with contacts)
    #: See TABLE_CONTACTS.
    table_contacts: str = "nodes"
    #: solimp of the cable's table contacts (the table gets the same, see CONTACT_SOLIMP).
    contact_solimp: tuple[float, ...] = CONTACT_SOLIMP
    #: solref of the cable's table contacts (the table gets the same, see CONTACT_SOLREF).
    contact_solref: tuple[float, ...] = CONTACT_SOLREF
    #: nu: the twist springs are k_j / (1 + nu), see the module docstring.
    poisson_ratio: float = 0.3
    #: Weld time constant (s) and solimp; MuJoCo raises the time constant to 2 * timestep.
    weld_timeconst: float = 1e-4
    weld_solimp: tuple[float, ...] = (0.9999, 0.9999, 0.001, 0.5, 2.0)

    #: See `armature`.
    ARMATURE_FRACTION = 0.05

    def __post_init__(self) -> None:
        for name in ("length", "diameter", "youngs_modulus", "linear_density"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"ChainParams.{name}: expected a number > 0, got {value!r}")
        if not isinstance(self.segments, int) or self.segments < 3:
            raise ValueError(
                f"ChainParams.segments: expected an integer >= 3, got {self.segments!r}"
            )
        if self.bending_law not in BENDING_LAWS:
            raise ValueError(
                f"ChainParams.bending_law: expected one of {', '.join(BENDING_LAWS)}, "
                f"got {self.bending_law!r}"
            )
        if self.end_treatment not in END_TREATMENTS:
            raise ValueError(
                f"ChainParams.end_treatment: expected one of {', '.join(END_TREATMENTS)}, "
                f"got {self.end_treatment!r}"
            )
        if self.end_treatment == "grasp":
            g = self.grasp
            if not (0 < g < 0.5 * self.length) or self.segments < 4:
                raise ValueError(
                    "ChainParams.grasp_length: expected 0 < grasp_length < L/2 and segments >= 4,"
                    f" got {g!r} with {self.segments} segments"
                )
        if self.table_contacts not in TABLE_CONTACTS:
            raise ValueError(
                f"ChainParams.table_contacts: expected one of {', '.join(TABLE_CONTACTS)}, "
                f"got {self.table_contacts!r}"
            )
        nu = self.poisson_ratio
        if not (isinstance(nu, (int, float)) and math.isfinite(nu) and -1.0 < nu <= 0.5):
            raise ValueError(f"ChainParams.poisson_ratio: expected -1 < nu <= 0.5, got {nu!r}")
        for name in ("damping", "armature"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ChainParams.{name}: expected a number >= 0, got {value!r}")
        n = self.joints
        if self.joint_factors is not None:
            f = np.asarray(self.joint_factors, dtype=float)
            if f.shape != (n,) or not np.all(np.isfinite(f)) or np.any(f <= 0):
                raise ValueError(
                    f"ChainParams.joint_factors: expected {n} numbers > 0 (one per joint)"
                )
        a = np.asarray(self.rest_angles, dtype=float)
        if a.ndim not in (0, 1) or (a.ndim == 1 and a.shape != (n,)) or not np.all(np.isfinite(a)):
            raise ValueError(f"ChainParams.rest_angles: expected a number or {n} numbers")

    # -- constructors --------------------------------------------------------------------------

    @classmethod
    def from_cable(cls, cable: Any, **overrides: Any) -> ChainParams:
        """Physical parameters from a :class:`~mjcable.core.task.Cable`, the rest from
        `overrides`."""
        return cls(**{**cable.material(), **overrides})

    @classmethod
    def from_task(cls, task: Any, **overrides: Any) -> ChainParams:
        """:meth:`from_cable` plus the task's ``[plant]`` mismatch mapped onto the chain's joints.

        * ``joint_factors`` = ``task.mismatch.joint_factors(M - 1)`` (bending_scale times a
          per-joint scatter drawn from the task's seed, one draw per chain joint);
        * ``natural_curvature`` is the rest angle per joint of the task's N-point model, i.e. a
          rest curvature kappa0 = natural_curvature / l_s; each chain joint gets
          kappa0 * l_j, the same curvature.
        """
        params = cls.from_cable(task.cable, **overrides)
        plant = task.mismatch
        changes: dict[str, Any] = {}
        if "joint_factors" not in overrides and not (
            plant.bending_scale == 1.0 and plant.stiffness_scatter == 0.0
        ):
            changes["joint_factors"] = tuple(float(x) for x in plant.joint_factors(params.joints))
        if "rest_angles" not in overrides and plant.natural_curvature != 0.0:
            kappa0 = plant.natural_curvature / task.cable.segment_length
            changes["rest_angles"] = kappa0 * params.joint_spacing
        return replace(params, **changes) if changes else params

    # -- derived quantities --------------------------------------------------------------------

    @property
    def joints(self) -> int:
        """Number of ball joints, M - 1."""
        return self.segments - 1

    @property
    def grasp(self) -> float:
        """Rigidly held length at each end with end_treatment "grasp", m."""
        return self.length / 9.0 if self.grasp_length is None else float(self.grasp_length)

    @property
    def joint_spacing(self) -> float:
        """l_j, distance between adjacent joints: L/M ("paper"), L/(M-1) ("corrected") or
        (L - 2 grasp)/(M - 2) ("grasp")."""
        if self.end_treatment == "paper":
            return self.length / self.segments
        if self.end_treatment == "grasp":
            return (self.length - 2.0 * self.grasp) / (self.segments - 2)
        return self.length / (self.segments - 1)

    @property
    def segment_lengths(self) -> np.ndarray:
        """(M,) capsule lengths, summing to L."""
        m, l_j = self.segments, self.joint_spacing
        lengths = np.full(m, l_j)
        if self.end_treatment == "corrected":
            lengths[0] = lengths[-1] = 0.5 * l_j
        elif self.end_treatment == "grasp":
            lengths[0] = lengths[-1] = self.grasp
        return lengths

    @property
    def bending_rigidity(self) -> float:
        """EI = E * pi * d^4 / 64, N m^2."""
        return self.youngs_modulus * math.pi * self.diameter**4 / 64.0

    @property
    def joint_stiffness(self) -> np.ndarray:
        """(M-1,) k_j in N m / rad: EI / l_j ("continuum") or 3 EI / l_j ("paper"), times the
        joint factors."""
        law = 1.0 if self.bending_law == "continuum" else 3.0
        k = np.full(self.joints, law * self.bending_rigidity / self.joint_spacing)
        if self.end_treatment == "grasp":
            # The joints at the grippers' edges bend only the half cell on the free side.
            k[0] *= 2.0
            k[-1] *= 2.0
        if self.joint_factors is not None:
            k = k * np.asarray(self.joint_factors, dtype=float)
        return k

    @property
    def twist_stiffness(self) -> np.ndarray:
        """(M-1,) k_t = k_j / (1 + nu) in N m / rad (GJ / l_j for a round rod)."""
        return self.joint_stiffness / (1.0 + self.poisson_ratio)

    @property
    def rest_angle_array(self) -> np.ndarray:
        """(M-1,) rest angles in rad."""
        return np.broadcast_to(np.asarray(self.rest_angles, dtype=float), (self.joints,)).copy()

    @property
    def first_mode_frequency(self) -> float:
        """omega_1 (rad/s) of the clamped-clamped continuum rod of length L, density rho and the
        law's nominal stiffness (EI for "continuum", 3 EI for "paper"; joint factors ignored):
        omega_1 = beta_1^2 sqrt(EI / (rho L^4)), beta_1 = 4.7300."""
        law = 1.0 if self.bending_law == "continuum" else 3.0
        ei, rho, length = law * self.bending_rigidity, self.linear_density, self.length
        return _BETA1**2 * math.sqrt(ei / (rho * length**4))

    @property
    def retardation_time(self) -> float:
        """tau = sqrt(2) / omega_1, s (the default damping is b_j = k_j * tau)."""
        return math.sqrt(2.0) / self.first_mode_frequency

    @property
    def joint_damping(self) -> np.ndarray:
        """(M-1,) b_j in N m s / rad (`damping` for all joints, or k_j * tau)."""
        if self.damping is not None:
            return np.full(self.joints, float(self.damping))
        return self.joint_stiffness * self.retardation_time

    @property
    def joint_armature(self) -> float:
        """a in kg m^2 (`armature`, or ARMATURE_FRACTION rho L^4 / (beta_1^4 l_j))."""
        if self.armature is not None:
            return float(self.armature)
        rho, length = self.linear_density, self.length
        return self.ARMATURE_FRACTION * rho * length**4 / (_BETA1**4 * self.joint_spacing)

    def describe(self) -> dict[str, Any]:
        """Plain-data summary (for result.json / diagnostics)."""
        k = self.joint_stiffness
        return {
            "segments": self.segments,
            "bending_law": self.bending_law,
            "end_treatment": self.end_treatment,
            "joint_spacing_m": self.joint_spacing,
            "joint_stiffness_Nm_per_rad": float(np.mean(k)),
            "joint_stiffness_min_max": [float(k.min()), float(k.max())],
            "twist_stiffness_Nm_per_rad": float(np.mean(self.twist_stiffness)),
            "poisson_ratio": self.poisson_ratio,
            "joint_damping_Nms_per_rad": float(np.mean(self.joint_damping)),
            "joint_armature_kgm2": self.joint_armature,
            "rest_angle_rad": float(np.mean(self.rest_angle_array)),
            "gravcomp": self.gravcomp,
        }
