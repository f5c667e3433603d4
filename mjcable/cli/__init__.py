"""The `mjcable` command line. Bad input exits with code 2 and one line saying what is wrong.

:mod:`~mjcable.cli.arguments` parses single flags, :mod:`~mjcable.cli.parser` builds the parser,
:mod:`~mjcable.cli.commands` runs each command; :func:`main` ties them and turns errors into exit
codes.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any

from mjcable.cli.arguments import EXIT_BAD_INPUT, EXIT_OK, EXIT_RUN_FAILED
from mjcable.cli.commands import COMMANDS
from mjcable.cli.parser import build_parser
from mjcable.errors import MjcableError

__all__ = ["COMMANDS", "EXIT_BAD_INPUT", "EXIT_OK", "EXIT_RUN_FAILED", "build_parser", "main"]


def _terminate(signum: int, frame: Any) -> None:
    """SIGTERM ends the command as Ctrl-C does, so a batch stops its workers on the way out."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return COMMANDS[args.command](args)
    except MjcableError as exc:
        sys.stderr.write(f"mjcable {args.command}: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        resumable = args.command in ("reproduce", "compare", "benchmark")
        hint = "finished results are kept (rerun with --resume)" if resumable else "stopped"
        sys.stderr.write(f"\ninterrupted; {hint}\n")
        return 130
    except BrokenPipeError:
        # the reader went away (`mjcable run ... | head -1`): say nothing more, exit quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (OSError, ValueError):
            pass
        return EXIT_RUN_FAILED
    except OSError as exc:
        # a fault while writing results (a full disk, a folder made read-only meanwhile):
        # the files are written atomically, result.json last, so none is left half-written
        where = f" on {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"mjcable {args.command}: I/O error{where}: {exc.strerror or exc}\n")
        return EXIT_RUN_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
