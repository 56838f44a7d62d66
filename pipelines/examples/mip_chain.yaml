# A 6-level mip chain in one image: a pattern is filtered down level by level and back
# up, each level adding the blurred level below it (the shape of a bloom). `chain` is one
# resource; each pass names the mip it reads or writes (chain@mip2), and the graph orders
# the passes and puts a barrier on each mip as it changes hands, never on the whole image.
# `himalaya graph pipelines/examples/mip_chain.yaml --format json` shows the ranges.
pipeline: mip_chain
description: Downsample and upsample through the six mips of one image.
resources:
  chain: {size: {of: source, scale: 0.5}, mips: 6}
passes:
  pattern:
    type: pattern
    params: {kind: checker, cell: 8, color_a: [0, 0, 0, 1], color_b: [4, 2, 1, 1]}
    writes: {out: source}
  down0: {type: downsample, params: {karis: true}, reads: {src: source}, writes: {dst: chain@mip0}}
  down1: {type: downsample, reads: {src: chain@mip0}, writes: {dst: chain@mip1}}
  down2: {type: downsample, reads: {src: chain@mip1}, writes: {dst: chain@mip2}}
  down3: {type: downsample, reads: {src: chain@mip2}, writes: {dst: chain@mip3}}
  down4: {type: downsample, reads: {src: chain@mip3}, writes: {dst: chain@mip4}}
  down5: {type: downsample, reads: {src: chain@mip4}, writes: {dst: chain@mip5}}
  up4: {type: upsample, reads: {src: chain@mip5}, writes: {dst: chain@mip4}}
  up3: {type: upsample, reads: {src: chain@mip4}, writes: {dst: chain@mip3}}
  up2: {type: upsample, reads: {src: chain@mip3}, writes: {dst: chain@mip2}}
  up1: {type: upsample, reads: {src: chain@mip2}, writes: {dst: chain@mip1}}
  up0: {type: upsample, reads: {src: chain@mip1}, writes: {dst: chain@mip0}}
  composite:
    type: blend
    params: {weight_a: 1.0, weight_b: 0.05}
    reads: {a: source, b: chain@mip0}
    writes: {out: hdr}
  tonemap:
    type: tonemap
    params: {operator: aces, metered: false}
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
