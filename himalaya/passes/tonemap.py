"""Exposure and ACES tonemapping of linear HDR into the display image, in compute."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import numpy as np

from himalaya.graph.pass_api import Pass, PassParams, knob
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write

HDR_FORMATS = ("rgba16f", "rgba32f", "r11g11b10f")


def aces_fitted(c: np.ndarray) -> np.ndarray:
    """Hill's ACES fit, as shaders/common/color.glsl (rows of its column-major mats)."""
    m_in = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566],
                     [0.02840, 0.13383, 0.83777]])
    m_out = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605],
                      [-0.00327, -0.07276, 1.07602]])
    v = np.clip(c @ m_in.T, -1e8, 1e8)
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip((a / b) @ m_out.T, 0.0, 1.0)


def display(radiance: np.ndarray, exposure_scale: float, operator: str = "aces") -> np.ndarray:
    """Linear radiance to an 8-bit sRGB image on the CPU, as the pass does on the GPU."""
    c = np.clip(np.nan_to_num(radiance[..., :3], nan=0.0), 0.0, 65504.0) * exposure_scale
    mapped = aces_fitted(c) if operator == "aces" else np.clip(c, 0.0, 1.0)
    srgb = np.where(mapped <= 0.0031308, mapped * 12.92, 1.055 * mapped ** (1 / 2.4) - 0.055)
    out = np.empty((*c.shape[:2], 4), np.uint8)
    out[..., :3] = (srgb * 255.0 + 0.5).astype(np.uint8)
    out[..., 3] = 255
    return out


@register_pass("tonemap")
class Tonemap(Pass):
    kind = "compute"
    roles = {"display_input": "color", "display": "ldr"}
    uniform_params = True

    class Params(PassParams):
        exposure: float = knob(0.0, "exposure compensation", unit="EV", ge=-16.0, le=16.0)
        operator: Literal["aces", "clamp"] = knob(
            "aces", "tone curve: ACES fitted (Hill) or a plain clamp to [0, 1]"
        )
        metered: bool = knob(
            True, "scale by the exposure metered from the scene's light (GlobalUBO.exposure)"
            " before the compensation; off: radiance 1 is display white at 0 EV")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            sampled("color", formats=HDR_FORMATS, sampler="nearest_clamp"),
            storage_write("ldr", ImageSpec("rgba8")),
        ]

    @classmethod
    def display_transform(
        cls, params: PassParams, frame_data: Any
    ) -> Callable[[np.ndarray], np.ndarray]:
        assert isinstance(params, Tonemap.Params)
        metered = float(frame_data["exposure"]) if params.metered else 1.0
        return functools.partial(display, exposure_scale=2.0 ** params.exposure * metered,
                                 operator=params.operator)

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("passes/tonemap.comp")

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        rec.dispatch_image("ldr", local=(8, 8))
