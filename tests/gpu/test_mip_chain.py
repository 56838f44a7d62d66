"""pipelines/examples/mip_chain.yaml: six mips of one image filtered down and back up, each
pass on its own mip, on lavapipe with synchronization validation on. Every mip is checked
against a float64 model of the filters (mip_filter.glsl) run on the pattern read back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from himalaya.graph.executor import Executor
from himalaya.graph.export import to_json
from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu
PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "mip_chain.yaml"
HALF_MAX = 65504.0


def bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Clamp-to-edge bilinear lookup at pixel coordinates (texel centres at k + 0.5)."""
    h, w = img.shape[:2]
    x, y = x - 0.5, y - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]

    def at(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        return img[np.clip(j, 0, h - 1), np.clip(i, 0, w - 1)]

    top = at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx
    bottom = at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def sanitize(c: np.ndarray) -> np.ndarray:
    return np.minimum(np.where(c > 0, c, 0.0), HALF_MAX)


def downsample(src: np.ndarray, size: tuple[int, int], karis: bool) -> np.ndarray:
    w, h = size
    sh, sw = src.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    cx, cy = xs / w * sw, ys / h * sh

    def tap(dx: float, dy: float) -> np.ndarray:
        return sanitize(bilinear(src, cx + dx, cy + dy))

    a, b, c = tap(-2, -2), tap(0, -2), tap(2, -2)
    d, e = tap(-1, -1), tap(1, -1)
    f, g, hh = tap(-2, 0), tap(0, 0), tap(2, 0)
    i, j = tap(-1, 1), tap(1, 1)
    k, ll, m = tap(-2, 2), tap(0, 2), tap(2, 2)
    boxes = [(d + e + i + j) / 4, (a + b + f + g) / 4, (b + c + g + hh) / 4,
             (f + g + k + ll) / 4, (g + hh + ll + m) / 4]
    weights = [0.5, 0.125, 0.125, 0.125, 0.125]
    total = np.zeros((h, w, 1))
    acc = np.zeros_like(g)
    for box, wt in zip(boxes, weights, strict=True):
        if karis:
            luma = box[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
            wt = wt / (1 + luma)[..., None]
        acc = acc + box * wt
        total = total + wt
    return np.minimum(acc / total, HALF_MAX)


def upsample(src: np.ndarray, dst: np.ndarray, radius: float = 1.0) -> np.ndarray:
    h, w = dst.shape[:2]
    sh, sw = src.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    cx, cy = xs / w * sw, ys / h * sh
    tent = np.zeros_like(dst)
    for dx, dy, wt in [(0, 0, 4), (-1, 0, 2), (1, 0, 2), (0, -1, 2), (0, 1, 2),
                       (-1, -1, 1), (1, 1, 1), (-1, 1, 1), (1, -1, 1)]:
        tent += wt * sanitize(bilinear(src, cx + dx * radius, cy + dy * radius))
    return np.minimum(sanitize(dst) + tent / 16, HALF_MAX)


@pytest.fixture(scope="module")
def rendered(vk_ctx):
    with Executor(vk_ctx, PIPELINE, CompileOptions(viewport=(256, 128))) as ex:
        ex.render(2)
        source = ex.readback("source").astype(np.float64)
        mips = [ex.readback("chain", mip=i).astype(np.float64) for i in range(6)]
        hdr = ex.readback("hdr").astype(np.float64)
        plan = ex.plan
    return source, mips, hdr, plan


def test_every_mip_matches_the_filters(rendered):
    source, mips, hdr, _ = rendered
    assert [m.shape[:2] for m in mips] == [(64 >> i, 128 >> i) for i in range(6)]
    down = [downsample(source, (128, 64), karis=True)]
    for i in range(1, 6):
        down.append(downsample(down[-1], (128 >> i, 64 >> i), karis=False))
    final = [None] * 6
    final[5] = down[5]
    for i in range(4, -1, -1):
        final[i] = upsample(final[i + 1], down[i])
    for i in range(6):
        np.testing.assert_allclose(mips[i], final[i], rtol=4e-3, atol=4e-3,
                                   err_msg=f"mip {i}")
    composite = source + 0.05 * bilinear(final[0], *np.meshgrid(
        np.arange(256) / 2 + 0.25, np.arange(128) / 2 + 0.25))
    np.testing.assert_allclose(hdr, composite, rtol=4e-3, atol=4e-3)
    # the chain blurred the checkerboard: its smallest mip is nearly flat
    spread = mips[5][..., :3].std(axis=(0, 1)) / source[..., :3].std(axis=(0, 1))
    assert (spread < 0.1).all(), spread


def test_barriers_name_one_mip_each(rendered):
    *_, plan = rendered
    chain = [b for b in plan.barriers if b.resource == "chain"]
    assert chain and all(b.mips is not None and b.mips[1] == 1 for b in chain)
    # pass N reads mip i while pass N+1 writes mip i+1: one barrier per mip, none whole
    down2 = [(b.mips, b.old_layout, b.new_layout) for b in chain if b.before == "down_2"]
    assert sorted(down2) == [((1, 1), "GENERAL", "SHADER_READ_ONLY_OPTIMAL"),
                             ((2, 1), "UNDEFINED", "GENERAL")]
    data = json.loads(to_json(plan))
    ranges = {tuple(b["mips"]) for b in data["barriers"] if b["resource"] == "chain"}
    assert ranges == {(i, 1) for i in range(6)}
    assert all(b["layers"] == [0, 1] for b in data["barriers"] if b["resource"] == "chain")
    assert [p["name"] for p in data["passes"]][:7] == [
        "pattern", "down_0", "down_1", "down_2", "down_3", "down_4", "down_5"]


@pytest.mark.parametrize("color, expect", [
    # past rgba16f's range: the pattern stores +Inf or the largest half (lavapipe), and
    # the upsample's sums pass it either way
    ((1e6, 1e6, 1e6, 1.0), "finite"),
    ((0.0, 0.0, 0.0, 0.0), "black"),
])
def test_hard_sources_stay_finite(vk_ctx, color, expect):
    opts = CompileOptions(viewport=(64, 64), overrides={"pattern": {"color_b": color}})
    with Executor(vk_ctx, PIPELINE, opts) as ex:
        ex.render(1)
        source = ex.readback("source")
        mips = [ex.readback("chain", mip=i) for i in range(6)]
    if expect == "finite":
        assert source.max() >= HALF_MAX
        for m in mips:
            assert np.isfinite(m).all() and (m >= 0).all() and (m <= HALF_MAX).all()
        assert mips[5][..., :3].max() > 100  # the bright half is still bright, not lost
    else:
        assert all((m[..., :3] == 0).all() for m in mips)
