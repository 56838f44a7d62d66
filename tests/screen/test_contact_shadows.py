"""Contact shadows on lavapipe: a 1 cm plate on a sunlit floor casts a 2.6 cm strip of
shadow along its foot that the cascaded shadow map at its default resolution half loses
(its normal offset and PCF at this scale), and the path tracer shows it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.screen.scenes import boxes_on_a_floor

pytestmark = pytest.mark.gpu
PT = Path(__file__).resolve().parents[2] / "pipelines" / "reference_pt.yaml"
SIZE = (192, 144)
# a plate 20 cm wide and 1 cm thick under a sun 21 degrees high, seen from half a metre on
# its shadowed side: the strip of shadow in front of it is a few shadow-map texels wide
BOX = ((0.0, 0.005, 0.0), (0.2, 0.01, 0.2))
SUN = (-0.6, -0.35, -0.7)  # the direction the light travels
EYE = tuple(0.5 * np.array((-0.35, 0.5, -0.9)) / np.linalg.norm((-0.35, 0.5, -0.9)))


def scene(folder: Path) -> Path:
    return boxes_on_a_floor(folder, "contact", [BOX], eye=EYE, target=(0.0, 0.0, 0.0),
                            sun=SUN)


def raster_sun(ctx, path: Path, contact: bool) -> np.ndarray:
    """The raster path's radiance with the sun alone (no environment: no ambient light)."""
    from himalaya.app.renderer import Renderer

    overrides = None if contact else {"contact_shadows": {"enabled": False}}
    with Renderer(path, ctx=ctx, size=SIZE, env=None, bake="none",
                  overrides=overrides) as r:
        assert ("contact_shadows" in {p.name for p in r.plan.passes}) == contact
        return r.render_hdr(1)[..., :3].astype(np.float64)


def traced_sun(ctx, path: Path, spp: int = 64) -> np.ndarray:
    """The path tracer's direct sunlight through the pixel centres (as the raster path
    samples them)."""
    from himalaya.app.renderer import Renderer

    with Renderer(path, PT, ctx=ctx, size=SIZE, env=None, bake="none",
                  overrides={"trace": {"max_bounces": 1, "jitter": False}}) as r:
        return r.render_hdr(spp)[..., :3].astype(np.float64)


def test_contact_shadows_find_what_the_shadow_map_misses(vk_ctx, tmp_path):
    path = scene(tmp_path)
    with_contact = raster_sun(vk_ctx, path, True)
    csm_only = raster_sun(vk_ctx, path, False)
    traced = traced_sun(vk_ctx, path)
    lum = [img.mean(axis=-1) for img in (with_contact, csm_only, traced)]
    lit_floor = np.median(lum[2][lum[2] > 0.0])
    dark = [im < 0.5 * lit_floor for im in lum]
    # the floor in the traced shadow: where the box is not (its own faces are excluded by
    # being lit or facing away, which both paths agree on)
    shadow = dark[2]
    missed = shadow & ~dark[1]  # in shadow, but the shadow map lights it
    found = missed & dark[0]
    false = dark[0] & ~dark[1] & ~shadow  # shadowed by contact shadows only, lit traced
    print(f"traced shadow {shadow.sum()} px, CSM misses {missed.sum()}, contact shadows "
          f"find {found.sum()}, add {false.sum()} the tracer lights")
    # measured: the tracer's shadow 954 pixels, the shadow map lights 247 of them, contact
    # shadows find 74 of those (the steps nearest the plate's steep side face fall within
    # the margin that keeps curved surfaces from shadowing themselves) and darken 3 that
    # the tracer lights
    assert missed.sum() >= 0.15 * shadow.sum(), "the shadow map should lose part of it"
    assert found.sum() >= 0.25 * missed.sum()
    assert false.sum() <= 0.02 * shadow.sum()
    # and only ever darken
    assert (with_contact <= csm_only + 1e-3).all()
