"""numpy dtypes of the scene's GPU structs; they mirror shaders/common/scene.glsl (std430)
and a GPU test checks every offset."""

from __future__ import annotations

from himalaya.rhi.structs import struct_dtype as _dtype

# Interleaved vertex of the merged vertex buffer (vertex input, not std430).
VERTEX = _dtype([
    ("position", ("<f4", 3), 0),
    ("normal", ("<f4", 3), 12),
    ("tangent", ("<f4", 4), 24),
    ("uv0", ("<f4", 2), 40),
    ("uv1", ("<f4", 2), 48),
    ("color", ("<f4", 4), 56),
], 72)

# Material texture slots, in the order of Material.tex[] and uv_transform[].
TEXTURE_SLOT_INDEX = {
    "base_color": 0, "metallic_roughness": 1, "normal": 2, "occlusion": 3, "emissive": 4,
}
ALPHA_MODES = {"OPAQUE": 0, "MASK": 1, "BLEND": 2}

MATERIAL = _dtype([
    ("base_color", ("<f4", 4), 0),
    ("emissive", ("<f4", 4), 16),
    ("metallic", "<f4", 32),
    ("roughness", "<f4", 36),
    ("normal_scale", "<f4", 40),
    ("occlusion_strength", "<f4", 44),
    ("alpha_cutoff", "<f4", 48),
    ("alpha_mode", "<u4", 52),
    ("double_sided", "<u4", 56),
    ("texcoords", "<u4", 60),  # bit i: slot i samples TEXCOORD_1
    ("tex", ("<u4", 8), 64),  # bindless indices per slot (defaults: white / flat normal)
    ("uv_transform", ("<f4", (10, 4)), 96),  # per slot two rows (a, b, c, _): u' = a u + b v + c
], 256)

INSTANCE = _dtype([
    ("model", ("<f4", (4, 4)), 0),  # column-major: stored transposed
    ("normal_matrix", ("<f4", (4, 4)), 64),  # inverse transpose of the model's 3x3, padded
], 128)

# One primitive of one instance: one indirect draw command when visible.
DRAW = _dtype([
    ("index_count", "<u4", 0),
    ("first_index", "<u4", 4),
    ("vertex_offset", "<i4", 8),
    ("instance", "<u4", 12),
    ("material", "<u4", 16),
    ("bucket", "<u4", 20),
    ("pad", ("<u4", 2), 24),
    ("sphere", ("<f4", 4), 32),  # world-space bounding sphere: centre, radius
], 48)

# One lightmapped draw (an instance's primitive) as the lightmap passes see it
# (shaders/common/lightmap.glsl). Lightmap triangle ids number the triangles of every
# lightmapped draw in order: a texel's coverage stores one, and the G-buffer finds its
# draw by a binary search over first_triangle.
LIGHTMAP_DRAW = _dtype([
    ("draw", "<u4", 0),  # index into the draw buffer
    ("first_triangle", "<u4", 4),  # lightmap triangle id of the draw's first triangle
    ("triangles", "<u4", 8),
    ("page", "<u4", 12),  # layer of the lightmap images
    ("scale_offset", ("<f4", 4), 16),  # page uv = uv1 * xy + zw
], 32)

# Per draw of the scene, where the raster path reads its baked light
# (shaders/common/draw_lightmaps.glsl): indexed by the draw, unlike LIGHTMAP_DRAW.
DRAW_LIGHTMAP = _dtype([
    ("scale_offset", ("<f4", 4), 0),  # page uv = uv1 * xy + zw
    ("page", "<u4", 16),  # layer of the lightmap images
    ("lightmapped", "<u4", 20),  # 0: the draw's instance has no lightmap texels
], 32)

# One reflection probe (shaders/common/probes.glsl): where it captures from and the box
# its lookups correct parallax with (the bake fills the box in; zero until then).
REFLECTION_PROBE = _dtype([
    # xyz metres; w: the open faces (rays escape: no parallax), bit i for face i of
    # +X, -X, +Y, -Y, +Z, -Z, as a float
    ("position", ("<f4", 4), 0),
    ("box_min", ("<f4", 4), 16),  # xyz; w unused
    ("box_max", ("<f4", 4), 32),  # xyz; w unused
    # rgb: coefficient k of the irradiance E(n) = sum_k c_k Y_k(n) (zero until baked)
    ("irradiance", ("<f4", (9, 4)), 48),
], 192)

LIGHT_TYPES = {"directional": 0, "point": 1, "spot": 2}
LIGHT = _dtype([
    ("position_range", ("<f4", 4), 0),  # range 0: unlimited
    ("direction_type", ("<f4", 4), 16),  # direction the light travels; w: type
    ("color_intensity", ("<f4", 4), 32),  # rgb: colour times intensity
    ("cone", ("<f4", 4), 48),  # cos(inner), cos(outer)
], 64)

# VkDrawIndexedIndirectCommand
INDIRECT_COMMAND = _dtype([
    ("index_count", "<u4", 0),
    ("instance_count", "<u4", 4),
    ("first_index", "<u4", 8),
    ("vertex_offset", "<i4", 12),
    ("first_instance", "<u4", 16),
], 20)
