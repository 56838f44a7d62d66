"""Persistent and imported images: what the compiler makes of the store's contents (kinds,
culled writers, the content key, the barriers at the frame's edges) and the errors."""

from __future__ import annotations

from himalaya.graph.slots import ImageSpec, Size
from himalaya.graph.state import StoredImage

from .helpers import compile_yaml
from .test_errors import assert_error, error_of

CS = "COMPUTE_SHADER"
W = "SHADER_STORAGE_WRITE"
RO = "SHADER_READ_ONLY_OPTIMAL"

MAKE = """
    pipeline: make
    settings: {env: a}
    persistent:
      kept: {key: [env]}
    passes:
      a: {type: gen, writes: {out: kept}}
      b: {type: filter, reads: {src: kept}, writes: {out: y}}
    outputs: [y]
"""


def brief(plan, resource):
    return [(b.before, b.src_stage, b.dst_stage, b.src_access, b.dst_access, b.old_layout,
             b.new_layout) for b in plan.barriers if b.resource == resource]


def test_making_a_persistent_image():
    plan = compile_yaml(MAKE)
    r = plan.resource("kept")
    assert (r.lifetime, r.store) == ("persistent", "persistent") and r.key
    assert brief(plan, "kept") == [
        # whatever came before in the store's layout; the writer starts it afresh
        ("a", "ALL_COMMANDS", CS, "NONE", W, "UNDEFINED", "GENERAL"),
        ("b", CS, CS, W, "SHADER_SAMPLED_READ", "GENERAL", RO),
    ]  # and it ends the frame in the store's layout: no barrier back is needed


def test_an_up_to_date_image_culls_its_writers():
    made = compile_yaml(MAKE)
    r = made.resource("kept")
    stored = {"kept": StoredImage(ImageSpec("rgba16f", Size.absolute(r.width, r.height)),
                                  r.key)}
    plan = compile_yaml(MAKE, stored=stored)
    assert plan.resource("kept").lifetime == "imported"
    culled = {c.name: c.reason for c in plan.culled}
    assert culled == {"a": "persistent 'kept' is up to date (made before for this content)"}
    assert brief(plan, "kept") == []  # read where it rests, nothing pending
    # another content (a setting of the key, a parameter of a writer) makes it again
    other = compile_yaml(MAKE, stored=stored, settings={"env": "b"})
    assert other.resource("kept").lifetime == "persistent"
    changed = compile_yaml(MAKE, stored=stored, overrides={"a": {"strength": 2.0}})
    assert changed.resource("kept").key != r.key


def test_importing_by_name_and_a_read_in_another_layout():
    stored = {"kept": StoredImage(ImageSpec("rgba16f", Size.absolute(16, 16)), "k")}
    plan = compile_yaml("""
        pipeline: read
        imports: [kept]
        passes:
          b: {type: load_filter, reads: {src: kept}, writes: {out: y}}
        outputs: [y]
    """, stored=stored)
    r = plan.resource("kept")
    assert (r.lifetime, r.width, r.height) == ("imported", 16, 16)
    assert brief(plan, "kept") == [
        ("b", "NONE", CS, "NONE", "SHADER_STORAGE_READ", RO, "GENERAL"),
        # handed back to the store's layout at the end of the frame
        (None, CS, "ALL_COMMANDS", "NONE", "SHADER_SAMPLED_READ", "GENERAL", RO),
    ]


def test_persistent_errors():
    err = error_of("""
        pipeline: bad
        persistent:
          nothing: {}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "persistent.nothing", "not written by any pass")
    err = error_of("""
        pipeline: bad
        persistent:
          x: {key: [missing]}
        passes:
          a: {type: gen, writes: {out: x}}
        outputs: [x]
    """)
    assert_error(err, 4, "persistent.x.key", "unknown setting 'missing'")
    err = error_of("""
        pipeline: bad
        imports: [kept]
        passes:
          b: {type: filter, reads: {src: kept}, writes: {out: y}}
        outputs: [y]
    """)
    assert_error(err, 3, "imports[0]", "no pipeline has made yet")
    assert "never written" not in str(err)
    stored = {"kept": StoredImage(ImageSpec("rgba16f", Size.absolute(16, 16)), "k")}
    err = error_of("""
        pipeline: bad
        imports: [kept]
        passes:
          b: {type: update, writes: {target: kept}}
        outputs: [kept]
    """, stored=stored)
    assert_error(err, 5, "passes.b.writes.target", "'kept' is imported")


OPTIONAL_BAKE = """
    pipeline: read_a_bake
    imports: [baked, probes]
    passes:
      plain: {type: filter, when: not lightmapped, reads: {src: x}, writes: {out: y}}
      make: {type: gen, writes: {out: x}}
      baked: {type: baked_filter, reads: {src: baked}, writes: {out: y}}
      lit: {type: lit, reads: {shadow: probes}, writes: {color: z}}
    outputs: [y, z]
"""


def wired(plan, name):
    return {s.slot: s.resource for s in next(p for p in plan.passes if p.name == name).slots}


def test_an_import_nothing_running_needs_may_be_absent():
    """A pass turned off by its requires or when: (the raster path's baked lighting,
    without a bake), or an optional slot, does not need its import: the store may lack
    it. The pass is culled with its reason; the optional slot goes unwired."""
    plan = compile_yaml(OPTIONAL_BAKE)
    culled = {c.name: c.reason for c in plan.culled}
    assert culled == {
        "baked": "requires lightmapped: no bake for this scene: run himalaya bake SCENE"}
    assert "baked" not in [r.name for r in plan.resources]
    assert wired(plan, "lit")["shadow"] is None
    stored = {name: StoredImage(ImageSpec("rgba16f", Size.absolute(16, 16)), "k")
              for name in ("baked", "probes")}
    plan = compile_yaml(OPTIONAL_BAKE, stored=stored, features=frozenset({"lightmapped"}))
    assert {c.name for c in plan.culled} == {"plain", "make"}
    assert plan.resource("baked").lifetime == "imported"
    assert wired(plan, "lit")["shadow"] == "probes"
    # a pass that runs and needs it: the import's error, as before
    err = error_of(OPTIONAL_BAKE, features=frozenset({"lightmapped"}))
    assert_error(err, 3, "imports[0]", "no pipeline has made yet")


def test_a_made_image_read_as_storage_chains_into_the_transition_back():
    """Made by one pass and read as a storage image by the next, a persistent image
    goes back to the store's layout at the frame's end. The write was made available by
    the barrier before the read, so the transition back chains after it through the
    access it was made visible to (synchronization validation needs that: with no
    access named it reports a write-after-write with the write)."""
    plan = compile_yaml("""
        pipeline: make_and_load
        persistent: {kept: {}}
        passes:
          a: {type: gen, writes: {out: kept}}
          b: {type: load_filter, reads: {src: kept}, writes: {out: y}}
        outputs: [y]
    """)
    assert brief(plan, "kept") == [
        ("a", "ALL_COMMANDS", CS, "NONE", W, "UNDEFINED", "GENERAL"),
        ("b", CS, CS, W, "SHADER_STORAGE_READ", "GENERAL", "GENERAL"),
        (None, CS, "ALL_COMMANDS", "SHADER_STORAGE_READ", "SHADER_SAMPLED_READ", "GENERAL",
         RO),
    ]
