"""Images decoded with Pillow to RGBA8, keyed by a hash of their encoded bytes."""

from __future__ import annotations

import hashlib
import io
import warnings

import numpy as np
from PIL import Image, UnidentifiedImageError

from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.scene_data import ImageData

# Decompression-bomb warnings are Pillow's guess at a hostile file; glTF textures are big.
_MAX_PIXELS = 1 << 28


def content_hash(data: bytes) -> str:
    return hashlib.blake2b(data, digest_size=16).hexdigest()


def decode_image(data: bytes, name: str) -> ImageData:
    """RGBA8 pixels as stored (sRGB or linear per the texture slot, not converted here)."""
    return ImageData(name=name, pixels=decode_rgba8(data), content_hash=content_hash(data))


def decode_rgba8(data: bytes) -> np.ndarray:
    """(H, W, 4) uint8. Raises SceneError (without an element prefix) when undecodable."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as img:
                if img.width * img.height > _MAX_PIXELS:
                    raise SceneError(f"image is {img.width}x{img.height}, too large")
                img.load()
                return _to_rgba8(img)
    except SceneError:
        raise
    # DecompressionBombError: past twice its own limit Pillow refuses at open, before
    # the size check above can (a header claiming 65535x65535)
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError,
            Image.DecompressionBombError) as exc:
        raise SceneError(f"cannot decode the image: {exc}") from None


def _to_rgba8(img: Image.Image) -> np.ndarray:
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):
        # 16-bit greyscale: Pillow's convert("RGBA") would clip, not rescale.
        # ("I" is how Pillow opens some 16-bit PNGs.)
        grey = np.asarray(img, dtype=np.int64)
        grey8 = np.clip(grey >> 8, 0, 255).astype(np.uint8)
        alpha = np.full_like(grey8, 255)
        return np.ascontiguousarray(np.stack([grey8, grey8, grey8, alpha], axis=-1))
    if img.mode != "RGBA":
        # P with transparency, LA, L, RGB, CMYK...: Pillow knows each conversion
        img = img.convert("RGBA")
    return np.asarray(img, dtype=np.uint8).copy()
