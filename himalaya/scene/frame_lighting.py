"""What a scene's lighting puts in the GlobalUBO: the sun, the baked IBL's bindless
indices, the light count and the metered exposure. Scene knowledge, shared by every
pipeline, so that no application layer has to know which fields passes read."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from himalaya.scene.exposure import exposure_scale


def write_scene_lighting(
    fd: np.ndarray, lights: Sequence[Any], sun: Any, ibl: Any, env_mean: float
) -> None:
    """``lights``: the scene's lights (the GPU light buffer's order); ``sun``: the
    directional light lit with shadows (None: no sun), possibly recoloured to match a
    procedural sky; ``ibl``: the baked environment (None: no environment);
    ``env_mean``: the environment's mean radiance, for metering."""
    fd["light_count"] = len(lights)
    sun_lux = 0.0
    if sun is not None:
        index = next(i for i, light in enumerate(lights) if light.type == "directional")
        fd["sun_light"] = index + 1
        fd["sun_direction"] = (*sun.direction, 1.0)
        fd["sun_radiance"] = (*(np.asarray(sun.color) * sun.intensity), 0.0)
        sun_lux = sun.intensity
    if ibl is not None:
        fd["env_cubemap"] = ibl.environment_index
        fd["irradiance_cubemap"] = ibl.irradiance_index
        fd["prefiltered_cubemap"] = ibl.prefiltered_index
        fd["brdf_lut"] = ibl.brdf_lut_index
        fd["prefiltered_mips"] = ibl.prefiltered_mips - 1
    # an environment of mean radiance L lights a horizontal surface with pi * L
    env_irradiance = math.pi * env_mean if ibl is not None else 0.0
    fd["exposure"] = exposure_scale(sun_lux + env_irradiance)
