"""A bake on disk: ``manifest.json`` and the lightmap atlas pages as KTX2, one folder.

Per page ``p``: ``page<p>_irradiance.ktx2`` (rgb irradiance in W/m²) and
``page<p>_sh_r/_sh_g/_sh_b.ktx2`` (per colour, the L1 spherical harmonics of the incident
radiance over the texel's hemisphere: xyz the l = 1 coefficients in x, y, z order, w the
l = 0 one). The irradiance is BC6H (unsigned half floats, RGB) by default, or RGBA16F or
RGBA32F, whose alpha holds the samples of the texel's own (0 where dilation filled it);
the harmonics are signed, which BC6H_UFLOAT cannot hold, so they are RGBA16F (RGBA32F
where a value is past the half range, or asked for). The manifest names each file's
format. Per kept reflection probe ``i``: ``probe<i>.ktx2``, a cubemap of radiance in
W/(sr·m²) with its GGX-prefiltered mips (mip k for perceptual roughness k / (mips - 1)),
BC6H or RGBA16F; the manifest holds each probe's position and parallax box. The folder
is written
beside its final place and renamed over it, so a reader sees an old whole bake, a new
whole one, or none; a folder that fails any check (manifest, version, scene hash, files,
sizes) is reported and ignored, never half used.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from himalaya.rhi.cache_files import cache_root
from himalaya.scene.textures.bc6h_decode import decode_bc6h
from himalaya.scene.textures.ktx2 import Ktx2Error, Ktx2Image, encode_ktx2, read_ktx2

log = logging.getLogger("himalaya.bake")

FORMAT_VERSION = 3  # 2: reflection probes, a format per file, BC6H; 3: the environment
LIGHT_IMAGES = ("irradiance", "sh_r", "sh_g", "sh_b")
HALF_MAX = 65504.0
MANIFEST = "manifest.json"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BakeSettings(_Model):
    spp: int  # samples per texel
    texel_density: float  # texels per metre
    padding: int  # texels
    page_size: int  # texels
    max_bounces: int
    clamp: float  # W/(sr·m²); 0: unbiased
    dilate_radius: int  # texels
    denoised: bool  # the irradiance went through OIDN (the harmonics did not)


class PageRecord(_Model):
    index: int
    files: dict[str, str]  # image name -> file in the folder
    formats: dict[str, str]  # image name -> bc6h, rgba16f or rgba32f
    covered_texels: int  # texels some triangle covers
    valid_texels: int  # of those, the ones not inside geometry


class PlacementRecord(_Model):
    instance: int
    page: int
    x: int
    y: int
    width: int
    height: int


class ProbeRecord(_Model):
    index: int
    file: str  # the cubemap in the folder
    format: str  # bc6h or rgba16f
    position: tuple[float, float, float]  # metres
    box_min: tuple[float, float, float]  # the parallax box
    box_max: tuple[float, float, float]
    origin: str  # "auto" (the grid) or the probe file it came from
    # per face (+X, -X, +Y, -Y, +Z, -Z): its rays escape, so lookups there see far away
    open_faces: tuple[bool, bool, bool, bool, bool, bool]
    backface_share: float  # of its rays: how far it is from counting as inside geometry


class ProbeSettings(_Model):
    face_size: int  # texels
    mips: int  # prefiltered mips (the last is roughness 1)
    filter_samples: int  # GGX samples per prefiltered texel
    max_bounces: int
    clamp: float  # W/(sr·m²); 0: unbiased
    backface_threshold: float
    placed: int  # probes captured
    left_out: int  # of those, the ones inside geometry


class BakeManifest(_Model):
    format_version: int = FORMAT_VERSION
    scene_hash: str
    scene: str  # where it came from, for people
    # the light it was baked under (himalaya.scene.environment.environment_identity)
    environment: str
    settings: BakeSettings
    samples: int
    seconds: float
    device: str
    pages: list[PageRecord]
    placements: list[PlacementRecord | None]  # per instance of the scene
    probes: list[ProbeRecord] = Field(default_factory=list)
    probe_settings: ProbeSettings | None = None  # None: the pipeline captures no probes


def default_bake_dir(scene_hash: str) -> Path:
    return cache_root("bake") / scene_hash


def page_files(index: int) -> dict[str, str]:
    return {name: f"page{index}_{name}.ktx2" for name in LIGHT_IMAGES}


_WRITER = {"KTXwriter": b"himalaya bake\0"}


def float_ktx2(levels: list[np.ndarray], fmt: str, faces: int = 1) -> bytes:
    """Mips of (h, w, 4) (or (faces, h, w, 4)) as an rgba16f or rgba32f KTX2 file; values
    past the half range are clipped to it in rgba16f."""
    dtype = np.float16 if fmt == "rgba16f" else np.float32
    data = [np.ascontiguousarray((np.clip(m, -HALF_MAX, HALF_MAX) if fmt == "rgba16f"
                                  else m).astype(dtype)).tobytes() for m in levels]
    h, w = levels[0].shape[-3:-1]
    return encode_ktx2(Ktx2Image(fmt, w, h, data, dict(_WRITER), faces))


def bc6h_ktx2(width: int, height: int, levels: list[bytes], faces: int = 1) -> bytes:
    """BC6H blocks (himalaya.scene.textures.bc6h) as a KTX2 file: per level, each face's
    blocks in turn."""
    return encode_ktx2(Ktx2Image("bc6h", width, height, levels, dict(_WRITER), faces))


def page_formats(images: dict[str, np.ndarray], wanted: str) -> dict[str, str]:
    """Per light image of a page its file's format: ``wanted`` (bc6h, rgba16f, rgba32f)
    for the irradiance, rgba16f for the signed harmonics (rgba32f if asked for); rgba16f
    becomes rgba32f for an image holding a value past the half range, which it would
    clip (BC6H clamps there: its range is the half range)."""
    out = {}
    for name in LIGHT_IMAGES:
        fmt = wanted if name == "irradiance" else ("rgba32f" if wanted == "rgba32f"
                                                   else "rgba16f")
        if fmt == "rgba16f" and float(np.abs(images[name]).max(initial=0.0)) > HALF_MAX:
            fmt = "rgba32f"
        out[name] = fmt
    return out


def probe_file(index: int) -> str:
    return f"probe{index}.ktx2"


def write_bake(folder: Path, manifest: BakeManifest, files: dict[str, bytes]) -> None:
    """Write the folder whole: ``files`` (name -> encoded KTX2, every file the manifest
    names) and the manifest into a sibling, then renamed into place."""
    named = {f for record in manifest.pages for f in record.files.values()}
    named |= {probe.file for probe in manifest.probes}
    if named != set(files):
        raise ValueError(f"write_bake: the manifest names {sorted(named)}, the files are "
                         f"{sorted(files)}")
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = folder.parent / f".{folder.name}.tmp-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        for name, data in sorted(files.items()):
            _write_file(staging / name, data)
        _write_file(staging / MANIFEST, manifest.model_dump_json(indent=1).encode())
        old = folder.parent / f".{folder.name}.old-{os.getpid()}"
        if folder.exists():
            os.replace(folder, old)
        os.replace(staging, folder)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _write_file(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


@dataclass(frozen=True)
class LoadedBake:
    folder: Path
    manifest: BakeManifest
    # float32 (page_size, page_size, 4) per image; a BC6H irradiance's alpha is 1 (the file
    # holds no sample counts)
    pages: list[dict[str, np.ndarray]]
    # per record of manifest.probes: its prefiltered mips, float32 (6, m, m, 4) each
    probes: list[list[np.ndarray]] = field(default_factory=list)


def load_bake(folder: Path, scene_hash: str) -> LoadedBake | None:
    """The bake in ``folder`` if it is whole and of this scene; otherwise None, with a
    warning that says why (missing, damaged, another version, stale)."""
    folder = Path(folder)
    try:
        text = (folder / MANIFEST).read_text()
    except FileNotFoundError:
        return None  # no bake: not worth a warning
    except OSError as e:
        return _ignored(folder, f"cannot read {MANIFEST} ({e})")
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as e:
        return _ignored(folder, f"{MANIFEST} is not JSON ({e})")
    if not isinstance(raw, dict) or raw.get("format_version") != FORMAT_VERSION:
        version = raw.get("format_version") if isinstance(raw, dict) else None
        return _ignored(folder, f"format version {version!r}, this himalaya reads "
                        f"{FORMAT_VERSION}")
    try:
        manifest = BakeManifest.model_validate(raw)
    except ValidationError as e:
        return _ignored(folder, f"{MANIFEST} is damaged ({e.errors()[0]['msg']} at "
                        f"{'.'.join(map(str, e.errors()[0]['loc']))})")
    if manifest.scene_hash != scene_hash:
        return _ignored(folder, "it was baked from another version of the scene (stale)")
    size = manifest.settings.page_size
    pages = []
    for record in manifest.pages:
        images = {}
        for name in LIGHT_IMAGES:
            file = record.files.get(name)
            if file is None:
                return _ignored(folder, f"page {record.index} has no {name} file")
            image = _load_level(folder, file, record.formats.get(name, "?"), size)
            if isinstance(image, str):
                return _ignored(folder, image)
            images[name] = image
        pages.append(images)
    probes = []
    for probe in manifest.probes:
        mips = _load_probe(folder, probe, manifest.probe_settings)
        if isinstance(mips, str):
            return _ignored(folder, mips)
        probes.append(mips)
    return LoadedBake(folder=folder, manifest=manifest, pages=pages, probes=probes)


def _load_level(folder: Path, file: str, fmt: str, size: int) -> np.ndarray | str:
    """A page's image as float32 (size, size, 4), or why it cannot be used."""
    levels = _load_ktx2(folder, file, fmt, size, faces=1, mips=1)
    return levels if isinstance(levels, str) else levels[0][0]


def _load_probe(folder: Path, probe: ProbeRecord,
                settings: ProbeSettings | None) -> list[np.ndarray] | str:
    """The probe's mips, (6, m, m, 4) float32 each, or why they cannot be used."""
    if settings is None:
        return "it lists probes but no probe settings"
    return _load_ktx2(folder, probe.file, probe.format, settings.face_size, faces=6,
                      mips=settings.mips)


def _load_ktx2(folder: Path, file: str, fmt: str, size: int, faces: int,
               mips: int) -> list[np.ndarray] | str:
    """Every level of a square KTX2 file the manifest describes, (faces, m, m, 4)
    float32 each, or why it cannot be used (unreadable, or not what the manifest says)."""
    try:
        ktx = read_ktx2(folder / file)
    except (OSError, Ktx2Error) as e:
        return f"{file}: {e}"
    found = (ktx.format, ktx.width, ktx.height, ktx.faces, len(ktx.levels))
    if found != (fmt, size, size, faces, mips):
        return (f"{file} is a {ktx.format} {ktx.width}x{ktx.height} image of {ktx.faces} "
                f"face(s) and {len(ktx.levels)} mip(s), the manifest says a {fmt} "
                f"{size}x{size} image of {faces} face(s) and {mips} mip(s)")
    return [_texels(level, fmt, max(1, size >> m), faces)
            for m, level in enumerate(ktx.levels)]


def _texels(level: bytes, fmt: str, size: int, faces: int) -> np.ndarray:
    """(faces, size, size, 4) float32 of one KTX2 level."""
    if fmt == "bc6h":
        block_bytes = len(level) // faces
        out = np.ones((faces, size, size, 4), np.float32)
        for f in range(faces):
            out[f, ..., :3] = decode_bc6h(level[f * block_bytes:(f + 1) * block_bytes],
                                          size, size)
        return out
    dtype = np.float16 if fmt == "rgba16f" else np.float32
    return np.frombuffer(level, dtype).reshape(faces, size, size, 4).astype(np.float32)


def _ignored(folder: Path, why: str) -> None:
    log.warning("bake in %s ignored: %s; run himalaya bake again", folder, why)
    return None


# --- checkpoints: an interrupted bake's accumulation, for --resume -----------------------

CHECKPOINT_VERSION = 1


def checkpoint_path(folder: Path) -> Path:
    """Beside the output folder (which is only ever written whole)."""
    folder = Path(folder)
    return folder.parent / f".{folder.name}.checkpoint"


def write_accumulation(path: Path, meta: dict[str, object],
                       images: dict[str, np.ndarray]) -> None:
    """A sealed .npz of accumulating images, (pages, h, w, 4) float32 each, and ``meta``
    (JSON): what a checkpoint and a shard hold."""
    import io

    from himalaya.rhi.cache_files import write_atomic

    buf = io.BytesIO()
    np.savez(buf, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **images)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, buf.getvalue())


def read_accumulation(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, images) of a file ``write_accumulation`` wrote; ValueError saying why it
    cannot be used (damaged, not such a file)."""
    import io

    from himalaya.rhi.cache_files import read_verified

    payload = read_verified(path)
    if payload is None:
        raise ValueError("it is damaged")
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            images = {name: z[name] for name in z.files if name != "meta"}
    except (KeyError, OSError, ValueError) as e:
        raise ValueError(f"it cannot be read ({e})") from None
    return meta, images


def write_checkpoint(path: Path, key: str, samples: int, seconds: float,
                     images: dict[str, np.ndarray]) -> None:
    """``images``: the accumulating resources, (pages, h, w, 4) float32 each."""
    write_accumulation(path, {"version": CHECKPOINT_VERSION, "key": key, "samples": samples,
                              "seconds": seconds}, images)


def read_checkpoint(path: Path, key: str) -> tuple[int, float, dict[str, np.ndarray]] | None:
    """(samples, seconds, images) of the checkpoint if it is whole and of this bake
    (``key``: scene, settings, pipeline); otherwise None, saying why."""
    if not Path(path).exists():
        return None
    try:
        meta, images = read_accumulation(path)
    except ValueError as e:
        log.warning("checkpoint %s: %s; baking from the start", path, e)
        return None
    if meta.get("version") != CHECKPOINT_VERSION or meta.get("key") != key:
        log.warning("checkpoint %s is of another bake (scene, settings or pipeline); "
                    "baking from the start", path)
        return None
    return int(meta["samples"]), float(meta["seconds"]), images
