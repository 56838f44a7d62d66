"""The GPU bake on lavapipe: analytic environments with known answers, checked texel by
texel, and the split-sum LUT against a float64 numpy integration."""

from __future__ import annotations

import numpy as np
import pytest

from himalaya.rhi.context import Context
from himalaya.scene.environment import equirect_directions
from himalaya.scene.ibl import IBL, IBLBaker
from himalaya.scene.ibl.transfer import read_image
from tests.ibl import cube_reference

pytestmark = pytest.mark.gpu

SMALL = dict(cube_size=16, irradiance_size=8, specular_mips=5, samples=32, lut_size=16,
             lut_samples=64)


def _read(ctx: Context, ibl: IBL, name: str) -> list[np.ndarray]:
    return [m.astype(np.float32) for m in read_image(ctx, getattr(ibl, name),
                                                     "SHADER_READ_ONLY_OPTIMAL")]


def _equirect_pixel(d: np.ndarray, width: int, height: int) -> tuple[int, int]:
    """The documented equirect convention, spelled out here rather than imported."""
    u = 0.5 + np.arctan2(d[0], -d[2]) / (2 * np.pi)
    v = np.arccos(d[1]) / np.pi
    return int(v * height), int(u * width) % width


def test_constant_environment_bakes_to_constants(vk_ctx: Context) -> None:
    baker = IBLBaker(vk_ctx)
    ibl = baker.bake(np.ones((32, 64, 3), np.float32), **SMALL)
    try:
        environment = _read(vk_ctx, ibl, "environment")
        assert len(environment) == 5  # 16, 8, 4, 2, 1: the full chain
        for mip, texels in enumerate(environment):
            assert texels.shape == (6, 16 >> mip, 16 >> mip, 4)
            np.testing.assert_allclose(texels[..., :3], 1.0, atol=1e-3, err_msg=f"mip {mip}")
        (irradiance,) = _read(vk_ctx, ibl, "irradiance")
        assert irradiance.shape == (6, 8, 8, 4)
        np.testing.assert_allclose(irradiance[..., :3], 1.0, rtol=0.01)
        prefiltered = _read(vk_ctx, ibl, "prefiltered")
        assert len(prefiltered) == ibl.prefiltered_mips == 5
        for mip, texels in enumerate(prefiltered):
            np.testing.assert_allclose(texels[..., :3], 1.0, rtol=0.01, err_msg=f"mip {mip}")
        indices = (ibl.environment_index, ibl.irradiance_index, ibl.prefiltered_index)
        assert len(set(indices)) == 3 and min(indices) >= 1  # cubemap 0 is the default
        assert ibl.brdf_lut_index >= 3  # textures 0-2 are the defaults
        assert not ibl.from_cache
    finally:
        ibl.destroy(vk_ctx)


def _dfg_reference(n_dot_v: float, roughness: float, n1: int = 4096, n2: int = 256):
    """(A, B) of the split sum in float64: a midpoint rule over the GGX-warped square of
    half vectors (pdf D(h) n.h), with the same roughness and N.V guards as brdf.glsl."""
    alpha = max(roughness, 0.045) ** 2
    a2 = alpha * alpha
    nv = max(n_dot_v, 1e-4)
    v = np.array([np.sqrt(1.0 - nv * nv), 0.0, nv])
    u1, u2 = np.meshgrid((np.arange(n1) + 0.5) / n1, (np.arange(n2) + 0.5) / n2, indexing="ij")
    cos_h = np.sqrt((1.0 - u1) / (1.0 + (a2 - 1.0) * u1))
    sin_h = np.sqrt(1.0 - cos_h * cos_h)
    h = np.stack([sin_h * np.cos(2 * np.pi * u2), sin_h * np.sin(2 * np.pi * u2), cos_h], -1)
    vh = h @ v
    nl = (2.0 * vh[..., None] * h - v)[..., 2]
    ok = (nl > 0) & (vh > 0)
    nl, vh = np.where(ok, nl, 1.0), np.where(ok, vh, 1.0)
    # height-correlated Smith V = G2 / (4 n.l n.v); f n.l / pdf(l) = 4 V n.l v.h / n.h
    vis = 0.5 / (nl * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2))
    weight = np.where(ok, 4.0 * vis * nl * vh / cos_h, 0.0)
    fc = (1.0 - vh) ** 5
    return float(np.mean((1.0 - fc) * weight)), float(np.mean(fc * weight))


def test_brdf_lut_matches_float64_integration(vk_ctx: Context) -> None:
    size = 16
    baker = IBLBaker(vk_ctx)
    ibl = baker.bake(np.ones((8, 16, 3), np.float32), **{**SMALL, "lut_size": size,
                                                          "lut_samples": 512})
    try:
        (lut,) = read_image(vk_ctx, ibl.brdf_lut, "SHADER_READ_ONLY_OPTIMAL")
        lut = lut[0].astype(np.float64)  # (rows = roughness, cols = N.V, 2)
        assert lut.shape == (size, size, 2)
        for col, row in [(0, 0), (0, 9), (2, 15), (5, 3), (8, 8), (12, 1), (15, 15), (15, 6)]:
            n_dot_v, roughness = (col + 0.5) / size, (row + 0.5) / size
            a, b = _dfg_reference(n_dot_v, roughness)
            np.testing.assert_allclose(
                lut[row, col], (a, b), atol=1e-2, err_msg=f"N.V {n_dot_v}, roughness {roughness}"
            )
        # a mirror seen head-on reflects everything: A + B -> 1
        assert lut[0, -1].sum() == pytest.approx(1.0, abs=0.01)
    finally:
        ibl.destroy(vk_ctx)


# (face, row, col) of 16x16 faces, one on each face, away from the centres
SPOTS = [(0, 3, 11), (1, 12, 2), (2, 5, 9), (3, 10, 4), (4, 1, 6), (5, 14, 13)]


@pytest.mark.parametrize(("face", "row", "col"), SPOTS)
def test_bright_spot_lands_on_the_vulkan_texel(
    vk_ctx: Context, face: int, row: int, col: int
) -> None:
    """A spot at a known direction in the equirect must light the texel that a
    samplerCube lookup of that direction reads, per the Vulkan spec's face table."""
    target = cube_reference.texel_direction(face, row, col, 16)
    h, w = 64, 128
    dirs = np.stack(np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h), -1)
    phi, theta = 2 * np.pi * (dirs[..., 0] - 0.5), np.pi * dirs[..., 1]
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], -1)
    angle = np.arccos(np.clip(d @ target, -1, 1))
    equirect = np.repeat(np.exp(-((angle / np.radians(2.0)) ** 2))[..., None], 3, -1)
    assert _equirect_pixel(target, w, h) == np.unravel_index(np.argmax(angle * -1), (h, w))
    ibl = IBLBaker(vk_ctx).bake(equirect.astype(np.float32), **SMALL)
    try:
        env = _read(vk_ctx, ibl, "environment")[0][..., 0]
        found = np.unravel_index(np.argmax(env), env.shape)
        assert found == (face, row, col), (
            f"spot for {cube_reference.FACES[face]} texel ({row}, {col}) found on "
            f"{cube_reference.FACES[found[0]]} texel ({found[1]}, {found[2]})"
        )
    finally:
        ibl.destroy(vk_ctx)


def test_irradiance_of_a_bright_upper_hemisphere(vk_ctx: Context) -> None:
    """Radiance 1 above the horizon, 0 below: irradiance / pi = (1 + n.y) / 2."""
    equirect = np.zeros((64, 128, 3), np.float32)
    equirect[:32] = 1.0
    ibl = IBLBaker(vk_ctx).bake(equirect, **{**SMALL, "cube_size": 32})
    try:
        (irradiance,) = _read(vk_ctx, ibl, "irradiance")
        normals = cube_reference.texel_directions(8)
        expected = 0.5 * (1.0 + normals[..., 1])
        np.testing.assert_allclose(irradiance[..., 0], expected, atol=0.02)
        np.testing.assert_allclose(irradiance[..., 1], irradiance[..., 0])
    finally:
        ibl.destroy(vk_ctx)


def _prefiltered_reference(n: np.ndarray, roughness: float) -> float:
    """What prefilter.comp estimates, in float64 by quadrature over a sphere grid: the
    mean radiance under the GGX lobe around n with N = V = R, weighted by D(h) n.l, for
    radiance 1 above the horizon and 0 below."""
    alpha = max(roughness, 0.045) ** 2
    a2 = alpha * alpha
    theta = (np.arange(512) + 0.5) / 512 * np.pi
    phi = (np.arange(1024) + 0.5) / 1024 * 2 * np.pi
    theta, phi = np.meshgrid(theta, phi, indexing="ij")
    light = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), np.sin(theta) * np.sin(phi)], -1)
    h = light + n
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    n_dot_h = h @ n
    d = a2 / (np.pi * (n_dot_h * n_dot_h * (a2 - 1.0) + 1.0) ** 2)
    weight = np.where(light @ n > 0, d * (light @ n) * np.sin(theta), 0.0)
    return float((weight * (light[..., 1] > 0)).sum() / weight.sum())


def test_prefiltered_lobes_of_a_bright_upper_hemisphere(vk_ctx: Context) -> None:
    equirect = np.zeros((64, 128, 3), np.float32)
    equirect[:32] = 1.0
    params = {**SMALL, "cube_size": 32, "samples": 256}
    ibl = IBLBaker(vk_ctx).bake(equirect, **params)
    try:
        prefiltered = _read(vk_ctx, ibl, "prefiltered")
        environment = _read(vk_ctx, ibl, "environment")
        np.testing.assert_array_equal(prefiltered[0], environment[0])  # the mirror
        for mip in (1, 2, 4):
            size = 32 >> mip
            roughness = mip / (ibl.prefiltered_mips - 1)
            for face, row, col in [(0, 0, 0), (0, size // 2, size // 2), (2, 0, 0),
                                   (4, size - 1, size // 2), (5, size // 4, size // 2)]:
                n = cube_reference.texel_direction(face, row, col, size)
                np.testing.assert_allclose(
                    prefiltered[mip][face, row, col, 0],
                    _prefiltered_reference(n, roughness),
                    atol=0.03,
                    err_msg=f"mip {mip} face {face} texel ({row}, {col})",
                )
    finally:
        ibl.destroy(vk_ctx)


def _ggx_d(n_dot_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    return a2 / (np.pi * (n_dot_h * n_dot_h * (a2 - 1.0) + 1.0) ** 2)


def _small_source_reference(
    normals: np.ndarray, source: np.ndarray, power: float, roughness: float
) -> np.ndarray:
    """Prefiltered value of a source of (radiance x solid angle) ``power`` much smaller
    than the lobe: power D(h) n.l / W, with W the integral of D(h) n.l over the lobe."""
    alpha = max(roughness, 0.045) ** 2
    theta = (np.arange(8192) + 0.5) / 8192 * (np.pi / 2)  # angle of l from n = v
    w = (_ggx_d(np.cos(theta / 2), alpha) * np.cos(theta) * np.sin(theta)).sum()
    w *= (np.pi / 2) / 8192 * 2 * np.pi
    n_dot_l = normals @ source
    h = normals + source
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    n_dot_h = np.sum(h * normals, axis=-1)
    return np.where(n_dot_l > 0, power * _ggx_d(n_dot_h, alpha) * n_dot_l / w, 0.0)


def test_small_bright_source_gives_no_fireflies(vk_ctx: Context) -> None:
    """A 3-degree 'sun' of radiance 20000 on black. Point-sampling it with 16 GGX samples
    would put ~20000/16 into the texels whose samples hit it and 0 beside them; reading
    each sample from the mip that matches its solid angle keeps every texel near the
    smooth answer, and with 256 samples the lobe's peak is right."""
    h, w = 64, 128
    dirs = equirect_directions(w, h)
    source = np.array([0.3, 0.8, -0.5]) / np.linalg.norm([0.3, 0.8, -0.5])
    disk = np.degrees(np.arccos(np.clip(dirs @ source, -1, 1))) < 3.0
    equirect = np.zeros((h, w, 3), np.float32)
    equirect[disk] = 20000.0
    edges = np.cos(np.pi * np.arange(h + 1) / h)
    row_solid_angle = (2 * np.pi / w) * (edges[:-1] - edges[1:])
    power = float((disk * row_solid_angle[:, None]).sum() * 20000.0)
    baker = IBLBaker(vk_ctx)
    for samples, peak_tolerance in ((16, None), (256, 0.15)):
        ibl = baker.bake(equirect, **{**SMALL, "cube_size": 64, "samples": samples})
        try:
            prefiltered = _read(vk_ctx, ibl, "prefiltered")
            for mip in (2, 3, 4):
                roughness = mip / (ibl.prefiltered_mips - 1)
                normals = cube_reference.texel_directions(64 >> mip)
                peak = _small_source_reference(normals, source, power, roughness).max()
                got = prefiltered[mip][..., 0].max()
                assert got < 1.25 * peak, f"{samples} samples, mip {mip}: {got} vs {peak}"
                if peak_tolerance is not None:
                    assert got == pytest.approx(peak, rel=peak_tolerance), f"mip {mip}"
        finally:
            ibl.destroy(vk_ctx)


def test_nan_and_inf_do_not_propagate(vk_ctx: Context) -> None:
    equirect = np.full((32, 64, 3), 0.5, np.float32)
    equirect[3, 7] = np.nan
    equirect[20, 40] = (np.inf, -np.inf, 1e30)
    equirect[10, 10] = -5.0
    ibl = IBLBaker(vk_ctx).bake(equirect, **SMALL)
    try:
        for name in ("environment", "irradiance", "prefiltered", "brdf_lut"):
            for mip, texels in enumerate(_read(vk_ctx, ibl, name)):
                assert np.isfinite(texels).all(), f"{name} mip {mip}"
                assert texels.min() >= 0.0, f"{name} mip {mip}"
        # +inf became the largest float16, and its energy reached the coarse mips
        top = _read(vk_ctx, ibl, "environment")[-1][..., 0]
        assert top.max() > 0.5 + 65504.0 / (6 * 16 * 16) * 0.2
    finally:
        ibl.destroy(vk_ctx)


def test_rejects_bad_parameters(vk_ctx: Context) -> None:
    baker = IBLBaker(vk_ctx)
    white = np.ones((8, 16, 3), np.float32)
    with pytest.raises(ValueError, match="power of two"):
        baker.bake(white, cube_size=24)
    with pytest.raises(ValueError, match="specular_mips"):
        baker.bake(white, cube_size=16, specular_mips=9)
    with pytest.raises(ValueError, match="shape"):
        baker.bake(np.ones((8, 16), np.float32))
