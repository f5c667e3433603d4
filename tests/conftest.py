"""Shared fixtures: small tasks built in code, and the Menagerie location for the arm tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from mjcable.core.task import task_from_dict

REPO = Path(__file__).resolve().parents[1]
TASKS = REPO / "tasks"
SHARED_MENAGERIE = REPO.parent / "shared" / "menagerie"
#: The quasi-static test plant (tests/qs_plant.py) as a plugin name (mjcable.plugins): tests run
#: it by this name without registering it in mjcable.plants.PLANTS.
QUASI_STATIC = "qs_plant:QuasiStaticPlant"

# The arm tests load the KUKA iiwa 14 from the shared Menagerie copy when there is one (CI and
# these machines cannot clone the Menagerie); off-screen rendering uses Mesa's EGL on the CPU.
if "MJCABLE_MENAGERIE" not in os.environ and SHARED_MENAGERIE.is_dir():
    os.environ["MJCABLE_MENAGERIE"] = str(SHARED_MENAGERIE)
os.environ.setdefault("MUJOCO_GL", "egl")


def require_menagerie():
    """The Menagerie's iiwa14.xml, or skip the test (fail it under CI, which has the Menagerie)
    with the error that says how to fix it."""
    from mjcable import menagerie
    from mjcable.errors import MenagerieNotFound

    try:
        return menagerie.iiwa14_xml()
    except MenagerieNotFound as exc:
        if os.environ.get("CI"):
            pytest.fail(f"the iiwa tests need the Menagerie under CI: {exc}")
        pytest.skip(str(exc))


def straight(n: int, length: float, y: float = 0.0) -> list[list[float]]:
    return [[length * i / (n - 1), y] for i in range(n)]


def task_dict(**changes) -> dict:
    """A valid straight-cable BMDeform task as a dict; keyword changes replace top-level keys."""
    n, length = 10, 0.7
    data = {
        "name": "unit",
        "setup": "BMDeform",
        "description": "a test task",
        "cable": {
            "length": length,
            "points": n,
            "diameter": 0.004,
            "youngs_modulus": 100e6,
            "damping": 25.0,
            "linear_density": 0.02,
        },
        "shape": {"initial": straight(n, length), "desired": straight(n, length, 0.01)},
    }
    data.update(changes)
    return data


@pytest.fixture
def straight_task():
    return task_from_dict(task_dict(), "<test>")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
