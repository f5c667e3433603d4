"""Every exception the package defines derives from MjcableError, and the runner ends a run with
`success: false` only for the project's run failures and numerical breakdowns: a bug propagates.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from conftest import REPO

import mjcable
from mjcable.core.task import load_task
from mjcable.errors import (
    ConfigError,
    EquilibriumNotFound,
    MenagerieNotFound,
    MjcableError,
    PlannerFailure,
    PlantFailure,
    RunFailure,
    TaskError,
)
from mjcable.planners.base import Planner
from mjcable.runner import RunConfig, run_task

OPTIONAL = {"mjcable.experiments.ray_engine"}  # needs the `ray` extra


def _defined_exceptions() -> list[type]:
    found = []
    for info in pkgutil.walk_packages(mjcable.__path__, "mjcable."):
        if info.name in OPTIONAL or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == info.name:
                found.append(cls)
    return found


def test_every_exception_of_the_package_is_an_mjcable_error():
    defined = _defined_exceptions()
    names = {cls.__name__ for cls in defined}
    assert {"TaskError", "RunFailure", "EquilibriumNotFound", "PathRejected"} <= names
    assert [cls for cls in defined if not issubclass(cls, MjcableError)] == []


def test_the_two_families():
    for cls in (TaskError, ConfigError, MenagerieNotFound):
        assert not issubclass(cls, RunFailure)
    for cls in (PlantFailure, PlannerFailure):
        assert issubclass(cls, RunFailure)
    assert PlannerFailure("no plan").reason == "no plan"


class _Raises(Planner):
    """A planner whose first plan raises the exception it was given."""

    error: BaseException

    def __init__(self, context):
        self.context = context

    def plan(self, measured, current, profile):
        raise type(self).error


def _run(monkeypatch, error: BaseException):
    import mjcable.runner as runner

    planner = type("P", (_Raises,), {"error": error})
    monkeypatch.setattr(runner, "make_planner", lambda name, context, **o: planner(context))
    return run_task(load_task(REPO / "tasks" / "bideform-tc1.toml"), RunConfig(settle_s=0.0))


@pytest.mark.parametrize(
    ("error", "reason"),
    [
        (PlannerFailure("stuck"), "planner: stuck"),
        (PlantFailure("diverged: x"), "diverged: x"),
        (EquilibriumNotFound("no branch"), "planner: shape model failed (no branch)"),
        (np.linalg.LinAlgError("singular"), "error: LinAlgError: singular"),
    ],
)
def test_run_failures_end_the_run_with_their_reason(monkeypatch, error, reason):
    result = _run(monkeypatch, error)
    assert result.summary["success"] is False and result.summary["reason"] == reason


@pytest.mark.parametrize("error", [ValueError("a bug"), KeyError("a bug"), TypeError("a bug")])
def test_a_bug_propagates_instead_of_becoming_a_failed_run(monkeypatch, error):
    with pytest.raises(type(error)):
        _run(monkeypatch, error)
