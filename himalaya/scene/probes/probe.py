"""One reflection probe (no scene imports: the scene data holds a tuple of them)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReflectionProbe:
    """A point whose surroundings the bake captures as a cubemap of radiance, and the
    box a lookup projects reflected rays onto (parallax correction): the room or the
    region the probe stands for. ``box`` None: the bake measures one around the probe."""

    position: tuple[float, float, float]  # metres, world space
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    origin: str = "auto"  # "auto" (placed on the grid) or the file it came from
    # per box face (+X, -X, +Y, -Y, +Z, -Z): the probe's rays through it mostly escape
    # the scene (the sky), so a lookup projects no parallax there: what it sees is far
    open_faces: tuple[bool, ...] = (False,) * 6
    # the irradiance its capture gives, nine coefficients of rgb (27 floats:
    # himalaya.scene.probes.irradiance); empty until the probe is baked
    irradiance: tuple[float, ...] = ()
