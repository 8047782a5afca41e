#!/usr/bin/env bash
# Stages `.device/` for one `run` call on the device machine, as scripts/device/README.md's
# "Staging" lists: the loaders in .gl/, HEAD's lscli built with kernel_override.patch applied
# (stripped, gzipped), run.sh and variants.py, and pipeline-stats. The patch is reverted on
# exit, also when a step fails, so the working tree is left as it was. Then it dumps the
# kernel the H100 gets (1080p, private stack) and checks that the named variants still match
# it (default: those of phases floor and dirs), so a stale edit shows up here, not there.
#
#   bash scripts/device/stage.sh [VARIANT ...]
set -euo pipefail
top=$(git rev-parse --show-toplevel); cd "$top"
dev=scripts/device
variants=("$@")
[ ${#variants[@]} -gt 0 ] || variants=(private_stack nopush nodigest nodigest_nofetch cap8 norec only_d0 only_d15)

[ -d .gl ] && ls .gl/*.deb >/dev/null 2>&1 || bash ../shared/tools/device-gl-loaders.sh
mkdir -p .device
grep -qx '/.device/' .git/info/exclude 2>/dev/null || echo /.device/ >> .git/info/exclude

git apply "$dev/kernel_override.patch"
trap 'git apply -R "$dev/kernel_override.patch"' EXIT
cargo build --release -p linesweep-cli
strip -o /tmp/lscli-device target/release/lscli
gzip -9 -c /tmp/lscli-device > .device/lscli.gz
cp "$dev/run.sh" "$dev/variants.py" .device/
(cd "$dev/pipeline-stats" && cargo build --release)
gzip -9 -c "$dev/pipeline-stats/target/release/pipeline-stats" > .device/pipeline-stats.gz

# The patched binary writes the kernel before compiling it; lavapipe needs no more than that.
kernel=$(mktemp --suffix .wgsl); out=$(mktemp -d)
LS_DUMP_WGSL="$kernel" XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}" timeout 600 target/release/lscli ao \
  --scene 1920x1080 --stack-memory private -q --json --out "$out/o.npy" >/dev/null || [ -s "$kernel" ]
mkdir -p "$out/variants"
made=$(python3 "$dev/variants.py" "$kernel" "$out/variants" "${variants[@]}" | wc -l)
[ "$made" -eq ${#variants[@]} ] || { echo "stage.sh: only $made of ${#variants[@]} variants match HEAD's kernel" >&2; exit 1; }
ls -l .device/
