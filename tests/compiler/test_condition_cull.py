"""`when:`, `requires` and culling: every dropped pass stays in the plan with its reason."""

from __future__ import annotations

from .helpers import compile_yaml

SHADOWED = """
    pipeline: lit
    settings: {msaa: 4}
    passes:
      shadows: {type: sun_shadow, writes: {shadow: shadow_map}}
      lit: {type: lit, reads: {shadow: shadow_map}, writes: {color: hdr}}
      tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
      debug: {type: filter, reads: {src: hdr}, writes: {out: debug_view}}
    outputs: [ldr]
"""


def culled(plan) -> dict[str, str]:
    return {c.name: c.reason for c in plan.culled}


def test_requires_culls_without_feature_and_optional_input_is_unbound():
    plan = compile_yaml(SHADOWED)
    assert culled(plan) == {
        "shadows": "requires directional_light: the scene has no directional light",
        "debug": "output unused: nothing reads 'debug_view'",
    }
    slot = next(s for s in plan.pass_("lit").slots if s.slot == "shadow")
    assert slot.resource is None and slot.binding == 0
    assert [r.name for r in plan.resources] == ["hdr", "ldr"]


def test_requires_kept_with_feature():
    plan = compile_yaml(SHADOWED, features=frozenset({"directional_light"}))
    assert "shadows" not in culled(plan)
    shadow = plan.resource("shadow_map")
    assert (shadow.lifetime, shadow.width, shadow.layers) == ("fixed", 512, 4)


def test_culled_input_propagates_with_chain_of_reasons():
    plan = compile_yaml("""
        pipeline: chain
        passes:
          shadows: {type: sun_shadow, writes: {shadow: shadow_map}}
          use: {type: needs_shadow, reads: {shadow: shadow_map}, writes: {out: shadowed}}
          base: {type: gen, writes: {out: base}}
          join: {type: combine, reads: {a: base, b: base}, writes: {out: final}}
        outputs: [final]
    """)
    assert culled(plan)["use"] == (
        "input 'shadow' (shadow_map) is not produced: pass 'shadows' was culled "
        "(requires directional_light: the scene has no directional light)"
    )


def test_when_expression_over_features_and_settings():
    text = """
        pipeline: w
        settings: {msaa: 4, debug: false}
        passes:
          base: {type: gen, writes: {out: x}}
          masked: {type: update, when: "alpha_mask and settings.msaa > 1", writes: {target: x}}
          dbg: {type: update, when: settings.debug, writes: {target: x}}
          tone: {type: tonemap, reads: {color: x}, writes: {ldr: ldr}}
        outputs: [ldr]
    """
    plan = compile_yaml(text)
    assert culled(plan) == {
        "masked": 'when: alpha_mask and settings.msaa > 1 is false',
        "dbg": "when: settings.debug is false",
    }
    plan = compile_yaml(text, features=frozenset({"alpha_mask"}))
    assert "masked" not in culled(plan)
    plan = compile_yaml(text, features=frozenset({"alpha_mask"}), settings={"msaa": 1})
    assert "masked" in culled(plan)


def test_alternative_writers_chosen_by_when():
    text = """
        pipeline: alt
        passes:
          plain: {type: gen, when: not alpha_mask, writes: {out: x}}
          masked: {type: gen, when: alpha_mask, writes: {out: x}}
        outputs: [x]
    """
    assert [p.name for p in compile_yaml(text).passes] == ["plain"]
    masked = compile_yaml(text, features=frozenset({"alpha_mask"}))
    assert [p.name for p in masked.passes] == ["masked"]


def test_cull_walks_back_from_outputs():
    plan = compile_yaml("""
        pipeline: c
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: filter, reads: {src: x}, writes: {out: y}}
          c: {type: filter, reads: {src: y}, writes: {out: z}}
          d: {type: gen, writes: {out: lonely}}
        outputs: [y]
    """)
    assert [p.name for p in plan.passes] == ["a", "b"]
    assert culled(plan) == {
        "c": "output unused: nothing reads 'z'",
        "d": "output unused: nothing reads 'lonely'",
    }


def test_side_effect_pass_is_never_culled():
    plan = compile_yaml("""
        pipeline: s
        passes:
          a: {type: gen, writes: {out: x}}
          b: {type: gen, writes: {out: y}}
          save: {type: writer_side, reads: {src: y}}
        outputs: [x]
    """)
    assert {p.name for p in plan.passes} == {"a", "b", "save"}


def test_output_not_produced_is_an_error():
    import pytest

    from himalaya.graph.errors import GraphError

    with pytest.raises(GraphError) as info:
        compile_yaml("""
            pipeline: o
            passes:
              shadows: {type: sun_shadow, writes: {shadow: shadow_map}}
            outputs: [shadow_map]
        """, file="o.yaml")
    assert "o.yaml:5: outputs[0]: output 'shadow_map' is not produced" in str(info.value)
    assert "no directional light" in str(info.value)


SWITCHED = """
    pipeline: switched
    passes:
      occlusion: {type: switchable, params: {enabled: %s}, writes: {out: ao}}
      lit: {type: lit, reads: {shadow: ao}, writes: {color: hdr}}
      tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
    outputs: [ldr]
"""


def test_a_pass_its_params_switch_off_is_culled_with_that_reason():
    """Pass.disabled_reason: a structural enabled: false culls the pass as a missing
    feature would, and the optional slot reading its output is left unbound."""
    plan = compile_yaml(SWITCHED % "false")
    assert culled(plan) == {"occlusion": "params say enabled: false"}
    slot = next(s for s in plan.pass_("lit").slots if s.slot == "shadow")
    assert slot.resource is None
    assert culled(compile_yaml(SWITCHED % "true")) == {}
