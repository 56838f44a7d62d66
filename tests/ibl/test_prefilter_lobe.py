"""The raster path's IBL specular lookup (lighting.glsl's image_based_light, run through
shaders/tests/ibl_lookup.comp with the GlobalUBO that write_scene_lighting fills) over a
baked non-uniform environment, against the float64 GGX lobes of tests/ibl/lobe_reference.py.

A white furnace hides the roughness -> mip mapping (every mip holds the same constant),
so the environment is a sky gradient with coloured lobes of four sizes, and the
directions R look at their centres and flanks, where each mip of the prefiltered chain
differs from the next by far more than the tolerance (test_the_environment_tells_the_mips_apart).

The bake keeps mip m = the lobe of perceptual roughness m / (mips - 1), so roughness r
must read lod = r (mips - 1) with linear filtering between mips: the reference at r is
lod_blend of the exact lobes of the mips around that lod (the exact lobe of an in-between
roughness is not what any mip chain can return; it differs from the blend by up to 25 %
here). Two checks:

- the lod fitted to the GPU values (the blend that matches all directions best, in log
  space) is the lod the roughness asks for, to LOD_SLACK mips. Measured: at most 0.14
  (the bake's filtering makes rough mips look slightly blurrier than their lobe); a lod
  formula off by one mip, or fed roughness^2, moves it by 0.4 to 1 mip at some roughness.
- every value is within VALUE_FLOOR of the reference's brightest channel plus a fraction
  of the step between the two neighbouring mips. The floor covers float16 storage, the
  1024 Hammersley samples of the estimate and the equirect -> cube texel filtering
  (measured <= 1.4 %). The step fraction covers the bake's blur beyond the GGX lobe: its
  taps read the environment one mip coarser than their solid angle (prefilter.comp's
  bias), and a 64^2 cube's mips are bilinearly reconstructed between texel centres,
  4^2 per face at the last mip, where a face centre is a texel corner. Measured: <= 0.07
  of a step up to lod mips - 2, <= 0.40 above it; a lookup one mip off is a whole step.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from tests.ibl import lobe_reference as ref
from tests.numerics.harness import Batch

pytestmark = pytest.mark.gpu

SHADER = "tests/ibl_lookup.comp"
MIPS = 5  # specular_mips: roughness 0, 0.25, 0.5, 0.75, 1
BAKE = dict(cube_size=64, irradiance_size=8, specular_mips=MIPS, samples=1024, lut_size=16,
            lut_samples=64)
EQUIRECT = (256, 128)
AT_MIPS = (0.0, 0.25, 0.5, 0.75, 1.0)
BETWEEN = (0.1, 0.4, 0.6, 0.9)
LOD_SLACK = 0.3  # mips
VALUE_FLOOR = 0.02  # of the reference's brightest channel
STEP_FRACTION = 0.25  # of the neighbouring mips' difference, up to lod MIPS - 2
LAST_STEP_FRACTION = 0.6  # above it: the last mip has 4^2 texels per face
MIN_STEP = 0.2  # of the brightest channel: how far apart adjacent mips must be somewhere


def _directions() -> np.ndarray:
    """Each lobe's centre and two flank points (about one width away), straight up and
    straight down."""
    out = []
    for lobe in ref.LOBES:
        c = lobe.unit_axis()
        out.append(c)
        for side in ref.basis(c):
            d = c + np.tan(lobe.width) * side
            out.append(d / np.linalg.norm(d))
    out += [np.array([0.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0])]
    return np.array(out)


def _write_frame_data(ctx: Any, ibl: Any, owner: object) -> None:
    """Frame slot 0's GlobalUBO as the renderer fills it for this IBL."""
    from himalaya.graph.frame_data import GLOBAL_UBO, default_frame_data
    from himalaya.rhi.frame_bindings import FrameBindings
    from himalaya.scene.frame_lighting import write_scene_lighting

    fd = default_frame_data()
    write_scene_lighting(fd, [], None, ibl, env_mean=1.0)
    bindings = FrameBindings.of(ctx)
    bindings.claim(0, owner)  # waits if an executor's frame may still read slot 0
    bindings.frame_data(GLOBAL_UBO)[0][...] = fd


@pytest.fixture(scope="module")
def lookups(vk_ctx: Any) -> Iterator[dict[float, np.ndarray]]:
    """roughness -> (directions, 3) what the lookup returned."""
    from himalaya.rhi.frame_bindings import FrameBindings
    from himalaya.scene.ibl import IBLBaker

    ibl = IBLBaker(vk_ctx).bake(ref.equirect(*EQUIRECT), **BAKE)
    owner = object()
    try:
        _write_frame_data(vk_ctx, ibl, owner)
        dirs = _directions()
        batch = Batch(SHADER)
        for r in (*AT_MIPS, *BETWEEN):
            batch.add(f"{r}", 0, len(dirs), a=np.c_[dirs, np.full(len(dirs), r)])
        cases = batch.run(vk_ctx, standard_sets=True)
        yield {float(name): case.result("x", 3) for name, case in cases.items()}
    finally:
        FrameBindings.of(vk_ctx).release(owner)
        vk_ctx.wait_idle()
        ibl.destroy(vk_ctx)


@pytest.fixture(scope="module")
def lobes() -> np.ndarray:
    """(MIPS, directions, 3): the exact lobe of each mip's roughness."""
    dirs = _directions()
    return np.array([[ref.prefiltered(d, m / (MIPS - 1)) for d in dirs] for m in range(MIPS)])


def _fitted_lod(got: np.ndarray, lobes: np.ndarray) -> float:
    """The lod whose blend of mips matches every direction and channel best (log space,
    so dim and bright directions count alike)."""
    candidates = np.linspace(0.0, MIPS - 1.0, 40 * (MIPS - 1) + 1)
    cost = [np.sum((np.log(got) - np.log(ref.lod_blend(lobes, lod))) ** 2)
            for lod in candidates]
    return float(candidates[int(np.argmin(cost))])


def _step(lobes: np.ndarray, lod: float) -> np.ndarray:
    """Per direction, the largest channel difference between the mips around lod (the
    last two for the last mip)."""
    lo = min(int(np.floor(lod)), MIPS - 2)
    return np.abs(lobes[lo + 1] - lobes[lo]).max(axis=1)


def test_the_environment_tells_the_mips_apart(lobes: np.ndarray) -> None:
    """Without this the checks below could not fail: somewhere every two adjacent mips
    differ by more than MIN_STEP of the brighter one."""
    for m in range(MIPS - 1):
        step = _step(lobes, m) / lobes[m].max(axis=1)
        assert step.max() > MIN_STEP, f"mips {m} and {m + 1}: at most {step.max():.3f} apart"


@pytest.mark.parametrize("roughness", (*AT_MIPS, *BETWEEN))
def test_the_lookup_reads_the_mip_of_its_roughness(
    lookups: dict[float, np.ndarray], lobes: np.ndarray, roughness: float
) -> None:
    want = roughness * (MIPS - 1)
    fitted = _fitted_lod(lookups[roughness], lobes)
    assert abs(fitted - want) <= LOD_SLACK, (
        f"roughness {roughness} should read lod {want:.2f}; the values look like lod "
        f"{fitted:.2f}")


@pytest.mark.parametrize("roughness", (*AT_MIPS, *BETWEEN))
def test_the_lookup_matches_the_lobes(
    lookups: dict[float, np.ndarray], lobes: np.ndarray, roughness: float
) -> None:
    lod = roughness * (MIPS - 1)
    want = ref.lod_blend(lobes, lod)
    got = lookups[roughness]
    fraction = STEP_FRACTION if lod <= MIPS - 2 else LAST_STEP_FRACTION
    tol = VALUE_FLOOR * want.max(axis=1) + fraction * _step(lobes, lod)
    err = np.abs(got - want).max(axis=1)
    worst = int(np.argmax(err / tol))
    assert (err <= tol).all(), (
        f"roughness {roughness}, direction {worst} {_directions()[worst]}: got {got[worst]}, "
        f"want {want[worst]} (tolerance {tol[worst]:.4f})")
