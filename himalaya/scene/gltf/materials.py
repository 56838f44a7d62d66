"""glTF materials: metallic-roughness factors, the five texture slots (with
KHR_texture_transform), alpha modes and KHR_materials_emissive_strength."""

from __future__ import annotations

import logging
from dataclasses import replace

import pygltflib

from himalaya.scene.gltf.errors import SceneError, element, label, lookup
from himalaya.scene.gltf.values import number, numbers
from himalaya.scene.scene_data import Material, TextureRef, TextureTransform

log = logging.getLogger("himalaya.scene")

_ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
_TRANSFORM = "KHR_texture_transform"
_EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"


def read_material(gltf: pygltflib.GLTF2, index: int) -> Material:
    """The material, its TextureRefs holding glTF texture indices (see ``remap_textures``)."""
    m = gltf.materials[index]
    what = label("material", index, m.name)
    with element(what):
        pbr = m.pbrMetallicRoughness or pygltflib.PbrMetallicRoughness()
        base = numbers(pbr.baseColorFactor, 4, (1.0,) * 4, what, "baseColorFactor")
        emissive = numbers(m.emissiveFactor, 3, (0.0,) * 3, what, "emissiveFactor")
        strength = ((m.extensions or {}).get(_EMISSIVE_STRENGTH) or {}).get(
            "emissiveStrength", 1.0)
        strength = number(strength, 1.0, what, f"{_EMISSIVE_STRENGTH}.emissiveStrength")
        if strength < 0.0 or min(emissive) < 0.0:
            raise SceneError(f"{what}: emissiveFactor and emissiveStrength must not be "
                             f"negative (factor {list(emissive)}, strength {strength})")
        alpha_mode = m.alphaMode or "OPAQUE"
        if alpha_mode not in _ALPHA_MODES:
            raise SceneError(f"{what}: unknown alphaMode {alpha_mode!r}")
        infos = {
            "base_color": ("baseColorTexture", pbr.baseColorTexture),
            "metallic_roughness": ("metallicRoughnessTexture", pbr.metallicRoughnessTexture),
            "normal": ("normalTexture", m.normalTexture),
            "occlusion": ("occlusionTexture", m.occlusionTexture),
            "emissive": ("emissiveTexture", m.emissiveTexture),
        }
        textures = {slot: _texture_ref(gltf, info, what, field)
                    for slot, (field, info) in infos.items()
                    if info is not None and info.index is not None}
        normal_scale = m.normalTexture.scale if m.normalTexture is not None else None
        strength_ao = m.occlusionTexture.strength if m.occlusionTexture is not None else None
        return Material(
            name=m.name or "",
            base_color=base,
            metallic=number(pbr.metallicFactor, 1.0, what, "metallicFactor"),
            roughness=number(pbr.roughnessFactor, 1.0, what, "roughnessFactor"),
            emissive=tuple(c * strength for c in emissive),
            normal_scale=number(normal_scale, 1.0, what, "normalTexture.scale"),
            occlusion_strength=number(strength_ao, 1.0, what, "occlusionTexture.strength"),
            alpha_mode=alpha_mode,
            alpha_cutoff=number(m.alphaCutoff, 0.5, what, "alphaCutoff"),
            double_sided=bool(m.doubleSided),
            textures=textures,
        )


def normal_texcoord(material: Material | None) -> int:
    """The UV set tangents must follow: the one the normal map is sampled with."""
    if material is None or "normal" not in material.textures:
        return 0
    return material.textures["normal"].texcoord


def remap_textures(material: Material, tex_map: dict[int, int]) -> Material:
    """Point the refs at scene textures; refs to textures left unloaded are dropped."""
    material.textures = {slot: replace(ref, texture=tex_map[ref.texture])
                         for slot, ref in material.textures.items() if ref.texture in tex_map}
    return material


def _texture_ref(gltf: pygltflib.GLTF2, info: object, owner: str, field: str) -> TextureRef:
    index = getattr(info, "index", None)
    lookup(gltf.textures, index, "texture", owner, field)
    texcoord = getattr(info, "texCoord", None) or 0
    transform = TextureTransform()
    ext = (getattr(info, "extensions", None) or {}).get(_TRANSFORM)
    if ext is not None:
        where = f"{field}.extensions.{_TRANSFORM}"
        offset = numbers(ext.get("offset"), 2, (0.0, 0.0), owner, f"{where}.offset")
        scale = numbers(ext.get("scale"), 2, (1.0, 1.0), owner, f"{where}.scale")
        rotation = number(ext.get("rotation"), 0.0, owner, f"{where}.rotation")
        transform = TextureTransform(offset=offset, rotation=rotation, scale=scale)
        if ext.get("texCoord") is not None:
            texcoord = ext["texCoord"]
    if texcoord not in (0, 1):
        log.warning("%s: %s uses TEXCOORD_%s; only TEXCOORD_0 and TEXCOORD_1 are loaded, "
                    "so it reads TEXCOORD_0", owner, field, texcoord)
        texcoord = 0
    return TextureRef(texture=int(index), texcoord=int(texcoord),
                      transform=transform)
