"""Bytes behind a glTF URI: a data URI or a file relative to the glTF file."""

from __future__ import annotations

import base64
import binascii
from pathlib import Path
from urllib.parse import unquote, unquote_to_bytes

from himalaya.scene.gltf.errors import SceneError


def read_uri(uri: str, base_dir: Path) -> bytes:
    if uri.startswith("data:"):
        return _data_uri(uri)
    # glTF URIs are percent-encoded relative references (RFC 3986).
    path = base_dir / unquote(uri)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise SceneError(f"file not found: {path}") from None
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
