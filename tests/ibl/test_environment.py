"""HDR loading, the equirect convention and the procedural sky (CPU only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from himalaya.scene.environment import (
    LUMINANCE,
    direction_to_equirect,
    equirect_directions,
    equirect_to_direction,
    load_hdr,
    procedural_sky,
)


def _luminance(image: np.ndarray) -> np.ndarray:
    return image @ LUMINANCE


def _sample(image: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Nearest texel of an equirect in a direction, by the documented formula."""
    h, w = image.shape[:2]
    u, v = direction_to_equirect(direction)
    return image[min(int(v * h), h - 1), int(u * w) % w]


# -- load_hdr --------------------------------------------------------------------------


def test_load_hdr_reads_a_real_asset(assets: Path) -> None:
    image = load_hdr(assets / "hdri" / "studio_small_03_1k.hdr")
    assert image.dtype == np.float32
    assert image.shape == (512, 1024, 3)
    assert np.isfinite(image).all()
    assert image.min() >= 0.0
    assert image.mean() > 0.0


def test_load_hdr_missing_file_names_it(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.hdr"
    with pytest.raises(ValueError, match=r"nowhere\.hdr"):
        load_hdr(missing)


def test_load_hdr_truncated_file_names_it(assets: Path, tmp_path: Path) -> None:
    truncated = tmp_path / "truncated.hdr"
    truncated.write_bytes((assets / "hdri" / "studio_small_03_1k.hdr").read_bytes()[:20000])
    with pytest.raises(ValueError, match=r"truncated\.hdr.*corrupt"):
        load_hdr(truncated)


def test_load_hdr_rejects_other_image_formats(tmp_path: Path) -> None:
    from PIL import Image

    png = tmp_path / "picture.hdr"
    Image.new("RGB", (4, 2), (200, 10, 10)).save(png, format="PNG")
    with pytest.raises(ValueError, match=r"picture\.hdr.*not a Radiance"):
        load_hdr(png)


# -- the equirect convention -----------------------------------------------------------


@pytest.mark.parametrize(
    ("u", "v", "expected"),
    [
        (0.5, 0.5, (0, 0, -1)),  # image centre: -Z, where a default glTF camera looks
        (0.75, 0.5, (1, 0, 0)),
        (0.25, 0.5, (-1, 0, 0)),
        (0.0, 0.5, (0, 0, 1)),  # the seam
        (0.5, 0.0, (0, 1, 0)),  # top row: up
        (0.5, 1.0, (0, -1, 0)),
    ],
)
def test_equirect_directions(u: float, v: float, expected: tuple[int, int, int]) -> None:
    np.testing.assert_allclose(equirect_to_direction(u, v), expected, atol=1e-12)


def test_equirect_round_trip() -> None:
    dirs = equirect_directions(64, 32)
    u, v = direction_to_equirect(dirs)
    np.testing.assert_allclose(u, ((np.arange(64) + 0.5) / 64)[None, :].repeat(32, 0), atol=1e-12)
    np.testing.assert_allclose(v, ((np.arange(32) + 0.5) / 32)[:, None].repeat(64, 1), atol=1e-12)


# -- the procedural sky ----------------------------------------------------------------


def _travel(elevation_deg: float, azimuth_deg: float = 30.0) -> np.ndarray:
    """Travel direction of sunlight from a sun at this elevation and azimuth."""
    e, a = np.radians(elevation_deg), np.radians(azimuth_deg)
    return -np.array([np.cos(e) * np.sin(a), np.sin(e), -np.cos(e) * np.cos(a)])


@pytest.mark.parametrize("elevation", [85.0, 45.0, 15.0, 2.0, -3.0])
def test_sky_is_finite_non_negative_and_shaped(elevation: float) -> None:
    sky, sun = procedural_sky(_travel(elevation), width=128, height=64)
    assert sky.shape == (64, 128, 3)
    assert sky.dtype == np.float32
    assert np.isfinite(sky).all()
    assert sky.min() >= 0.0
    assert sky.max() < 65504.0  # fits the float16 cube without clamping
    assert np.isfinite(sun.illuminance) and sun.illuminance >= 0.0
    np.testing.assert_allclose(sun.direction, _travel(elevation), atol=1e-12)
    np.testing.assert_allclose(sun.color @ LUMINANCE, 1.0, rtol=1e-9)


@pytest.mark.parametrize("elevation", [60.0, 25.0, 8.0])
def test_sky_is_brighter_towards_the_sun(elevation: float) -> None:
    sky, _ = procedural_sky(_travel(elevation), width=256, height=128)
    lum = _luminance(sky)
    to_sun = -_travel(elevation)
    opposite = np.array([-to_sun[0], to_sun[1], -to_sun[2]])  # same elevation, across
    near_sun = _sample(lum, to_sun)
    assert near_sun > 2.0 * _sample(lum, opposite)
    # the brightest sky texel is within a few degrees of the sun
    dirs = equirect_directions(256, 128)
    brightest = dirs.reshape(-1, 3)[np.argmax(lum)]
    assert np.degrees(np.arccos(np.clip(brightest @ to_sun, -1, 1))) < 6.0


def test_sky_is_continuous_across_horizon_and_seam() -> None:
    sky, _ = procedural_sky(_travel(20.0), width=256, height=128)
    lum = _luminance(sky).astype(np.float64)
    above, below = lum[63], lum[64]  # the rows either side of the horizon
    assert np.max(np.abs(above - below) / np.maximum(above, below)) < 0.1
    # the sky-to-ground change is spread over several rows (the 5 degree blend), not
    # taken in one step: no row pair holds more than half of it
    band = lum[60:72]
    change = np.abs(lum[63] - lum[75])
    assert np.max(np.abs(np.diff(band, axis=0)) / change) < 0.5
    seam = np.abs(lum[:, 0] - lum[:, -1]) / np.maximum(lum[:, 0], lum[:, -1])
    assert seam.max() < 0.05


def test_sky_units_are_plausible_for_a_high_sun() -> None:
    sky, sun = procedural_sky(np.array([0.0, -1.0, 0.0]), width=256, height=128)
    assert 80_000 < sun.illuminance < 110_000  # ~100 klux at the ground
    lum = _luminance(sky).astype(np.float64)
    dirs = equirect_directions(256, 128)
    edges = np.cos(np.pi * np.arange(129) / 128)
    solid = (2 * np.pi / 256) * (edges[:-1] - edges[1:])
    sky_lux = float((lum * np.maximum(dirs[..., 1], 0) * solid[:, None]).sum())
    # the IES clear sky: 0.8 + 15.5 klux of diffuse light beside the sun
    assert sky_lux == pytest.approx(16_300, rel=0.02)
    # the ground reflects albedo * (sun + sky) / pi
    assert lum[-1].mean() == pytest.approx(0.3 * (sun.illuminance + sky_lux) / np.pi, rel=0.02)


def test_sun_below_the_horizon_gives_no_direct_light() -> None:
    day, day_sun = procedural_sky(_travel(5.0), width=64, height=32)
    dusk, dusk_sun = procedural_sky(_travel(-4.0), width=64, height=32)
    night, night_sun = procedural_sky(_travel(-30.0), width=64, height=32)
    assert day_sun.illuminance > 0.0
    assert dusk_sun.illuminance == 0.0 and night_sun.illuminance == 0.0
    assert 0.0 < _luminance(dusk).mean() < _luminance(day).mean()
    assert night.max() == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sun_direction": np.zeros(3)}, "non-zero"),
        ({"sun_direction": np.ones(2)}, "3-vector"),
        ({"sun_direction": np.array([0, -1, 0]), "turbidity": 0.5}, "turbidity"),
        ({"sun_direction": np.array([0, -1, 0]), "ground_albedo": 2.0}, "albedo"),
    ],
)
def test_sky_rejects_bad_arguments(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        procedural_sky(**kwargs)
