"""Image sizes in the memory report, where mutation testing (tools/mutate_python.sh)
found the mip tail and multisampling unchecked: every mip of a chain counts, down to
1 x 1 (never less than one texel a side), and each sample of a multisampled image."""

from __future__ import annotations

from himalaya.graph.phases.aliasing import image_bytes

from .helpers import compile_yaml


def test_a_mip_chain_counts_each_level_down_to_one_texel():
    plan = compile_yaml("""
        pipeline: mips
        resources:
          m: {size: [4, 2], mips: 3}
        passes:
          a: {type: gen, writes: {out: m}}
          b: {type: filter, reads: {src: m}, writes: {out: y}}
        outputs: [y]
    """)
    # 4x2 + 2x1 + 1x1 texels of rgba16f (8 bytes)
    assert image_bytes(plan.resource("m")) == (8 + 2 + 1) * 8


def test_every_sample_of_a_multisampled_image_counts():
    plan = compile_yaml("""
        pipeline: msaa
        passes:
          draw: {type: raster, params: {samples: 4}, writes: {color: hdr, depth: depth}}
          tone: {type: tonemap, reads: {color: hdr}, writes: {ldr: ldr}}
        outputs: [ldr]
    """, viewport=(16, 8))
    assert image_bytes(plan.resource("hdr")) == 16 * 8 * 8 * 4
    assert image_bytes(plan.resource("depth")) == 16 * 8 * 4 * 4  # d32f
