"""Writing rendered images: PNG for display images, OpenEXR for linear HDR radiance,
.npy for exact values."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from himalaya.app.errors import UsageError


def to_display_uint8(image: np.ndarray) -> np.ndarray:
    """8-bit images pass through; float images are clamped and sRGB-encoded."""
    if image.dtype == np.uint8:
        return image
    linear = np.clip(np.nan_to_num(image.astype(np.float32), nan=0.0), 0.0, 1.0)
    srgb = np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)
    return (srgb * 255.0 + 0.5).astype(np.uint8)


OUTPUT_SUFFIXES = (".png", ".exr", ".npy")


def check_output(path: str | Path) -> Path:
    """Refuse an output path before any rendering: a suffix we cannot write, a folder,
    or a parent that cannot be made (a file where a folder should be, no permission)."""
    path = Path(path)
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise UsageError(
            f"cannot write '{path}': use .png (display image), .exr (linear HDR) or .npy")
    if path.is_dir():
        raise UsageError(f"cannot write '{path}': it is a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError as exc:
        raise UsageError(f"cannot write '{path}': '{exc.filename}' is a file, where a "
                         "folder should be") from None
    except OSError as exc:
        raise UsageError(f"cannot write '{path}': {exc.strerror or exc} "
                         f"({exc.filename or path.parent})") from None
    return path


def write_image(path: str | Path, image: np.ndarray) -> Path:
    path = check_output(path)
    suffix = path.suffix.lower()
    try:
        return _write(path, suffix, image)
    except OSError as exc:
        raise UsageError(f"cannot write '{path}': {exc.strerror or exc}") from None


def _write(path: Path, suffix: str, image: np.ndarray) -> Path:
    if suffix == ".npy":
        np.save(path, image)
        return path
    if suffix == ".exr":
        return write_exr(path, image)
    if suffix != ".png":
        raise UsageError(
            f"cannot write '{path}': use .png (display image), .exr (linear HDR) or .npy")
    from PIL import Image

    pixels = to_display_uint8(image)
    if pixels.ndim == 3 and pixels.shape[2] >= 3:
        pixels = pixels[..., :3]  # display images carry no meaningful alpha
    elif pixels.ndim == 3:
        pixels = pixels[..., 0]
    Image.fromarray(np.ascontiguousarray(pixels)).save(path)
    return path


def write_exr(path: Path, image: np.ndarray) -> Path:
    """Linear RGB as 32-bit float OpenEXR (alpha dropped; radiance has none)."""
    import OpenEXR

    rgb = np.ascontiguousarray(image[..., :3], dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": rgb}) as f:
        f.write(str(path))
    return path


def read_exr(path: str | Path) -> np.ndarray:
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["RGB"].pixels, dtype=np.float32)
