#!/usr/bin/env bash
# Installs the system packages Himalaya needs on a bare Debian 12/13 machine:
# the Vulkan loader, Mesa lavapipe with ray tracing (Mesa >= 25), the Khronos
# validation layer, glslc, spirv-cross (shader interface checks), Xvfb. Installs nothing
# when everything is already there.
set -euo pipefail

have_tools() {
    command -v glslc >/dev/null 2>&1 || return 1
    command -v Xvfb >/dev/null 2>&1 || return 1
    command -v dot >/dev/null 2>&1 || return 1
    command -v spirv-cross >/dev/null 2>&1 || return 1
    python3 -m venv --help >/dev/null 2>&1 || return 1
    # grep without -q reads to the end: with pipefail, -q's early exit can kill ldconfig
    # with SIGPIPE and fail the check although the library is there
    ldconfig -p 2>/dev/null | grep 'libvulkan.so.1' >/dev/null || return 1
    ls /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json >/dev/null 2>&1 || return 1
    # A Vulkan driver with ray tracing: a vendor GPU driver, or lavapipe from Mesa >= 25.
    if ls /usr/share/vulkan/icd.d/nvidia_icd*.json /etc/vulkan/icd.d/nvidia_icd*.json \
        /usr/share/vulkan/icd.d/amd_icd*.json >/dev/null 2>&1; then
        return 0
    fi
    local v
    v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || echo 0)
    dpkg --compare-versions "$v" ge 25 || return 1
    return 0
}

if have_tools; then
    exit 0
fi

if [ "$(id -u)" != 0 ]; then
    echo "himalaya setup: system packages are missing (Vulkan loader, Mesa >= 25 lavapipe," >&2
    echo "validation layer, glslc, spirv-cross, Xvfb) and this is not root; install them or" >&2
    echo "rerun as root." >&2
    exit 1
fi

. /etc/os-release
export DEBIAN_FRONTEND=noninteractive
pkgs="libvulkan1 vulkan-tools vulkan-validationlayers spirv-cross xvfb xauth graphviz python3-venv
      libglfw3 libx11-6 libxrandr2 libxinerama1 libxcursor1 libxi6"
if [ "${VERSION_CODENAME:-}" = bookworm ]; then
    if ! grep -rqs bookworm-backports /etc/apt/sources.list /etc/apt/sources.list.d/; then
        echo "deb http://deb.debian.org/debian bookworm-backports main" \
            > /etc/apt/sources.list.d/himalaya-backports.list
    fi
    apt-get update -qq
    # glslc is in bookworm-backports only (shaderc); Mesa 25 brings lavapipe with ray tracing.
    apt-get install -y -qq --no-install-recommends -t bookworm-backports \
        mesa-vulkan-drivers glslc >/dev/null
    apt-get install -y -qq --no-install-recommends $pkgs >/dev/null
else
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers glslc $pkgs >/dev/null
fi
ldconfig 2>/dev/null || true
have_tools || { echo "himalaya setup: system packages installed but checks still fail" >&2; exit 1; }
