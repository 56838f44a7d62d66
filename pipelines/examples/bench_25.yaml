# 25 passes for `himalaya bench graph`: four branches of blends over procedural
# patterns, merged pairwise, accumulated over time and tonemapped.
pipeline: bench_25
passes:
  src0: {type: pattern, params: {kind: gradient}, writes: {out: s0_0}}
  mix0_1: {type: blend, reads: {a: s0_0, b: s0_0}, writes: {out: s0_1}}
  mix0_2: {type: blend, reads: {a: s0_1, b: s0_0}, writes: {out: s0_2}}
  mix0_3: {type: blend, reads: {a: s0_2, b: s0_0}, writes: {out: s0_3}}
  mix0_4: {type: blend, reads: {a: s0_3, b: s0_0}, writes: {out: s0_4}}
  src1: {type: pattern, params: {kind: checker}, writes: {out: s1_0}}
  mix1_1: {type: blend, reads: {a: s1_0, b: s1_0}, writes: {out: s1_1}}
  mix1_2: {type: blend, reads: {a: s1_1, b: s1_0}, writes: {out: s1_2}}
  mix1_3: {type: blend, reads: {a: s1_2, b: s1_0}, writes: {out: s1_3}}
  mix1_4: {type: blend, reads: {a: s1_3, b: s1_0}, writes: {out: s1_4}}
  src2: {type: pattern, params: {kind: noise}, writes: {out: s2_0}}
  mix2_1: {type: blend, reads: {a: s2_0, b: s2_0}, writes: {out: s2_1}}
  mix2_2: {type: blend, reads: {a: s2_1, b: s2_0}, writes: {out: s2_2}}
  mix2_3: {type: blend, reads: {a: s2_2, b: s2_0}, writes: {out: s2_3}}
  mix2_4: {type: blend, reads: {a: s2_3, b: s2_0}, writes: {out: s2_4}}
  src3: {type: pattern, params: {kind: gradient}, writes: {out: s3_0}}
  mix3_1: {type: blend, reads: {a: s3_0, b: s3_0}, writes: {out: s3_1}}
  mix3_2: {type: blend, reads: {a: s3_1, b: s3_0}, writes: {out: s3_2}}
  mix3_3: {type: blend, reads: {a: s3_2, b: s3_0}, writes: {out: s3_3}}
  mix3_4: {type: blend, reads: {a: s3_3, b: s3_0}, writes: {out: s3_4}}
  merge_a: {type: blend, reads: {a: s0_4, b: s1_4}, writes: {out: m_a}}
  merge_b: {type: blend, reads: {a: s2_4, b: s3_4}, writes: {out: m_b}}
  merge: {type: blend, reads: {a: m_a, b: m_b}, writes: {out: merged}}
  accumulate: {type: temporal_blend, reads: {current: merged, history: accum}, writes: {out: accum}}
  tonemap: {type: tonemap, params: {metered: false}, reads: {color: accum}, writes: {ldr: ldr}}
outputs: [ldr]
