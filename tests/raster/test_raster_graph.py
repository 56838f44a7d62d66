"""pipelines/raster.yaml compiles to the graph each kind of scene calls for, with reasons."""

from __future__ import annotations

from pathlib import Path

import pytest

from himalaya.graph.compiler import compile_plan
from himalaya.graph.state import CompileOptions

RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
FULL = frozenset({"directional_light", "punctual_lights", "alpha_mask", "transparent",
                  "environment"})


def plan_for(features: frozenset[str], **settings):
    return compile_plan(RASTER, CompileOptions(viewport=(128, 72), features=features,
                                               settings={"scene_draws": 10, **settings}))


NO_BAKE = "requires lightmapped: no bake for this scene: run himalaya bake SCENE"


def culled(plan) -> dict[str, str]:
    """The culled passes besides the baked lighting's, which a scene without a bake
    (every scene here but the last tests') never runs."""
    out = {c.name: c.reason for c in plan.culled}
    assert out.pop("forward_baked") == NO_BAKE
    return out


def test_a_full_scene_keeps_every_pass():
    plan = plan_for(FULL)
    assert culled(plan) == {}
    assert [p.name for p in plan.passes] == [
        "cull", "shadow_cull", "shadows", "prepass", "prepass_masked", "resolve_depth",
        "lights", "hiz", "hiz_mips_1", "contact_shadows", "hiz_mips_2", "hiz_mips_3",
        "hiz_mips_4", "gtao", "ao_filter", "ao_temporal", "forward", "transparent", "resolve",
        "skybox", "tonemap"]
    # the depth resolve and the light tiles both read the finished multisampled depth
    assert ("resolve_depth", "lights") in plan.levels


def test_no_sun_drops_the_shadow_passes():
    plan = plan_for(FULL - {"directional_light"})
    reason = "requires directional_light: the scene has no directional light"
    assert culled(plan) == {"shadow_cull": reason, "shadows": reason,
                            "contact_shadows": reason}
    forward = plan.pass_("forward")
    assert next(s for s in forward.slots if s.slot == "shadow_map").resource is None


def test_no_point_or_spot_lights_drops_the_light_tiles():
    plan = plan_for(FULL - {"punctual_lights"})
    assert culled(plan) == {
        "lights": "requires punctual_lights: the scene has no point or spot lights"}
    grid = next(s for s in plan.pass_("forward").slots if s.slot == "light_grid")
    assert grid.resource is None


def test_light_grid_is_sized_by_tiles():
    plan = compile_plan(RASTER, CompileOptions(viewport=(100, 40), features=FULL,
                                               settings={"scene_draws": 1}))
    assert plan.resource("light_grid").bytes == 7 * 3 * 64 * 4
    assert plan.resource("light_grid").lifetime == "managed"


def test_no_masked_materials_drops_the_masked_prepass():
    assert culled(plan_for(FULL - {"alpha_mask"})) == {
        "prepass_masked": "when: alpha_mask is false"}


def test_no_transparency_drops_the_transparent_pass():
    assert culled(plan_for(FULL - {"transparent"})) == {
        "transparent":
            "requires transparent: the scene has no transparent (blended) materials"}


def test_no_environment_drops_the_skybox_and_the_ambient_occlusion():
    # no ambient light to occlude; the contact shadows still read the resolved depth
    no_gtao = "when: environment or lightmapped is false"
    why = culled(plan_for(FULL - {"environment"}))
    assert why.pop("skybox") == "requires environment: the scene has no environment map"
    assert why.pop("gtao") == no_gtao
    # the contact shadows read only the pyramid's first level
    for m in range(1, 5):
        assert why.pop(f"hiz_mips_{m}") == (
            f"output unused: nothing reads 'hiz' (mip {m}, layer 0)")
    assert set(why) == {"ao_filter", "ao_temporal"}


def test_no_sun_and_no_environment_drop_the_depth_resolve():
    # the resolved depth and normal feed the skybox and the screen-space effects only
    # (the light tiles read the multisampled depth)
    why = culled(plan_for(FULL - {"environment", "directional_light"}))
    assert why["resolve_depth"] == "output unused: nothing reads 'depth', 'normal'"


def test_the_bare_scene():
    plan = plan_for(frozenset())
    assert [p.name for p in plan.passes] == [
        "cull", "prepass", "forward", "resolve", "tonemap"]


@pytest.mark.parametrize("msaa", [1, 2, 4, 8])
def test_msaa_settings(msaa):
    plan = plan_for(FULL, msaa=msaa)
    assert plan.resource("hdr_ms").samples == msaa
    assert plan.resource("depth_ms").samples == msaa
    assert plan.resource("hdr").samples == 1


def test_shadow_map_is_a_cascade_array():
    plan = plan_for(FULL, shadow_cascades=3)
    r = plan.resource("shadow_map")
    assert (r.format, r.layers, r.width, r.lifetime) == ("d32f", 3, 2048, "fixed")


def test_default_scene_features_keep_the_shadowed_graph():
    from himalaya.scene.default_scene import default_scene

    features = default_scene().features() | {"environment"}
    names = {p.name for p in plan_for(features).passes}
    assert {"shadows", "shadow_cull", "skybox"} <= names


def baked(probes: bool) -> dict:
    from himalaya.graph.slots import ImageSpec, Size
    from himalaya.graph.state import StoredImage

    names = ["baked_irradiance", "baked_sh_r", "baked_sh_g", "baked_sh_b"]
    stored = {n: StoredImage(ImageSpec("rgba16f", Size.absolute(64, 64)), "k") for n in names}
    if probes:
        stored["baked_probes"] = StoredImage(ImageSpec("rgba16f", Size.absolute(8, 8),
                                                       layers=12, mips=4, cube=True), "k")
    return stored


def test_a_bake_swaps_the_forward_pass_for_the_baked_one():
    """With the scene's bake imported (the application puts it into the store and adds
    the feature), forward_baked shades instead of forward, reading the lightmap pages
    and the probes; a bake without probes leaves the probes slot unwired (the sky's
    reflection only)."""
    features = FULL | {"lightmapped"}
    plan = compile_plan(RASTER, CompileOptions(viewport=(128, 72), features=features,
                                               settings={"scene_draws": 10},
                                               stored=baked(True)))
    assert {c.name: c.reason for c in plan.culled} == {
        "forward": "when: not lightmapped is false"}
    slots = {s.slot: s.resource for s in plan.pass_("forward_baked").slots}
    assert (slots["irradiance"], slots["sh_r"], slots["probes"]) == (
        "baked_irradiance", "baked_sh_r", "baked_probes")
    assert plan.resource("baked_irradiance").lifetime == "imported"
    plan = compile_plan(RASTER, CompileOptions(viewport=(128, 72), features=features,
                                               settings={"scene_draws": 10},
                                               stored=baked(False)))
    slots = {s.slot: s.resource for s in plan.pass_("forward_baked").slots}
    assert slots["probes"] is None and slots["irradiance"] == "baked_irradiance"
