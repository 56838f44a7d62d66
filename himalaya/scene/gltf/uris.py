"""Bytes behind a glTF URI: a data URI, or a file inside the scene's folder.

A glTF file is input from anywhere, so its URIs are not trusted: a file URI must be a
relative reference that stays inside the glTF's folder (after links are resolved), or
inside ``HIMALAYA_ASSET_ROOT`` when that is set (an asset library whose scenes share
files); it must be a regular file (not a device such as /dev/zero, a FIFO or a
directory), and a buffer reads exactly its declared ``byteLength`` (its file may hold up
to 3 bytes of padding beyond it, and no more).
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import stat
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, unquote_to_bytes

from himalaya.scene.gltf.errors import SceneError

# the largest image file a URI may name (an image declares no length of its own)
MAX_IMAGE_BYTES = 512 * 1024 * 1024
_PADDING = 3  # a buffer file may be padded to a multiple of 4 bytes
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def allowed_root(base_dir: Path) -> Path:
    """Where a scene's files may live: its folder, or HIMALAYA_ASSET_ROOT."""
    wider = os.environ.get("HIMALAYA_ASSET_ROOT")
    return Path(wider).resolve() if wider else base_dir.resolve()


def read_uri(uri: str, base_dir: Path, *, byte_length: int | None = None) -> bytes:
    """``byte_length``: a buffer's declared length (read exactly that); None for images."""
    if uri.startswith("data:"):
        data = _data_uri(uri)
        if byte_length is not None and len(data) < byte_length:
            raise SceneError(f"the data URI holds {len(data)} bytes but byteLength is "
                             f"{byte_length}")
        return data if byte_length is None else data[:byte_length]
    return _read_file(uri, base_dir, byte_length)


def _read_file(uri: str, base_dir: Path, byte_length: int | None) -> bytes:
    # glTF URIs are percent-encoded relative references (RFC 3986).
    rel = unquote(uri)
    if _SCHEME.match(uri) or rel.startswith(("/", "\\")) or PurePosixPath(rel).is_absolute() \
            or re.match(r"^[A-Za-z]:[\\/]", rel):
        raise SceneError(f"'{uri}': only relative file references and data: URIs are "
                         "allowed, not absolute paths or other schemes")
    if "\0" in rel:
        raise SceneError(f"'{uri}': a file name cannot hold a NUL character")
    root = allowed_root(base_dir)
    path = base_dir / rel
    try:
        resolved = path.resolve(strict=True)
    except FileNotFoundError:
        raise SceneError(f"file not found: {path}") from None
    except (OSError, RuntimeError) as exc:  # RuntimeError: a loop of links
        raise SceneError(f"cannot read {path}: {exc}") from None
    if not resolved.is_relative_to(root):
        raise SceneError(f"'{uri}' leaves the scene's folder ({root}); set "
                         "HIMALAYA_ASSET_ROOT to a folder above both to allow it")
    try:
        st = resolved.stat()
    except OSError as exc:
        raise SceneError(f"cannot read {path}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise SceneError(f"'{uri}' is not a regular file")
    limit = MAX_IMAGE_BYTES if byte_length is None else byte_length + _PADDING
    if st.st_size > limit:
        what = (f"the buffer declares byteLength {byte_length}" if byte_length is not None
                else f"images are limited to {MAX_IMAGE_BYTES >> 20} MiB")
        raise SceneError(f"'{uri}' is {st.st_size} bytes, but {what}")
    if byte_length is not None and st.st_size < byte_length:
        raise SceneError(f"byteLength is {byte_length} but '{uri}' holds {st.st_size} bytes")
    try:
        with resolved.open("rb") as f:
            return f.read(byte_length if byte_length is not None else st.st_size)
    except OSError as exc:
        raise SceneError(f"cannot read {path}: {exc.strerror}") from None


def uri_name(uri: str) -> str:
    """A short name for messages: the file name, or the media type of a data URI."""
    if uri.startswith("data:"):
        return uri[5:].split(",", 1)[0].split(";", 1)[0] or "data URI"
    return Path(unquote(uri)).name


def _data_uri(uri: str) -> bytes:
    header, sep, payload = uri[5:].partition(",")
    if not sep:
        raise SceneError("malformed data URI (no ',')")
    if header.endswith(";base64"):
        try:
            return base64.b64decode(payload, validate=False)
        except (binascii.Error, ValueError) as exc:
            raise SceneError(f"malformed base64 in data URI: {exc}") from None
    return unquote_to_bytes(payload)
