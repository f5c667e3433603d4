"""Argument types of the `mjcable` command line: each parses one flag's text or says, in one
line, what it expected."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (no usage dump) and exit code 2."""

    def error(self, message: str):  # noqa: D401
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def positive(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
        return value

    parse.__name__ = name
    return parse


def non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def whole_number(minimum: int):
    def parse(text: str) -> int:
        try:
            value: int | None = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
        return value

    return parse


count = whole_number(1)
seed = whole_number(0)


def plugin(allowed: list[str], group: str, what: str):
    """A built-in name, an entry-point name of `group`, or package.module:Class."""
    from mjcable.plugins import is_known

    def parse(text: str) -> str:
        name = text.strip()
        if not is_known(name, dict.fromkeys(allowed, ""), group):
            raise argparse.ArgumentTypeError(
                f"unknown {what} {text!r}; expected one of {', '.join(allowed)} "
                "or package.module:Class"
            )
        return name

    parse.__name__ = what
    return parse


def names(allowed: list[str], what: str, group: str = ""):
    from mjcable.plugins import is_known

    def parse(text: str) -> list[str]:
        names = [n.strip() for n in text.split(",") if n.strip()]
        bad = [n for n in names if not is_known(n, dict.fromkeys(allowed, ""), group)]
        if bad or not names:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(map(repr, bad)) or repr(text)}; "
                f"expected a comma-separated list of {', '.join(allowed)}"
                + (" (or package.module:Class)" if group else "")
            )
        return names

    parse.__name__ = what
    return parse


def number_list(minimum: float, name: str, whole: bool = False):
    """A comma-separated list of numbers >= minimum (whole numbers with `whole`)."""

    def parse(text: str) -> list:
        values = []
        for part in text.split(","):
            try:
                value = int(part) if whole else float(part)
            except ValueError:
                value = None
            if value is None or not math.isfinite(value) or value < minimum:
                kind = "whole numbers" if whole else "numbers"
                raise argparse.ArgumentTypeError(
                    f"expected comma-separated {kind} >= {minimum:g}, got {text!r}"
                )
            values.append(value)
        return sorted(set(values))

    parse.__name__ = name
    return parse


def key_value(text: str) -> tuple[str, Any]:
    if "=" not in text or not text.split("=", 1)[0].strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    try:
        value = json.loads(raw)
    except ValueError:
        value = raw
    except RecursionError:
        raise argparse.ArgumentTypeError(f"{key.strip()}: value nested too deeply") from None
    return key.strip(), value
