"""The project's own exceptions. Each carries a message meant for one line on a terminal."""


class MjcableError(Exception):
    """Base class: anything the command line reports as a clean one-line error (exit code 2)."""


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


class PlannerFailure(MjcableError):
    """A planner cannot go on (its shape model found no equilibrium, a plan could not be made):
    the run ends with `success: false` and this as its reason."""


class RunFailure(Exception):
    """A run ended without success for a reason worth reporting (stored as result['reason'])."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


class PlantFailure(RunFailure):
    """The simulated plant cannot go on: diverged, overstretched, an unreachable IK target."""
