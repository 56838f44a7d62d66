#!/usr/bin/env bash
# On the GPU machine: the raster path with the scene's bake against the path tracer
# (FLIP with and without the bake) and the forward pass's cost at 1920x1080 with and
# without the bake's lightmaps and probes (bench-NAME after NAME, whose bake it reads).
# Run in two calls (each within the 10 minutes of one; carry .gl):
#   tools/device_run.sh bash tools/device_baked_raster.sh tests room default bench-default
#   tools/device_run.sh bash tools/device_baked_raster.sh helmet bench-helmet
cd "$(dirname "$0")/.."
export PYTHONUNBUFFERED=1
cli() { python3 -m himalaya.app.cli "$@"; }
for what in "$@"; do
  case $what in
    tests)
      timeout 300 python3 -m pytest -q -p no:cacheprovider tests/baked \
        tests/raster/test_raster_graph.py 2>&1 | tail -4 ;;
    room|default|helmet)
      # no OIDN on this machine: more samples instead
      python3 tools/baked_vs_reference.py --size 640x480 --spp 4096 --bake-spp 4096 \
        --density 16 --no-denoise --work /tmp/bvr --cases "$what" ${VARIANTS:-} 2>&1 \
        | grep -v "^wrote\|^note" ;;
    bench-*)
      for name in ${what#bench-}; do
        if [ "$name" = default ]; then scene=""; env=sky; bake=/tmp/bvr/bake_default_4096_16
        else scene=$(ls .gl/assets/gltf/DamagedHelmet/*.glb); bake=/tmp/bvr/bake_helmet_4096_64
             env=.gl/assets/hdri/studio_small_03_1k.hdr; fi
        for b in "$bake" none; do
          echo "-- $name, bake $b"
          cli bench frame $scene --env $env --bake "$b" --size 1920x1080 --frames 120 2>&1 \
            | grep "forward\|total\|host\|x1080"
        done
      done ;;
  esac
done
