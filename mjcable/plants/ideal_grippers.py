"""What the two MuJoCo plants with ideal grippers share (:class:`IdealGripperPlant`): the
``mujoco`` capsule chain (:mod:`mjcable.plants.mujoco_cable`) and the ``mujoco-flex`` rod
(:mod:`mjcable.plants.mujoco_flex`).

- Each gripper is a body ``grip{e}`` with three joints (slide x, slide y, hinge z: its qpos is
  the pose g = (x, y, phi) less the body's ``qpos0`` pose) and a large mass (100 kg), driven
  kinematically: before every physics step its qpos is set to the linearly interpolated
  commanded pose and its qvel to the commanded velocity, so the simulated cable sees the
  grippers' true motion.
- ``move(target, duration)`` runs ``max(1, round(duration / timestep))`` steps, so ``time``
  counts whole steps. Angles are interpolated the short way round (their difference wrapped to
  (-pi, pi]); afterwards :meth:`~IdealGripperPlant.poses` returns ``target`` itself.
- MuJoCo's auto-reset on bad accelerations is disabled so that a divergence is reported, not
  hidden: a MuJoCo warning or a non-finite state after a move raises
  ``PlantFailure("diverged: ...")``, and after a failure moves are refused with the same reason.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from mjcable.core.geometry import wrap_angle
from mjcable.core.task import Task
from mjcable.errors import ConfigError, PlantFailure
from mjcable.plants import Option, checked_target
from mjcable.plants.base import Plant

GRIPPER_MASS = 100.0  # kg; the cable's reaction barely moves it, and it is reset every step

#: The options both plants take.
TIMESTEP = Option(float, 0.0, 0.01, low_open=True)
MAX_STRAIN = Option(float, 0.0, low_open=True)
DAMPING = Option(float, 0.0, optional=True)

_WARNINGS = {
    "mjWARN_BADQACC": "non-finite or huge acceleration",
    "mjWARN_BADQVEL": "non-finite or huge velocity",
    "mjWARN_BADQPOS": "non-finite or huge position",
    "mjWARN_CONTACTFULL": "contact buffer full",
    "mjWARN_CNSTRFULL": "constraint buffer full",
    "mjWARN_INERTIA": "bad inertia",
    "mjWARN_BADCTRL": "bad control",
}


def number(name: str, value: Any, lower: float = 0.0, strict: bool = True) -> float:
    """`value` as a float, or ConfigError naming `name` unless it is a finite number above
    `lower` (at least `lower` where not `strict`)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name}: expected a finite number, got {value!r}")
    if value < lower or (strict and value == lower):
        raise ConfigError(
            f"{name}: expected a number {'>' if strict else '>='} {lower}, got {value!r}"
        )
    return float(value)


def count(name: str, value: Any, lower: int = 3) -> int:
    """`value`, or ConfigError naming `name` unless it is an integer >= `lower`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lower:
        raise ConfigError(f"{name}: expected an integer >= {lower}, got {value!r}")
    return value


def choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """`value`, or ConfigError naming `name` unless it is one of `choices`."""
    if value not in choices:
        raise ConfigError(f"{name}: expected one of {', '.join(choices)}, got {value!r}")
    return value


def flag(name: str, value: Any) -> bool:
    """`value`, or ConfigError naming `name` unless it is true or false."""
    if not isinstance(value, bool):
        raise ConfigError(f"{name}: expected true or false, got {value!r}")
    return value


def disable_autoreset(opt: Any) -> None:
    """Turn off MuJoCo's silent reset on bad accelerations (where this MuJoCo has one)."""
    autoreset = getattr(mujoco.mjtDisableBit, "mjDSBL_AUTORESET", None)
    if autoreset is not None:
        opt.disableflags |= int(autoreset)


def add_gripper(spec: mujoco.MjSpec, e: int, pos: list[float]) -> Any:
    """The world body ``grip{e}`` at `pos` with joints ``grip{e}_x``, ``_y`` (slides) and
    ``_phi`` (hinge about z), of mass :data:`GRIPPER_MASS`."""
    body = spec.worldbody.add_body(name=f"grip{e}", pos=pos)
    body.add_joint(name=f"grip{e}_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    body.add_joint(name=f"grip{e}_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    body.add_joint(name=f"grip{e}_phi", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    body.mass = GRIPPER_MASS
    body.inertia = [1.0, 1.0, 1.0]
    body.ipos = [0.0, 0.0, 0.0]  # MuJoCo 3.2 leaves ipos and iquat unset
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    if hasattr(body, "explicitinertial"):
        body.explicitinertial = True
    return body


class IdealGripperPlant(Plant):
    """Base of the MuJoCo plants whose cable ends are held by two kinematically driven gripper
    bodies (see the module docstring). A subclass builds ``self.model`` and ``self.data`` with
    :func:`add_gripper`, calls :meth:`_bind_grippers`, and implements :meth:`_check` (which
    starts with :meth:`_check_state`)."""

    #: Whether a divergence message explains MuJoCo's warning in words.
    EXPLAIN_WARNINGS = True

    model: mujoco.MjModel
    data: mujoco.MjData

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float:
        """Every move lasts a whole number of physics steps."""
        return float(options.get("timestep", 0.002))

    def __init__(self, task: Task, *, timestep: float, max_strain: float):
        self.task = task
        self.timestep = number("timestep", timestep)
        self.max_strain_limit = number("max_strain", max_strain)
        #: Each gripper's qpos is its pose less this (its body's pose in ``qpos0``).
        self._offset = np.zeros((2, 3))
        self._steps = 0
        self._failure: str | None = None
        self._max_plane = 0.0
        self._max_strain = 0.0

    def _bind_grippers(self) -> None:
        """Find the grippers' qpos and dof addresses in the compiled model."""
        m = self.model
        self._qadr = np.array(
            [[m.joint(f"grip{e}_{c}").qposadr[0] for c in ("x", "y", "phi")] for e in (1, 2)]
        )
        self._vadr = np.array(
            [[m.joint(f"grip{e}_{c}").dofadr[0] for c in ("x", "y", "phi")] for e in (1, 2)]
        )
        # Each gripper's three joints are consecutive (one body): views of its qpos and qvel
        # are set in place every step (no new array per access).
        assert np.all(np.diff(self._qadr, axis=1) == 1) and np.all(np.diff(self._vadr, axis=1) == 1)
        d = self.data
        self._qpos_views = [d.qpos[a : a + 3] for a in self._qadr[:, 0]]
        self._qvel_views = [d.qvel[a : a + 3] for a in self._vadr[:, 0]]

    def _set_grippers(self, poses: np.ndarray, velocity: np.ndarray) -> None:
        self.data.qpos[self._qadr] = poses - self._offset
        self.data.qvel[self._vadr] = velocity

    # -- protocol ------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since construction (whole steps)."""
        return self._steps * self.timestep

    def poses(self) -> np.ndarray:
        return self._poses.copy()

    def move(self, target: np.ndarray, duration: float) -> None:
        if self._failure is not None:
            raise PlantFailure(self._failure)
        target = checked_target(target, duration)
        dt = self.timestep
        steps = max(1, round(duration / dt))
        start = self._drive
        delta = target - self._poses
        delta[:, 2] = wrap_angle(target[:, 2] - self._drive[:, 2])  # the short way round
        end = start + delta
        velocity = delta / (steps * dt)
        m, d = self.model, self.data
        path = (start - self._offset) + delta * (np.arange(steps) / steps)[:, None, None]
        (q1, q2), (v1, v2) = self._qpos_views, self._qvel_views
        v_1, v_2 = velocity
        step = mujoco.mj_step
        for k in range(steps):
            q1[:], q2[:] = path[k]
            v1[:], v2[:] = v_1, v_2
            step(m, d)
        d.qpos[self._qadr] = end - self._offset  # the commanded poses (the integrator: ~1e-12)
        self._steps += steps
        self._drive = end
        self._poses = target
        self._update_positions()
        self._check()

    def _update_positions(self) -> None:
        """Bring the positions :meth:`_check` and :meth:`measure` read up to date with qpos."""
        mujoco.mj_kinematics(self.model, self.data)

    # -- health --------------------------------------------------------------------------------

    def _fail(self, reason: str) -> None:
        self._failure = reason
        raise PlantFailure(reason)

    def _when(self) -> str:
        return f"at t = {self.time:.3f} s (step {self._steps})"

    def _check_state(self) -> None:
        """Fail on any MuJoCo warning or a non-finite state."""
        d = self.data
        when = self._when()
        for i in range(len(d.warning)):
            w = d.warning[i]
            if w.number > 0:
                name = mujoco.mjtWarning(i).name
                what = f"{_WARNINGS.get(name, 'warning')}, " if self.EXPLAIN_WARNINGS else ""
                self._fail(
                    f"diverged: MuJoCo {name} ({what}{w.number} times, last info {w.lastinfo}) "
                    f"{when}"
                )
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            self._fail(f"diverged: non-finite MuJoCo state {when}")

    def _check(self) -> None:
        """The plant's health after a move (:meth:`_check_state`, then its own limits)."""
        self._check_state()
