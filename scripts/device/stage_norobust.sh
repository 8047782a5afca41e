#!/usr/bin/env bash
# Stages `.device/lscli_norobust.gz` for run.sh's phase `robust`: HEAD's lscli with
# kernel_override.patch, built against a copy of wgpu-hal whose Vulkan device enables neither
# robustBufferAccess nor robustBufferAccess2. wgpu-hal still sees robustness2 among the
# adapter's capabilities, so naga leaves its buffer checks to the driver as usual, and with the
# driver's off too (and LS_TRUSTED=nobounds for naga's index checks) no access is checked:
# timing only, never a build to ship. Cargo.toml, Cargo.lock and the patch are restored on
# exit; the build goes to its own target folder (/tmp/target-norobust, a cold build).
#
#   bash scripts/device/stage_norobust.sh
set -euo pipefail
top=$(git rev-parse --show-toplevel); cd "$top"
dev=scripts/device
hal=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/wgpu-hal-30.* | tail -1)
copy=/tmp/wgpu-hal-norobust
rm -rf "$copy"; cp -r "$hal" "$copy"
python3 - "$copy/src/vulkan/adapter.rs" <<'EOF'
import sys
p = sys.argv[1]
s = open(p).read()
for name in ("robust_buffer_access", "robust_buffer_access2"):
    old = f".{name}(private_caps.{name})"
    assert s.count(old) == 1, old
    s = s.replace(old, f".{name}(false)")
open(p, "w").write(s)
EOF
cp Cargo.toml /tmp/Cargo.toml.norobust; cp Cargo.lock /tmp/Cargo.lock.norobust
git apply "$dev/kernel_override.patch"
trap 'git apply -R "$dev/kernel_override.patch"; cp /tmp/Cargo.toml.norobust Cargo.toml; cp /tmp/Cargo.lock.norobust Cargo.lock' EXIT
printf '\n[patch.crates-io]\nwgpu-hal = { path = "%s" }\n' "$copy" >> Cargo.toml
CARGO_TARGET_DIR=/tmp/target-norobust cargo build --release -p linesweep-cli
mkdir -p .device
strip -o /tmp/lscli-norobust /tmp/target-norobust/release/lscli
gzip -9 -c /tmp/lscli-norobust > .device/lscli_norobust.gz
ls -l .device/lscli_norobust.gz
