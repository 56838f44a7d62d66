"""Per-pixel comparison of two paths' first hits, away from edges, and the picture of
where they disagree. Pure numpy: no device."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NO_PRIMITIVE = 0xFFFFFFFF  # a triangle id the device could not provide
DEPTH_TOLERANCE = 1e-3  # relative; reverse-Z depth is proportional to 1 / distance
NORMAL_TOLERANCE = 0.99  # cosine of the angle between the two normals
ALBEDO_TOLERANCE = 0.02  # per channel, linear
AGREEMENT = 0.99  # fraction of the compared pixels that must agree
# every mesh primitive of every instance the raster image shows on at least this many
# interior pixels must be seen there by the tracer too, on this fraction of them: a
# small part gone missing barely moves the image-wide agreement
PRIMITIVE_PIXELS = 16
PRIMITIVE_AGREEMENT = 0.9
OPAQUE_ALPHA = 0.999  # a blended surface at least this opaque is hit like an opaque one


@dataclass(frozen=True)
class FirstHit:
    """One path's first-hit AOVs: ``surface`` (h, w, 4) uint32 (instance + 1, material,
    first index of the mesh primitive, triangle; 0 for background), ``depth`` (h, w)
    reverse-Z, ``normal`` (h, w, 3) and ``albedo`` (h, w, 4: alpha in a, 1 where a path
    does not know it) sampled at the finest mip; the raster path also has its prepass's
    ``prepass_normal`` (h, w, 3), whose normal maps are mip-filtered."""

    surface: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    albedo: np.ndarray
    prepass_normal: np.ndarray | None = None

    @property
    def hit(self) -> np.ndarray:
        return self.surface[..., 0] > 0

    @property
    def key(self) -> np.ndarray:
        """Which mesh primitive of which instance: 0 for background."""
        s = self.surface.astype(np.int64)
        return np.where(s[..., 0] > 0, (s[..., 0] << 32) | s[..., 2], 0)


@dataclass(frozen=True)
class MaterialFlags:
    """Per material index: ``blend`` (the tracer hits it with probability alpha, so a
    partly transparent one is not compared) and ``normal_mapped`` (the prepass normal
    differs from a finest-mip one there, so it is not compared)."""

    blend: np.ndarray
    normal_mapped: np.ndarray

    def of(self, flags: np.ndarray, surface: np.ndarray) -> np.ndarray:
        """Where a surface of a material with the flag is hit (an index past the material
        table raises: the ids are wrong, and no flag can be guessed for them)."""
        return (surface[..., 0] > 0) & flags[surface[..., 1]]


@dataclass(frozen=True)
class Check:
    name: str
    considered: np.ndarray  # (h, w) bool: pixels this check compared
    mismatch: np.ndarray  # (h, w) bool

    @property
    def compared(self) -> int:
        return int(self.considered.sum())

    @property
    def agreement(self) -> float:
        n = self.compared
        return 1.0 if n == 0 else 1.0 - float(self.mismatch.sum()) / n


@dataclass
class ParityReport:
    checks: dict[str, Check]
    interior: np.ndarray  # (h, w) bool: pixels away from the raster image's edges
    stochastic: np.ndarray  # (h, w) bool: partly transparent blended surfaces, not compared
    raster_albedo: np.ndarray = field(repr=False)
    pt_albedo: np.ndarray = field(repr=False)
    # (instance, first index, pixels, agreement) of each primitive the raster image shows
    primitives: list[tuple[int, int, int, float]] = field(default_factory=list)

    def failures(self, agreement: float = AGREEMENT) -> list[str]:
        out = [f"{c.name}: {100 * c.agreement:.2f} % of {c.compared} pixels agree"
               for c in self.checks.values() if c.agreement < agreement]
        out += [f"instance {i} primitive at index {first}: {100 * a:.1f} % of {n} pixels agree"
                for i, first, n, a in self.primitives
                if n >= PRIMITIVE_PIXELS and a < PRIMITIVE_AGREEMENT]
        return out

    def summary(self) -> str:
        lines = [f"interior pixels: {int(self.interior.sum())} of {self.interior.size} "
                 f"({int(self.stochastic.sum())} more behind partly transparent surfaces)"]
        lines += [f"{c.name:14s} {100 * c.agreement:7.2f} % of {c.compared} pixels agree"
                  for c in self.checks.values()]
        shown = [p for p in self.primitives if p[2] >= PRIMITIVE_PIXELS]
        if shown:
            worst = min(shown, key=lambda p: p[3])
            lines.append(f"primitives     {len(shown)} seen; the worst, instance {worst[0]} at "
                         f"index {worst[1]}: {100 * worst[3]:.1f} % of {worst[2]} pixels")
        return "\n".join(lines)

    def mismatch_image(self) -> np.ndarray:
        """(h, n w + gaps, 3) uint8: both albedos, then one panel per check: green where
        the paths agree, red where they do not, black where the check did not look."""
        panels = [_display(self.raster_albedo[..., :3]), _display(self.pt_albedo[..., :3])]
        for c in self.checks.values():
            p = np.zeros((*c.considered.shape, 3), np.uint8)
            p[c.considered & ~c.mismatch] = (40, 140, 40)
            p[c.mismatch] = (255, 30, 30)
            panels.append(p)
        gap = np.full((panels[0].shape[0], 2, 3), 255, np.uint8)
        out = [panels[0]]
        for p in panels[1:]:
            out += [gap, p]
        return np.concatenate(out, axis=1)


def _display(albedo: np.ndarray) -> np.ndarray:
    srgb = np.clip(np.nan_to_num(albedo), 0.0, 1.0) ** (1 / 2.2)
    return (srgb * 255 + 0.5).astype(np.uint8)


def _uniform(values: np.ndarray) -> np.ndarray:
    """Where a pixel's 3x3 neighbourhood holds one value (image borders replicated)."""
    padded = np.pad(values, 1, mode="edge")
    h, w = values.shape
    same = np.ones(values.shape, bool)
    for dy in range(3):
        for dx in range(3):
            same &= padded[dy:dy + h, dx:dx + w] == values
    return same


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def compare_first_hits(raster: FirstHit, pt: FirstHit, materials: MaterialFlags) -> ParityReport:
    """Edges (a change of surface within a pixel's neighbourhood in the raster image) are
    left out; so are triangle edges, for the triangle check, and partly transparent
    blended surfaces, which the path tracer hits by chance. Edges are the raster's alone:
    both paths sample pixel centres, so a path tracer that agrees has its edges within
    that neighbourhood, and one that scatters holes or specks cannot pass them as edges."""
    if raster.surface.shape != pt.surface.shape:
        raise ValueError(f"sizes differ: {raster.surface.shape} and {pt.surface.shape}")
    r_key, p_key = raster.key, pt.key
    blended = materials.of(materials.blend, raster.surface)
    stochastic = blended & (raster.albedo[..., 3] < OPAQUE_ALPHA)
    interior = _uniform(r_key) & ~stochastic
    both = interior & raster.hit & pt.hit
    same = both & (r_key == p_key) & (raster.surface[..., 1] == pt.surface[..., 1])
    r_tri, p_tri = raster.surface[..., 3], pt.surface[..., 3]
    tri_interior = same & _uniform(r_tri.astype(np.int64)) & (r_tri != NO_PRIMITIVE)
    dr, dp = raster.depth, pt.depth
    depth_bad = np.abs(dr - dp) > DEPTH_TOLERANCE * np.maximum(np.abs(dr), np.abs(dp))
    cos = np.sum(_unit(raster.normal) * _unit(pt.normal), axis=-1)
    albedo_bad = np.max(np.abs(raster.albedo[..., :3] - pt.albedo[..., :3]),
                        axis=-1) > ALBEDO_TOLERANCE
    # the raster depth and prepass normal are the depth prepass's: blending draws no depth
    drawn = same & ~blended
    checks = [
        Check("coverage", interior, interior & (raster.hit != pt.hit)),
        Check("surface", both, both & ~same),
        Check("triangle", tri_interior, tri_interior & (r_tri != p_tri)),
        Check("depth", drawn, drawn & depth_bad),
        Check("normal", same, same & ~(cos >= NORMAL_TOLERANCE)),
        Check("albedo", same, same & albedo_bad),
    ]
    if raster.prepass_normal is not None:
        plain = drawn & ~materials.of(materials.normal_mapped, raster.surface)
        cos = np.sum(_unit(raster.prepass_normal) * _unit(pt.normal), axis=-1)
        checks.append(Check("prepass normal", plain, plain & ~(cos >= NORMAL_TOLERANCE)))
    return ParityReport({c.name: c for c in checks}, interior, stochastic, raster.albedo,
                        pt.albedo, _per_primitive(r_key, interior & raster.hit, same))


def _per_primitive(key: np.ndarray, shown: np.ndarray, same: np.ndarray
                   ) -> list[tuple[int, int, int, float]]:
    keys, inverse, counts = np.unique(key[shown], return_inverse=True, return_counts=True)
    agree = np.bincount(inverse, weights=same[shown], minlength=len(keys))
    return [(int(k >> 32) - 1, int(k & 0xFFFFFFFF), int(n), float(a / n))
            for k, n, a in zip(keys, counts, agree, strict=True)]
