"""The plant base class: what every plant implements, and its optional hooks with defaults.

A plant holds a cable, takes end-effector poses and returns the measured points. It is built
from a task (``Plant(task, **options)``), starts holding the task's initial shape at the poses
that shape implies (:func:`mjcable.core.geometry.poses_from_shape`), and is driven by :meth:`move`.
It never sees the planner.

Subclasses implement :meth:`measure`, :meth:`poses`, :meth:`move` and :meth:`diagnostics` and
keep :attr:`time`. Optional, with defaults here: :attr:`OPTIONS` (the keywords the plant takes,
checked before it is built), :meth:`check_resources` (files it needs), :meth:`check_task`
(tasks it cannot hold), :meth:`time_step` (its
simulation step), :meth:`statics` (its own quasi-static model, for the oracle) and
:meth:`render` (a picture, for videos).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np


class Plant:
    """Base class of every plant (see the module docstring)."""

    #: name -> :class:`mjcable.plants.Option`: the keywords this plant takes. None: the plant
    #: checks its options itself.
    OPTIONS: ClassVar[dict[str, Any] | None] = None

    #: Simulated seconds since construction.
    time: float = 0.0

    @classmethod
    def check_resources(cls) -> None:
        """Raise an MjcableError naming what is missing (e.g. a robot model on disk), before
        anything runs. Default: nothing needed."""

    @classmethod
    def check_task(cls, task: Any) -> None:
        """Raise a :class:`~mjcable.errors.TaskError` naming the field if this plant cannot hold
        `task` (e.g. a shape beyond its arms' reach), before anything runs. Default: any task
        that loads."""

    @classmethod
    def time_step(cls, options: dict[str, Any]) -> float | None:
        """The simulation step (s) a move lasts a whole number of, with `options`; None where
        any duration works."""
        return None

    def measure(self) -> np.ndarray:
        """The cable's N points (N, 2), metres, in the task plane. A fresh array."""
        raise NotImplementedError

    def poses(self) -> np.ndarray:
        """The end-effector poses (2, 3) the cable ends are actually held at now."""
        raise NotImplementedError

    def move(self, target: np.ndarray, duration: float) -> None:
        """Drive both ends from their current commanded poses to `target` (2, 3), linearly in
        time, over `duration` simulated seconds, then return. Raises
        :class:`~mjcable.errors.PlantFailure` if the simulation diverges or a pose cannot be
        reached."""
        raise NotImplementedError

    def diagnostics(self) -> dict[str, Any]:
        """Plain-data health figures for result.json (e.g. largest strain, plane deviation)."""
        return {}

    def statics(self) -> Any:
        """The plant's own quasi-static model (a :class:`~mjcable.cables.shape_model.ElasticaModel`,
        its stiffness scatter and discretisation), where it has one: the oracle uses it.
        Default: None."""
        return None

    def render(self, width: int, height: int, overlays: dict[str, np.ndarray]) -> Any:
        """An RGB image (height, width, 3) of the scene with `overlays` (desired, profile) drawn,
        or None where the plant cannot render (default)."""
        return None
