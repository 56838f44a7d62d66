"""A scene on the CPU: what a loaded glTF (or the built-in default scene) contains.

Pure numpy data, no GPU handles. The GPU scene (merged buffers, bindless textures) is
built from this; the graph compiler only sees ``features()``.
Units: metres, radians; light intensities as glTF KHR_lights_punctual defines them
(lux for directional lights, candela for point and spot lights).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from himalaya.scene.lightmap.placement import LightmapLayout
from himalaya.scene.probes.probe import ReflectionProbe

AlphaMode = Literal["OPAQUE", "MASK", "BLEND"]
TextureSlot = Literal["base_color", "metallic_roughness", "normal", "occlusion", "emissive"]
TEXTURE_SLOTS: tuple[TextureSlot, ...] = (
    "base_color", "metallic_roughness", "normal", "occlusion", "emissive",
)
# Colour data is sRGB-encoded in glTF; the other maps are linear.
SRGB_SLOTS = frozenset({"base_color", "emissive"})


@dataclass(frozen=True)
class SamplerInfo:
    mag_filter: Literal["linear", "nearest"] = "linear"
    min_filter: Literal["linear", "nearest"] = "linear"
    mip_filter: Literal["linear", "nearest", "none"] = "linear"
    wrap_s: Literal["repeat", "clamp", "mirror"] = "repeat"
    wrap_t: Literal["repeat", "clamp", "mirror"] = "repeat"


@dataclass(frozen=True)
class TextureTransform:
    """KHR_texture_transform: uv' = T(offset) * R(rotation) * S(scale) * uv."""

    offset: tuple[float, float] = (0.0, 0.0)
    rotation: float = 0.0
    scale: tuple[float, float] = (1.0, 1.0)

    def matrix(self) -> np.ndarray:
        """The 3x3 matrix applied to (u, v, 1)."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        t = np.array([[1, 0, self.offset[0]], [0, 1, self.offset[1]], [0, 0, 1]])
        r = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        sc = np.diag([self.scale[0], self.scale[1], 1.0])
        return t @ r @ sc


@dataclass(frozen=True)
class TextureRef:
    texture: int  # index into SceneData.textures
    texcoord: int = 0  # 0 or 1
    transform: TextureTransform = TextureTransform()


@dataclass
class Material:
    name: str = ""
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # linear RGBA
    metallic: float = 1.0
    roughness: float = 1.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # linear, strength applied
    normal_scale: float = 1.0
    occlusion_strength: float = 1.0
    alpha_mode: AlphaMode = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    textures: dict[str, TextureRef] = field(default_factory=dict)  # TextureSlot -> ref


@dataclass
class ImageData:
    """A decoded image: RGBA8 pixels as stored in the file (not yet linearized)."""

    name: str
    pixels: np.ndarray  # (H, W, 4) uint8
    content_hash: str  # of the encoded bytes: keys texture caches


@dataclass
class Texture:
    image: int  # index into SceneData.images
    sampler: SamplerInfo = SamplerInfo()
    name: str = ""


@dataclass
class Primitive:
    """One triangle list. Every attribute is present (generated when the file had none)."""

    positions: np.ndarray  # (N, 3) float32
    normals: np.ndarray  # (N, 3) float32, unit length
    tangents: np.ndarray  # (N, 4) float32, xyz unit, w = +-1 bitangent sign
    uv0: np.ndarray  # (N, 2) float32
    uv1: np.ndarray  # (N, 2) float32
    colors: np.ndarray  # (N, 4) float32, linear
    indices: np.ndarray  # (3T,) uint32
    material: int  # index into SceneData.materials; -1: the default material
    # TEXCOORD_1 came from the file (not zeros): it is then also the lightmap UV set
    uv1_from_file: bool = False

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.positions.min(axis=0), self.positions.max(axis=0)


@dataclass
class Mesh:
    name: str
    primitives: list[Primitive]


@dataclass
class Instance:
    mesh: int
    transform: np.ndarray  # (4, 4) float64, object to world (column vectors: p' = M @ p)
    name: str = ""
    # moves at run time (glTF node extras "dynamic": true): a bake leaves it out (no
    # lightmap texels, no shadow or bounce in the bake) and the raster path lights it
    # with the probes' irradiance
    dynamic: bool = False

    @property
    def flip_winding(self) -> bool:
        """True for a mirroring transform (negative determinant): it turns counter-clockwise
        front faces clockwise, so the renderer must flip its front-face winding."""
        return bool(np.linalg.det(self.transform[:3, :3]) < 0.0)


@dataclass
class Camera:
    name: str
    type: Literal["perspective", "orthographic"]
    transform: np.ndarray  # (4, 4) camera to world; the camera looks down its -Z
    yfov: float = 0.8  # radians (perspective)
    aspect: float | None = None  # None: the viewport's
    znear: float = 0.05
    zfar: float | None = None  # None: infinite (perspective)
    xmag: float = 1.0  # orthographic half extents
    ymag: float = 1.0


@dataclass
class Light:
    type: Literal["directional", "point", "spot"]
    color: tuple[float, float, float]  # linear
    intensity: float  # lux (directional) or candela (point, spot)
    transform: np.ndarray  # (4, 4) light to world; lights point down their -Z
    range: float | None = None
    inner_cone: float = 0.0
    outer_cone: float = np.pi / 4
    name: str = ""

    @property
    def position(self) -> np.ndarray:
        return self.transform[:3, 3]

    @property
    def direction(self) -> np.ndarray:
        """Unit vector the light travels along (its -Z axis in world space)."""
        d = -self.transform[:3, 2]
        return d / max(float(np.linalg.norm(d)), 1e-30)


@dataclass
class SceneData:
    meshes: list[Mesh] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    textures: list[Texture] = field(default_factory=list)
    images: list[ImageData] = field(default_factory=list)
    instances: list[Instance] = field(default_factory=list)
    cameras: list[Camera] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    name: str = ""
    source: str = ""  # file path, or "builtin:default"
    # where each instance's lightmap texels lie, once lightmap UVs are prepared
    lightmap: LightmapLayout | None = None
    # the reflection probes a bake captures (placed on a grid or read from a file)
    probes: tuple[ReflectionProbe, ...] = ()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of every instance."""
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for inst in self.instances:
            for prim in self.meshes[inst.mesh].primitives:
                pmin, pmax = prim.bounds
                corners = np.array(np.meshgrid(*zip(pmin, pmax, strict=True))).reshape(3, -1).T
                world = corners @ inst.transform[:3, :3].T + inst.transform[:3, 3]
                lo = np.minimum(lo, world.min(axis=0))
                hi = np.maximum(hi, world.max(axis=0))
        if not np.isfinite(lo).all():
            return np.zeros(3), np.zeros(3)
        return lo, hi

    def features(self) -> frozenset[str]:
        found: set[str] = set()
        used = {p.material for inst in self.instances for p in self.meshes[inst.mesh].primitives}
        for i in used:
            if i < 0:
                continue
            m = self.materials[i]
            if m.alpha_mode == "MASK":
                found.add("alpha_mask")
            elif m.alpha_mode == "BLEND":
                found.add("transparent")
            if m.double_sided:
                found.add("double_sided")
            if any(c > 0.0 for c in m.emissive):
                found.add("emissive")
        for light in self.lights:
            found.add("directional_light" if light.type == "directional" else "punctual_lights")
        if self.lightmap is not None and self.lightmap.pages > 0:
            found.add("lightmap_uvs")
        if self.probes:
            found.add("reflection_probes")
        return frozenset(found)
