#!/usr/bin/env bash
# Packs what benches/gpu-machine.sh needs on a bare GPU machine into dist/:
# the portable release binary (baseline x86-64, no target-cpu=native), its
# commit in dist/COMMIT (the machine has no .git), and with DEBS=1 the Vulkan
# loader's Debian packages (dist/debs, for a machine without libvulkan1).
#
#   benches/gpu-pack.sh            # then carry dist/ (BENCHMARKS.md)
#   DEBS=1 benches/gpu-pack.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
mkdir -p dist
cp "${CARGO_TARGET_DIR:-target}/release/tractor-sweep" dist/tractor-sweep
strip dist/tractor-sweep 2>/dev/null || true
git rev-parse HEAD >dist/COMMIT 2>/dev/null || echo unknown >dist/COMMIT
if [ "${DEBS:-0}" = 1 ]; then
  mkdir -p dist/debs
  (cd dist/debs && apt-get download libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)
fi
ls -la dist
