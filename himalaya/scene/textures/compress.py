"""Block compression of mip levels with etcpak: BC7 for colour and data, BC5 for normals.

BC formats cover whole 4x4 blocks; a level whose size is not a multiple of 4 is padded
by repeating its last row and column, so the padding texels (which sampling never
reaches) cost no error in the blocks they share with real texels.
"""

from __future__ import annotations

from typing import Literal

import etcpak
import numpy as np

from himalaya.rhi.formats import format_info

TextureUsage = Literal["color", "data", "normal"]
USAGES: tuple[TextureUsage, ...] = ("color", "data", "normal")

# bc7enc's BC7 mode 1 has no alpha (it decodes as exactly 1.0); the other modes it can
# pick for an opaque block may land on 254/255 through the shared p-bit.
_BC7_MODE_1 = 1 << 1


def texture_format(usage: TextureUsage, srgb: bool, compress: bool) -> str:
    """The format a texture of this usage is stored in."""
    if usage not in USAGES:
        raise ValueError(f"unknown texture usage '{usage}' (known: {', '.join(USAGES)})")
    if usage == "normal":
        if srgb:
            raise ValueError("a normal map holds vectors, not sRGB colours")
        # two channels; the shader reconstructs z = sqrt(1 - x^2 - y^2)
        return "bc5" if compress else "rgba8"
    if compress:
        return "bc7_srgb" if srgb else "bc7"
    return "rgba8_srgb" if srgb else "rgba8"


def pad_to_blocks(pixels: np.ndarray, block: int = 4) -> np.ndarray:
    h, w = pixels.shape[:2]
    ph, pw = -h % block, -w % block
    if not ph and not pw:
        return pixels
    return np.pad(pixels, ((0, ph), (0, pw), (0, 0)), mode="edge")


def _bc7_params(pixels: np.ndarray, usage: TextureUsage) -> etcpak.BC7CompressBlockParams:
    params = etcpak.BC7CompressBlockParams()
    if usage == "color":
        params.init_perceptual_weights()  # error measured in YCbCr: what the eye sees
    else:
        params.init_linear_weights()  # channels are independent numbers
        return params
    if bool((pixels[..., 3] == 255).all()):
        params.m_mode_mask = _BC7_MODE_1
    return params


def compress_level(pixels: np.ndarray, fmt: str, usage: TextureUsage) -> bytes:
    """One (H, W, 4) uint8 level in ``fmt``: rows of blocks, top to bottom."""
    info = format_info(fmt)
    if not info.compressed:
        return np.ascontiguousarray(pixels, dtype=np.uint8).tobytes()
    padded = np.ascontiguousarray(pad_to_blocks(pixels, info.block))
    h, w = padded.shape[:2]
    if fmt == "bc5":
        # etcpak's BC5 takes RGBA and keeps R and G
        return etcpak.compress_bc5(padded.tobytes(), w, h)
    if fmt in ("bc7", "bc7_srgb"):
        return etcpak.compress_bc7(padded.tobytes(), w, h, _bc7_params(pixels, usage))
    raise ValueError(f"no compressor for format '{fmt}'")


def decompress_level(data: bytes, fmt: str, width: int, height: int) -> np.ndarray:
    """(height, width, 4) uint8 texels of one BC level; BC5 gets z = sqrt(1 - x^2 - y^2)
    in blue, so the result is an ordinary RGBA normal map."""
    import texture2ddecoder  # only needed where a device lacks BC support

    info = format_info(fmt)
    pw, ph = -(-width // info.block) * info.block, -(-height // info.block) * info.block
    decoders = {
        "bc7": texture2ddecoder.decode_bc7,
        "bc7_srgb": texture2ddecoder.decode_bc7,
        "bc5": texture2ddecoder.decode_bc5,
    }
    if fmt not in decoders:
        raise ValueError(f"no decompressor for format '{fmt}'")
    bgra = np.frombuffer(decoders[fmt](bytes(data), pw, ph), np.uint8).reshape(ph, pw, 4)
    rgba = bgra[:height, :width, [2, 1, 0, 3]].copy()
    if fmt == "bc5":
        xy = rgba[..., :2].astype(np.float32) / 127.5 - 1.0
        z = np.sqrt(np.clip(1.0 - (xy * xy).sum(axis=-1), 0.0, 1.0))
        rgba[..., 2] = np.rint((z * 0.5 + 0.5) * 255.0).astype(np.uint8)
        rgba[..., 3] = 255
    return rgba
