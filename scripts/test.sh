#!/usr/bin/env bash
# Runs every test, installing Mesa's lavapipe (the CPU Vulkan driver the GPU tests run on
# in CI) first where it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
        SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
        $SUDO apt-get update -qq
        DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers >/dev/null
    else
        echo "no Vulkan driver found: install Mesa's lavapipe (mesa-vulkan-drivers)" >&2
        exit 1
    fi
fi
cargo test --workspace --all-targets
# The API docs build without a warning (a broken intra-doc link fails here).
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
