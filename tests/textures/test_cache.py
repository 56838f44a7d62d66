"""The KTX2 texture cache: cold builds, warm reads without compression work, keys,
corrupt entries, and the batch API's progress bar and worker pool."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from himalaya.scene.scene_data import ImageData
from himalaya.scene.textures import cache
from himalaya.scene.textures.cache import (
    cache_key,
    default_cache_dir,
    prepare_texture,
    prepare_textures,
)
from himalaya.scene.textures.ktx2 import decode_ktx2


def _image(name: str, h: int = 12, w: int = 20, seed: int = 0) -> ImageData:
    pixels = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    return ImageData(name, pixels, f"hash-{name}-{seed}")


@pytest.fixture
def compressions(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Counts calls of the compressor made in this process."""
    calls: list[str] = []
    real = cache.compress_level

    def counting(pixels, fmt, usage):
        calls.append(fmt)
        return real(pixels, fmt, usage)

    monkeypatch.setattr(cache, "compress_level", counting)
    return calls


def test_second_call_reads_the_file_without_compressing(tmp_path: Path, compressions) -> None:
    image = _image("albedo")
    cold = prepare_texture(image, usage="color", srgb=True, cache_dir=tmp_path)
    assert not cold.from_cache
    assert (cold.format, cold.width, cold.height, cold.mips) == ("bc7_srgb", 20, 12, 5)
    assert len(compressions) == 5
    files = list(tmp_path.iterdir())
    assert [f.suffix for f in files] == [".ktx2"]  # no temporary file left behind
    warm = prepare_texture(image, usage="color", srgb=True, cache_dir=tmp_path)
    assert warm.from_cache and warm.levels == cold.levels and warm.format == cold.format
    assert len(compressions) == 5


def test_uncompressed_textures_keep_their_texels(tmp_path: Path) -> None:
    image = _image("orm")
    out = prepare_texture(image, usage="data", srgb=False, compress=False, cache_dir=tmp_path)
    assert out.format == "rgba8" and out.levels[0] == image.pixels.tobytes()
    assert [len(level) for level in out.levels] == [20 * 12 * 4, 10 * 6 * 4, 5 * 3 * 4, 2 * 4, 4]


def test_key_covers_every_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    image = _image("a")
    keys = {
        cache_key(image, "color", True, True),
        cache_key(image, "color", False, True),
        cache_key(image, "data", False, True),
        cache_key(image, "color", True, False),
        cache_key(_image("a", seed=1), "color", True, True),
    }
    monkeypatch.setattr(cache, "CACHE_VERSION", cache.CACHE_VERSION + 1)
    keys.add(cache_key(image, "color", True, True))
    assert len(keys) == 6


def test_images_without_a_content_hash_are_keyed_by_their_pixels() -> None:
    a, b = _image("a"), _image("a")
    a.content_hash = b.content_hash = ""
    assert cache_key(a, "data", False, True) == cache_key(b, "data", False, True)
    b.pixels[0, 0, 0] ^= 1
    assert cache_key(a, "data", False, True) != cache_key(b, "data", False, True)


def _entry(tmp_path: Path) -> Path:
    (path,) = tmp_path.glob("*.ktx2")
    return path


@pytest.mark.parametrize(
    "damage",
    [
        lambda b: b[: len(b) // 2],  # truncated
        lambda b: b[:-1] + bytes([b[-1] ^ 0x40]),  # one bit of level 0 flipped
        lambda b: b"not a texture",
    ],
    ids=["truncated", "bit-flip", "garbage"],
)
def test_corrupt_entries_are_rebuilt(tmp_path: Path, caplog, compressions, damage) -> None:
    image = _image("normal")
    first = prepare_texture(image, usage="normal", srgb=False, cache_dir=tmp_path)
    path = _entry(tmp_path)
    path.write_bytes(damage(path.read_bytes()))
    with caplog.at_level(logging.WARNING, logger="himalaya.textures"):
        again = prepare_texture(image, usage="normal", srgb=False, cache_dir=tmp_path)
    assert not again.from_cache and again.levels == first.levels
    assert "corrupt" in caplog.text and path.name in caplog.text
    assert decode_ktx2(path.read_bytes()).levels == first.levels  # repaired on disk
    assert prepare_texture(image, usage="normal", srgb=False, cache_dir=tmp_path).from_cache


def test_an_entry_under_another_key_is_not_trusted(tmp_path: Path) -> None:
    a, b = _image("a"), _image("b", seed=5)
    prepare_texture(a, usage="data", srgb=False, cache_dir=tmp_path)
    path_a = _entry(tmp_path)
    path_b = tmp_path / f"{cache_key(b, 'data', False, True)}.ktx2"
    path_b.write_bytes(path_a.read_bytes())
    out = prepare_texture(b, usage="data", srgb=False, cache_dir=tmp_path)
    assert not out.from_cache


def test_an_unwritable_cache_still_prepares(tmp_path: Path, caplog) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with caplog.at_level(logging.WARNING, logger="himalaya.textures"):
        out = prepare_texture(_image("x"), usage="data", srgb=False, cache_dir=blocker / "sub")
    assert out.mips == 5 and "cannot write" in caplog.text


def test_default_cache_dir_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / "himalaya" / "textures"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "himalaya" / "textures"


def test_batch_shows_progress_only_when_building(tmp_path: Path, capsys) -> None:
    requests = [(_image("a"), "color", True), (_image("b", seed=2), "normal", False)]
    cold = prepare_textures(requests, cache_dir=tmp_path, workers=1)
    assert "preparing textures" in capsys.readouterr().err
    warm = prepare_textures(requests, cache_dir=tmp_path, workers=1)
    assert capsys.readouterr().err == ""
    assert [p.from_cache for p in cold] == [False, False]
    assert [p.from_cache for p in warm] == [True, True]
    assert [p.levels for p in warm] == [p.levels for p in cold]


def test_batch_builds_shared_requests_once(tmp_path: Path, compressions) -> None:
    a = _image("a", h=4, w=4)
    out = prepare_textures(
        [(a, "data", False), (a, "color", True), (a, "data", False)],
        cache_dir=tmp_path,
        workers=1,
        progress=False,
    )
    assert out[0] is out[2] and out[1] is not out[0]
    assert [p.format for p in out] == ["bc7", "bc7_srgb", "bc7"]
    assert len(compressions) == 2 * 3 and len(list(tmp_path.iterdir())) == 2


def test_worker_processes_give_the_same_result(tmp_path: Path) -> None:
    requests = [(_image(f"t{i}", h=16, w=8, seed=i), "color", True) for i in range(3)]
    parallel = prepare_textures(requests, cache_dir=tmp_path / "p", workers=2, progress=False)
    serial = prepare_textures(requests, cache_dir=tmp_path / "s", workers=1, progress=False)
    assert [p.levels for p in parallel] == [s.levels for s in serial]
    assert len(list((tmp_path / "p").iterdir())) == 3


def test_bad_requests_fail_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="normal map"):
        prepare_textures([(_image("a"), "normal", True)], cache_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []
