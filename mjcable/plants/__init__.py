"""Plants: anything that holds a cable, takes end-effector poses and returns the measured points.

A plant is built from a task (`Plant(task, **options)`), starts holding the task's initial shape
at the poses that shape implies (:func:`mjcable.geometry.poses_from_shape`), and is driven by
:meth:`Plant.move`. It never sees the planner, and the planner never sees it: the runner passes
measured points one way and poses the other.

To add a plant, write one module with a class that follows :class:`Plant` and add one line to
:data:`PLANTS`.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mjcable.task import Task

#: name -> "module:Class". Imported lazily so the mass-spring plant needs no MuJoCo.
PLANTS: dict[str, str] = {
    "mass-spring": "mjcable.plants.mass_spring:MassSpringPlant",
    "mujoco": "mjcable.plants.mujoco_cable:MujocoCablePlant",
    "mujoco-iiwa": "mjcable.plants.mujoco_iiwa:MujocoIiwaPlant",
}


@runtime_checkable
class Plant(Protocol):
    """What the runner needs from a simulated cable held by two end-effectors."""

    #: Simulated seconds since construction.
    time: float

    def measure(self) -> np.ndarray:
        """The cable's N points (N, 2), metres, in the task plane. A fresh array."""

    def poses(self) -> np.ndarray:
        """The end-effector poses (2, 3) the cable ends are actually held at now."""

    def move(self, target: np.ndarray, duration: float) -> None:
        """Drive both ends from their current commanded poses to `target` (2, 3), linearly in
        time, over `duration` simulated seconds, then return. Raises
        :class:`~mjcable.errors.PlantFailure` if the simulation diverges or a pose cannot be
        reached."""

    def diagnostics(self) -> dict[str, Any]:
        """Plain-data health figures for result.json (e.g. largest strain, plane deviation)."""

    # Optional: ``statics() -> ElasticaModel | None``, the plant's own quasi-static model
    # (its stiffness scatter, its discretisation) where it has one. The batch uses it for the
    # oracle: the best error poses give on this plant without stretching the cable.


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


def plant_names() -> list[str]:
    return list(PLANTS)


def make_plant(name: str, task: Task, **options: Any) -> Plant:
    """Build the plant `name` for `task`: a built-in (:data:`PLANTS`), an entry point of the
    group ``mjcable.plants``, or ``package.module:Class``. Unknown names raise ConfigError."""
    from mjcable.plugins import resolve

    cls = resolve(name, PLANTS, "mjcable.plants", "--model")
    return cls(task, **options)
