"""Where the package's own data lies: the MJCF models, the shipped tasks, the published benchmarks.

They are package data (``mjcable/data/``), found through :mod:`importlib.resources`, so they
are there whether the package is a repository checkout, an editable install or a wheel in
``site-packages``. The repository root keeps the short names (``tasks/``, ``models/``,
``benchmarks/``) as links to these folders.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mjcable.errors import ConfigError


def data_dir() -> Path:
    """The folder ``mjcable/data`` of the installed package, as a file-system path."""
    root = resources.files("mjcable") / "data"
    # MuJoCo and the task loader need real files; a zipped install has none to give them.
    if not isinstance(root, Path) or not root.is_dir():
        raise ConfigError(f"mjcable's package data is not on the file system ({root})")
    return root


def models_dir() -> Path:
    """The MJCF folder: ``scene.xml``, ``gripper.xml``, ``demo.xml`` (the iiwa is not here)."""
    return data_dir() / "models"


def tasks_dir() -> Path:
    """The 18 shipped tasks."""
    return data_dir() / "tasks"


def benchmarks_dir() -> Path:
    """The published benchmark sets, one folder each with its ``tasks/``."""
    return data_dir() / "benchmarks"


def shipped_task(name: str) -> Path:
    """The shipped task file ``name`` (a stem such as ``bideform-tc2``, or a file name)."""
    path = tasks_dir() / (name if name.endswith(".toml") else f"{name}.toml")
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in tasks_dir().glob("*.toml")))
        raise ConfigError(f"no shipped task {name!r} (known: {known})")
    return path


def default_tasks() -> Path:
    """The task folder ``reproduce`` and ``compare`` use without ``--tasks``: ``./tasks`` when
    the working folder has one (a checkout, or a user's own set), else the shipped tasks."""
    local = Path("tasks")
    return local if local.is_dir() else tasks_dir()
