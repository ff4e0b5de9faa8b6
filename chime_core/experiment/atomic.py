"""Crash-safe file writes for run folders.

A run can be killed at any moment (Ctrl-C, a cluster pre-empting a worker);
whatever it leaves behind must be either the old file or the new one, never
half of one, so that ``chime resume`` and ``chime report`` can trust what they
read. Whole files are written to a temporary file in the same folder, synced
and renamed over the target (``os.replace`` is atomic on POSIX and Windows
within one file system). Logs are appended a whole line at a time, and a
reader skips a final line cut short by a crash.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = ["append_jsonl", "read_jsonl", "write_bytes_atomic", "write_json_atomic", "write_text_atomic"]


def _jsonable(value: Any) -> Any:
    """``json`` fallback for numpy scalars and arrays (anything with ``tolist``)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable; a no-op where folders cannot be opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Replace ``path`` with ``text`` (UTF-8) atomically; create its folder if needed."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically: temp file in the same folder, fsync, rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_folder(path.parent)
    return path


def write_json_atomic(path: str | Path, obj: Any, *, indent: int | None = 2) -> Path:
    """Replace ``path`` with ``obj`` as JSON atomically (numpy values become lists/numbers)."""
    return write_text_atomic(path, json.dumps(obj, indent=indent, default=_jsonable) + "\n")


def append_jsonl(path: str | Path, record: Mapping[str, Any], *, fsync: bool = True) -> None:
    """Append ``record`` as one JSON line, written with a single ``write`` call.

    ``fsync`` makes the line survive a power cut; switch it off for records
    written every iteration.
    """
    line = json.dumps(record, default=_jsonable, separators=(",", ":")) + "\n"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(line)
        handle.flush()
        if fsync:
            os.fsync(handle.fileno())


def read_jsonl(path: str | Path) -> Iterator[dict[str, Any]]:
    """The records of a JSON lines file, skipping a last line left unfinished by a crash.

    A malformed line anywhere else is real corruption and raises ``ValueError``
    naming the file and line.
    """
    path = Path(path)
    with open(path, encoding="utf-8") as handle:
        lines = handle.readlines()
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            yield json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(lines) and not line.endswith("\n"):
                return  # the torn tail of an interrupted append
            raise ValueError(f"{path}:{number}: not a JSON record: {exc.msg}") from None
