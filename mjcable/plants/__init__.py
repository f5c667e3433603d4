"""Plants: anything that holds a cable, takes end-effector poses and returns the measured points.

A plant is built from a task (`Plant(task, **options)`), starts holding the task's initial shape
at the poses that shape implies (:func:`mjcable.core.geometry.poses_from_shape`), and is driven by
:meth:`Plant.move`. It never sees the planner, and the planner never sees it: the runner passes
measured points one way and poses the other.

To add a plant, write one module with a subclass of :class:`~mjcable.plants.base.Plant` (its
optional hooks have defaults) and add one line to :data:`PLANTS`, or name it as
``package.module:Class`` (:mod:`mjcable.plugins`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjcable.core.task import Task
from mjcable.errors import ConfigError
from mjcable.plants.base import Plant

#: name -> "module:Class". Imported lazily so the mass-spring plant needs no MuJoCo.
PLANTS: dict[str, str] = {
    "mass-spring": "mjcable.plants.mass_spring:MassSpringPlant",
    "mujoco": "mjcable.plants.mujoco_cable:MujocoCablePlant",
    "mujoco-iiwa": "mjcable.plants.mujoco_iiwa:MujocoIiwaPlant",
    "mujoco-flex": "mjcable.plants.mujoco_flex:MujocoFlexPlant",
}


def checked_target(target: np.ndarray, duration: float) -> np.ndarray:
    """The checks every :meth:`Plant.move` starts with: `target` as a float (2, 3) array, finite
    (else PlantFailure "diverged: ..."), and a finite `duration` >= 0 (else ValueError)."""
    from mjcable.errors import PlantFailure

    target = np.array(target, dtype=float)
    if target.shape != (2, 3):
        raise ValueError(f"target must have shape (2, 3), got {target.shape}")
    if not np.isfinite(target).all():
        raise PlantFailure(f"diverged: non-finite target poses {target.tolist()}")
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f"duration must be a finite number >= 0, got {duration!r}")
    return target


@dataclass(frozen=True)
class Option:
    """One keyword a plant takes: its kind (``bool``, ``int``, ``float``, ``str`` or ``None``
    for any value, e.g. a settings object), a closed range ``[low, high]`` (``low_open``:
    ``low`` itself excluded) or a set of `choices`, and whether ``None`` is allowed."""

    kind: type | None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False

    def describe(self) -> str:
        if self.choices:
            return f"one of {', '.join(self.choices)}"
        if self.kind is bool:
            return "true or false"
        what = {int: "a whole number", float: "a number", str: "a string"}.get(self.kind, "")
        if not what:
            return "any value"
        if self.low is not None and self.high is not None:
            return f"{what} in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"
        if self.low is not None:
            return f"{what} {'>' if self.low_open else '>='} {self.low:g}"
        return what

    def accepts(self, value: Any) -> bool:
        if value is None:
            return self.optional
        if self.kind is None:
            return True
        if self.choices:
            return isinstance(value, str) and value in self.choices
        if self.kind is bool or isinstance(value, bool):
            return self.kind is bool and isinstance(value, bool)
        if self.kind is str:
            return isinstance(value, str)
        allowed = (int,) if self.kind is int else (int, float)
        if not isinstance(value, allowed) or not math.isfinite(value):
            return False
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return self.high is None or value <= self.high


#: The segments of a MuJoCo chain: fewer cannot follow a bent cable, more exceed MuJoCo's body
#: tree depth (about 1000) long before that and cost minutes per simulated second.
SEGMENTS = Option(int, 4, 200)

#: Plant options that have their own command-line flag (named in error messages).
_FLAGS = {"segments": "--segments", "solver": "--solver"}


def plant_class(name: str) -> type[Plant]:
    """The class of plant `name` (see :func:`make_plant`). Unknown names, and classes that are
    not :class:`~mjcable.plants.base.Plant` subclasses, raise ConfigError."""
    from mjcable.plugins import resolve

    return resolve(name, PLANTS, "mjcable.plants", "--model", Plant)


def check_plant_options(name: str, options: dict[str, Any]) -> None:
    """Check `options` against the ``OPTIONS`` the plant class declares (name -> :class:`Option`)
    before anything is built: an unknown name or a bad value raises one ConfigError naming the
    option and what it takes. A plugin plant without ``OPTIONS`` checks them itself."""
    declared: dict[str, Option] | None = plant_class(name).OPTIONS
    if declared is None:
        return
    for key, value in options.items():
        flag = _FLAGS.get(key, f"--plant-option {key}")
        if key not in declared:
            raise ConfigError(
                f"{flag}: the {name} model has no option {key!r} (it takes: {', '.join(declared)})"
            )
        if not declared[key].accepts(value):
            raise ConfigError(f"{flag}: expected {declared[key].describe()}, got {value!r}")


def plant_options_for(name: str, options: dict[str, Any]) -> dict[str, Any]:
    """The part of `options` that plant `name` declares (all of them for a plant that declares
    none): a batch over several plants passes each one the options it takes."""
    declared = plant_class(name).OPTIONS
    if declared is None:
        return dict(options)
    return {key: value for key, value in options.items() if key in declared}


def check_options_for_plants(names: list[str], options: dict[str, Any]) -> None:
    """Check `options` for a run or batch over plants `names`: each option must be taken by at
    least one of them (else one ConfigError naming the flag), and each plant's share must be
    valid (:func:`check_plant_options`)."""
    if len(names) == 1:
        check_plant_options(names[0], options)
        return
    for key in options:
        if not any(key in plant_options_for(name, {key: None}) for name in names):
            flag = _FLAGS.get(key, f"--plant-option {key}")
            takes = "; ".join(
                f"{name} takes {', '.join(plant_class(name).OPTIONS or ()) or 'none'}"
                for name in names
            )
            raise ConfigError(f"{flag}: none of these models has the option {key!r} ({takes})")
    for name in names:
        check_plant_options(name, plant_options_for(name, options))


def plant_renders(name: str) -> bool:
    """Whether plant `name` draws pictures (it overrides :meth:`Plant.render`), for videos."""
    return plant_class(name).render is not Plant.render


def check_plant_resources(name: str) -> None:
    """What plant `name` needs besides its options (e.g. a robot model on disk), checked before
    anything runs; raises an MjcableError naming the problem (``check_resources`` classmethod)."""
    plant_class(name).check_resources()


def check_plant_task(name: str, task: Task) -> None:
    """Whether plant `name` can hold `task` (``check_task`` classmethod); raises TaskError."""
    plant_class(name).check_task(task)


def plant_time_step(name: str, options: dict[str, Any]) -> float | None:
    """The simulation step of plant `name` with `options` (a move lasts a whole number of
    them), or None where the plant does not say (``time_step`` classmethod)."""
    step = plant_class(name).time_step(options)
    return None if step is None else float(step)


def plant_names() -> list[str]:
    return list(PLANTS)


def make_plant(name: str, task: Task, **options: Any) -> Plant:
    """Build the plant `name` for `task`: a built-in (:data:`PLANTS`), an entry point of the
    group ``mjcable.plants``, or ``package.module:Class``. Unknown names and options the plant
    does not declare raise ConfigError."""
    check_plant_options(name, options)
    return plant_class(name)(task, **options)
