# The real-time path: GPU-culled indirect draws, depth+normal prepass with MSAA, cascaded
# shadows of the sun, Forward+ light tiles, a depth pyramid, ground-truth ambient
# occlusion (GTAO, filtered in space and time) and contact shadows in compute, forward PBR
# lighting with IBL (or, where the scene has a bake, `himalaya bake`, its lightmaps and
# reflection probes), resolves and the skybox in compute, exposure and ACES tonemapping.
# Passes a scene does not call for are culled with a reason.
pipeline: raster
description: Forward rendering of a glTF scene, lit physically and shadowed by the sun.
settings:
  msaa: 4             # samples of the colour and depth targets: 1, 2, 4 or 8
  shadow_cascades: 4  # depth layers of the shadow map (1-4)
# the scene's bake, which the application puts into the persistent store when it finds
# one (by the scene's content hash); without one the passes reading it are culled
imports: [baked_irradiance, baked_sh_r, baked_sh_g, baked_sh_b, baked_probes]
resources:
  hiz: {mips: 5}  # the depth pyramid: GTAO's far samples read its coarser levels
passes:
  cull:
    type: gpu_cull
    writes: {commands: camera_draws}
  shadow_cull:
    type: shadow_cull
    reads: {cascades: cascades}     # written on the host by shadows: no wait for it
    writes: {commands: shadow_draws}
  shadows:
    type: csm_shadow
    params: {resolution: 2048, distance: 60.0, pcf_radius: 1}
    reads: {commands: shadow_draws}
    writes: {shadow_map: shadow_map, cascades: cascades}
  prepass:
    type: depth_prepass
    reads: {commands: camera_draws}
    writes: {depth: depth_ms, normal: normal_ms}
  prepass_masked:
    type: depth_prepass
    when: alpha_mask
    params: {masked: true}
    reads: {commands: camera_draws}
    writes: {depth: depth_ms, normal: normal_ms}
  resolve_depth:
    type: depth_resolve
    reads: {depth_ms: depth_ms, normal_ms: normal_ms}
    writes: {depth: depth, normal: normal}
  hiz:
    type: depth_pyramid
    reads: {depth: depth}
    writes: {dst: hiz@mip0}
  hiz_mips:
    type: depth_pyramid
    repeat: {m: [1, 4]}
    reads: {src: "hiz@mip{m - 1}"}
    writes: {dst: "hiz@mip{m}"}
  gtao:  # occludes ambient light only: without an environment or a bake there is none
    type: gtao
    when: environment or lightmapped
    params: {resolution: full, radius: 0.5, slices: 2, steps: 4}
    reads: {depth: hiz, normal: normal}
    writes: {ao: ao_raw}
  ao_filter:
    type: ao_filter
    reads: {ao: ao_raw, depth: hiz@mip0, normal: normal}
    writes: {out: ao_filtered}
  ao_temporal:
    type: ao_temporal
    params: {max_history: 16}
    reads: {current: ao_filtered, history: ao.history, meta_history: ao_meta.history,
            depth: hiz@mip0, normal: normal}
    writes: {out: ao, meta: ao_meta}
  contact_shadows:
    type: contact_shadows
    params: {ray_length: 0.25, steps: 12, thickness: 0.1}
    reads: {depth: hiz@mip0, normal: normal}
    writes: {shadow: contact_shadow}
  lights:
    type: light_cull
    reads: {depth: depth_ms}
    writes: {grid: light_grid}
  forward:
    type: forward
    when: not lightmapped
    reads: {commands: camera_draws, depth: depth_ms, shadow_map: shadow_map,
            cascades: cascades, light_grid: light_grid, ao: ao,
            contact_shadow: contact_shadow}
    writes: {color: hdr_ms}
  forward_baked:  # forward, its indirect light from the bake
    type: forward_baked
    params: {probe_blend: 0.5, parallax: 1.0, specular_occlusion: 1.0, lightmap_ao: 0.0}
    reads: {commands: camera_draws, depth: depth_ms, shadow_map: shadow_map,
            cascades: cascades, light_grid: light_grid, irradiance: baked_irradiance,
            sh_r: baked_sh_r, sh_g: baked_sh_g, sh_b: baked_sh_b, probes: baked_probes,
            ao: ao, contact_shadow: contact_shadow}
    writes: {color: hdr_ms}
  transparent:
    type: forward_transparent
    reads: {commands: camera_draws, depth: depth_ms, shadow_map: shadow_map,
            cascades: cascades, light_grid: light_grid}
    writes: {color: hdr_ms}
  resolve:
    type: msaa_resolve
    reads: {color: hdr_ms}
    writes: {out: hdr}
  skybox:
    type: skybox
    reads: {depth: depth}
    writes: {color: hdr}
  tonemap:
    type: tonemap
    params: {exposure: 1.0, operator: aces}   # EV on top of the metered exposure
    reads: {color: hdr}
    writes: {ldr: ldr}
outputs: [ldr]
