"""A planar cable as a MuJoCo multi-body chain: capsules joined by stiff, damped ball joints.

MuJoCo 4 dropped ``<composite type="cable">`` and the ``mujoco.elasticity.cable`` plugin, so the
chain is built here with :class:`mujoco.MjSpec` (works on MuJoCo 3.2+ and 4).

Structure (``prefix`` = "cable", M = ``segments``)::

    parent ── cable_b0 ── cable_b1 ── ... ── cable_b{M-1} ═weld═ holder
              (no joint)  ball j1           ball j{M-1}

* ``cable_b0`` (the root capsule) is a child of ``parent`` with no joint: it is rigid in the
  gripper that holds end 1 (exactly: it moves with ``parent``), as in the paper's eq. 6.
* ``cable_bk`` (k >= 1) hangs from ``cable_b{k-1}`` by the ball joint ``cable_jk`` at node k.
* The last capsule is tied to ``holder`` (the body holding end 2) by the weld equality
  ``cable_weld`` (mjEQ_WELD; relpose = the holder frame seen from the last capsule, fixed by
  the geometry, so it does not depend on the layout). A MuJoCo weld is a soft constraint whose
  stiffness is normalised by the (tiny) effective inertia of the cable's end, so it is made as
  hard as MuJoCo allows: time constant clamped to 2 timesteps (``refsafe``), impedance
  solimp = (0.9999, 0.9999): at rest its residual is ~1e-8 m and ~1e-5 rad for the paper's
  cable. It must see the holder's velocity (a body driven through joints or an arm, not a mocap
  body, which has none in MuJoCo and makes the weld lag ~2 timesteps x speed).
  :func:`end_gap` measures the residual; the plants turn a large one into a strain failure.
* Sites: ``cable_n0`` .. ``cable_n{M}`` at the M+1 nodes (``cable_n{M}`` is the tip, the end of
  the last capsule) and ``cable_hold`` on ``holder`` where the tip should be.

Frames. The *gripper frame* of an end has its origin at the cable end, x along the cable
(leaving end 1, arriving at end 2) and z normal to the cable plane. By default ``parent``'s and
``holder``'s body frames *are* the gripper frames; otherwise pass ``root_pose`` / ``tip_pose``
(the gripper frame expressed in that body). Each capsule body's frame has its origin at its
first node and x along the capsule, so body k+1 sits at (l_k, 0, 0) in body k.

Bending stiffness. The joints sit at the nodes between capsules, a distance ``l_j`` apart
(:attr:`ChainParams.joint_spacing`); each joint stands for the bending of the length ``l_j``
around it. With EI = E * pi * d^4 / 64 (Young's modulus E, diameter d) the joint spring is::

    bending_law = "continuum":  k_j = E * pi * d^4 / 64 / l_j        (N m / rad)
    bending_law = "paper":      k_j = 3 * E * pi * d^4 / 64 / l_j    (like eq. 35)

The paper's torsion spring is k_b = 3 * Y * pi * d^4 / 64 / l_s (eq. 35, Y = E, l_s = L/(N-1)
the spacing of its N points); "paper" uses the same factor 3 with the chain's joint spacing in
place of l_s. "continuum" is the discretisation of a continuum rod (moment = EI * curvature,
curvature = joint angle / l_j), so a chain with it converges to the elastica as M grows.
Each joint's k_j is multiplied by ``joint_factors[j]`` (per-joint mismatch). MuJoCo's ball
joint spring is isotropic: the same k_j resists in-plane bending, out-of-plane bending and
twist (a real rod has twist stiffness GJ = EI / (1 + nu), about 0.77 EI; irrelevant in-plane).

Rest shape. ``rest_angles`` (rad, one per joint, about +z) are built into the body frames: body
k is rotated by its rest angle in body k-1, so the ball joints' spring reference
(``qpos_spring`` = identity quaternion) *is* the rest shape. The initial shape is then a joint
configuration: :func:`set_shape` writes it into ``data.qpos`` (joints found by name).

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
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from mjcable.core.geometry import resample_by_arclength, wrap_angle

BENDING_LAWS = ("continuum", "paper")
END_TREATMENTS = ("paper", "corrected", "grasp")

#: Frequency of the first clamped-clamped bending mode: omega_1 = BETA1**2 sqrt(EI/(rho L^4)).
_BETA1 = 4.730040744862704


@dataclass(frozen=True)
class ChainParams:
    """Everything :func:`add_chain` needs. Build it from a task with :meth:`from_task` (applies
    the task's ``[plant]`` table) or from a :class:`~mjcable.core.task.Cable` with
    :meth:`from_cable`.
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
    #: stable at millisecond timesteps, and it makes the weld at end 2 stiff (see the module doc).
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
    friction: float = 0.3  # sliding friction of the capsules (used only with contacts)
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
        base = dict(
            length=cable.length,
            diameter=cable.diameter,
            youngs_modulus=cable.youngs_modulus,
            linear_density=cable.linear_density,
        )
        base.update(overrides)
        return cls(**base)

    @classmethod
    def from_task(cls, task: Any, **overrides: Any) -> ChainParams:
        """:meth:`from_cable` plus the task's ``[plant]`` mismatch mapped onto the chain's joints.

        * ``joint_factors`` = ``task.plant.joint_factors(M - 1)`` (bending_scale times a
          per-joint scatter drawn from the task's seed, one draw per chain joint);
        * ``natural_curvature`` is the rest angle per joint of the task's N-point model, i.e. a
          rest curvature kappa0 = natural_curvature / l_s; each chain joint gets
          kappa0 * l_j, the same curvature.
        """
        params = cls.from_cable(task.cable, **overrides)
        plant = task.plant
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
            "joint_damping_Nms_per_rad": float(np.mean(self.joint_damping)),
            "joint_armature_kgm2": self.joint_armature,
            "rest_angle_rad": float(np.mean(self.rest_angle_array)),
            "gravcomp": self.gravcomp,
        }


@dataclass(frozen=True)
class ChainHandles:
    """Names of what :func:`add_chain` created (valid in any model compiled from the spec)."""

    prefix: str
    params: ChainParams
    bodies: tuple[str, ...]  # M capsule bodies, root first
    joints: tuple[str, ...]  # M - 1 ball joints; joints[j] sits at node j + 1
    node_sites: tuple[str, ...]  # M + 1 node sites, node 0 (end 1) .. node M (tip, end 2)
    hold_site: str | None  # site on the holder where the tip must be (None: free tip)
    weld: str | None  # the weld equality (None: free tip)
    #: Initial joint angles (rad, relative to straight) from the `points` given to add_chain.
    initial_angles: tuple[float, ...] = field(default=(), repr=False)

    @property
    def root_body(self) -> str:
        return self.bodies[0]

    @property
    def tip_site(self) -> str:
        return self.node_sites[-1]


# ---------------------------------------------------------------------------------------------
# Building


def _quat_z(angle: float) -> np.ndarray:
    return np.array([math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)])


def pose_inverse(pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse (position, quaternion) of a rigid transform."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(quat, dtype=float))
    p = np.zeros(3)
    mujoco.mju_rotVecQuat(p, -np.asarray(pos, dtype=float), inv)
    return p, inv


def add_chain(
    spec: mujoco.MjSpec,
    parent: Any,
    params: ChainParams,
    points: np.ndarray | None = None,
    *,
    end_angles: tuple[float, float] | None = None,
    holder: str | None = None,
    prefix: str = "cable",
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0),
    root_pose: tuple[np.ndarray, np.ndarray] | None = None,
    tip_pose: tuple[np.ndarray, np.ndarray] | None = None,
) -> ChainHandles:
    """Add the cable chain to `spec` under `parent` (an ``MjsBody``) and return its names.

    `points` (K, 2), optional: a planar polyline (any frame, e.g. the task's initial N points)
    whose shape becomes :attr:`ChainHandles.initial_angles` (see :func:`layout_angles`; the end
    capsules along `end_angles`, the grippers' phi, default the polyline's end chords);
    call :func:`set_shape` after compiling to put the chain in it (until then, after
    ``mj_resetData``, the chain is in its rest shape). `holder`: name of the body that holds
    end 2; the last capsule is welded to it. None leaves the tip free (a cantilever).
    `root_pose` / `tip_pose`: (pos, quat) of end 1's / end 2's gripper frame in `parent` /
    `holder` (default: identity). The chain lies in the z = 0 plane of end 1's gripper frame;
    that frame's z must point *up* out of the task plane (world +z when task (x, y) = world
    (x, y)), otherwise turning angles change sign and the shape is mirrored. E.g. for a flange
    whose z points down into the table, 5 cm above the grip point:
    ``root_pose = ([0, 0, 0.05], [0, 1, 0, 0])`` (half a turn about x).

    The holder's velocity must be part of the dynamics (a body moved through joints, e.g. an arm,
    or driven by qpos *and* qvel); with a mocap holder the weld lags ~2 timesteps x speed.
    """
    p = params
    lengths = p.segment_lengths
    radius = 0.5 * p.diameter
    rest = p.rest_angle_array
    stiffness = p.joint_stiffness
    damping, armature = p.joint_damping, p.joint_armature
    bodies, joints, sites = [], [], []
    body = parent
    for k in range(p.segments):
        name = f"{prefix}_b{k}"
        if k == 0:
            pos, quat = (np.zeros(3), np.array([1.0, 0, 0, 0])) if root_pose is None else root_pose
        else:
            pos, quat = np.array([lengths[k - 1], 0.0, 0.0]), _quat_z(rest[k - 1])
        body = body.add_body(name=name, pos=list(pos), quat=list(quat))
        body.gravcomp = p.gravcomp
        _set_inertia(body, p.linear_density * lengths[k], lengths[k], radius)
        if k > 0:
            jname = f"{prefix}_j{k}"
            body.add_joint(
                name=jname,
                type=mujoco.mjtJoint.mjJNT_BALL,
                stiffness=float(stiffness[k - 1]),
                damping=float(damping[k - 1]),
                armature=armature,
            )
            joints.append(jname)
        body.add_geom(
            name=f"{prefix}_g{k}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, 0.0, float(lengths[k]), 0.0, 0.0],
            size=[radius, 0.0, 0.0],
            mass=p.linear_density * lengths[k],
            contype=p.contype,
            conaffinity=p.conaffinity,
            friction=[p.friction, 0.005, 0.0001],
            rgba=list(rgba),
        )
        sname = f"{prefix}_n{k}"
        body.add_site(name=sname, pos=[0.0, 0.0, 0.0], size=[0.6 * radius, 0, 0], group=4)
        sites.append(sname)
        bodies.append(name)
    tip = f"{prefix}_n{p.segments}"
    body.add_site(name=tip, pos=[float(lengths[-1]), 0.0, 0.0], size=[0.6 * radius, 0, 0], group=4)
    sites.append(tip)

    hold_site = weld = None
    if holder is not None:
        hold_body = find_body(spec, holder)
        if hold_body is None:
            raise ValueError(f"add_chain: no body named {holder!r} to hold end 2")
        tpos, tquat = (np.zeros(3), np.array([1.0, 0, 0, 0])) if tip_pose is None else tip_pose
        hold_site = f"{prefix}_hold"
        hold_body.add_site(
            name=hold_site, pos=list(tpos), quat=list(tquat), size=[radius, 0, 0], group=4
        )
        # relpose = holder frame seen from the last capsule's frame:
        # capsule -> tip node (l_last, 0, 0) -> inverse(tip frame in holder).
        ipos, iquat = pose_inverse(np.asarray(tpos, float), np.asarray(tquat, float))
        rel_pos = ipos + np.array([lengths[-1], 0.0, 0.0])
        weld = f"{prefix}_weld"
        eq = spec.add_equality(name=weld)
        eq.type = mujoco.mjtEq.mjEQ_WELD
        eq.objtype = mujoco.mjtObj.mjOBJ_BODY
        eq.name1 = bodies[-1]
        eq.name2 = holder
        data = np.zeros(len(eq.data))
        data[3:6] = rel_pos
        data[6:10] = iquat
        data[10] = 1.0  # torquescale
        eq.data = data
        eq.solref = [p.weld_timeconst, 1.0]
        eq.solimp = list(p.weld_solimp)

    initial = (
        ()
        if points is None
        else tuple(float(a) for a in joint_angles(layout_angles(p, points, end_angles)))
    )
    return ChainHandles(
        prefix=prefix,
        params=p,
        bodies=tuple(bodies),
        joints=tuple(joints),
        node_sites=tuple(sites),
        hold_site=hold_site,
        weld=weld,
        initial_angles=initial,
    )


def make_planar(
    spec: mujoco.MjSpec, handles: ChainHandles, end_pitch: bool = True
) -> tuple[str, ...]:
    """Keep the chain in its plane: each ball joint becomes a hinge about the plane normal
    (body z; same stiffness, damping, armature), so the cable cannot buckle out of the plane.

    Out of the plane the chain is then rigid, and held at both ends (rigidly at end 1, by the
    weld at end 2) it closes a stiff loop between the grippers: a 0.3 mm height difference
    between two arms' tool points, or a 1.6 mrad pitch of one, has to go into the weld (seen on
    bmdeform-tc1 with the arms: the tip 1.02 mm out of the plane, the weld open by 1.3 mm). So
    the end capsules also get a pitch hinge each (about body y, the joint stiffness
    of the chain's first joint): the chain tilts as a near-rigid body to meet both grippers, a
    mechanism with no buckling mode (the chain between the two pitch hinges stays rigid out of
    the plane). With ideal grippers these hinges stay at zero. `end_pitch=False` leaves them
    out (a cable on a table: the table holds it in the plane and carries its weight, which the
    pitch hinges would otherwise have to). Returns the pitch joints' names. Call before
    compiling."""
    for name in handles.joints:
        joint = spec.joint(name)
        joint.type = mujoco.mjtJoint.mjJNT_HINGE
        joint.axis = [0.0, 0.0, 1.0]
    p = handles.params
    pitch: list[str] = []
    for body_name in (handles.bodies[0], handles.bodies[-1]) if end_pitch else ():
        name = f"{body_name}_pitch"
        find_body(spec, body_name).add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 1.0, 0.0],
            stiffness=float(p.joint_stiffness[0]),
            damping=float(p.joint_damping[0]),
            armature=p.joint_armature,
        )
        pitch.append(name)
    return tuple(pitch)


def find_body(spec: mujoco.MjSpec, name: str) -> Any:
    """The ``MjsBody`` called `name`, or None (``spec.body`` on MuJoCo 4, ``find_body`` on 3)."""
    finder = getattr(spec, "body", None)
    if not callable(finder):
        finder = spec.find_body
    return finder(name)


def _set_inertia(body: Any, mass: float, length: float, radius: float) -> None:
    """Solid-cylinder inertia of one capsule, about its centre (explicit, so the chain's mass is
    exactly rho * L whatever the scene's compiler settings)."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (length**2 / 12.0 + radius**2 / 4.0)
    body.mass = mass
    body.ipos = [0.5 * length, 0.0, 0.0]
    body.inertia = [axial, transverse, transverse]
    body.iquat = [1.0, 0.0, 0.0, 0.0]  # MuJoCo 3.2 leaves it unset
    if hasattr(body, "explicitinertial"):
        body.explicitinertial = True


# ---------------------------------------------------------------------------------------------
# Layout: a planar polyline -> capsule directions


def layout_angles(
    params: ChainParams,
    points: np.ndarray,
    end_angles: tuple[float, float] | None = None,
    *,
    tol: float = 1e-12,
) -> np.ndarray:
    """(M,) directions of the capsules that lay the chain along `points` (K >= 2, any planar
    frame, absolute angles in that frame).

    The end capsules point along `end_angles` (default: the polyline's first and last chords,
    i.e. the grippers' phi of :func:`~mjcable.core.geometry.poses_from_shape`); the interior ones
    start from the polyline resampled at the chain's node arc lengths and are corrected, by the
    smallest change (Gauss-Newton, minimum norm), so that the chain's tip lands exactly on the
    polyline's last point. Raises ValueError if the ends are farther apart than the chain spans.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError("layout_angles: expected a (K >= 2, 2) array of finite points")
    lengths = params.segment_lengths
    if end_angles is None:
        d1, d2 = pts[1] - pts[0], pts[-1] - pts[-2]
        end_angles = (math.atan2(d1[1], d1[0]), math.atan2(d2[1], d2[0]))
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = chord.sum()
    s_nodes = np.concatenate([[0.0], np.cumsum(lengths)]) * (total / params.length)
    s_pts = np.concatenate([[0.0], np.cumsum(chord)])
    ref = np.stack([np.interp(s_nodes, s_pts, pts[:, i]) for i in range(2)], axis=1)
    d = np.diff(ref, axis=0)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    theta[0] = end_angles[0] + 2 * np.pi * np.round((theta[0] - end_angles[0]) / (2 * np.pi))
    theta = theta[0] + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(theta)))])
    theta[-1] = theta[-2] + wrap_angle(end_angles[1] - theta[-2])
    target = pts[-1] - pts[0]
    ref_inner = theta[1:-1].copy()
    for _ in range(50):
        tip = (lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)).sum(axis=0)
        r = target - tip
        if np.linalg.norm(r) <= tol * params.length:
            break
        inner = theta[1:-1]
        jac = np.stack([-lengths[1:-1] * np.sin(inner), lengths[1:-1] * np.cos(inner)])  # (2, M-2)
        jjt = jac @ jac.T + 1e-12 * params.length**2 * np.eye(2)
        # Minimum-norm step towards the reference that satisfies the linearised closure.
        rhs = r + jac @ (inner - ref_inner)
        theta[1:-1] = ref_inner + jac.T @ np.linalg.solve(jjt, rhs)
    tip = (lengths[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)).sum(axis=0)
    gap = float(np.linalg.norm(target - tip))
    if gap > 1e-6 * params.length:
        raise ValueError(
            f"layout_angles: cannot lay a {params.length:.4g} m chain with these end angles "
            f"between points {np.linalg.norm(target):.4g} m apart (closure gap {gap * 1e3:.3f} mm)"
        )
    return theta


def joint_angles(theta: np.ndarray) -> np.ndarray:
    """(M-1,) turning angle at each joint from (M,) capsule directions."""
    return wrap_angle(np.diff(theta))


# ---------------------------------------------------------------------------------------------
# Runtime helpers (model/data level; joints and sites are found by name)


def set_shape(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    handles: ChainHandles,
    points: np.ndarray | None = None,
    *,
    angles: np.ndarray | None = None,
) -> None:
    """Put the chain in a shape: joint turning angles `angles` (M-1,), or those that lay it
    along `points`, or (neither given) :attr:`ChainHandles.initial_angles`. Writes the ball
    joints' qpos (relative to the rest angles built into the bodies), zeroes their qvel; call
    ``mj_forward`` afterwards."""
    if angles is None:
        if points is not None:
            angles = joint_angles(layout_angles(handles.params, points))
        elif handles.initial_angles:
            angles = np.asarray(handles.initial_angles)
        else:
            angles = handles.params.rest_angle_array
    angles = np.asarray(angles, dtype=float)
    rest = handles.params.rest_angle_array
    if angles.shape != rest.shape:
        raise ValueError(f"set_shape: expected {rest.size} joint angles, got {angles.shape}")
    for name, a, a0 in zip(handles.joints, angles, rest, strict=True):
        j = model.joint(name)
        data.qpos[j.qposadr[0] : j.qposadr[0] + 4] = _quat_z(a - a0)
        data.qvel[j.dofadr[0] : j.dofadr[0] + 3] = 0.0


def node_site_ids(model: mujoco.MjModel, handles: ChainHandles) -> np.ndarray:
    """(M+1,) site ids of the nodes in `model` (resolve once, reuse for speed)."""
    return np.array([model.site(name).id for name in handles.node_sites])


def chain_points(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles, ids: np.ndarray | None = None
) -> np.ndarray:
    """(M+1, 2) world (x, y) of the chain's nodes, end 1 first (valid after mj_forward/mj_step).

    Task coordinates are world x, y: both MuJoCo plants put the task plane at a world z = const.
    """
    if ids is None:
        ids = node_site_ids(model, handles)
    return data.site_xpos[ids, :2].copy()


def measure(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    handles: ChainHandles,
    n: int,
    ids: np.ndarray | None = None,
) -> np.ndarray:
    """(n, 2) points evenly spaced by arc length along the chain's node polyline (the task's N
    measured points; node 0 and the tip are kept exactly)."""
    return resample_by_arclength(chain_points(model, data, handles, ids), n)


def plane_deviation(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles, ids: np.ndarray | None = None
) -> float:
    """Largest distance (m) of a node from the plane z = 0 of the root capsule's frame (end 1's
    gripper plane)."""
    if ids is None:
        ids = node_site_ids(model, handles)
    root = model.body(handles.root_body).id
    normal = data.xmat[root].reshape(3, 3)[:, 2]
    rel = data.site_xpos[ids] - data.xpos[root]
    return float(np.max(np.abs(rel @ normal)))


def end_gap(
    model: mujoco.MjModel, data: mujoco.MjData, handles: ChainHandles
) -> tuple[float, float]:
    """(distance m, angle rad) between the chain's tip frame and where its holder holds it: the
    weld's residual, 0 for an ideal grip. (0, 0) for a free tip."""
    if handles.hold_site is None:
        return 0.0, 0.0
    tip = model.site(handles.tip_site).id
    hold = model.site(handles.hold_site).id
    dist = float(np.linalg.norm(data.site_xpos[tip] - data.site_xpos[hold]))
    r_rel = data.site_xmat[tip].reshape(3, 3).T @ data.site_xmat[hold].reshape(3, 3)
    cos = np.clip(0.5 * (np.trace(r_rel) - 1.0), -1.0, 1.0)
    return dist, float(math.acos(cos))


#: Amplitude (rad per joint) of :func:`imperfection`.
IMPERFECTION = 1e-5


def imperfection(params: ChainParams, angles: np.ndarray) -> np.ndarray:
    """`angles` plus, where the chain is exactly straight (all angles below 1e-9 rad), tiny
    joint angles in the shape of the first clamped-clamped buckling mode's
    curvature, cos(2 pi s / L), amplitude :data:`IMPERFECTION` (about a micrometre of shape).

    A perfectly straight simulated cable that is pushed together never buckles: nothing breaks
    its symmetry, and the compression goes into the end weld instead (seen: 4 mm of weld gap on
    a straight task). A real cable is never perfectly straight; this stands for that, and makes
    it buckle the same way every run (toward +y when the cable runs along +x)."""
    angles = np.asarray(angles, dtype=float)
    if np.abs(angles).max(initial=0.0) >= 1e-9:
        return angles
    s = np.cumsum(params.segment_lengths)[:-1]
    return angles + IMPERFECTION * np.cos(2.0 * np.pi * s / params.length)
