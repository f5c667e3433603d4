"""The project's exceptions, all rooted in :class:`MjcableError`. Each carries a message meant
for one line on a terminal.

Two families matter to callers:

- bad input (:class:`TaskError`, :class:`ConfigError`, :class:`MenagerieNotFound`): raised before
  anything runs; the command line prints the message and exits with code 2;
- a run that cannot go on (:class:`RunFailure`: :class:`PlantFailure`, :class:`PlannerFailure`,
  and a shape model's :class:`EquilibriumNotFound`): the runner ends the run with
  ``success: false`` and the message as its ``reason``.
"""


class MjcableError(Exception):
    """Base class of every exception the project raises on purpose. Reaching the command line,
    it is reported as one line (exit code 2)."""


class TaskError(MjcableError):
    """A task file (or a task built in code) is invalid. The message names file and field."""

    def __init__(self, source: str, field: str, message: str):
        self.source = source
        self.field = field
        super().__init__(f"{source}: {field}: {message}" if field else f"{source}: {message}")


class ConfigError(MjcableError):
    """A bad option value (command line or keyword argument). The message names the option."""


class MenagerieNotFound(MjcableError):
    """The KUKA iiwa 14 model could not be found (no MJCABLE_MENAGERIE, no robot_descriptions)."""


class RunFailure(MjcableError):
    """A run ended without success for a reason worth reporting (stored as result['reason'])."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


class PlantFailure(RunFailure):
    """The simulated plant cannot go on: diverged, overstretched, an unreachable IK target."""


class PlannerFailure(RunFailure):
    """A planner cannot go on (a plan could not be made): the run ends with `success: false`
    and this as its reason."""


class EquilibriumNotFound(MjcableError, RuntimeError):
    """A shape model's Newton method did not converge (the poses are out of reach, or the branch
    ended). Planners and the oracle catch it where a miss is an answer; a run it ends reports
    ``planner: shape model failed (...)``."""
