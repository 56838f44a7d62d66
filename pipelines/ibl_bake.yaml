# The image-based light of an environment, baked on the GPU as a graph: the equirect
# (imported: the application puts it in the persistent store) onto the environment
# cube's mip 0, its mip chain, the irradiance cube from one small mip, the GGX-prefiltered
# mips and the split-sum BRDF LUT. Every barrier comes from the graph, per mip. The
# settings are the bake's knobs (himalaya.scene.ibl.params.BakeParams); env_mips is the
# cube's full chain (log2(cube_size) + 1) and irradiance_source_mip the mip read for
# the irradiance.
pipeline: ibl_bake
description: An equirect environment to the cubes and LUT of image-based lighting.
settings: {cube_size: 256, env_mips: 9, specular_mips: 6, irradiance_size: 32,
           irradiance_source_mip: 3, samples: 256, lut_size: 128, lut_samples: 1024,
           subsamples: 1}
imports: [equirect]
# kept for their content (the equirect's and every parameter of their writers): the
# application takes them from the store once the bake's frame has run
persistent: {environment: {}, irradiance: {}, prefiltered: {}, brdf_lut: {}}
passes:
  to_cube:
    type: ibl_to_cube
    params: {cube_size: "{settings.cube_size}", specular_mips: "{settings.specular_mips}",
             subsamples: "{settings.subsamples}"}
    reads: {equirect: equirect}
    writes: {environment: environment@mip0, mirror: prefiltered@mip0}
  env_mip:
    type: ibl_downsample
    repeat: {m: [1, "settings.env_mips - 1"]}
    reads: {src: "environment@mip{m - 1}"}
    writes: {dst: "environment@mip{m}"}
  irradiance:
    type: ibl_irradiance
    params: {size: "{settings.irradiance_size}"}
    reads: {source: "environment@mip{settings.irradiance_source_mip}"}
    writes: {irradiance: irradiance}
  prefilter:
    type: ibl_prefilter
    repeat: {m: [1, "settings.specular_mips - 1"]}
    params: {mip: "{m}", specular_mips: "{settings.specular_mips}",
             samples: "{settings.samples}"}
    reads: {environment: environment}
    writes: {prefiltered: "prefiltered@mip{m}"}
  brdf_lut:
    type: ibl_brdf_lut
    params: {size: "{settings.lut_size}", samples: "{settings.lut_samples}"}
    writes: {lut: brdf_lut}
outputs: [environment, irradiance, prefiltered, brdf_lut]
