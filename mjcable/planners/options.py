"""Checks of planner options: a ConfigError naming the option, for the CLI's one-line errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjcable.errors import ConfigError


def check_number(
    name: str, value: Any, *, lower: float, upper: float | None = None, strict: bool = True
) -> None:
    """ConfigError unless `value` is a finite real number above `lower` (at least, unless
    `strict`) and at most `upper`."""
    ok = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > lower if strict else value >= lower)
    ok = ok and (upper is None or value <= upper)
    if not ok:
        where = f"{'>' if strict else '>='} {lower:g}" + (
            f" and <= {upper:g}" if upper is not None else ""
        )
        raise ConfigError(f"planner option {name}: expected a number {where}, got {value!r}")


def check_count(name: str, value: Any) -> None:
    """ConfigError unless `value` is a whole number >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(f"planner option {name}: expected a whole number >= 0, got {value!r}")


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    """ConfigError unless `value` is one of `choices`."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(
            f"planner option {name}: expected one of {', '.join(choices)}, got {value!r}"
        )
