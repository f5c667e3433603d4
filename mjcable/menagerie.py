"""Where the KUKA iiwa 14 model of the MuJoCo Menagerie comes from, found at run time.

The model is third-party data and is never copied into this repository. :func:`iiwa14_xml`
looks, in order, at

1. ``$MJCABLE_MENAGERIE/kuka_iiwa_14/iiwa14.xml`` when the environment variable
   ``MJCABLE_MENAGERIE`` names a Menagerie root (a checkout of
   https://github.com/google-deepmind/mujoco_menagerie, or the offline copy in
   ``../shared/menagerie``); a set variable that points nowhere is an error, not a fallback;
2. ``robot_descriptions.iiwa14_mj_description.MJCF_PATH``, whose import clones the Menagerie
   into ``~/.cache/robot_descriptions`` on first use (it needs network access);

and raises :class:`~mjcable.errors.MenagerieNotFound` with a one-line hint otherwise.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
from pathlib import Path

from mjcable.errors import MenagerieNotFound

#: Environment variable naming a Menagerie root directory.
ENV_VAR = "MJCABLE_MENAGERIE"

#: The model file, relative to a Menagerie root.
IIWA14_RELPATH = Path("kuka_iiwa_14") / "iiwa14.xml"

HINT = (
    f"set {ENV_VAR} to a MuJoCo Menagerie root (e.g. {ENV_VAR}=../shared/menagerie) or let "
    "robot_descriptions download it (needs network access)"
)


def iiwa14_xml() -> Path:
    """Absolute path of the Menagerie ``kuka_iiwa_14/iiwa14.xml``, checked to load in MuJoCo
    (its meshes included). Raises MenagerieNotFound."""
    root = os.environ.get(ENV_VAR)
    if root:
        path = (Path(root).expanduser() / IIWA14_RELPATH).resolve()
        if not path.is_file():
            raise MenagerieNotFound(
                f"KUKA iiwa 14 model not found: {ENV_VAR}={root} has no "
                f"{IIWA14_RELPATH.as_posix()}; {HINT}"
            )
    else:
        reason = _from_robot_descriptions()
        if not isinstance(reason, Path):
            raise MenagerieNotFound(f"KUKA iiwa 14 model not found ({reason}); {HINT}")
        path = reason
    stat = path.stat()
    problem = _load_problem(str(path), stat.st_mtime_ns, stat.st_size)
    if problem:
        raise MenagerieNotFound(f"KUKA iiwa 14 model at {path} does not load ({problem}); {HINT}")
    return path


@functools.lru_cache(maxsize=8)
def _load_problem(path: str, mtime_ns: int, size: int) -> str:
    """Why MuJoCo cannot load the model file at `path` (its first line), or "" when it can.
    Cached per file version: a run builds the scene more than once."""
    import mujoco

    try:
        mujoco.MjModel.from_xml_path(path)
    except Exception as exc:  # MuJoCo reports every parse or asset problem as ValueError
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        return (lines[0] if lines else type(exc).__name__)[:200]
    return ""


def _from_robot_descriptions() -> Path | str:
    """The robot_descriptions path, or a short reason why there is none."""
    try:
        # The import clones the Menagerie on first use and chatters on stdout/stderr while
        # doing so; keep that off the terminal (the reason is reported instead).
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            from robot_descriptions import iiwa14_mj_description

        path = Path(iiwa14_mj_description.MJCF_PATH).resolve()
    except Exception as exc:  # git, network, import errors of any kind
        first = str(exc).strip().splitlines()
        detail = first[0][:120] if first else ""
        return f"{ENV_VAR} unset; robot_descriptions failed: {type(exc).__name__} {detail}".rstrip()
    if not path.is_file():
        return f"{ENV_VAR} unset; robot_descriptions gave {path}, which does not exist"
    return path
