# A persistent image: made once for its content and kept. The first frame runs `bake`;
# from then on `bake` is culled ("up to date") and frames only read `baked`, which also
# outlives this plan (a resize, another pipeline) and can be imported by name elsewhere
# (imports: [baked]). Changing `settings.variant` or a parameter of `bake` makes it anew.
pipeline: persistent
description: A checkerboard made once and kept in the persistent store.
settings: {variant: 1}
persistent:
  baked: {key: [variant]}
resources:
  baked: {size: [64, 64]}
passes:
  bake:
    type: pattern
    params: {kind: checker, cell: 4, color_a: [0, 0, 0, 1], color_b: [1, 0.5, 0.25, 1]}
    writes: {out: baked}
  show:
    type: tonemap
    params: {operator: clamp, metered: false}
    reads: {color: baked}
    writes: {ldr: ldr}
outputs: [ldr]
