"""Bake parameters and input sanitizing (CPU only)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from himalaya.scene.ibl import FP16_MAX, BakeParams, sanitize_equirect


def test_defaults_and_derived_sizes() -> None:
    p = BakeParams()
    assert (p.cube_size, p.irradiance_size, p.specular_mips) == (256, 32, 6)
    assert p.environment_mips == 9  # 256 .. 1
    assert p.irradiance_source_mip == 3  # the 32^2 mip
    assert [p.roughness(m) for m in range(6)] == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert BakeParams(cube_size=16, specular_mips=5).irradiance_source_mip == 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cube_size": 48}, "power of two"),
        ({"cube_size": 0}, "positive"),
        ({"samples": 2.5}, "positive integer"),
        ({"lut_size": True}, "positive integer"),
        ({"cube_size": 8, "specular_mips": 5}, r"specular_mips must be in \[2, 4\]"),
        ({"specular_mips": 1}, "specular_mips"),
    ],
)
def test_bad_parameters_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        BakeParams(**kwargs)


def test_sanitize_removes_nan_inf_and_out_of_range_values() -> None:
    data = np.ones((4, 8, 3))
    data[0, 0] = (np.nan, np.inf, -np.inf)
    data[0, 1] = (1e300, -2.0, 70000.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow on the way to float32
        rgba = sanitize_equirect(data)
    assert rgba.dtype == np.float32 and rgba.shape == (4, 8, 4)
    np.testing.assert_array_equal(rgba[0, 0], (0.0, FP16_MAX, 0.0, 1.0))
    np.testing.assert_array_equal(rgba[0, 1], (FP16_MAX, 0.0, FP16_MAX, 1.0))
    np.testing.assert_array_equal(rgba[1:, :, :3], 1.0)
    assert rgba.flags.c_contiguous


def test_sanitize_takes_rgba_and_integers() -> None:
    rgba = sanitize_equirect(np.full((2, 4, 4), 7, np.uint16))
    np.testing.assert_array_equal(rgba, np.array([7, 7, 7, 1], np.float32).reshape(1, 1, 4)
                                  .repeat(2, 0).repeat(4, 1))


@pytest.mark.parametrize("shape", [(4, 8), (4, 8, 2), (1, 8, 3), (4, 7, 3)])
def test_sanitize_rejects_bad_shapes(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="equirect"):
        sanitize_equirect(np.ones(shape, np.float32))
