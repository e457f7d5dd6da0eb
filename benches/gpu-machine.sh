#!/usr/bin/env bash
# The GPU-machine benchmark (BENCHMARKS.md, "On a hardware GPU"), for a bare
# machine: no Rust toolchain, no network, no .git. It runs a binary built
# elsewhere (benches/gpu-pack.sh makes dist/ with it), finds the hardware
# adapter or says what is missing within a minute, wraps every step in
# `timeout`, and appends each table row to $OUT/gpu-machine.md as it is
# measured; at most 7 files go to $OUT. About 4 minutes on one H100, 16 cores.
#
#   BIN=dist/tractor-sweep OUT=/tmp/out benches/gpu-machine.sh
#
# Environment:
#   BIN      the tractor-sweep binary (required); its commit is read from
#            COMMIT beside it (gpu-pack.sh writes it), else "unknown"
#   OUT      results folder (default ./bench-out)
#   ADAPTER  adapter name to require (default NVIDIA; "llvmpipe" for lavapipe)
#   DEBS     folder of Debian packages (libvulkan1 …) unpacked with dpkg -x
#            when the machine has no Vulkan loader
#   CONFIG   a config for every step (a reduced grid: the end-to-end test)
#   CANDIDATES  candidates of the CPU's 1 ms sample and of each family (default 200)
set -uo pipefail
cd "$(dirname "$0")/.."
: "${BIN:?BIN=path/to/tractor-sweep is required (benches/gpu-pack.sh builds dist/)}"
out="${OUT:-bench-out}"
adapter="${ADAPTER:-NVIDIA}"
candidates="${CANDIDATES:-200}"
mkdir -p "$out"
md="$out/gpu-machine.md"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
cfg=()
[ -n "${CONFIG:-}" ] && cfg=(--config "$CONFIG")
commit=unknown
[ -f "$(dirname "$BIN")/COMMIT" ] && commit=$(head -c 40 "$(dirname "$BIN")/COMMIT")

row() { echo "$*" >>"$md"; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

# step NAME LIMIT_S ARGS...: the command under `timeout`, its output in
# $out/NAME.log, its exit code and wall time in $rc and $wall
step() {
  local name=$1 limit=$2
  shift 2
  local s
  s=$(now)
  timeout "$limit" "$BIN" "$@" >"$out/$name.log" 2>&1
  rc=$?
  wall=$(elapsed "$s" "$(now)")
  [ "$rc" = 124 ] && echo "timed out after $limit s" >>"$out/$name.log"
}

# The Vulkan loader: the machine's, else the carried packages'.
if ! ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1'; then
  if [ -n "${DEBS:-}" ] && [ -d "$DEBS" ]; then
    root="$out/.debs"
    mkdir -p "$root"
    for d in "$DEBS"/*.deb; do dpkg -x "$d" "$root"; done
    export LD_LIBRARY_PATH="$root/usr/lib/x86_64-linux-gnu${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  fi
fi
for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json /usr/share/vulkan/icd.d/nvidia_icd.json \
  /etc/vulkan/icd.d/nvidia_icd.json; do
  if [ -z "${VK_DRIVER_FILES:-}" ] && [ -f "$icd" ] && [ "$adapter" = NVIDIA ]; then
    export VK_DRIVER_FILES="$icd"
  fi
done

{
  echo "# GPU-machine benchmark"
  echo
  echo "- date: $(date -u +%Y-%m-%dT%H:%MZ); commit: $commit; binary: $("$BIN" --version 2>&1)"
  echo "- GPU: $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null | head -1 || true)"
  echo "- CPU: $(nproc) cores; WGPU_BACKEND=$WGPU_BACKEND; VK_DRIVER_FILES=${VK_DRIVER_FILES:-unset}"
} >"$md"

# Preflight (≤ 60 s): the adapter must be there, or nothing else runs.
step preflight 60 check --lanes 5 --adapter "$adapter" "${cfg[@]}"
found=$(grep -m1 -E '^(adapter|gpu): ' "$out/preflight.log" | sed -E 's/^[a-z]+: //')
if [ "$rc" != 0 ]; then
  row "- adapter: **not found** (\`$adapter\`, exit $rc): $(grep -m1 -iE 'error|adapter' "$out/preflight.log" | cut -c1-300)"
  row "- Vulkan loader: $(ldconfig -p 2>/dev/null | grep -m1 'libvulkan.so.1' | sed 's/.*=> //' || echo missing) (carry it as packages in DEBS=, BENCHMARKS.md)"
  cat "$md"
  exit 2
fi
row "- adapter: ${found:-$adapter} (preflight ${wall} s)"
row ""
row "| step | command | exit | wall s | lanes | lane-steps | lane-steps/s | result |"
row "|---|---|---|---|---|---|---|---|"

# rate LOG: "lanes lane-steps rate" of a bench line "L lanes, S lane-steps in T s = R lane-steps/s"
rate() {
  grep -m1 -E 'lane-steps in' "$1" |
    sed -E 's/.*: ([0-9]+) lanes, ([0-9.e+]+) lane-steps in [0-9.]+ s = ([0-9.e+]+) lane-steps\/s.*/\1 | \2 | \3/'
}
bench_row() { # NAME COMMAND-TEXT
  local r
  r=$(rate "$out/$1.log")
  [ -n "$r" ] || r="– | – | –"
  row "| $1 | \`$2\` | $rc | $wall | $r | $(grep -m1 -E 'speed ratio|backend:' "$out/$1.log" | cut -c1-80) |"
}

step check 150 check --all --adapter "$adapter" "${cfg[@]}"
row "| check | \`check --all\` | $rc | $wall | – | – | – | $(grep -m1 -E '^check (passed|failed)|FAIL' "$out/check.log" | cut -c1-120) |"

step bench_default 90 bench --full --backend gpu --adapter "$adapter" "${cfg[@]}"
bench_row bench_default "bench --full --backend gpu"

step bench_1ms 120 bench --full --backend gpu --dt 0.001 --adapter "$adapter" "${cfg[@]}"
bench_row bench_1ms "bench --full --backend gpu --dt 0.001"

step cpu_1ms 60 bench --backend cpu --candidates "$candidates" --dt 0.001 "${cfg[@]}"
bench_row cpu_1ms "bench --backend cpu --candidates $candidates --dt 0.001"

step families 90 bench --by-family --backend gpu --candidates "$candidates" --adapter "$adapter" "${cfg[@]}"
row "| families | \`bench --by-family --backend gpu\` | $rc | $wall | – | – | – | table below |"
row ""
grep -E '^\|' "$out/families.log" >>"$md"
cat "$md"
