#!/usr/bin/env bash
# Gathers, on the development machine, what tools/device_run.sh needs on a GPU machine
# without network: .deb files of the Vulkan loader, glslc and the validation layer, and
# Python wheels for the device's Python (3.12). .gl/ is ignored by git.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p .gl/debs .gl/wheels
(cd .gl/debs && apt-get download libvulkan1 vulkan-validationlayers libshaderc1 spirv-cross \
    libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2 \
    && apt-get download -t bookworm-backports glslc)
.venv/bin/pip download -q --only-binary=:all: --python-version 3.12 --implementation cp \
    --platform manylinux2014_x86_64 --platform manylinux_2_17_x86_64 \
    --platform manylinux_2_28_x86_64 -d .gl/wheels \
    vulkan==1.3.275.1 cffi pycparser pydantic ruamel.yaml pygltflib etcpak archspec \
    texture2ddecoder openexr flip-evaluator glfw imgui-bundle watchdog xatlas
# rectpack ships only as a source archive: carry it as a wheel built here
.venv/bin/pip wheel -q --no-deps -w .gl/wheels rectpack
# the test assets (pyoidn's 87 MB wheel is over the carry limit: denoise tests stay here)
mkdir -p .gl/assets && cp -r ../shared/assets/gltf ../shared/assets/hdri .gl/assets/
