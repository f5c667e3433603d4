"""Planners: measured points in, the next end-effector poses out.

A planner is built from a :class:`PlannerContext` (what the robot side knows: N, l_s, which
end-effector coordinates it may move, the velocity bounds and the control period) and never sees
the plant. Each control step the runner calls ``plan(measured, poses, profile)`` with the cable's
measured points (N, 2), the poses it commanded last (2, 3) and the current intermediate profile
(N, 2); the planner returns the next poses, with every coordinate within eta * dt of the last
and the setup's fixed coordinates unchanged (the runner checks both).

To add a planner, write one module with a subclass of :class:`~mjcable.planners.base.Planner`
(its optional hooks have defaults) and add one line to :data:`PLANNERS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from mjcable.core.task import Task
from mjcable.errors import ConfigError
from mjcable.planners.base import Planner

if TYPE_CHECKING:  # scipy.linalg, which boxls imports, is slow to import
    from mjcable.planners.boxls import ActiveSetMemory

PLANNERS: dict[str, str] = {
    "paper": "mjcable.planners.paper:PaperPlanner",
    "equilibrium": "mjcable.planners.equilibrium:EquilibriumPlanner",
    "route": "mjcable.planners.route:RoutePlanner",
    "jacobian": "mjcable.planners.jacobian:JacobianPlanner",
}

#: Table 1 of the paper: 0.03 m/s and 0.08 rad/s for each end-effector.
DEFAULT_ETA = (0.03, 0.03, 0.08, 0.03, 0.03, 0.08)


@dataclass(frozen=True)
class PlannerContext:
    """Everything a planner may know. No cable stiffness, mass or damping."""

    n: int
    l_s: float
    dof: np.ndarray  # (2, 3) bool: the coordinates the planner may move
    eta: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_ETA))  # (6,) per second
    dt: float = 0.01  # control period, s
    q: float = 100.0  # Q = q * identity (Table 1)
    alpha: float = 0.5  # length-term weight (Table 1)
    #: The runner's limit on one stage, s (it ends a stage then, busy or not); None: no limit
    #: known. A planner with a long manoeuvre in a stage ends it before.
    stage_timeout_s: float | None = None

    @classmethod
    def from_task(cls, task: Task, **overrides: Any) -> PlannerContext:
        return cls(n=task.cable.points, l_s=task.cable.segment_length, dof=task.dof, **overrides)

    @property
    def step_bound(self) -> np.ndarray:
        """(2, 3) largest |dg| per control step: eta * dt, zero where the setup fixes it."""
        return np.where(self.dof, np.asarray(self.eta).reshape(2, 3) * self.dt, 0.0)

    @cached_property
    def free_bounds(self) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
        """What :func:`bounded_step` needs every control step, computed once (a context is
        never changed): the indices of the free coordinates of the flattened poses (None where
        all six are free), their step bounds, and +1 and -1 for each."""
        bound = self.step_bound.ravel()
        free = np.flatnonzero(bound > 0)
        ones = np.ones(free.size)
        for a in (free, ones):
            a.setflags(write=False)
        bound = bound[free]
        bound.setflags(write=False)
        minus = -ones
        minus.setflags(write=False)
        return (None if free.size == bound.size == 6 else free), bound, ones, minus


def planner_names() -> list[str]:
    return list(PLANNERS)


def make_planner(name: str, context: PlannerContext, **options: Any) -> Planner:
    """Build the planner `name`: a built-in (:data:`PLANNERS`), an entry point of the group
    ``mjcable.planners``, or ``package.module:Class`` (a :class:`Planner` subclass)."""
    from mjcable.plugins import resolve

    cls = resolve(name, PLANNERS, "mjcable.planners", "--planner", Planner)
    return cls(context, **options)


def check_planner_options(name: str, options: dict[str, Any]) -> None:
    """ConfigError unless the planner `name` takes every key of `options` and accepts its
    value (it is built once on a small context; the built-in planners' own checks name the
    option, a plugin's refusal is passed on as it words it)."""
    import inspect

    from mjcable.plugins import resolve

    cls = resolve(name, PLANNERS, "mjcable.planners", "--planner", Planner)
    parameters = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    for key in options:
        if not takes_any and (key not in parameters or key in ("self", "context")):
            raise ConfigError(f"--planner-option {key}: the {name} planner has no such option")
    if options:
        context = PlannerContext(n=10, l_s=0.05, dof=np.ones((2, 3), bool))
        try:
            cls(context, **options)
        except (TypeError, ValueError, ArithmeticError) as exc:
            raise ConfigError(f"--planner-option: the {name} planner refused them: {exc}") from None


_box_lsq = None  # mjcable.planners.boxls.box_lsq, once bounded_step has run


def bounded_step(
    context: PlannerContext,
    jac: np.ndarray,
    residual: np.ndarray,
    reg: float,
    memory: ActiveSetMemory | None = None,
) -> np.ndarray:
    """Shared per-step problem over the free pose coordinates, |dg| <= eta * dt:

        min ||residual + J dg||^2 + reg * mean(diag(Js^T Js)) ||x||^2,   x = dg / (eta dt),

    i.e. a Levenberg-Marquardt damping `reg`, relative to the Jacobian Js in units of one
    step's bound, so metres and radians are weighed alike. `jac` is (rows, 6). Returns dg as
    (2, 3). A planner that solves this every control step passes its own `memory` (one per
    kind of problem it solves): the solver then starts from the bounds the last step held,
    which changes the time taken, not the answer."""
    global _box_lsq
    if _box_lsq is None:  # imported on first use: scipy.linalg is slow to import
        from mjcable.planners.boxls import box_lsq as _box_lsq
    free, bound, ones, minus_ones = context.free_bounds
    if free is None:  # every coordinate free: no column selection, the same numbers in the
        # same (Fortran) layout as jac[:, free] gives, which the sums and products below follow
        scaled = np.multiply(jac, bound, order="F")
    elif not free.size:
        return np.zeros((2, 3))
    else:
        scaled = jac[:, free] * bound
    columns = np.add.reduce(scaled * scaled, axis=0)  # np.sum(..., axis=0)
    damping = reg * (float(columns.sum()) / columns.size)  # their mean
    x = bound * _box_lsq(scaled, -residual, minus_ones, ones, damping, memory)
    if free is None:
        return x.reshape(2, 3)
    dg = np.zeros(6)
    dg[free] = x
    return dg.reshape(2, 3)
