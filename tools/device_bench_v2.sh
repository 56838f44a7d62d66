#!/usr/bin/env bash
# On the GPU machine, in one call: the raster frame at 1080p MSAA 4 with aliasing on and off,
# and the path tracer before the parity fixes (3c86c8c) and after. Prepare on the development
# machine: bash tools/device_fetch.sh; mkdir -p .gl/old && git archive 3c86c8c himalaya shaders
# pipelines | tar -x -C .gl/old; then run: tools/device_run.sh bash tools/device_bench_v2.sh
cd "$(dirname "$0")/.."
DH=.gl/assets/gltf/DamagedHelmet/DamagedHelmet.glb
cli() { python3 -m himalaya.app.cli "$@"; }
old() { (cd .gl/old && python3 -c "import sys; sys.path.insert(0, '.'); from himalaya.app.cli import main; raise SystemExit(main(sys.argv[1:]))" "$@"); }
echo "== raster 1080p MSAA 4, aliasing on / off / on"
for a in true false true; do
  echo "-- aliasing=$a"; cli bench frame --size 1920x1080 --frames 60 --set settings.aliasing=$a --format json
done
echo "== path tracer before (3c86c8c) / after, 1080p, 32 frames"
for r in 1 2; do
  echo "-- run $r default old"; old bench pt --size 1920x1080 --frames 32 --format json
  echo "-- run $r default new"; cli bench pt --size 1920x1080 --frames 32 --format json
  echo "-- run $r helmet old"; old bench pt ../../$DH --size 1920x1080 --frames 32 --format json
  echo "-- run $r helmet new"; cli bench pt $DH --size 1920x1080 --frames 32 --format json
done
echo "== tests"
python3 -m pytest -q -p no:cacheprovider tests/parity tests/gpu/test_mip_chain.py tests/gpu/test_aliasing.py \
  tests/gpu/test_persistent.py tests/gpu/test_jobs.py tests/gpu/test_frame_bindings.py \
  tests/gpu/test_uniform_params.py tests/gpu/test_shader_interface.py tests/gpu/test_history.py \
  tests/gpu/test_internal.py tests/gpu/test_random_order.py 2>&1 | tail -6
