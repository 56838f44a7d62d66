#!/usr/bin/env bash
# On the GPU machine, in one call: host time per replayed frame before render graph v2
# (3622765) and after, the raster frame at 1080p MSAA 4 with aliasing on and off, the path
# tracer before the parity fixes (3c86c8c) and after, and the GPU tests of graph v2.
# Prepare on the development machine: bash tools/device_fetch.sh;
#   mkdir -p .gl/old .gl/base
#   git archive 3c86c8c himalaya shaders pipelines | tar -x -C .gl/old
#   git archive 3622765 himalaya shaders pipelines | tar -x -C .gl/base
# then run: tools/device_run.sh bash tools/device_bench_v3.sh   (carry .gl)
cd "$(dirname "$0")/.."
DH=.gl/assets/gltf/DamagedHelmet/DamagedHelmet.glb
cli() { python3 -m himalaya.app.cli "$@"; }
at() {  # at DIR ARGS...: the CLI of the tree archived in DIR
  local dir=$1; shift
  (cd "$dir" && python3 -c "import sys; sys.path.insert(0, '.'); from himalaya.app.cli import main; raise SystemExit(main(sys.argv[1:]))" "$@")
}
echo "== host ms per frame, default scene 1080p, before graph v2 (3622765) / after"
for r in 1 2 3; do
  echo "-- run $r base"; at .gl/base bench frame --size 1920x1080 --frames 300 --format json
  echo "-- run $r new"; cli bench frame --size 1920x1080 --frames 300 --format json
done
echo "-- helmet, base / new"
at .gl/base bench frame ../../$DH --size 1920x1080 --frames 300 --format json
cli bench frame $DH --size 1920x1080 --frames 300 --format json
echo "== raster 1080p MSAA 4, aliasing on / off"
for a in true false; do
  echo "-- aliasing=$a"; cli bench frame --size 1920x1080 --frames 60 --set settings.aliasing=$a --format json
done
echo "== path tracer before (3c86c8c) / after, 1080p, 32 frames"
echo "-- default old"; at .gl/old bench pt --size 1920x1080 --frames 32 --format json
echo "-- default new"; cli bench pt --size 1920x1080 --frames 32 --format json
echo "-- helmet old"; at .gl/old bench pt ../../$DH --size 1920x1080 --frames 32 --format json
echo "-- helmet new"; cli bench pt $DH --size 1920x1080 --frames 32 --format json
echo "== tests"
python3 -m pytest -q -p no:cacheprovider tests/gpu tests/raster tests/compiler/test_host_uniform.py \
  tests/ibl/test_ibl_bake_graph.py 2>&1 | tail -8
