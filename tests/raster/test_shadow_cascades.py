"""The shadow cascades block: its numpy dtype is the shaders' std140 layout, csm_shadow
fills each frame slot's copy every frame, and a moved camera refits it."""

from __future__ import annotations

import json
import subprocess
import tempfile

import numpy as np
import pytest

from himalaya.passes.raster.cascades_block import SHADOW_CASCADES

pytestmark = pytest.mark.gpu
SIZE = (64, 48)


def _ubo_offsets(ctx, shader: str, stage: str, defines: dict[str, str], binding: int):
    from himalaya.rhi.reflection import tool

    spirv = ctx.pipelines.shaders.compile(shader, defines, stage)
    with tempfile.NamedTemporaryFile(suffix=".spv") as f:
        f.write(spirv)
        f.flush()
        data = json.loads(subprocess.run([tool(), f.name, "--reflect"], capture_output=True,
                                         text=True, check=True).stdout)
    ubo = next(u for u in data["ubos"] if u["set"] == 2 and u["binding"] == binding)
    return [m["offset"] for m in data["types"][ubo["type"]]["members"]], ubo["block_size"]


@pytest.mark.parametrize(("shader", "stage", "defines", "binding"), [
    ("raster/mesh.vert", "vertex", {"SHADOW": "1"}, 0),
    ("raster/gpu_cull.comp", "compute", {"SHADOW_VIEWS": "1"}, 1),
    ("raster/forward.frag", "fragment", {}, 2),
])
def test_dtype_matches_every_shader(vk_ctx, shader, stage, defines, binding):
    offsets, size = _ubo_offsets(vk_ctx, shader, stage, defines, binding)
    # a shader may leave unused trailing members out; the ones it has sit where numpy has them
    expected = [SHADOW_CASCADES.fields[n][1] for n in SHADOW_CASCADES.names]
    assert offsets == expected[: len(offsets)]
    assert size <= SHADOW_CASCADES.itemsize


def _copies(r) -> list[np.ndarray]:
    ex = r.executor
    out = []
    for handle in ex._phys["cascades"].handles:
        mapped = r.ctx.resources.buffer(handle).mapped
        out.append(np.frombuffer(bytes(mapped[: SHADOW_CASCADES.itemsize]), SHADOW_CASCADES)[0])
    return out


def test_every_frame_slot_holds_this_cameras_cascades(vk_ctx):
    from dataclasses import replace

    from himalaya.app.renderer import Renderer

    with Renderer(None, ctx=vk_ctx, size=SIZE, env_size=32) as r:
        assert r.plan.resource("cascades").lifetime == "per_frame"
        r.render(2)
        a, b = _copies(r)
        assert a["count"] == b["count"] == 4
        assert np.isfinite(a["view_proj"]).all() and a["splits"][3] > a["splits"][0] > 0
        # a static camera: both slots were written (the fit was reused, not skipped)
        np.testing.assert_array_equal(a["view_proj"], b["view_proj"])
        cam = r.executor.camera
        shifted = cam.view.copy()
        shifted[0, 3] += 1.0  # a metre to the side
        moved = replace(cam, view=shifted)
        r.executor.set_view(moved)
        r.render(1)
        newest = _copies(r)[(r.executor.frame - 1) % 2]
        assert not np.array_equal(newest["view_proj"], a["view_proj"])
