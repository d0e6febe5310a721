#!/usr/bin/env bash
# The test command of the README. Installs what the tests need (idempotently), then runs
# fmt, clippy, the doc build and the whole test suite in release mode.
# Runs as root on a fresh Debian machine (CI) or as a developer.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '\n== %s\n' "$*"; }

install_rust_components() {
    if ! cargo fmt --version >/dev/null 2>&1; then rustup component add rustfmt; fi
    if ! cargo clippy --version >/dev/null 2>&1; then rustup component add clippy; fi
}

log "installing test dependencies"
install_rust_components
# the GPU tests run on lavapipe: Vulkan driver, WGPU_BACKEND=vulkan, SPH_REQUIRE_GPU=1
source tests/gpu_env.sh
install_gpu_deps

log "cargo fmt --check"
cargo fmt --all -- --check

log "cargo clippy --all-targets -- -D warnings"
cargo clippy --release --all-targets -- -D warnings

log "cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet

log "cargo test --release"
cargo test --release
