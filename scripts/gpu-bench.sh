#!/usr/bin/env bash
# The GPU measurement, for a machine with an NVIDIA GPU and its Vulkan
# driver (the driver's ICD, nvidia_icd.json, and libvulkan.so.1): prints the
# machine's GPU and the wgpu adapter it got, runs the GPU depth-map
# benchmark on the bench city (default texel size, 256 directions) and
# times `skylit bake` of the bench city with `--visibility gpu`, reading and
# writing included. Without a Vulkan driver for the GPU, wgpu finds only a
# software adapter or none, and the output says which.
#
#   scripts/gpu-bench.sh --prepare   # on a machine with cargo: the release
#                                    # binaries, the bench city and the
#                                    # Vulkan loader into target-gpu-bench/
#   scripts/gpu-bench.sh             # on the GPU machine: uses
#                                    # target-gpu-bench/ if it is there,
#                                    # else builds with cargo
#
# target-gpu-bench/ (ignored by git, stripped binaries well under 64 MiB)
# is all a GPU machine without cargo or ../shared needs besides the working
# tree; the whole run takes a few minutes.
#
# Environment: SKYLIT_BENCH_CITY (default: target-gpu-bench/city.gml, else
# ../shared/bench/city.gml),
# BENCH_ARGS (extra arguments for the benchmark, e.g. "--fraction 0.1").
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bin=target-gpu-bench
# the bench city: as given, else the copy --prepare made (for a machine
# that has the working tree but not ../shared), else ../shared
city="${SKYLIT_BENCH_CITY:-}"
if [ -z "$city" ]; then
    city="$PWD/../shared/bench/city.gml"
    [ -e "$PWD/$bin/city.gml" ] && city="$PWD/$bin/city.gml"
fi
say() { printf '==> %s\n' "$*"; }

# --- building ------------------------------------------------------------------
build() {
    mkdir -p "$bin"
    say "cargo build --release -p skylit-cli --features gpu"
    cargo build --release -p skylit-cli --features gpu
    local target="${CARGO_TARGET_DIR:-target}"
    cp "$target/release/skylit" "$bin/skylit"
    say "cargo bench -p skylit-gpu --bench gpu --no-run"
    local exe
    exe="$(cargo bench -p skylit-gpu --bench gpu --no-run --message-format=json 2>/dev/null |
        grep -o '"executable":"[^"]*"' | tail -1 | cut -d'"' -f4)"
    cp "$exe" "$bin/gpu-bench"
    strip "$bin/skylit" "$bin/gpu-bench" 2>/dev/null || true
    # the bench city (7.5 MiB) travels with the binaries
    cp "$PWD/../shared/bench/city.gml" "$bin/city.gml" 2>/dev/null || true
    for lib in /usr/lib/x86_64-linux-gnu/libvulkan.so.1 /usr/lib/libvulkan.so.1; do
        if [ -e "$lib" ]; then
            cp -L "$lib" "$bin/"
            break
        fi
    done
    ls -la "$bin"
}

if [ "${1:-}" = "--prepare" ]; then
    build
    exit 0
fi
if [ ! -x "$bin/skylit" ] || [ ! -x "$bin/gpu-bench" ]; then
    build
fi
# the Vulkan loader taken along, used only where the machine has none
if ! ldconfig -p 2>/dev/null | grep -q libvulkan.so.1 && [ -e "$bin/libvulkan.so.1" ]; then
    export LD_LIBRARY_PATH="$PWD/$bin${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi

# --- the machine -----------------------------------------------------------------
say "machine"
date -u
nproc
nvidia-smi -L 2>/dev/null || echo "(no nvidia-smi)"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv 2>/dev/null || true
ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>/dev/null || echo "(no Vulkan ICD folders)"

# --- the benchmark -----------------------------------------------------------------
# the whole city on the GPU alone (both rasterisers: fixed-function and the
# compute shader), then a tenth of it with the CPU depth maps beside it for
# the difference (the exact reference takes minutes on CPUs); then the bake
# with SKYLIT_GPU_RASTER=compute too
export SKYLIT_BENCH_CITY="$city"
say "gpu-bench --backends gpu,gpu-compute ${BENCH_ARGS:-}"
# shellcheck disable=SC2086
"$bin/gpu-bench" --backends gpu,gpu-compute ${BENCH_ARGS:-}
say "gpu-bench --backends gpu,gpu-compute,depth-maps --fraction 0.1"
"$bin/gpu-bench" --backends gpu,gpu-compute,depth-maps --fraction 0.1

# --- the whole bake ------------------------------------------------------------------
out="$(mktemp -d)"
say "skylit bake $city --visibility gpu (default texel size, 256 directions)"
start=$(date +%s%N)
"$bin/skylit" bake "$city" --visibility gpu --rays 256 -o "$out/city.glb"
end=$(date +%s%N)
ms=$(((end - start) / 1000000))
printf 'skylit bake --visibility gpu: %d.%03d s wall\n' $((ms / 1000)) $((ms % 1000))
start=$(date +%s%N)
SKYLIT_GPU_RASTER=compute "$bin/skylit" bake "$city" --visibility gpu --rays 256 -o "$out/city-compute.glb"
end=$(date +%s%N)
ms=$(((end - start) / 1000000))
printf 'skylit bake --visibility gpu (SKYLIT_GPU_RASTER=compute): %d.%03d s wall\n' $((ms / 1000)) $((ms % 1000))
ls -la "$out"
rm -rf "$out"
