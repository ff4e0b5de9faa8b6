"""Files whose bytes are checked before they are trusted: checkpoints and kept learners.

A checkpoint or a learner file is a pickle, and unpickling damaged bytes can
succeed and hand back a subtly different learner (a flipped byte inside an
array is still an array). So each such file starts with a fixed-size header
(what it is, its format version, the payload's length and its SHA-256), and
:func:`read_checked` verifies all of it before the payload is unpickled: a
file that fails is refused with a message saying what to do, never half used.
"""

from __future__ import annotations

import hashlib
import struct
from pathlib import Path

from chime_core.errors import ChimeError

__all__ = ["DamagedFileError", "frame", "read_checked", "unframe"]

MAGIC = b"CHIME\x00"
#: magic, kind (padded), format version, payload length, payload SHA-256
_HEADER = struct.Struct(">6s16sIQ32s")


class DamagedFileError(ChimeError):
    """A checked file that is not what it claims, of another version, cut short or damaged."""


def frame(payload: bytes, kind: str, version: int) -> bytes:
    """``payload`` behind a header that lets :func:`unframe` check it."""
    digest = hashlib.sha256(payload).digest()
    return _HEADER.pack(MAGIC, kind.encode("ascii"), version, len(payload), digest) + payload


def unframe(data: bytes, kind: str, version: int, where: str, remedy: str) -> bytes:
    """The payload of ``data``, checked; :class:`DamagedFileError` naming ``where`` and ``remedy`` if not."""
    if len(data) < _HEADER.size or not data.startswith(MAGIC):
        raise DamagedFileError(f"{where}: not a {kind} file of this version of CHIME; {remedy}")
    _, found_kind, found_version, length, digest = _HEADER.unpack_from(data)
    found = found_kind.rstrip(b"\x00").decode("ascii", "replace")
    if found != kind:
        raise DamagedFileError(f"{where}: a {found} file, not a {kind} file; {remedy}")
    if found_version != version:
        raise DamagedFileError(f"{where}: written by another version of CHIME (format {found_version}, this "
                               f"version reads format {version}); {remedy}")
    payload = data[_HEADER.size:]
    if len(payload) != length:
        raise DamagedFileError(f"{where}: cut short or extended ({len(payload)} bytes where its header says "
                               f"{length}); {remedy}")
    if hashlib.sha256(payload).digest() != digest:
        raise DamagedFileError(f"{where}: damaged (its checksum does not match its contents); {remedy}")
    return payload


def read_checked(path: Path, kind: str, version: int, remedy: str) -> bytes:
    """The checked payload of the file at ``path`` (see :func:`unframe`)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise ChimeError(f"{path}: cannot read it: {exc.strerror or exc}") from None
    return unframe(data, kind, version, str(path), remedy)
