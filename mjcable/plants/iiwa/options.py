"""The keyword options of the `mujoco-iiwa` plant: their declarations (checked before the plant
is built, :func:`mjcable.plants.check_plant_options`) and the plant's own checks of them."""

from __future__ import annotations

import math
from typing import Any

from mjcable.cables.chain_params import BENDING_LAWS, END_TREATMENTS, TABLE_CONTACTS
from mjcable.errors import ConfigError
from mjcable.plants import SEGMENTS, Option

#: The keywords of :class:`~mjcable.plants.mujoco_iiwa.MujocoIiwaPlant`: name -> what it takes.
OPTIONS: dict[str, Option] = {
    "segments": SEGMENTS,
    "ik_rate": Option(float, 100.0, 10000.0),
    "timestep": Option(float, 0.0, 0.01, low_open=True),
    "on_table": Option(bool),
    "planar": Option(bool),
    "friction": Option(float, 0.0),
    "bending_law": Option(str, choices=tuple(BENDING_LAWS)),
    "end_treatment": Option(str, choices=tuple(END_TREATMENTS)),
    "poisson_ratio": Option(float, -1.0, 0.5, low_open=True),
    "table_contacts": Option(str, choices=tuple(TABLE_CONTACTS)),
    "unreachable_mm": Option(float, 0.0, low_open=True),
    "unreachable_deg": Option(float, 0.0, low_open=True),
    "grace_s": Option(float, 0.0),
    "max_gap_mm": Option(float, 0.0, low_open=True),
    "camera": Option(str),
    "ik": Option(None, optional=True),
}

#: The names of :data:`OPTIONS`, in order.
PLANT_OPTIONS = tuple(OPTIONS)


def check_options(
    unknown: dict[str, Any],
    *,
    segments: Any,
    ik_rate: Any,
    timestep: Any,
    on_table: Any,
    planar: Any,
    friction: Any,
    unreachable_mm: Any,
    grace_s: Any,
) -> None:
    """The plant's checks of its options when built directly (not through
    :func:`~mjcable.plants.make_plant`): any `unknown` keyword, and the values the physics
    needs; raises ConfigError naming the first bad one."""
    if unknown:
        raise ConfigError(
            f"mujoco-iiwa: unknown option(s) {', '.join(sorted(unknown))} (allowed: "
            f"{', '.join(PLANT_OPTIONS)})"
        )
    _check_steps(segments, ik_rate, timestep)
    if not isinstance(on_table, bool):
        raise ConfigError(f"on_table: expected true or false, got {on_table!r}")
    if not isinstance(unreachable_mm, (int, float)) or unreachable_mm <= 0:
        raise ConfigError(f"unreachable_mm: expected a number > 0, got {unreachable_mm!r}")
    if not isinstance(grace_s, (int, float)) or grace_s < 0:
        raise ConfigError(f"grace_s: expected a number >= 0, got {grace_s!r}")
    if not isinstance(planar, bool):
        raise ConfigError(f"planar: expected true or false, got {planar!r}")
    if isinstance(friction, bool) or not (
        isinstance(friction, (int, float)) and math.isfinite(friction) and friction >= 0
    ):
        raise ConfigError(f"friction: expected a number >= 0, got {friction!r}")


def _check_steps(segments: Any, ik_rate: Any, timestep: Any) -> None:
    """The chain's segments, and an IK step of a whole number of physics steps."""
    if isinstance(segments, bool) or not isinstance(segments, int) or segments < 3:
        raise ConfigError(f"segments: expected an integer >= 3, got {segments!r}")
    if not isinstance(timestep, (int, float)) or not (0.0 < timestep <= 0.01):
        raise ConfigError(f"timestep: expected a number in (0, 0.01] s, got {timestep!r}")
    if not isinstance(ik_rate, (int, float)) or not ik_rate >= 100.0:
        raise ConfigError(f"ik_rate: expected a number >= 100 Hz, got {ik_rate!r}")
    ratio = 1.0 / (ik_rate * timestep)
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(
            f"ik_rate: 1/(ik_rate * timestep) must be a whole number of physics steps, got "
            f"{ratio:.4g} (ik_rate {ik_rate:g} Hz, timestep {timestep:g} s)"
        )
