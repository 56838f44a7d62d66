#!/usr/bin/env bash
# On the GPU machine (issue #12's figures), in one call, any of:
#   bench: the raster frame at 1920x1080 (MSAA 4) of the default scene and DamagedHelmet
#          with the screen-space effects as shipped (GTAO at full resolution), GTAO at
#          half resolution, and without them, per pass from GPU timestamps;
#   flip:  tools/screen_space_vs_reference.py at 640x480 against 4096-sample references;
#   tests: the screen-space tests.
# Prepare on the development machine: bash tools/device_fetch.sh
# then run: tools/device_run.sh bash tools/device_gtao.sh bench flip tests   (carry .gl)
cd "$(dirname "$0")/.."
export PYTHONUNBUFFERED=1 HIMALAYA_ASSETS=.gl/assets
DH=.gl/assets/gltf/DamagedHelmet/DamagedHelmet.glb
cli() { python3 -m himalaya.app.cli "$@"; }
[ $# -eq 0 ] && set -- bench flip tests
for what in "$@"; do
  case $what in
    bench)
      for scene in "" "$DH"; do
        echo "== ${scene:-default}: full / half / off"
        cli bench frame $scene --bake none --size 1920x1080 --frames 120 --format json
        cli bench frame $scene --bake none --size 1920x1080 --frames 120 \
            --set gtao.resolution=half --format json
        cli bench frame $scene --bake none --size 1920x1080 --frames 120 \
            --set gtao.enabled=false --set contact_shadows.enabled=false --format json
      done ;;
    flip)
      python3 tools/screen_space_vs_reference.py --size 640x480 --spp 4096 --ao-spp 1024 \
        --variant gtao.resolution=half --variant contact_shadows.enabled=false \
        --variant gtao.enabled=false 2>&1 | grep -v "^wrote\|^note" ;;
    tests)
      python3 -m pytest -q -p no:cacheprovider tests/screen tests/numerics/test_ambient_occlusion.py \
        2>&1 | tail -5 ;;
  esac
done
