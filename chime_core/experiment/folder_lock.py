"""One writer per run folder and per ablation folder.

Two processes appending to one run folder interleave their records and leave
a folder that looks finished but is not one run (two ``chime resume`` of the
same run, or an ablation run again while workers of the first one still
write). Every command that writes a folder therefore holds an exclusive lock
on it for as long as it writes, and a second writer is refused with a user
error that names the holder.

The lock is an operating-system file lock (``filelock``) on
``<parent>/.<folder name>.lock``, beside the folder rather than in it, so that
it can be taken before the folder exists and is never part of what a run
records, rewinds or reports. The operating system releases it when its
process ends, however it ends: a lock left by a killed process is simply
taken over. Who holds it (pid, host, since when) is written beside it for the
message, and removed with the lock; the empty lock file itself stays, as lock
files do (removing it could let two processes lock two different files).
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import filelock

from chime_core.errors import ChimeError

__all__ = ["FolderBusyError", "hold_folder", "lock_path"]


class FolderBusyError(ChimeError):
    """Another process is writing the folder."""


def lock_path(folder: Path) -> Path:
    """The lock file of ``folder``: hidden, beside it."""
    folder = Path(folder).resolve()
    return folder.parent / f".{folder.name}.lock"


def _holder_path(folder: Path) -> Path:
    return lock_path(folder).with_suffix(".holder.json")


def _holder(folder: Path) -> str:
    try:
        info = json.loads(_holder_path(folder).read_text(encoding="utf-8"))
        since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(float(info["since"])))
        return f"{info['command']} (pid {info['pid']} on {info['host']}, since {since})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


@contextmanager
def hold_folder(folder: Path, command: str) -> Iterator[None]:
    """Hold the exclusive lock of ``folder`` for the block; :class:`FolderBusyError` if another process
    holds it. ``command`` names the writer in the message a second one gets."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ChimeError(f"{folder} is a file, not a folder; pass a folder (new or empty) to write into")
    path = lock_path(folder)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = filelock.FileLock(path, timeout=0)
        lock.acquire()
    except filelock.Timeout:
        raise FolderBusyError(
            f"{folder} is being written by {_holder(folder)}; wait for it to finish or stop it "
            "(a second writer would interleave its records with the first one's)"
        ) from None
    except OSError as exc:
        raise ChimeError(f"cannot lock {folder} ({path}): {exc.strerror or exc}") from None
    try:
        info = {"command": command, "pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}
        try:
            _holder_path(folder).write_text(json.dumps(info), encoding="utf-8")
        except OSError:
            pass  # the lock holds without it; the message then says "another process"
        yield
    finally:
        _holder_path(folder).unlink(missing_ok=True)
        lock.release()
