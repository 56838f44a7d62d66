"""From SceneData to the arrays the GPU scene uploads: merged geometry, instances,
materials, draws sorted into pipeline buckets, lights. Pure numpy, no device."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from himalaya.scene.gpu.layout import (
    ALPHA_MODES,
    DRAW,
    INSTANCE,
    LIGHT,
    LIGHT_TYPES,
    MATERIAL,
    TEXTURE_SLOT_INDEX,
    VERTEX,
)
from himalaya.scene.scene_data import Material, SceneData

# Pipeline buckets: one indirect draw per bucket and pass. Single-sided geometry under a
# mirroring transform is culled from the other side, so it gets buckets of its own.
CULL_MODES = ("back", "front", "none")
BUCKETS = tuple((alpha, cull) for alpha in ("OPAQUE", "MASK", "BLEND") for cull in CULL_MODES)
BUCKET_INDEX = {b: i for i, b in enumerate(BUCKETS)}

WHITE, BLACK, FLAT_NORMAL = 0, 1, 2  # bindless defaults (himalaya.rhi.bindless)
DEFAULT_MATERIAL = Material(name="default", metallic=0.0, roughness=0.5)


@dataclass
class SceneArrays:
    vertices: np.ndarray  # VERTEX
    indices: np.ndarray  # uint32, relative to each primitive's vertex_offset
    instances: np.ndarray  # INSTANCE
    materials: np.ndarray  # MATERIAL, the default material last
    draws: np.ndarray  # DRAW, sorted by bucket
    bucket_first: np.ndarray  # (len(BUCKETS),) first draw of each bucket
    bucket_count: np.ndarray  # (len(BUCKETS),)
    lights: np.ndarray  # LIGHT
    material_textures: list[dict[str, int]]  # per material: slot -> scene texture index
    triangles: int


def _material_record(m: Material) -> np.ndarray:
    r = np.zeros((), MATERIAL)
    r["base_color"] = m.base_color
    r["emissive"][:3] = m.emissive
    r["metallic"] = m.metallic
    r["roughness"] = m.roughness
    r["normal_scale"] = m.normal_scale
    r["occlusion_strength"] = m.occlusion_strength
    r["alpha_cutoff"] = m.alpha_cutoff
    r["alpha_mode"] = ALPHA_MODES[m.alpha_mode]
    r["double_sided"] = int(m.double_sided)
    tex = np.full(8, WHITE, np.uint32)
    tex[TEXTURE_SLOT_INDEX["normal"]] = FLAT_NORMAL
    r["tex"] = tex
    uvt = np.zeros((10, 4), np.float32)
    texcoords = 0
    for slot, i in TEXTURE_SLOT_INDEX.items():
        ref = m.textures.get(slot)
        t = ref.transform.matrix() if ref is not None else np.eye(3)
        uvt[2 * i, :3], uvt[2 * i + 1, :3] = t[0], t[1]
        if ref is not None and ref.texcoord == 1:
            texcoords |= 1 << i
    r["uv_transform"] = uvt
    r["texcoords"] = texcoords
    return r


def _sphere(positions: np.ndarray, model: np.ndarray) -> np.ndarray:
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(positions - centre, axis=1).max())
    scale = float(np.sqrt(np.max(np.sum(model[:3, :3] ** 2, axis=0))))
    world_centre = model[:3, :3] @ centre + model[:3, 3]
    return np.array([*world_centre, radius * scale], np.float32)


def build_arrays(scene: SceneData) -> SceneArrays:
    vertex_chunks, index_chunks = [], []
    prim_ranges: list[list[tuple[int, int, int]]] = []  # per mesh: (first_index, count, vofs)
    vertex_base = index_base = 0
    for mesh in scene.meshes:
        ranges = []
        for p in mesh.primitives:
            v = np.zeros(len(p.positions), VERTEX)
            v["position"], v["normal"], v["tangent"] = p.positions, p.normals, p.tangents
            v["uv0"], v["uv1"], v["color"] = p.uv0, p.uv1, p.colors
            vertex_chunks.append(v)
            index_chunks.append(p.indices.astype(np.uint32))
            ranges.append((index_base, len(p.indices), vertex_base))
            vertex_base += len(p.positions)
            index_base += len(p.indices)
        prim_ranges.append(ranges)

    materials = [_material_record(m) for m in scene.materials]
    materials.append(_material_record(DEFAULT_MATERIAL))
    default_index = len(materials) - 1
    material_textures = [
        {slot: ref.texture for slot, ref in m.textures.items()} for m in scene.materials
    ] + [{}]

    instances = np.zeros(len(scene.instances), INSTANCE)
    draws = []
    for i, inst in enumerate(scene.instances):
        model = np.asarray(inst.transform, float)
        instances[i]["model"] = model.T
        normal = np.eye(4)
        try:
            normal[:3, :3] = np.linalg.inv(model[:3, :3]).T
        except np.linalg.LinAlgError:  # a zero scale: nothing of it is visible anyway
            normal[:3, :3] = np.eye(3)
        instances[i]["normal_matrix"] = normal.T
        mirrored = np.linalg.det(model[:3, :3]) < 0.0
        for p, (first, count, vofs) in zip(scene.meshes[inst.mesh].primitives,
                                           prim_ranges[inst.mesh], strict=True):
            if count == 0:
                continue
            mat_index = p.material if p.material >= 0 else default_index
            m = scene.materials[p.material] if p.material >= 0 else DEFAULT_MATERIAL
            cull = "none" if m.double_sided else ("front" if mirrored else "back")
            d = np.zeros((), DRAW)
            d["index_count"], d["first_index"], d["vertex_offset"] = count, first, vofs
            d["instance"], d["material"] = i, mat_index
            d["bucket"] = BUCKET_INDEX[(m.alpha_mode, cull)]
            d["sphere"] = _sphere(p.positions, model)
            draws.append(d)
    draw_array = np.array(draws, DRAW) if draws else np.zeros(0, DRAW)
    order = np.argsort(draw_array["bucket"], kind="stable")
    draw_array = draw_array[order]
    counts = np.bincount(draw_array["bucket"], minlength=len(BUCKETS)).astype(np.uint32)
    firsts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.uint32)

    lights = np.zeros(len(scene.lights), LIGHT)
    for i, light in enumerate(scene.lights):
        lights[i]["position_range"] = (*light.position, light.range or 0.0)
        lights[i]["direction_type"] = (*light.direction, LIGHT_TYPES[light.type])
        lights[i]["color_intensity"] = (*np.asarray(light.color) * light.intensity, 0.0)
        lights[i]["cone"] = (np.cos(light.inner_cone), np.cos(light.outer_cone), 0.0, 0.0)

    vertices = np.concatenate(vertex_chunks) if vertex_chunks else np.zeros(1, VERTEX)
    indices = np.concatenate(index_chunks) if index_chunks else np.zeros(3, np.uint32)
    return SceneArrays(
        vertices, indices, instances, np.array(materials, MATERIAL), draw_array, firsts, counts,
        lights, material_textures, int(sum(len(c) for c in index_chunks) // 3),
    )
