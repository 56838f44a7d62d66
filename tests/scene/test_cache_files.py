"""Cache file I/O (himalaya.rhi.cache_files) and the caches built on it: round trips,
damaged files rejected with one warning and rebuilt by the real cache users (shaders,
IBL, pipeline cache), and processes filling one cache entry at once while another
reads it."""

from __future__ import annotations

import logging
import multiprocessing
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from himalaya.rhi.cache_files import (
    HEADER_SIZE,
    SEAL_PLACEHOLDER,
    SEAL_SIZE,
    Seal,
    read_verified,
    seal,
    write_atomic,
)
from himalaya.scene.ibl import BakeParams, IBLCache
from himalaya.scene.ibl.cache import expected_shapes

IBL_PARAMS = dict(cube_size=8, irradiance_size=4, specular_mips=3, samples=16, lut_size=8,
                  lut_samples=32)


def _embedded_payload(body: bytes) -> bytes:
    # the shape of a KTX2 entry: format bytes, the placeholder in a field, more bytes
    return b"FMT" + body[:7] + SEAL_PLACEHOLDER + b"\0" + body[7:]


def _flip(data: bytes, at: int) -> bytes:
    return data[:at] + bytes([data[at] ^ 0x01]) + data[at + 1 :]


def _warnings(caplog: pytest.LogCaptureFixture) -> list[logging.LogRecord]:
    return [r for r in caplog.records if r.levelno >= logging.WARNING]


# -- the module ------------------------------------------------------------------------


@pytest.mark.parametrize("how", ["header", "embedded"])
@pytest.mark.parametrize("size", [0, 1, 4096, 300_001])
def test_round_trip_leaves_no_temporary_file(tmp_path: Path, how: Seal, size: int) -> None:
    body = np.random.default_rng(size).integers(0, 256, size, dtype=np.uint8).tobytes()
    payload = _embedded_payload(body) if how == "embedded" else body
    path = tmp_path / "sub" / "entry.bin"
    write_atomic(path, payload, how=how)
    stored = read_verified(path, how=how)
    if how == "header":
        assert stored == payload and path.stat().st_size == HEADER_SIZE + size
    else:
        # the file is the payload with its placeholder replaced by the record, in place
        assert stored is not None and len(stored) == len(payload)
        assert SEAL_PLACEHOLDER not in stored
        at = payload.index(SEAL_PLACEHOLDER)
        assert stored[:at] == payload[:at] and stored[at + SEAL_SIZE :] == payload[at + SEAL_SIZE :]
    assert [p.name for p in path.parent.iterdir()] == ["entry.bin"]
    write_atomic(path, payload[::-1] if how == "header" else payload, how=how)  # overwrite
    assert read_verified(path, how=how) is not None


def test_a_missing_file_is_a_quiet_miss(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    assert read_verified(tmp_path / "absent") is None
    assert _warnings(caplog) == []


def test_an_unreadable_file_is_a_miss_with_a_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    (tmp_path / "entry").mkdir()  # reading a folder fails with an OSError other than ENOENT
    assert read_verified(tmp_path / "entry") is None
    (record,) = _warnings(caplog)
    assert "unreadable" in record.getMessage() and "entry" in record.getMessage()


DAMAGES: dict[str, Callable[[bytes], bytes]] = {
    "truncated": lambda b: b[: len(b) // 2],
    "truncated_to_nothing": lambda b: b"",
    "one_byte_short": lambda b: b[:-1],
    "trailing_byte": lambda b: b + b"\0",
    "flip_first": lambda b: _flip(b, 0),
    "flip_middle": lambda b: _flip(b, len(b) // 2),
    "flip_last": lambda b: _flip(b, len(b) - 1),
}
REASONS = ("truncated", "hash mismatch", "length mismatch", "bad magic", "no seal", "damaged")


@pytest.mark.parametrize("how", ["header", "embedded"])
@pytest.mark.parametrize("damage", DAMAGES)
def test_damaged_files_are_rejected_with_one_warning_and_removed(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, how: Seal, damage: str
) -> None:
    body = bytes(range(256)) * 8
    payload = _embedded_payload(body) if how == "embedded" else body
    path = tmp_path / "entry.bin"
    write_atomic(path, payload, how=how)
    path.write_bytes(DAMAGES[damage](path.read_bytes()))
    assert read_verified(path, how=how) is None
    (record,) = _warnings(caplog)
    message = record.getMessage()
    assert str(path) in message and any(reason in message for reason in REASONS), message
    assert not path.exists()  # removed, so an unwritable cache does not warn on every run


def test_every_byte_of_an_embedded_seal_is_checked(tmp_path: Path) -> None:
    payload = _embedded_payload(bytes(range(256)))
    path = tmp_path / "entry.ktx2"
    write_atomic(path, payload, how="embedded")
    good = path.read_bytes()
    at = payload.index(SEAL_PLACEHOLDER)
    for offset in range(at, at + SEAL_SIZE):
        for mask in (0x01, 0x20):  # 0x20 turns hex "a" into "A", which int() would forgive
            path.write_bytes(good[:offset] + bytes([good[offset] ^ mask]) + good[offset + 1 :])
            assert read_verified(path, how="embedded") is None, (offset, mask)


def test_the_seal_names_what_is_wrong(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "entry"
    cases = {
        "truncated": seal(b"x" * 100)[:-10],
        "hash mismatch": _flip(seal(b"x" * 100), HEADER_SIZE + 5),
        "bad magic": b"not a cache file, but long enough to hold a header" * 2,
        "length mismatch": seal(b"x" * 100) + b"extra",
    }
    for reason, data in cases.items():
        caplog.clear()
        path.write_bytes(data)
        assert read_verified(path) is None
        assert reason in caplog.text, (reason, caplog.text)


def test_an_embedded_seal_is_the_first_placeholder(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="SEAL_PLACEHOLDER"):
        write_atomic(tmp_path / "a", b"no placeholder", how="embedded")
    with pytest.raises(ValueError, match="SEAL_PLACEHOLDER"):
        write_atomic(tmp_path / "a", SEAL_PLACEHOLDER[:30] + SEAL_PLACEHOLDER, how="embedded")
    assert list(tmp_path.iterdir()) == []
    # content after the seal that spells out the placeholder is only content
    payload = b"head" + SEAL_PLACEHOLDER + b"texels" + SEAL_PLACEHOLDER * 2
    write_atomic(tmp_path / "a", payload, how="embedded")
    stored = read_verified(tmp_path / "a", how="embedded")
    assert stored is not None and stored.endswith(b"texels" + SEAL_PLACEHOLDER * 2)


def test_texels_that_spell_out_the_seal_are_cached(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    from himalaya.scene.scene_data import ImageData
    from himalaya.scene.textures.cache import prepare_texture

    raw = (SEAL_PLACEHOLDER * 3).ljust(8 * 16 * 4, b"\x7f")
    image = ImageData("hostile", np.frombuffer(raw, np.uint8).reshape(8, 16, 4).copy(), "h")
    cold = prepare_texture(image, usage="data", srgb=False, compress=False, cache_dir=tmp_path)
    assert cold.levels[0] == raw
    warm = prepare_texture(image, usage="data", srgb=False, compress=False, cache_dir=tmp_path)
    assert warm.from_cache and warm.levels == cold.levels
    assert _warnings(caplog) == []


def test_a_failed_write_leaves_no_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(src: object, dst: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr("himalaya.rhi.cache_files.os.replace", refuse)
    with pytest.raises(OSError, match="disk full"):
        write_atomic(tmp_path / "entry", b"payload")
    assert list(tmp_path.iterdir()) == []


# -- the cache users rebuild what they reject ------------------------------------------

SHADER = """#version 460
layout(local_size_x = 8) in;
layout(set = 0, binding = 0) buffer Out { float values[]; };
void main() { values[gl_GlobalInvocationID.x] = 3.0; }
"""


@pytest.mark.skipif(shutil.which("glslc") is None, reason="glslc not installed")
@pytest.mark.parametrize("damage", ["truncated", "flip_middle"])
def test_a_damaged_shader_entry_is_recompiled(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, damage: str
) -> None:
    from himalaya.rhi.shaders import ENTRY_SUFFIX, ShaderCompiler

    root = tmp_path / "shaders"
    (root / "common").mkdir(parents=True)
    (root / "fill.comp").write_text(SHADER)
    cache_dir = tmp_path / "cache"
    spirv = ShaderCompiler(root, cache_dir=cache_dir).compile("fill.comp")
    (entry,) = cache_dir.iterdir()
    assert entry.suffix == ENTRY_SUFFIX
    entry.write_bytes(DAMAGES[damage](entry.read_bytes()))

    again = ShaderCompiler(root, cache_dir=cache_dir)
    assert again.compile("fill.comp") == spirv
    assert again.glslc_runs == 1  # rejected, so compiled again
    (record,) = _warnings(caplog)
    assert entry.name in record.getMessage()
    warm = ShaderCompiler(root, cache_dir=cache_dir)  # the rewritten entry is trusted
    assert warm.compile("fill.comp") == spirv and warm.glslc_runs == 0
    assert list(cache_dir.iterdir()) == [entry]


@pytest.mark.gpu
@pytest.mark.parametrize("damage", ["truncated", "flip_middle"])
def test_a_damaged_ibl_entry_is_rebaked(
    vk_ctx: Any, tmp_path: Path, caplog: pytest.LogCaptureFixture, damage: str
) -> None:
    from himalaya.scene.ibl import IBLBaker

    baker = IBLBaker(vk_ctx)
    equirect = np.random.default_rng(7).uniform(0.0, 4.0, (16, 32, 3)).astype(np.float32)
    baker.bake_cached(equirect, tmp_path, **IBL_PARAMS).destroy(vk_ctx)
    (entry,) = tmp_path.iterdir()
    entry.write_bytes(DAMAGES[damage](entry.read_bytes()))
    caplog.clear()

    rebaked = baker.bake_cached(equirect, tmp_path, **IBL_PARAMS)
    rebaked.destroy(vk_ctx)
    assert not rebaked.from_cache
    (record,) = _warnings(caplog)
    assert entry.name in record.getMessage()
    assert read_verified(entry) is not None  # rewritten whole
    warm = baker.bake_cached(equirect, tmp_path, **IBL_PARAMS)
    warm.destroy(vk_ctx)
    assert warm.from_cache


@pytest.mark.gpu
def test_a_damaged_pipeline_cache_is_not_given_to_the_driver(
    vk_ctx: Any, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    from himalaya.rhi.pipeline_cache import PersistentPipelineCache

    path = tmp_path / "pipeline_cache.bin"
    write_atomic(path, vk_ctx.pipelines.disk.data())
    good = PersistentPipelineCache(vk_ctx.device, vk_ctx.caps, path)
    assert good.loaded_bytes > 0
    good.destroy()
    path.write_bytes(_flip(path.read_bytes(), path.stat().st_size - 1))
    damaged = PersistentPipelineCache(vk_ctx.device, vk_ctx.caps, path)
    assert damaged.loaded_bytes == 0
    assert str(path) in caplog.text and "hash mismatch" in caplog.text
    damaged.destroy()
    assert read_verified(path) is not None  # rewritten whole on the way out


# -- two writers and a reader on one key -----------------------------------------------

WRITES = 150


def _payload(writer: int, index: int) -> bytes:
    # self-describing, so a reader can tell a whole payload from a mix of two
    size = (writer * 7919 + index * 104_729) % 200_000 + 1
    rng = np.random.default_rng([writer, index])
    return b"%d:%d:" % (writer, index) + rng.integers(0, 256, size, dtype=np.uint8).tobytes()


def _fake_ibl(params: BakeParams, value: int) -> dict[str, list[np.ndarray]]:
    # every texel of a write holds its number, so a reader can tell one write from a mix
    return {
        name: [np.full(shape, value, np.float16) for shape in shapes]
        for name, shapes in expected_shapes(params).items()
    }


def _writer(kind: str, folder: str, writer: int, start: Any) -> None:
    start.wait()
    params = BakeParams(**IBL_PARAMS)
    for index in range(WRITES):
        if kind == "raw":
            write_atomic(Path(folder) / "entry.bin", _payload(writer, index))
        else:
            IBLCache(folder).store("k" * 64, params, _fake_ibl(params, writer * 1000 + index))


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _reader(kind: str, folder: str, start: Any, stop: Any, results: Any) -> None:
    collect = _Collect()
    logging.getLogger("himalaya").addHandler(collect)
    params = BakeParams(**IBL_PARAMS)
    misses = whole = 0
    bad: list[str] = []
    start.wait()
    while not stop.is_set() or whole == 0:
        hit = False
        if kind == "raw":
            got = read_verified(Path(folder) / "entry.bin")
            if got is not None:
                hit = True
                writer, index, _ = got.split(b":", 2)
                if got != _payload(int(writer), int(index)):
                    bad.append(f"payload {writer!r}:{index!r} differs from what was written")
        else:
            images = IBLCache(folder).load("k" * 64, params)
            if images is not None:
                hit = True
                values = {float(v) for mips in images.values() for m in mips for v in np.unique(m)}
                if len(values) != 1:
                    bad.append(f"an entry mixing writes {sorted(values)[:4]}")
        misses += not hit
        whole += hit
    results.put({"misses": misses, "whole": whole, "bad": bad, "warnings": collect.messages})


@pytest.mark.parametrize("kind", ["raw", "ibl"])
def test_two_writers_and_a_reader_never_see_a_damaged_entry(tmp_path: Path, kind: str) -> None:
    ctx = multiprocessing.get_context("spawn")
    start, stop, results = ctx.Barrier(3), ctx.Event(), ctx.Queue()
    writers = [ctx.Process(target=_writer, args=(kind, str(tmp_path), w, start)) for w in (1, 2)]
    reader = ctx.Process(target=_reader, args=(kind, str(tmp_path), start, stop, results))
    for p in (*writers, reader):
        p.start()
    try:
        for p in writers:
            p.join(120)
            assert p.exitcode == 0
        stop.set()
        report = results.get(timeout=120)
        reader.join(30)
        assert reader.exitcode == 0
    finally:
        for p in (*writers, reader):
            if p.is_alive():
                p.kill()
    assert report["bad"] == [] and report["warnings"] == [], report
    assert report["whole"] > 0
    (entry,) = tmp_path.iterdir()  # the entry alone: no temporary file left behind
    final = read_verified(entry)
    assert final is not None
    if kind == "raw":
        assert final in (_payload(1, WRITES - 1), _payload(2, WRITES - 1))
