"""Where results go: one check of an output folder before anything runs, and one atomic writer
for every result file (written to a temporary name beside it, then renamed, so a reader, a kill
or a full disk never leaves a half-written file under the final name)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from mjcable.errors import ConfigError


def prepare_output_dir(path: Path, flag: str = "--out") -> Path:
    """Create `path` (and its parents) if needed and check that files can be written there.
    Raises ConfigError naming `flag` otherwise: before any simulation, not after it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag}: {path} exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise ConfigError(f"{flag}: cannot write to {path} ({exc.strerror or exc})") from None
    return path


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write `data` to `path` atomically (temporary file in the same folder, fsync, rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, allow_nan=True))


#: Longest name :func:`safe_name` returns (well under every file system's 255-byte limit, with
#: room for the suffixes the batch adds).
MAX_NAME_CHARS = 80


def safe_name(name: str, fallback: str = "task") -> str:
    """`name` as one safe path component: letters, digits, '.', '_' and '-' kept, every other
    run of characters (path separators, NUL, spaces, non-ASCII) turned into one '-', no leading
    dots (no hidden files, no '..'), at most :data:`MAX_NAME_CHARS` characters (a long name
    keeps its start and gets a digest of the whole, so two long names stay distinct); `fallback`
    when nothing is left. A task file's `name` goes through here before it names a folder."""
    text = re.sub(r"[^A-Za-z0-9._-]+", "-", str(name)).strip("-.")
    if not text:
        text = fallback
    if len(text) > MAX_NAME_CHARS:
        digest = hashlib.sha256(str(name).encode("utf-8", "surrogatepass")).hexdigest()[:8]
        text = f"{text[: MAX_NAME_CHARS - 9].rstrip('-.')}-{digest}"
    return text
