"""Cache file I/O shared by every on-disk cache: atomic writes, verified reads.

Every cache (SPIR-V, the Vulkan pipeline cache, KTX2 textures, baked IBLs, and any later
one such as lightmap bakes) stores one file per entry through ``write_atomic`` and reads
it back through ``read_verified``. A file carries its payload's length and blake2b
digest, so a truncated, bit-rotted or foreign file is a miss (one warning, the file
removed) that the caller rebuilds, never data handed on.

Two ways to carry the seal:

- ``"header"`` (the default): a 48-byte header (magic, payload length, digest) in front
  of the payload. For files only himalaya reads.
- ``"embedded"``: the payload holds ``SEAL_PLACEHOLDER`` in a field of its own format
  that other tools skip (a KTX2 key/value entry); the writer swaps it for the record of
  the whole file's length and digest, so the file stays valid in that format for the
  tools a user may open it with. The digest covers the file with the placeholder put
  back, i.e. every byte but the record's own. The first occurrence is the seal, so the
  placeholder must come before any bytes the caller does not control: texels of an
  untrusted image may spell out the placeholder, and must not be taken for it.

Writes go to a temporary file in the entry's own folder, are fsynced and renamed over
the entry: ``os.replace`` is atomic, so concurrent readers and writers of one key (test
workers, a viewer beside a render) see an old whole file or a new whole file, and the
last writer wins. Lives in the RHI layer because the shader and pipeline caches are
there; the scene caches import it from below.
"""

from __future__ import annotations

import hashlib
import logging
import os
import struct
import tempfile
import threading
from pathlib import Path
from typing import Literal

log = logging.getLogger("himalaya.cache")

Seal = Literal["header", "embedded"]

_DIGEST_SIZE = 32
# the last byte is the layout version: a file of another version is a miss, not a misread
_MAGIC = b"HMLYCCH\x01"
_HEADER = struct.Struct(f"<8sQ{_DIGEST_SIZE}s")
HEADER_SIZE = _HEADER.size

_SEAL_TAG = b"himalaya-cache-seal:"
# tag, payload length as 16 hex digits, ".", digest as hex
SEAL_SIZE = len(_SEAL_TAG) + 16 + 1 + 2 * _DIGEST_SIZE
SEAL_PLACEHOLDER = _SEAL_TAG + b"0" * (SEAL_SIZE - len(_SEAL_TAG))


class CacheFileError(Exception):
    """Why a cache file was rejected (the text goes into the warning)."""


def cache_root(name: str) -> Path:
    """``$XDG_CACHE_HOME/himalaya/<name>`` (``~/.cache`` when the variable is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "himalaya" / name


def _digest(data: bytes | memoryview) -> bytes:
    return hashlib.blake2b(data, digest_size=_DIGEST_SIZE).digest()


def seal(payload: bytes, how: Seal = "header") -> bytes:
    """The bytes ``write_atomic`` puts on disk for ``payload``."""
    if how == "header":
        return _HEADER.pack(_MAGIC, len(payload), _digest(payload)) + payload
    at = payload.find(SEAL_PLACEHOLDER)
    if at < 0 or payload.find(_SEAL_TAG) != at:
        raise ValueError("an embedded seal needs SEAL_PLACEHOLDER before any other seal tag")
    return payload[:at] + _record(len(payload), _digest(payload)) + payload[at + SEAL_SIZE :]


def _record(length: int, digest: bytes) -> bytes:
    record = b"%s%016x.%s" % (_SEAL_TAG, length, digest.hex().encode())
    assert len(record) == SEAL_SIZE
    return record


def unseal(data: bytes, how: Seal = "header") -> bytes:
    """The payload of a file's bytes; raises ``CacheFileError`` saying what is wrong."""
    if how == "header":
        if len(data) < _HEADER.size:
            raise CacheFileError(f"truncated: {len(data)} bytes, shorter than the header")
        magic, length, digest = _HEADER.unpack_from(data)
        if magic != _MAGIC:
            raise CacheFileError("not a himalaya cache file of this version (bad magic)")
        payload = data[_HEADER.size :]
        _check(len(payload), length, payload, digest)
        return payload
    at = data.find(_SEAL_TAG)
    if at < 0 or len(data) < at + SEAL_SIZE:
        raise CacheFileError("no seal found: truncated, or not written by himalaya")
    record = data[at : at + SEAL_SIZE]
    try:
        length = int(record[len(_SEAL_TAG) : len(_SEAL_TAG) + 16], 16)
        digest = bytes.fromhex(record[-2 * _DIGEST_SIZE :].decode("ascii"))
    except ValueError:
        raise CacheFileError("the seal is damaged") from None
    # the digest cannot cover the record itself, and int() and fromhex() forgive case and
    # spaces: only the exact bytes the writer puts there are accepted
    if record != _record(length, digest):
        raise CacheFileError("the seal is damaged")
    restored = data[:at] + SEAL_PLACEHOLDER + data[at + SEAL_SIZE :]
    _check(len(data), length, restored, digest)
    return data


def _check(size: int, length: int, hashed: bytes, expected: bytes) -> None:
    if size < length:
        raise CacheFileError(f"truncated: {size} of {length} bytes")
    if size > length:
        raise CacheFileError(f"length mismatch: {size} bytes, the seal says {length}")
    if _digest(hashed) != expected:
        raise CacheFileError("hash mismatch: the content changed after it was written")


def write_atomic(path: Path | str, payload: bytes, *, how: Seal = "header") -> None:
    """Seal ``payload`` and put it at ``path`` in one rename. Raises ``OSError`` when the
    folder cannot be written; callers treat that as "not cached", never as fatal."""
    path = Path(path)
    data = seal(payload, how)
    path.parent.mkdir(parents=True, exist_ok=True)
    # mkstemp's O_EXCL makes the name unique; pid and thread in it say whose a leftover
    # from a killed process was
    fd, tmp = tempfile.mkstemp(
        dir=path.parent,
        prefix=f".{path.name}.{os.getpid()}.{threading.get_ident()}.",
        suffix=".tmp",
    )
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            # the data must be on disk before the rename is: otherwise a crash can leave
            # the new name on an empty file. The folder is not fsynced: losing the rename
            # in a crash only loses the entry, which the next run rebuilds.
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_verified(path: Path | str, *, how: Seal = "header") -> bytes | None:
    """The payload at ``path``, or None: quietly when there is no file, with one warning
    naming the file and the fault when it is unreadable or fails its seal. A file that
    fails its seal is removed, so a caller that cannot rewrite it does not warn again."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            opened = os.fstat(f.fileno())
            data = f.read()
    except FileNotFoundError:
        return None
    except OSError as exc:
        log.warning("unreadable cache file %s (%s); it will be rebuilt", path, exc)
        return None
    try:
        return unseal(data, how)
    except CacheFileError as exc:
        log.warning("corrupt cache file %s (%s); it will be rebuilt", path, exc)
        _remove_if_same(path, opened)
        return None


def _remove_if_same(path: Path, opened: os.stat_result) -> None:
    # a writer may have renamed a good file over the bad one since it was read: remove
    # only the file that was checked (a race lost here costs one rebuild, nothing worse)
    try:
        now = os.stat(path)
        if (now.st_dev, now.st_ino) == (opened.st_dev, opened.st_ino):
            path.unlink()
    except OSError:
        pass
