# tests/gpu_env.sh: sourced by tests/run.sh before the GPU tests run on lavapipe.
# Provides install_gpu_deps (idempotent: installs the Vulkan loader and Mesa's lavapipe driver
# once) and exports the environment the GPU tests need: Vulkan only (a missing lavapipe then
# fails loudly instead of wgpu falling back to GL on llvmpipe), a missing adapter is a test
# failure (not a skip), and a private XDG_RUNTIME_DIR silences a harmless Mesa warning.

install_gpu_deps() {
    if [ -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ] && ldconfig -p | grep -q libvulkan.so.1; then
        return 0
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq && apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
}

export WGPU_BACKEND=vulkan
export SPH_REQUIRE_GPU=1
export XDG_RUNTIME_DIR=/tmp/xdg
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
