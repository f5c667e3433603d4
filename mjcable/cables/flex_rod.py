"""MuJoCo's own 1-D flex rod, built from a cable's E, d, rho and L with :mod:`mujoco`'s
``MjSpec``: :class:`RodParams`, :func:`add_rod` and the model-level helpers. The
``mujoco-flex`` plant (:mod:`mjcable.plants.mujoco_flex`) holds it with two ideal grippers.

MuJoCo 4 removed ``<composite type="cable">`` and the ``elasticity.cable`` plugin; their
successor is a 1-D flex (``<flex dim="1">``, what ``<flexcomp dim="1">`` expands to) with
``<elasticity young=...>``: a *discrete elastic rod* (Bergou et al. 2008).

The rod (MuJoCo 4.0.1, as documented in its XML reference under flex/elasticity and as measured
in ``tests/test_mujoco_flex.py``)
------------------------------------------------------------------------------------------------
* Vertices v_0 .. v_n at arc lengths s_i = i h, h = L / n (``elements`` = n). Each free vertex is
  a body with three world-axis slide joints and the lumped mass rho h (rho h / 2 at a free end).
* Bending: every interior vertex between edges of rest lengths l_0, l_1 stores the energy
  k |kb - kb_0|^2 with k = E I / (l_0 + l_1), kb = 2 e_0 x e_1 / (|e_0||e_1| + e_0 . e_1) the
  discrete curvature binormal (|kb| = 2 tan(theta / 2) for a turning angle theta) and
  I = pi r^4 / 4 = pi d^4 / 64 from the flex radius r = d / 2. For small angles this is the
  hinge spring 2 E I / (l_0 + l_1), i.e. E I / h inside the rod: the continuum law.
* Stretch: MuJoCo's rod has none ("stretching is not included"); the edges are kept at their
  rest length by the flex's edge equality (``mjEQ_FLEX``), a soft constraint with the hardest
  impedance MuJoCo allows and the time constant ``edge_timeconst`` (default a tenth of a
  timestep: the ``discrete`` integrator keeps equality rows stable at any time constant). Its
  residual is the plant's strain: measured on bmdeform-tc4 under the equilibrium planner,
  1.5e-5 at most (with 2 timesteps, 1.5e-3: the rod's end lags a gripper that starts to move).
* Damping: the flex's Rayleigh coefficient b (s): the bending force gets b times its own
  stiffness times the velocity (Kelvin-Voigt). Default b = sqrt(2) / omega_1, omega_1 the first
  clamped-clamped bending mode: the first mode at zeta = 0.71, the same quasi-static choice as
  the capsule chain's joints (:attr:`mjcable.cables.chain_params.ChainParams.retardation_time`).
* Mass: lumped, rho h per free vertex (rho h / 2 at a free end); the clamped vertices ride
  with their gripper.
* Integrator: rod elasticity is supported only by ``discrete`` (implicit in position and
  velocity, inside the constraint solve; Newton solver) or explicit ``Euler`` / ``RK4``;
  ``implicit`` and ``implicitfast`` refuse it. The plant uses ``discrete`` with Newton.
* Torsion: a raw flex without twist joints has none for a straight rest shape; a planar rod
  needs none. Poisson's ratio (``poisson``, 0.3) enters only MuJoCo's torsion constants.
* The rest shape is the rod's geometry in ``qpos0``: the rod is built straight along +x and
  then put into the initial shape. (A curved ``qpos0`` is kept as rest curvature, but MuJoCo
  4.0.1 then switches to "hinge pair" records whose in-plane forces differ from the documented
  k |kb - kb_0|^2 by up to 13 % of the largest force (measured against that energy's
  gradient, 8 elements, in-plane displacements), so natural curvature is not offered.)

End treatments (the clamp: the gripper fixes the end point and the end tangent)
------------------------------------------------------------------------------
* ``"corrected"`` (default): a ghost vertex a tiny distance ``GHOST * h`` behind v_0 (beyond
  v_n) rides with the gripper together with v_0 (v_n). The clamp vertex then bends with
  k = E I / (h + GHOST h), i.e. the hinge 2 E I / h of the half cell [0, h/2] it stands for:
  the ends of the cells tile [0, L] and the shape converges at second order (``mjcable
  validate``, 10-80 elements: fitted orders 1.9-2.1; at 20 elements a small tip load's
  deflection +0.125 %, a large one's tip 0.027 % of L, omega_1 -0.21 %).
* ``"paper"``: v_0 and v_1 (v_{n-1} and v_n) ride with the gripper: the first edge is rigid,
  like the paper's eqs. 6-7 and the ``mujoco`` plant's default ends (first order: -7.4 % on
  the small tip load at 20 elements).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from mjcable.cables.chain_layout import IMPERFECTION, layout_angles
from mjcable.core.geometry import wrap_angle
from mjcable.core.task import Task
from mjcable.errors import TaskError

END_TREATMENTS = ("corrected", "paper")

#: Length of the ghost edge behind a clamped end, in units of h (see the module docstring). The
#: clamp's hinge is 2 E I / (h (1 + GHOST)): 1e-3 costs a first-order error of 7.5e-5 of a
#: tip deflection at 20 elements (measured), 1e-6 nothing measurable.
GHOST = 1e-6

#: Impedance of the edge-length equality: as hard as MuJoCo allows (the default 0.9-0.95 lets
#: a compressed 20-element rod shorten by 0.5 %; this: 1e-5).
EDGE_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)

#: omega_1 = BETA1^2 sqrt(EI / (rho L^4)) of the clamped-clamped rod.
_BETA1 = 4.730040744862704
_BENDING_RECORD = 10  # MuJoCo 4: values per 1-D bending record in mjModel.flex_bending
_BENDING_K = 4  # index of the stiffness k in a record


@dataclass(frozen=True)
class RodParams:
    """Everything :func:`add_rod` needs (SI units)."""

    length: float
    diameter: float
    youngs_modulus: float
    linear_density: float
    elements: int = 20
    end_treatment: str = "corrected"
    #: Rayleigh damping coefficient b (s); None: sqrt(2) / omega_1 (see the module docstring).
    damping: float | None = None
    #: Multipliers of each bending vertex's stiffness, in rod order; None: all 1.
    bending_factors: tuple[float, ...] | None = None
    #: Time constant (s) of the edge-length equality (the plant: a tenth of its timestep).
    edge_timeconst: float = 2e-4
    poisson: float = 0.3

    def __post_init__(self) -> None:
        for name in ("length", "diameter", "youngs_modulus", "linear_density", "edge_timeconst"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"RodParams.{name}: expected a number > 0, got {value!r}")
        if isinstance(self.elements, bool) or not isinstance(self.elements, int):
            raise ValueError(f"RodParams.elements: expected an integer, got {self.elements!r}")
        if self.elements < 3:
            raise ValueError(f"RodParams.elements: expected an integer >= 3, got {self.elements}")
        if self.end_treatment not in END_TREATMENTS:
            raise ValueError(
                f"RodParams.end_treatment: expected one of {', '.join(END_TREATMENTS)}, "
                f"got {self.end_treatment!r}"
            )
        if self.damping is not None and not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"RodParams.damping: expected a number >= 0, got {self.damping!r}")
        if self.bending_factors is not None:
            f = np.asarray(self.bending_factors, float)
            if f.shape != (self.bending_vertices,) or not np.all(np.isfinite(f) & (f > 0)):
                raise ValueError(
                    f"RodParams.bending_factors: expected {self.bending_vertices} numbers > 0"
                )

    @classmethod
    def from_cable(cls, cable: Any, **overrides: Any) -> RodParams:
        return cls(**{**cable.material(), **overrides})

    @classmethod
    def from_task(cls, task: Task, **overrides: Any) -> RodParams:
        """:meth:`from_cable` plus the task's ``[plant]`` mismatch (see the module docstring);
        a nonzero natural curvature raises TaskError."""
        params = cls.from_cable(task.cable, **overrides)
        plant = task.mismatch
        if plant.natural_curvature != 0.0:
            raise TaskError(
                task.source,
                "plant.natural_curvature",
                "not supported by the mujoco-flex plant (MuJoCo 4.0.1's curved rest rods do not "
                "follow its documented bending law); use 0",
            )
        if plant.bending_scale == 1.0 and plant.stiffness_scatter == 0.0:
            return params
        factors = plant.joint_factors(params.bending_vertices)
        return replace(params, bending_factors=tuple(float(x) for x in factors))

    @property
    def spacing(self) -> float:
        """h = L / n, the rest length of every edge (ghost edges aside)."""
        return self.length / self.elements

    @property
    def ghost(self) -> bool:
        return self.end_treatment == "corrected"

    @property
    def bending_vertices(self) -> int:
        """Vertices that store bending energy with both ends clamped: n - 1 interior ones, plus
        v_0 and v_n with ghost vertices (a cantilever's free v_n stores none)."""
        return self.elements + 1 if self.ghost else self.elements - 1

    @property
    def bending_rigidity(self) -> float:
        """E I = E pi d^4 / 64, N m^2."""
        return self.youngs_modulus * math.pi * self.diameter**4 / 64.0

    @property
    def first_mode_frequency(self) -> float:
        """omega_1 (rad/s) of the clamped-clamped continuum rod."""
        ei, rho, length = self.bending_rigidity, self.linear_density, self.length
        return _BETA1**2 * math.sqrt(ei / (rho * length**4))

    @property
    def rayleigh(self) -> float:
        """The flex's Rayleigh damping coefficient b (s)."""
        if self.damping is not None:
            return float(self.damping)
        return math.sqrt(2.0) / self.first_mode_frequency

    def reference(self) -> np.ndarray:
        """(n + 1, 2) rest positions of v_0 .. v_n: from the origin along +x."""
        s = np.arange(self.elements + 1) * self.spacing
        return np.c_[s, np.zeros_like(s)]

    def describe(self) -> dict[str, Any]:
        return {
            "elements": self.elements,
            "end_treatment": self.end_treatment,
            "spacing_m": self.spacing,
            "bending_rigidity_Nm2": self.bending_rigidity,
            "rayleigh_damping_s": self.rayleigh,
            "edge_timeconst_s": self.edge_timeconst,
        }


@dataclass(frozen=True)
class RodHandles:
    """Names and indices of what :func:`add_rod` created."""

    prefix: str
    params: RodParams
    flex: str
    #: Body name of each of v_0 .. v_n (a gripper's name for a clamped vertex).
    vertex_bodies: tuple[str, ...]
    #: Index of v_0 in the flex's vertex list (1 with a ghost vertex in front).
    first: int
    equality: str


def add_rod(
    spec: mujoco.MjSpec,
    params: RodParams,
    start: str,
    end: str | None = None,
    *,
    prefix: str = "rod",
    rgba: tuple[float, float, float, float] = (0.85, 0.45, 0.1, 1.0),
) -> RodHandles:
    """Add the rod to `spec`: clamped at v_0 to the body `start`, and at v_n to `end` (None: a
    free tip). In ``qpos0`` `start` must sit at the world origin and `end` at the rest position
    of v_n (``params.reference()[-1]``), both unrotated: the rod's rest shape is its ``qpos0``
    geometry, straight along +x. The free vertices become world bodies ``{prefix}_v{i}`` with
    slide joints ``{prefix}_v{i}_x/_y/_z`` (three world axes: MuJoCo's fastest flex path; two
    are 25 % faster per step but the flex solve warns of ill-conditioning from 40 elements on);
    the edge-length equality is ``{prefix}_edges``."""
    p = params
    n, h = p.elements, p.spacing
    ref = p.reference()
    ghost = GHOST * h
    end_pos = ref[-1]
    held = 2 if p.end_treatment == "paper" else 1  # vertices fixed in each gripper
    names: list[str] = []
    local: list[np.ndarray] = []
    bodies: list[str] = []
    radius = 0.5 * p.diameter
    if p.ghost:
        names.append(start)
        local.append(np.array([-ghost, 0.0, 0.0]))
    for i in range(n + 1):
        if i < held:
            body, pos = start, np.r_[ref[i], 0.0]
        elif end is not None and i > n - held:
            body, pos = end, np.r_[ref[i] - end_pos, 0.0]
        else:
            body = f"{prefix}_v{i}"
            mass = p.linear_density * h * (0.5 if (end is None and i == n) else 1.0)
            _add_vertex_body(spec, body, ref[i], mass, radius)
            pos = np.zeros(3)
        names.append(body)
        local.append(pos)
        bodies.append(body)
    if p.ghost and end is not None:
        names.append(end)
        local.append(np.array([ghost, 0.0, 0.0]))
    flex = spec.add_flex()
    flex.name = prefix
    flex.dim = 1
    flex.radius = radius
    flex.vertbody = names
    flex.vert = [float(x) for v in local for x in v]
    flex.elem = [j for k in range(len(names) - 1) for j in (k, k + 1)]
    flex.young = p.youngs_modulus
    flex.poisson = p.poisson
    flex.damping = p.rayleigh
    flex.contype = 0
    flex.conaffinity = 0
    flex.rgba = list(rgba)
    eq = spec.add_equality(name=f"{prefix}_edges")
    eq.type = mujoco.mjtEq.mjEQ_FLEX
    eq.name1 = prefix
    eq.solref = [p.edge_timeconst, 1.0]
    eq.solimp = list(EDGE_SOLIMP)
    return RodHandles(
        prefix=prefix,
        params=p,
        flex=prefix,
        vertex_bodies=tuple(bodies),
        first=1 if p.ghost else 0,
        equality=f"{prefix}_edges",
    )


def _add_vertex_body(
    spec: mujoco.MjSpec, name: str, at: np.ndarray, mass: float, radius: float
) -> None:
    """A free vertex: the world body `name` at (x, y) `at` with slide joints along the three world
    axes."""
    b = spec.worldbody.add_body(name=name, pos=[float(at[0]), float(at[1]), 0.0])
    b.mass = mass
    b.inertia = [mass * radius**2] * 3  # irrelevant: slide joints only
    b.ipos = [0.0, 0.0, 0.0]
    b.iquat = [1.0, 0.0, 0.0, 0.0]
    b.explicitinertial = True
    for axis, c in zip(np.eye(3), "xyz", strict=True):
        b.add_joint(name=f"{name}_{c}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)


def bending_stiffness(model: mujoco.MjModel, flex: int = 0) -> np.ndarray:
    """View (records,) of the stiffness k of each bending vertex of a 1-D flex in
    ``model.flex_bending`` (MuJoCo 4: a count, then records [v0, v1, v2, -1, k, ...] of 10);
    writes go to the model. Raises RuntimeError if the layout is not the documented one."""
    adr = int(model.flex_bendingadr[flex])
    count = int(round(model.flex_bending[adr]))
    block = model.flex_bending[adr + 1 : adr + 1 + _BENDING_RECORD * count]
    if block.size != _BENDING_RECORD * count or count == 0:
        raise RuntimeError("unexpected mjModel.flex_bending layout for a 1-D flex")
    records = block.reshape(count, _BENDING_RECORD)
    if not np.all(records[:, 3] == -1.0):
        raise RuntimeError("flex_bending: expected single-hinge records (a straight rest rod)")
    return records[:, _BENDING_K]


def scale_bending(model: mujoco.MjModel, factors: np.ndarray, flex: int = 0) -> None:
    """Multiply each bending vertex's stiffness (and so its Kelvin-Voigt damping) in place."""
    k = bending_stiffness(model, flex)
    f = np.asarray(factors, float)
    if f.shape != k.shape:
        raise ValueError(f"scale_bending: expected {k.size} factors, got {f.shape}")
    adr = int(model.flex_bendingadr[flex]) + 1
    idx = adr + _BENDING_RECORD * np.arange(k.size) + _BENDING_K
    model.flex_bending[idx] = model.flex_bending[idx] * f


def rod_vertices(model: mujoco.MjModel, data: mujoco.MjData, handles: RodHandles) -> np.ndarray:
    """(n + 1, 3) world positions of v_0 .. v_n (valid after mj_forward / mj_step)."""
    adr = (
        int(model.flex_vertadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, handles.flex)])
        + handles.first
    )
    return data.flexvert_xpos[adr : adr + handles.params.elements + 1].copy()


def layout(params: RodParams, points: np.ndarray) -> np.ndarray:
    """(n + 1, 2) vertex positions with every edge exactly h long, laying the rod along the
    polyline `points` (K, 2) from its first point to its last, the end edges along the
    polyline's end chords (:func:`mjcable.cables.chain_layout.layout_angles`). Raises ValueError
    if the ends are farther apart than the rod spans."""
    like = SimpleNamespace(
        length=params.length, segment_lengths=np.full(params.elements, params.spacing)
    )
    theta = layout_angles(like, np.asarray(points, float))
    steps = params.spacing * np.c_[np.cos(theta), np.sin(theta)]
    return np.asarray(points, float)[0] + np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def imperfection(points: np.ndarray) -> np.ndarray:
    """`points` (n + 1, 2), or, where they lie exactly on a line (every turning angle below
    1e-9 rad), the same with turning angles 1e-5 cos(2 pi s / L) added: the first
    clamped-clamped buckling mode, as :func:`mjcable.cables.chain_layout.imperfection` gives the
    chain (about 2 micrometres of shape). A perfectly straight rod pushed together never
    buckles: its edges give instead (measured on bmdeform-tc1, ends 1 cm closer: strain 2.1 %,
    no buckle; with this, it bows 45 mm to its left at strain < 0.1 %), the same way every run."""
    pts = np.asarray(points, float)
    chords = np.diff(pts, axis=0)
    theta = np.arctan2(chords[:, 1], chords[:, 0])
    if np.abs(wrap_angle(np.diff(theta))).max(initial=0.0) >= 1e-9:
        return pts
    h = np.linalg.norm(chords, axis=1).mean()
    s = np.arange(len(pts)) * h
    length = s[-1]
    # w(s) = A (1 - cos(2 pi s / L)) turns by w'' h = IMPERFECTION cos(2 pi s / L) per vertex
    amplitude = IMPERFECTION * length**2 / (4.0 * math.pi**2 * h)
    w = amplitude * (1.0 - np.cos(2.0 * np.pi * s / length))
    normal = np.array([-math.sin(theta[0]), math.cos(theta[0])])
    return pts + w[:, None] * normal
