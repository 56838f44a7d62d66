"""The disk cache: keys, entries, corruption; and bake_cached on the GPU (a warm load
must not bake, a corrupt entry must be rebaked)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from himalaya.rhi.context import Context
from himalaya.scene.ibl import IBL, BakeParams, IBLBaker, IBLCache, sanitize_equirect
from himalaya.scene.ibl.cache import cache_key, expected_shapes
from himalaya.scene.ibl.transfer import read_image

PARAMS = dict(cube_size=8, irradiance_size=4, specular_mips=3, samples=16, lut_size=8,
              lut_samples=32)


def _equirect(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 4.0, (16, 32, 3)).astype(np.float32)


def _fake_images(params: BakeParams, seed: int = 0) -> dict[str, list[np.ndarray]]:
    rng = np.random.default_rng(seed)
    return {
        name: [rng.uniform(0, 2, shape).astype(np.float16) for shape in shapes]
        for name, shapes in expected_shapes(params).items()
    }


# -- CPU: keys and entries -------------------------------------------------------------


def test_key_depends_on_content_parameters_and_shaders() -> None:
    params = BakeParams(**PARAMS)
    rgba = sanitize_equirect(_equirect())
    key = cache_key(rgba, params, [b"shader"])
    assert key == cache_key(rgba.copy(), BakeParams(**PARAMS), [b"shader"])
    other = rgba.copy()
    other[3, 4, 1] += 1e-3
    assert cache_key(other, params, [b"shader"]) != key
    assert cache_key(rgba, BakeParams(**{**PARAMS, "samples": 17}), [b"shader"]) != key
    assert cache_key(rgba, params, [b"shader v2"]) != key


def test_sanitized_inputs_share_a_key() -> None:
    params = BakeParams(**PARAMS)
    a = _equirect()
    b = a.copy()
    a[0, 0] = np.nan
    b[0, 0] = 0.0
    key_a = cache_key(sanitize_equirect(a), params, [])
    assert key_a == cache_key(sanitize_equirect(b), params, [])


def test_store_then_load_is_bit_exact(tmp_path: Path) -> None:
    params = BakeParams(**PARAMS)
    images = _fake_images(params)
    store = IBLCache(tmp_path)
    assert store.load("k" * 64, params) is None
    store.store("k" * 64, params, images)
    loaded = store.load("k" * 64, params)
    assert loaded is not None
    for name, mips in images.items():
        for a, b in zip(mips, loaded[name], strict=True):
            assert a.tobytes() == b.tobytes()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no leftovers


@pytest.mark.parametrize("damage", ["flip_byte", "truncate", "garbage", "empty"])
def test_corrupt_entries_are_misses_and_removed(
    tmp_path: Path, damage: str, caplog: pytest.LogCaptureFixture
) -> None:
    params = BakeParams(**PARAMS)
    store = IBLCache(tmp_path)
    path = store.store("c" * 64, params, _fake_images(params))
    raw = path.read_bytes()
    if damage == "flip_byte":
        path.write_bytes(raw[:-300] + bytes([raw[-300] ^ 0xFF]) + raw[-299:])
    elif damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x93NUMPY garbage")
    else:
        path.write_bytes(b"")
    with caplog.at_level(logging.WARNING):
        assert store.load("c" * 64, params) is None
    assert path.name in caplog.text
    assert not path.exists()


def test_entry_of_other_parameters_is_not_used(tmp_path: Path) -> None:
    params = BakeParams(**PARAMS)
    store = IBLCache(tmp_path)
    store.store("p" * 64, params, _fake_images(params))
    assert store.load("p" * 64, BakeParams(**{**PARAMS, "lut_size": 16})) is None


# -- GPU: bake_cached ------------------------------------------------------------------


def _all_texels(ctx: Context, ibl: IBL) -> dict[str, list[bytes]]:
    return {
        name: [m.tobytes() for m in read_image(ctx, handle, "SHADER_READ_ONLY_OPTIMAL")]
        for name, handle in ibl.handles().items()
    }


@pytest.mark.gpu
def test_warm_load_uploads_without_baking(
    vk_ctx: Context, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    baker = IBLBaker(vk_ctx)
    equirect = _equirect()
    first = baker.bake_cached(equirect, tmp_path, **PARAMS)
    try:
        assert not first.from_cache
        entries = list(tmp_path.iterdir())
        assert len(entries) == 1 and entries[0].suffix == ".ibl"
        baked = _all_texels(vk_ctx, first)
    finally:
        first.destroy(vk_ctx)

    def no_bake(*args: object, **kwargs: object) -> IBL:
        raise AssertionError("a warm cache must not bake")

    monkeypatch.setattr(baker, "bake", no_bake)
    monkeypatch.setattr(baker, "_bake", no_bake)
    second = baker.bake_cached(equirect, tmp_path, **PARAMS)
    try:
        assert second.from_cache
        assert _all_texels(vk_ctx, second) == baked
        assert second.prefiltered_mips == PARAMS["specular_mips"]
    finally:
        second.destroy(vk_ctx)


@pytest.mark.gpu
def test_corrupt_entry_is_rebaked(
    vk_ctx: Context, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    baker = IBLBaker(vk_ctx)
    bakes = []
    real_bake = baker.bake

    def counting_bake(*args: object, **kwargs: object) -> IBL:
        bakes.append(1)
        return real_bake(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(baker, "bake", counting_bake)
    equirect = _equirect(1)
    baker.bake_cached(equirect, tmp_path, **PARAMS).destroy(vk_ctx)
    (entry,) = tmp_path.iterdir()
    entry.write_bytes(entry.read_bytes()[:-1])
    rebaked = baker.bake_cached(equirect, tmp_path, **PARAMS)
    rebaked.destroy(vk_ctx)
    assert not rebaked.from_cache and len(bakes) == 2
    warm = baker.bake_cached(equirect, tmp_path, **PARAMS)  # the rewritten entry
    warm.destroy(vk_ctx)
    assert warm.from_cache and len(bakes) == 2


@pytest.mark.gpu
def test_default_cache_dir_follows_xdg(
    vk_ctx: Context, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    ibl = IBLBaker(vk_ctx).bake_cached(_equirect(2), **PARAMS)
    ibl.destroy(vk_ctx)
    entries = list((tmp_path / "himalaya" / "ibl").iterdir())
    assert len(entries) == 1 and len(entries[0].stem) == 64 and entries[0].suffix == ".ibl"
