"""How far a render is from the path tracer's: FLIP between a pipeline's HDR image and
the reference path tracer's of the same scene, camera and environment, both shown
through the same display transform (the tested pipeline's exposure and tonemapping).

The reference is the path tracer's mean over ``spp`` samples, denoised with OIDN (its
albedo and normal as guides) where pyoidn is installed, so that what FLIP sees is the
tested image's error and not the reference's noise. References are slow: each is cached
in ``$XDG_CACHE_HOME/himalaya/reference`` by the scene's content, the environment, the
view, the size, the samples and the path tracer's pipeline file.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.rhi.cache_files import cache_root, read_verified, write_atomic

REFERENCE_PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"
CACHE_VERSION = 1


@dataclass(frozen=True)
class FlipScore:
    mean: float  # mean per-pixel FLIP over the frame
    p99: float  # its 99th percentile: a small region gone wrong

    def __str__(self) -> str:
        return f"FLIP mean {self.mean:.4f}, p99 {self.p99:.3f}"


def flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """(H, W) per-pixel LDR FLIP of two 8-bit sRGB frames (H, W, 3|4), at FLIP's default
    67 pixels per degree."""
    import flip_evaluator

    if reference.shape[:2] != test.shape[:2]:
        raise ValueError(f"reference {reference.shape} and test {test.shape} differ in size")
    error, _, _ = flip_evaluator.evaluate(_rgb(reference), _rgb(test), "LDR", applyMagma=False)
    return np.asarray(error, np.float64).reshape(reference.shape[:2])


def _rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 in [0, 1] of an 8-bit RGB or RGBA image."""
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] < 3:
        raise ValueError(f"expected an 8-bit (H, W, 3|4) image, got {image.dtype} {image.shape}")
    return np.ascontiguousarray(image[..., :3], np.float32) / np.float32(255.0)


def flip_score(reference: np.ndarray, test: np.ndarray) -> FlipScore:
    error = flip_map(reference, test)
    return FlipScore(float(error.mean()), float(np.percentile(error, 99.0)))


def reference_radiance(scene: Any, *, size: tuple[int, int], spp: int, env: Any,
                       camera: int | None = None, ctx: Any = None,
                       cache: Path | bool = True, max_bounces: int | None = None
                       ) -> np.ndarray:
    """The path tracer's (h, w, 3) radiance of ``scene`` (a glTF path or None for the
    built-in scene): from the cache when it holds it; ``cache`` False never caches, a
    Path caches there; ``max_bounces`` None: the pipeline file's."""
    from himalaya.app.renderer import Renderer, load_scene
    from himalaya.scene.content_hash import scene_content_hash
    from himalaya.scene.denoise import available as denoises
    from himalaya.scene.environment import environment_identity

    data = load_scene(scene)
    key = hashlib.sha256(json.dumps([
        CACHE_VERSION, scene_content_hash(data), environment_identity(env), list(size), spp,
        camera, hashlib.sha256(REFERENCE_PIPELINE.read_bytes()).hexdigest(), denoises(),
        max_bounces],
    ).encode()).hexdigest()
    folder = None if cache is False else (cache_root("reference") if cache is True
                                          else Path(cache))  # type: ignore[arg-type]
    path = None if folder is None else folder / f"{key}.npy"
    if path is not None:
        payload = read_verified(path)
        if payload is not None:
            return np.load(io.BytesIO(payload), allow_pickle=False)
    from himalaya.graph.executor import Job

    overrides = {} if max_bounces is None else {"trace": {"max_bounces": max_bounces}}
    with Renderer(data, REFERENCE_PIPELINE, size=size, env=env, camera=camera, ctx=ctx,
                  overrides=overrides) as r:
        r.executor.run(Job(spp, name="reference"), progress=False)
        radiance = (r.denoised(hdr=True) if denoises()
                    else r.executor.readback(r.hdr_resource()))[..., :3]
    radiance = np.ascontiguousarray(radiance, np.float32)
    if path is not None:
        buf = io.BytesIO()
        np.save(buf, radiance)
        with contextlib.suppress(OSError):  # an unwritable cache costs time, not the result
            write_atomic(path, buf.getvalue())
    return radiance
