"""Textures, samplers and the images they use. Only images some material reaches through
a texture are read and decoded (in parallel: Pillow releases the GIL while decoding)."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import pygltflib

from himalaya.scene.gltf.buffers import BufferStore
from himalaya.scene.gltf.document import Document
from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.images import decode_image
from himalaya.scene.gltf.uris import read_uri, uri_name
from himalaya.scene.scene_data import ImageData, SamplerInfo, Texture

log = logging.getLogger("himalaya.scene")
V = TypeVar("V")

_MAG = {9728: "nearest", 9729: "linear"}
# minFilter -> (min_filter, mip_filter)
_MIN = {
    9728: ("nearest", "none"), 9729: ("linear", "none"),
    9984: ("nearest", "nearest"), 9985: ("linear", "nearest"),
    9986: ("nearest", "linear"), 9987: ("linear", "linear"),
}
_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirror"}


def sampler_info(gltf: pygltflib.GLTF2, index: int, owner: str) -> SamplerInfo:
    s = lookup(gltf.samplers, index, "sampler", owner, "sampler")
    what = label("sampler", index, getattr(s, "name", None))
    mag = _pick(_MAG, s.magFilter, "linear", what, "magFilter")
    min_filter, mip = _pick(_MIN, s.minFilter, ("linear", "linear"), what, "minFilter")
    wrap_s = _pick(_WRAP, s.wrapS, "repeat", what, "wrapS")
    wrap_t = _pick(_WRAP, s.wrapT, "repeat", what, "wrapT")
    return SamplerInfo(mag_filter=mag, min_filter=min_filter, mip_filter=mip,
                       wrap_s=wrap_s, wrap_t=wrap_t)


def _pick(table: Mapping[int, V], value: object, default: V, what: str, field: str) -> V:
    if value is None:
        return default
    if value not in table:
        raise SceneError(f"{what}: unknown {field} {value}")
    return table[value]


def build_textures(doc: Document, buffers: BufferStore, used: Iterable[int]
                   ) -> tuple[list[Texture], list[ImageData], dict[int, int]]:
    """Scene textures and images for the glTF textures in ``used`` (already validated).
    Returns them with a map from glTF texture index to scene texture index; a texture
    without a readable source is left out of the map."""
    gltf = doc.gltf
    textures: list[Texture] = []
    tex_map: dict[int, int] = {}
    image_map: dict[int, int] = {}
    image_jobs: list[tuple[int, str]] = []  # (glTF image, the first texture that uses it)
    for ti in sorted(set(used)):
        tex = gltf.textures[ti]
        what = label("texture", ti, tex.name)
        with element(what):
            if tex.source is None:
                log.warning("%s has no image source this loader reads (an extension's?); "
                            "materials use it as if it were absent", what)
                continue
            img = lookup(gltf.images, tex.source, "image", what, "source")
            sampler = (sampler_info(gltf, tex.sampler, what) if tex.sampler is not None
                       else SamplerInfo())
            if tex.source not in image_map:
                image_map[tex.source] = len(image_jobs)
                image_jobs.append((tex.source, f"{what} ({_image_label(tex.source, img)})"))
        tex_map[ti] = len(textures)
        textures.append(Texture(image=image_map[tex.source], sampler=sampler,
                                name=tex.name or ""))
    images = _decode_all(doc, buffers, image_jobs)
    return textures, images, tex_map


def _image_label(index: int, img: pygltflib.Image) -> str:
    name = img.name or (uri_name(img.uri) if img.uri else None)
    return label("image", index, name)


def _decode_all(doc: Document, buffers: BufferStore,
                jobs: list[tuple[int, str]]) -> list[ImageData]:
    if not jobs:
        return []
    # Reading happens here, serially (buffers are cached, not thread-safe); decoding in
    # a pool, which is where the time goes for large JPEGs and PNGs.
    encoded = [(_read_image(doc, buffers, i, what), i, what) for i, what in jobs]
    workers = min(len(jobs), os.cpu_count() or 1, 8)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_decode_one, doc.gltf, data, i, what)
                   for data, i, what in encoded]
        return [f.result() for f in futures]


def _read_image(doc: Document, buffers: BufferStore, index: int, what: str) -> bytes:
    img = doc.gltf.images[index]
    if img.uri is not None:
        try:
            return read_uri(img.uri, doc.base_dir)
        except SceneError as exc:
            raise SceneError(f"{what}: {exc}") from None
    if img.bufferView is not None:
        return buffers.view_bytes(img.bufferView, what)
    raise SceneError(f"{what}: has neither a uri nor a bufferView")


def _decode_one(gltf: pygltflib.GLTF2, data: bytes, index: int, what: str) -> ImageData:
    img = gltf.images[index]
    try:
        image = decode_image(data, img.name or (uri_name(img.uri) if img.uri else ""))
    except SceneError as exc:
        raise SceneError(f"{what}: {exc}") from None
    return image
