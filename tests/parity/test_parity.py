"""The raster path and the path tracer see the same scene: first-hit ids, depth, normal
and albedo agree per pixel (edges aside) for every shipped asset, the built-in scene and
generated scenes that stress the scene's structure; and a scene renders the same in both
paths whatever structure (primitives, instancing, hierarchy) expresses it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.app.image_io import write_image
from himalaya.app.parity import compare_first_hits, render_first_hits
from tests.parity.scenes import ParityScene, stress_scenes, twins
from tests.raster.test_raster_render import ASSET_MODELS

pytestmark = pytest.mark.gpu
SIZE = (96, 96)
STRESS = ("multi_primitive", "shared_mesh", "gpu_instancing", "mirrored", "deep_hierarchy",
          "multi_uv", "camera_aspect", "single_sided_backfaces", "two_sided_normal_map",
          "mirrored_two_sided")
TWINS = ("primitive_split", "instancing_expanded", "hierarchy_flattened")
PIPELINES = Path(__file__).resolve().parents[2] / "pipelines"


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ParityScene]:
    return {s.name: s for s in stress_scenes(tmp_path_factory.mktemp("parity"))}


@pytest.fixture(scope="module")
def twin_pairs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Any, Any, str]]:
    pairs = twins(tmp_path_factory.mktemp("twins"))
    return {a.name.removesuffix("_original"): (a, b, what) for a, b, what in pairs}


# what every check must have looked at, so that none passes by comparing nothing; the
# triangle and prepass-normal checks may see no pixels where triangles are smaller than
# their neighbourhoods or every material is normal-mapped, so generated scenes, whose
# triangles are large, name them in ``expect``
ALWAYS = ("coverage", "surface", "depth", "normal", "albedo")


def assert_parity(ctx: Any, scene: Any, camera: int | None, out: Path,
                  expect: tuple[str, ...] = ()) -> None:
    raster, pt, materials = render_first_hits(scene, size=SIZE, camera=camera, ctx=ctx)
    report = compare_first_hits(raster, pt, materials)
    for name in (*ALWAYS, *expect):
        assert report.checks[name].compared > 0.02 * SIZE[0] * SIZE[1], (
            f"{name} compared too few pixels:\n{report.summary()}")
    failures = report.failures()
    if failures:
        path = write_image(out / "mismatch.png", report.mismatch_image())
        pytest.fail(f"the paths disagree: {'; '.join(failures)}\n{report.summary()}\n"
                    f"mismatch image: {path}", pytrace=False)


def test_builtin_scene_parity(vk_ctx: Any, tmp_path: Path) -> None:
    assert_parity(vk_ctx, None, None, tmp_path)


@pytest.mark.parametrize("model", ASSET_MODELS)
def test_shipped_asset_parity(vk_ctx: Any, assets: Path, model: str, tmp_path: Path) -> None:
    assert_parity(vk_ctx, assets / "gltf" / model, None, tmp_path)


@pytest.mark.parametrize("name", STRESS)
def test_generated_scene_parity(vk_ctx: Any, generated: dict[str, ParityScene], name: str,
                                tmp_path: Path) -> None:
    scene = generated[name]
    expect = ("triangle",) if vk_ctx.caps.primitive_id_in_fragment else ()
    if "normal_map" not in name and "two_sided" not in name:
        expect += ("prepass normal",)
    assert_parity(vk_ctx, scene.path, scene.camera, tmp_path, expect)


def _render(ctx: Any, scene: ParityScene, pipeline: str, frames: int) -> np.ndarray:
    from himalaya.app.renderer import Renderer

    with Renderer(scene.path, PIPELINES / pipeline, ctx=ctx, size=(64, 64), env="sky",
                  env_size=16, camera=scene.camera) as r:
        return r.render_hdr(frames)[..., :3]


@pytest.mark.parametrize("name", TWINS)
def test_structure_does_not_change_the_image(vk_ctx: Any, twin_pairs: dict[str, Any],
                                             name: str) -> None:
    original, twin, what = twin_pairs[name]
    for pipeline, frames in (("raster.yaml", 1), ("reference_pt.yaml", 4)):
        a = _render(vk_ctx, original, pipeline, frames)
        b = _render(vk_ctx, twin, pipeline, frames)
        assert np.isfinite(a).all() and np.isfinite(b).all()
        assert a.std() > 0.01, f"{pipeline}: a flat image"
        close = np.abs(a - b) <= 1e-3 + 1e-2 * np.abs(a)
        assert close.mean() >= 0.99, (
            f"{pipeline}, {what}: {100 * (1 - close.mean()):.2f} % of pixels differ "
            f"(largest difference {np.abs(a - b).max():.4f})")
        np.testing.assert_allclose(b.mean(axis=(0, 1)), a.mean(axis=(0, 1)), rtol=2e-3)
