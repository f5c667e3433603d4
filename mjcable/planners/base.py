"""The planner base class: what every planner implements, and its optional hooks with defaults.

A planner is built from a :class:`~mjcable.planners.PlannerContext` and never sees the plant.
The runner calls, in this order:

0. :meth:`Planner.perceive` on every measurement (default: occluded points filled in);
1. :meth:`Planner.reset` with the measured shape after the initial settle and the commanded poses;
2. :meth:`Planner.profiles` once: the intermediate profiles the run goes through, stage by stage
   (default: Algorithm 1 of the paper, :func:`mjcable.core.path.generate_path`, from the task's
   initial to its desired shape; a planner that plans its own path overrides it);
3. :meth:`Planner.plan` every control period, with the current profile;
   after each, :meth:`Planner.busy` (default False): True suspends the runner's stall rule;
4. :meth:`Planner.diagnostics` at the end (plain data for result.json; default: nothing).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjcable.core.path import generate_path
from mjcable.perception import fill_missing


class Planner:
    """Base class of every planner. Subclasses implement :meth:`plan` and usually :meth:`reset`."""

    def reset(self, measured: np.ndarray, poses: np.ndarray) -> None:
        """Start a run from this measured shape (N, 2) and these commanded poses (2, 3)."""

    def profiles(
        self, initial: np.ndarray, desired: np.ndarray, l_s: float, lam: float | None
    ) -> list[np.ndarray]:
        """The intermediate profiles (each (N, 2); the last is `desired`). Default: Algorithm 1
        from the task's `initial` shape, with step `lam` (None: 0.5 l_s)."""
        return generate_path(initial, desired, l_s, lam)

    def perceive(self, seen: np.ndarray) -> np.ndarray:
        """What :meth:`reset` and :meth:`plan` get as `measured`, from what the shape sensor
        returned (:mod:`mjcable.perception`: noisy points, occluded ones as NaN rows). Default:
        each missing point filled by linear interpolation along the cable."""
        return fill_missing(seen)

    def plan(self, measured: np.ndarray, poses: np.ndarray, profile: np.ndarray) -> np.ndarray:
        """The next commanded poses (2, 3), each coordinate within eta * dt of `poses`."""
        raise NotImplementedError

    def busy(self) -> bool:
        """True while the planner runs a manoeuvre whose progress the tracked error does not
        show within the runner's stall window (e.g. a dither that lets a cable on a table relax):
        the runner's stall rule waits; its stage timeout does not. Default: False."""
        return False

    def diagnostics(self) -> dict[str, Any]:
        """Plain-data figures for result.json (e.g. how often the planner re-synchronised)."""
        return {}
