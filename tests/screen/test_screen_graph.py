"""The screen-space passes of pipelines/raster.yaml in the compiled graph: what runs for
which scene, what is culled and why, and what the lighting reads."""

from __future__ import annotations

from pathlib import Path

import pytest

from himalaya.graph.compiler import compile_plan
from himalaya.graph.errors import GraphErrors
from himalaya.graph.state import CompileOptions

RASTER = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
SUNNY_SKY = frozenset({"directional_light", "environment"})
AO_PASSES = ("gtao", "ao_filter", "ao_temporal")
PYRAMID = ("hiz", "hiz_mips_1", "hiz_mips_2", "hiz_mips_3", "hiz_mips_4")


def plan_for(features: frozenset[str], overrides=None, viewport=(128, 72)):
    return compile_plan(RASTER, CompileOptions(viewport=viewport, features=features,
                                               settings={"scene_draws": 4},
                                               overrides=overrides or {}))


def names(plan) -> list[str]:
    return [p.name for p in plan.passes]


def reasons(plan) -> dict[str, str]:
    return {c.name: c.reason for c in plan.culled}


def reads(plan, pass_name: str) -> dict[str, str | None]:
    return {s.slot: s.resource for s in plan.pass_(pass_name).slots}


def test_a_sunlit_scene_with_a_sky_runs_every_screen_pass_before_forward():
    plan = plan_for(SUNNY_SKY)
    order = names(plan)
    for name in (*PYRAMID, *AO_PASSES, "contact_shadows"):
        assert order.index("resolve_depth") < order.index(name) < order.index("forward")
    assert order.index("gtao") > order.index("hiz_mips_4")  # it reads every level
    assert order.index("gtao") < order.index("ao_filter") < order.index("ao_temporal")
    wired = reads(plan, "forward")
    assert wired["ao"] == "ao" and wired["contact_shadow"] == "contact_shadow"
    hiz = plan.resource("hiz")
    assert (hiz.format, hiz.mips) == ("rg32f", 5)
    # the temporal filter's image and its depth/normal record are kept from frame to frame
    assert plan.resource("ao").lifetime == "temporal"
    assert plan.resource("ao_meta").lifetime == "temporal"


def test_no_ambient_light_culls_the_occlusion_and_says_why():
    plan = plan_for(frozenset({"directional_light"}))
    why = reasons(plan)
    assert why["gtao"] == "when: environment or lightmapped is false"
    assert "pass 'gtao' was culled" in why["ao_filter"]
    assert "pass 'ao_filter' was culled" in why["ao_temporal"]
    assert reads(plan, "forward")["ao"] is None
    # the contact shadows still need the pyramid
    assert "contact_shadows" in names(plan) and "hiz" in names(plan)


def test_without_gtao_only_the_pyramid_level_the_contact_shadows_read_is_made():
    """Culling is per subresource: the contact shadows read mip 0 alone, so the writers
    of the coarser levels, which only GTAO wanted, go."""
    plan = plan_for(frozenset({"directional_light"}))
    why = reasons(plan)
    assert "hiz" in names(plan)
    for m in range(1, 5):
        assert why[f"hiz_mips_{m}"] == f"output unused: nothing reads 'hiz' (mip {m}, layer 0)"


def test_no_sun_culls_the_contact_shadows():
    plan = plan_for(frozenset({"environment"}))
    assert reasons(plan)["contact_shadows"] == (
        "requires directional_light: the scene has no directional light")
    assert reads(plan, "forward")["contact_shadow"] is None
    assert set(AO_PASSES) <= set(names(plan))


def test_neither_culls_the_pyramid_too():
    plan = plan_for(frozenset())
    why = reasons(plan)
    for name in PYRAMID:
        assert why[name] == "output unused: nothing reads 'hiz'"


@pytest.mark.parametrize("pass_name", ["gtao", "contact_shadows"])
def test_a_pass_switched_off_by_its_params_is_culled_with_that_reason(pass_name):
    plan = plan_for(SUNNY_SKY, {pass_name: {"enabled": False}})
    assert reasons(plan)[pass_name] == "params say enabled: false"
    slot = "ao" if pass_name == "gtao" else "contact_shadow"
    assert reads(plan, "forward")[slot] is None


def test_a_bake_feeds_the_occlusion_to_the_baked_forward_pass():
    from tests.raster.test_raster_graph import baked

    plan = compile_plan(RASTER, CompileOptions(viewport=(128, 72),
                                               features=frozenset({"lightmapped"}),
                                               settings={"scene_draws": 4},
                                               stored=baked(False)))
    assert "gtao" in names(plan)  # the bake is ambient light: no environment needed
    assert reads(plan, "forward_baked")["ao"] == "ao"


def test_half_resolution_traces_a_quarter_of_the_pixels_and_filters_to_full():
    plan = plan_for(SUNNY_SKY, {"gtao": {"resolution": "half"}}, viewport=(128, 72))
    raw = plan.resource("ao_raw")
    assert (raw.width, raw.height) == (64, 36)
    out = plan.resource("ao_filtered")
    assert (out.width, out.height) == (128, 72)


def test_a_radius_is_a_length_that_must_be_positive():
    with pytest.raises(GraphErrors, match="radius"):
        plan_for(SUNNY_SKY, {"gtao": {"radius": 0.0}})
