"""A glTF file's URIs reach nothing outside its folder: no absolute paths or schemes, no
way out through '..' or links, no devices, and a buffer reads exactly its byteLength."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from himalaya.scene.gltf import load_gltf

from .test_gltf_errors import expect_error, quad_scene


def scene_with_buffer_uri(folder: Path, uri: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    b = quad_scene()
    path = b.write(folder / "scene")
    text = path.read_text().replace('"uri": "scene.bin"', f'"uri": "{uri}"')
    path.write_text(text)
    return path


@pytest.mark.parametrize("uri", ["/etc/passwd", "file:///etc/passwd",
                                 "http://example.com/a.bin", "C:\\\\Windows\\\\x.bin"])
def test_absolute_paths_and_schemes_are_refused(tmp_path, uri):
    expect_error(scene_with_buffer_uri(tmp_path, uri), "only relative file references")


def test_leaving_the_folder_is_refused_unless_the_asset_root_allows(tmp_path, monkeypatch):
    folder = tmp_path / "library" / "scene"
    path = scene_with_buffer_uri(folder, "../../outside.bin")
    (tmp_path / "outside.bin").write_bytes((folder / "scene.bin").read_bytes())
    expect_error(path, "leaves the scene's folder", "HIMALAYA_ASSET_ROOT")
    monkeypatch.setenv("HIMALAYA_ASSET_ROOT", str(tmp_path))
    load_gltf(path)


def test_links_are_followed_before_the_check(tmp_path):
    path = scene_with_buffer_uri(tmp_path / "s", "link.bin")
    secret = tmp_path / "secret.bin"
    secret.write_bytes((tmp_path / "s" / "scene.bin").read_bytes())
    os.symlink(secret, tmp_path / "s" / "link.bin")
    expect_error(path, "leaves the scene's folder")


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_devices_are_not_read(tmp_path):
    path = scene_with_buffer_uri(tmp_path, "zero.bin")
    os.symlink("/dev/zero", tmp_path / "zero.bin")
    os.environ.pop("HIMALAYA_ASSET_ROOT", None)
    # /dev is outside the folder; with the whole filesystem allowed it is still no file
    expect_error(path, "leaves the scene's folder")
    os.environ["HIMALAYA_ASSET_ROOT"] = "/"
    try:
        expect_error(path, "is not a regular file")
    finally:
        del os.environ["HIMALAYA_ASSET_ROOT"]


def test_a_buffer_file_may_not_be_larger_than_its_byte_length(tmp_path):
    path = quad_scene().write(tmp_path / "scene")
    data = (tmp_path / "scene.bin").read_bytes()
    (tmp_path / "scene.bin").write_bytes(data + b"\0" * 3)  # padding to 4 bytes: fine
    load_gltf(path)
    (tmp_path / "scene.bin").write_bytes(data + b"\0" * 4096)
    expect_error(path, f"but the buffer declares byteLength {len(data)}")


def test_a_non_integer_byte_length(tmp_path):
    path = quad_scene().write(tmp_path / "scene")
    text = path.read_text()
    import json

    doc = json.loads(text)
    doc["buffers"][0]["byteLength"] = -5
    path.write_text(json.dumps(doc))
    expect_error(path, "byteLength must be a non-negative integer")
