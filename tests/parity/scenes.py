"""Generated glTF scenes that stress scene *structure* for the raster / path-tracer parity
test, and "twins": one scene written with two different structures that must render the
same pixels.

Each scene is small (a few hundred triangles), fits in a 4 m cube, has one perspective
camera (glTF camera 0) that sees the content fill most of a square image, and no lights
(the renderer supplies a sky). Materials have distinct saturated base colours, and every
visible surface faces the camera, is double-sided or belongs to a closed box, so that a
back-face culling rasterizer and a ray tracer agree; ``single_sided_backfaces`` is the one
scene that breaks this on purpose.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tests.parity.parts import (
    GPU_INSTANCING,
    TEXTURE_TRANSFORM,
    Geometry,
    Layout,
    ParityScene,
    Vec,
    box,
    camera,
    checker,
    column_major,
    material,
    mesh,
    node_matrix,
    primitive,
    quad,
    quat,
    texture,
    trs_matrix,
    unindexed,
    uses,
    without,
    write,
)
from tests.scene.gltf_builder import GltfBuilder

__all__ = ["ParityScene", "stress_scenes", "twins"]


# ---------------------------------------------------------------------------- contents

RED = (0.9, 0.1, 0.08, 1.0)
GREEN = (0.1, 0.85, 0.15, 1.0)
BLUE = (0.1, 0.2, 0.95, 1.0)
YELLOW = (0.95, 0.85, 0.05, 1.0)
MAGENTA = (0.9, 0.1, 0.85, 1.0)
CYAN = (0.05, 0.85, 0.9, 1.0)
ORANGE = (1.0, 0.45, 0.0, 1.0)
PURPLE = (0.45, 0.1, 0.95, 1.0)
LIME = (0.6, 1.0, 0.0, 1.0)
PINK = (1.0, 0.3, 0.55, 1.0)
TEAL = (0.0, 0.6, 0.5, 1.0)
NAVY = (0.1, 0.1, 0.55, 1.0)


def multi_primitive_mesh(b: GltfBuilder) -> int:
    """One mesh, five primitives: every alpha mode, double-sided, no material, every index
    type, no indices, a strip, and differing attribute sets."""
    opaque = material(b, "opaque_red", RED)
    mask_tex = np.zeros((8, 8, 4), np.uint8)
    mask_tex[..., :3] = (255, 255, 255)
    mask_tex[..., 3] = checker(8, 1, (0,), (255,))[..., 0]
    mask = material(b, "mask_green_checker", GREEN, alpha_mode="MASK", cutoff=0.5,
                    texture={"index": texture(b, mask_tex, "alpha_checker")})
    blend = material(b, "blend_blue_opaque_alpha", BLUE, alpha_mode="BLEND")
    two_sided = material(b, "double_sided_yellow", YELLOW, double_sided=True)

    cube = box((-0.95, 0.75, -0.3), 1.1)
    masked = quad((-0.25, -0.05, 0.7), (1.35, 0, 0), (0, 1.35, 0))
    masked.normals = None
    masked.uv1 = masked.uv0[:, ::-1] * 2.0 + 0.25  # a different second set, unused here
    blended = box((0.95, 0.95, -0.5), 1.1)
    blended.colors = np.tile([[1.0, 1.0, 1.0, 1.0], [0.4, 1.0, 1.0, 1.0],
                              [1.0, 0.5, 1.0, 1.0], [1.0, 1.0, 0.3, 1.0]], (6, 1))
    # Seen from its back: the double-sided material's flipped side.
    back = quad((-0.25, -1.65, 0.25), (-1.5, 0, 0.45), (0, 1.4, 0))
    # A zig-zag strip facing the camera, default material.
    xs = np.linspace(0.1, 1.8, 5)
    strip = np.array([[x, y, 0.15 + 0.1 * (i % 2)] for i, x in enumerate(xs)
                      for y in (-0.35, -1.65)], np.float32)
    return mesh(b, [
        primitive(b, cube, opaque, np.uint8),
        primitive(b, masked, mask, np.uint16),
        primitive(b, blended, blend, np.uint32),
        primitive(b, without(unindexed(back), "normals"), two_sided, None),
        primitive(b, Geometry(strip, np.arange(len(strip))), None, np.uint8, mode=5),
    ], "multi_primitive")


def shared_mesh_content(b: GltfBuilder) -> None:
    body = material(b, "body_orange", ORANGE)
    lid = material(b, "lid_cyan", CYAN)
    flag = material(b, "flag_magenta_two_sided", MAGENTA, double_sided=True)
    m = mesh(b, [
        primitive(b, box((0, 0, 0), 0.75), body, np.uint16),
        primitive(b, box((0, 0.5, 0), (0.95, 0.2, 0.95)), lid, np.uint32),
        primitive(b, quad((-0.1, 0.6, 0.0), (0.55, 0, 0), (0, 0.45, 0)), flag, np.uint8),
    ], "shared")
    for t, r, s in (((-0.95, 0.55, 0.0), quat((0, 1, 0), 30), (1.0, 1.0, 1.0)),
                    ((0.95, 0.45, -0.2), quat((1, 0.4, 0), 25), (1.25, 1.25, 1.25)),
                    ((-0.95, -1.05, 0.2), quat((0, 1, 0.2), -40), (0.9, 1.4, 1.1)),
                    ((0.95, -1.0, 0.0), quat((0, 0, 1), 15), (1.1, 1.1, 1.1))):
        b.node(mesh=m, translation=list(t), rotation=r, scale=list(s))


def instanced_mesh(b: GltfBuilder) -> int:
    base = material(b, "instance_body_purple", PURPLE)
    top = material(b, "instance_top_lime", LIME)
    return mesh(b, [
        primitive(b, box((0, 0, 0), 0.85), base, np.uint16),
        primitive(b, box((0, 0.55, 0), (0.5, 0.25, 0.5)), top, np.uint8),
    ], "instanced")


INSTANCE_PARENT = {"translation": [0.1, -0.1, -0.2], "rotation": quat((0.2, 1, 0), 15),
                   "scale": [1.1, 1.1, 1.1]}
INSTANCES = [
    ((-1.05, 0.65, 0.0), quat((0, 1, 0), 20), (1.0, 1.0, 1.0)),
    ((0.0, 0.7, 0.0), quat((1, 0, 0), 30), (1.2, 0.8, 1.0)),
    ((1.05, 0.65, 0.0), quat((0, 0, 1), -25), (0.9, 0.9, 0.9)),
    ((-1.05, -0.75, 0.2), quat((1, 1, 0), 40), (1.1, 1.1, 1.1)),
    ((0.0, -0.75, 0.0), quat((0, 1, 1), -35), (0.8, 1.3, 0.8)),
    ((1.05, -0.75, -0.2), quat((1, 0, 1), 50), (1.0, 1.0, 1.2)),
]


def gpu_instancing_content(b: GltfBuilder) -> None:
    m = instanced_mesh(b)
    t, r, s = (np.array([inst[k] for inst in INSTANCES], np.float32) for k in range(3))
    ext = {"attributes": {"TRANSLATION": b.accessor(t), "ROTATION": b.accessor(r),
                          "SCALE": b.accessor(s)}}
    b.node(mesh=m, name="instanced", extensions={GPU_INSTANCING: ext}, **INSTANCE_PARENT)
    uses(b, GPU_INSTANCING)


def instances_expanded_content(b: GltfBuilder) -> None:
    """The instances as child nodes of the same parent transform. The accessors above are
    float32, so the TRS written here is rounded to float32 as well."""
    m = instanced_mesh(b)
    children = []
    for k, (t, r, s) in enumerate(INSTANCES):
        t32, r32, s32 = (np.asarray(v, np.float32).astype(np.float64).tolist() for v in (t, r, s))
        children.append(b.node(root=False, mesh=m, name=f"instance[{k}]", translation=t32,
                               rotation=r32, scale=s32))
    b.node(name="instanced", children=children, **INSTANCE_PARENT)


def mirrored_content(b: GltfBuilder) -> None:
    warm = material(b, "faces_plus_red", RED)
    cool = material(b, "faces_minus_teal", TEAL)
    # Off-centre in its node, so mirroring moves the box as well as flipping it.
    centre, size = (0.1, 0.05, 0.0), 1.15
    m = mesh(b, [primitive(b, box(centre, size, ("+x", "+y", "+z")), warm, np.uint16),
                 primitive(b, box(centre, size, ("-x", "-y", "-z")), cool, np.uint8)],
             "two_tone_box")
    spin = quat((0, 1, 0), 25)
    b.node(mesh=m, name="plain", translation=[-1.0, 0.75, 0.0], rotation=spin)
    b.node(mesh=m, name="mirror_x", translation=[1.0, 0.75, 0.0], rotation=spin,
           scale=[-1.0, 1.0, 1.0])
    b.node(mesh=m, name="mirror_xyz", translation=[-1.0, -0.85, 0.0], rotation=spin,
           scale=[-1.0, -1.0, -1.0])
    # Mirrored twice (parent in x, child in y): det > 0 again.
    child = b.node(root=False, mesh=m, name="mirror_x_then_y", scale=[1.0, -1.0, 1.0])
    b.node(name="mirror_parent", translation=[1.0, -0.85, 0.0], rotation=spin,
           scale=[-1.0, 1.0, 1.0], children=[child])


def deep_chain_nodes() -> list[dict[str, Any]]:
    """The 12 nodes of the chain (mesh indices filled in later): small rotation +
    translation + scale each, non-uniform at level 4, node 7 as a ``matrix``."""
    nodes: list[dict[str, Any]] = []
    for level in range(12):
        if level == 0:
            t, r, s = [-0.5, -1.2, 0.3], quat((0, 1, 0), 10), [1.0, 1.0, 1.0]
        else:
            t = [0.41, 0.0, 0.03 * (-1) ** level]
            r = quat((0.15 * (-1) ** level, 0.25, 1.0), 23 + (level % 3))
            s = [1.2, 0.85, 1.0] if level == 4 else [0.985] * 3
        node: dict[str, Any] = {"name": f"level{level}"}
        if level == 7:
            node["matrix"] = column_major(trs_matrix(t, r, s))
        else:
            node.update(translation=t, rotation=r, scale=s)
        nodes.append(node)
    return nodes


DEEP_MESH_LEVELS = (2, 5, 8, 11)
DEEP_COLORS = (ORANGE, BLUE, PINK, LIME)


def deep_meshes(b: GltfBuilder) -> list[int]:
    out = []
    for level, rgba in zip(DEEP_MESH_LEVELS, DEEP_COLORS, strict=True):
        mat = material(b, f"deep_level{level}", rgba)
        out.append(mesh(b, [primitive(b, box((0, 0, 0), (1.1, 1.0, 0.9)), mat)],
                        f"deep_box{level}"))
    return out


def deep_hierarchy_content(b: GltfBuilder) -> None:
    nodes = deep_chain_nodes()
    meshes = dict(zip(DEEP_MESH_LEVELS, deep_meshes(b), strict=True))
    index = None
    for level in reversed(range(12)):
        node = dict(nodes[level])
        if level in meshes:
            node["mesh"] = meshes[level]
        if index is not None:
            node["children"] = [index]
        index = b.node(root=level == 0, **node)


def hierarchy_flattened_content(b: GltfBuilder) -> None:
    nodes = deep_chain_nodes()
    meshes = dict(zip(DEEP_MESH_LEVELS, deep_meshes(b), strict=True))
    world = np.eye(4)
    for level, node in enumerate(nodes):
        world = world @ node_matrix(node)
        if level in meshes:
            b.node(mesh=meshes[level], name=f"flat_level{level}", matrix=column_major(world))


def multi_uv_content(b: GltfBuilder) -> None:
    tex = texture(b, checker(16, 2, (250, 240, 40), (40, 60, 250)), "uv_checker")
    uses(b, TEXTURE_TRANSFORM)
    transform = {TEXTURE_TRANSFORM: {"offset": [0.3, -0.15], "scale": [1.5, 0.75],
                                     "rotation": 0.5}}
    override = {TEXTURE_TRANSFORM: {"offset": [0.1, 0.2], "rotation": -0.3, "texCoord": 1}}
    mats = [
        material(b, "uv0_pinkish", (1.0, 0.55, 0.7, 1.0), texture={"index": tex}),
        material(b, "uv1_greenish", (0.55, 1.0, 0.55, 1.0),
                 texture={"index": tex, "texCoord": 1}),
        material(b, "uv0_transform_cyanish", (0.5, 1.0, 1.0, 1.0),
                 texture={"index": tex, "extensions": transform}),
        material(b, "uv_transform_texcoord1_orangeish", (1.0, 0.7, 0.35, 1.0),
                 texture={"index": tex, "texCoord": 0, "extensions": override}),
    ]
    angle = np.radians(35.0)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    for k, mat in enumerate(mats):
        x0, y0 = (-1.75, 0.1) if k % 2 == 0 else (0.1, 0.1)
        y0 = y0 if k < 2 else -1.75
        g = quad((x0, y0, 0.05 * k), (1.5, 0, 0), (0, 1.5, 0))
        g.uv1 = ((g.uv0 - 0.5) @ rot.T * 1.7 + 0.5).astype(np.float32)
        b.node(mesh=mesh(b, [primitive(b, g, mat)], f"uv_quad{k}"), name=f"uv_quad{k}")


SPLIT_COLORS = (RED, GREEN, BLUE, YELLOW)
SPLIT_INDEX_TYPES: tuple[type | None, ...] = (np.uint8, np.uint16, np.uint32, None)
SPLIT_NODES = (
    {"translation": [-0.85, 0.2, 0.0], "rotation": quat((0, 1, 0), 20)},
    {"translation": [0.9, -0.1, -0.3], "rotation": quat((1, -1, 0), 30), "scale": [1.0, 1.2, 1.0]},
)


def split_parts(b: GltfBuilder) -> list[dict[str, Any]]:
    """Four pieces of a figure (body, head, two arms), each its own material."""
    mats = [material(b, f"split_{k}", rgba) for k, rgba in enumerate(SPLIT_COLORS)]
    parts = [box((0, -0.4, 0), (0.95, 1.8, 0.7)), box((0, 0.9, 0), 0.65),
             box((-0.72, 0.0, 0), (0.4, 1.3, 0.4)), box((0.72, 0.0, 0), (0.4, 1.3, 0.4))]
    parts[3] = unindexed(parts[3])
    return [primitive(b, g, m, t) for g, m, t in zip(parts, mats, SPLIT_INDEX_TYPES, strict=True)]


def primitives_together_content(b: GltfBuilder) -> None:
    m = mesh(b, split_parts(b), "figure")
    for k, node in enumerate(SPLIT_NODES):
        b.node(mesh=m, name=f"figure{k}", **node)


def primitives_apart_content(b: GltfBuilder) -> None:
    meshes = [mesh(b, [p], f"figure_part{k}") for k, p in enumerate(split_parts(b))]
    for k, node in enumerate(SPLIT_NODES):
        children = [b.node(root=False, mesh=m, name=f"figure{k}_part{j}")
                    for j, m in enumerate(meshes)]
        b.node(name=f"figure{k}", children=children, **node)


def backface_content(b: GltfBuilder) -> None:
    wall = material(b, "box_behind_green", GREEN)
    sheet = material(b, "single_sided_sheet_red", RED)
    b.node(mesh=mesh(b, [primitive(b, box((0, 0, -0.9), (3.1, 2.9, 1.0)), wall)], "box"),
           name="box")
    # Its front side faces -Z, away from the camera: only its back is seen.
    sheet_geom = quad((0.9, -0.9, 0.7), (-1.8, 0, 0), (0, 1.9, 0))
    b.node(mesh=mesh(b, [primitive(b, sheet_geom, sheet)], "sheet"), name="sheet")


def two_sided_normal_map_content(b: GltfBuilder) -> None:
    """Double-sided quads with one tilted normal map (both tangent-space components non-zero,
    so a flipped tangent or bitangent shows), one seen from its front and one from its back:
    glTF wants the back's normal to be the front's, reversed."""
    n = np.array([0.35, -0.45, 0.0])
    n[2] = np.sqrt(1.0 - n @ n)
    pixels = np.tile(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8), (4, 4, 1))
    tex = texture(b, pixels, "tilted_normals")
    m = material(b, "two_sided_bumped_cyan", CYAN, double_sided=True)
    b.doc["materials"][m]["normalTexture"] = {"index": tex}
    front = quad((-1.7, -0.9, 0.0), (1.6, 0.0, 0.0), (0.0, 1.8, 0.0))
    back = quad((1.7, -0.9, 0.0), (-1.6, 0.0, 0.0), (0.0, 1.8, 0.0))  # its front faces -Z
    b.node(mesh=mesh(b, [primitive(b, front, m), primitive(b, back, m)], "bumped"),
           name="bumped")


def mirrored_two_sided_content(b: GltfBuilder) -> None:
    """The same under a mirroring node: glTF's front faces are then clockwise on screen."""
    two_sided_normal_map_content(b)
    b.doc["nodes"][-1]["scale"] = [-1.0, 1.0, 1.0]


# ---------------------------------------------------------------------------- scenes

EYE = (0.55, 1.0, 4.6)
TARGET = (0.0, 0.0, 0.0)
DEEP_EYE = (0.4, 0.5, 3.8)


def _scene(folder: Path, name: str, content: Callable[[GltfBuilder], None],
           layout: Layout = "file", eye: Vec = EYE, target: Vec = TARGET,
           aspect: float | None = None, scene_name: str | None = None) -> ParityScene:
    b = GltfBuilder()
    content(b)
    camera(b, eye, target, aspect)
    return write(b, folder, name, layout, scene_name)


def _multi_primitive(b: GltfBuilder) -> None:
    b.node(mesh=multi_primitive_mesh(b), name="multi_primitive")


def stress_scenes(folder: Path) -> list[ParityScene]:
    """Writes every generated stress scene into folder and returns them."""
    folder.mkdir(parents=True, exist_ok=True)
    return [
        _scene(folder, "multi_primitive", _multi_primitive, "glb"),
        _scene(folder, "shared_mesh", shared_mesh_content, eye=(0.5, 0.9, 4.4)),
        _scene(folder, "gpu_instancing", gpu_instancing_content),
        _scene(folder, "mirrored", mirrored_content, "datauri"),
        _scene(folder, "deep_hierarchy", deep_hierarchy_content, eye=DEEP_EYE),
        _scene(folder, "multi_uv", multi_uv_content, "glb", eye=(0.3, 0.4, 4.4)),
        # The camera's own aspect (2:1) in a square viewport squeezes the image sideways;
        # it stands closer to keep the content large.
        _scene(folder, "camera_aspect", _multi_primitive, eye=(0.35, 0.6, 3.3), aspect=2.0),
        _scene(folder, "single_sided_backfaces", backface_content, eye=(0.3, 0.4, 4.4)),
        _scene(folder, "two_sided_normal_map", two_sided_normal_map_content,
               eye=(0.0, 0.3, 4.0)),
        _scene(folder, "mirrored_two_sided", mirrored_two_sided_content, eye=(0.0, 0.3, 4.0)),
    ]


def twins(folder: Path) -> list[tuple[ParityScene, ParityScene, str]]:
    """(original, twin, what changed) pairs that must render identically."""
    folder.mkdir(parents=True, exist_ok=True)
    pairs: list[tuple[str, Callable[[GltfBuilder], None], Callable[[GltfBuilder], None],
                      dict[str, Any], str]] = [
        ("primitive_split", primitives_together_content, primitives_apart_content,
         {"eye": (0.4, 0.7, 4.4)},
         "a 4-primitive mesh on 2 nodes became 4 single-primitive meshes on child nodes"),
        ("instancing_expanded", gpu_instancing_content, instances_expanded_content, {},
         "EXT_mesh_gpu_instancing's 6 instances became 6 child nodes of the parent"),
        ("hierarchy_flattened", deep_hierarchy_content, hierarchy_flattened_content,
         {"eye": DEEP_EYE},
         "a 12-level node chain became root nodes holding their world matrices"),
    ]
    out = []
    for name, original, twin, view, what in pairs:
        a = _scene(folder, f"twin_{name}_a", original, scene_name=f"{name}_original", **view)
        b = _scene(folder, f"twin_{name}_b", twin, scene_name=f"{name}_twin", **view)
        out.append((a, b, what))
    return out
