"""The vocabulary of scene and device features that `requires` and `when:` refer to."""

from __future__ import annotations

# feature -> why a pass needing it is culled when it is absent
FEATURES: dict[str, str] = {
    "directional_light": "the scene has no directional light",
    "punctual_lights": "the scene has no point or spot lights",
    "alpha_mask": "the scene has no alpha-masked materials",
    "transparent": "the scene has no transparent (blended) materials",
    "emissive": "the scene has no emissive materials",
    "double_sided": "the scene has no double-sided materials",
    "lightmapped": "no bake for this scene: run himalaya bake SCENE",
    "lightmap_uvs": "the scene has no lightmap layout (the bake prepares one)",
    "reflection_probes": "the scene has no reflection probes (the bake places them)",
    "environment": "the scene has no environment map",
    "ray_tracing": "the device has no ray-tracing support",
}


def missing_reason(feature: str) -> str:
    return FEATURES.get(feature, f"feature '{feature}' is absent")
