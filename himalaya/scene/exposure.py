"""Exposure from the light in the scene, as a photographer's meter would set it.

A scene lit by illuminance E (lux) shows an 18% grey card at luminance 0.18 E / pi; the
reflected-light meter equation (ISO 2720, calibration K = 12.5, ISO 100) gives EV100 =
log2(L * 100 / K), and the saturation-based scale 1 / (1.2 * 2^EV100) maps scene
luminance to display values. The tonemap's ``exposure`` parameter compensates on top.
"""

from __future__ import annotations

import math

K_METER = 12.5


def ev100_for_illuminance(lux: float) -> float:
    grey = 0.18 * max(lux, 1e-6) / math.pi
    return math.log2(grey * 100.0 / K_METER)


def exposure_scale(lux: float) -> float:
    """Scene radiance to display scale; 1 when the scene has no light at all."""
    if lux <= 0.0:
        return 1.0
    return 1.0 / (1.2 * 2.0 ** ev100_for_illuminance(lux))
