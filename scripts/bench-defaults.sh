#!/usr/bin/env bash
# The default bake's timings, for a quiet machine: the bench city and the
# NRW tile (../shared) and the README's example district with no options,
# the same bakes with the earlier default (per-point directions, BVH) at the
# new default texel size, and the exact backend; then a 1 M-point probe.
# Prints one table (wall and CPU seconds, peak memory, texel size, texels,
# rays, backend). Errors against the dense reference are deterministic and
# come from `cargo bench -p skylit-bake --bench estimators` (docs/bench/).
#
#   scripts/bench-defaults.sh [SKYLIT_BINARY]
#
# Default binary: target/release/skylit (built here with cargo if missing).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bin="${1:-target/release/skylit}"
if [ ! -x "$bin" ]; then
    cargo build --release -p skylit-cli
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
city=../shared/bench/city.gml
nrw=../shared/data/nrw_lod2_tile_citygml10/LoD2_32_334_5730_1_NW.gml

# 1 M probe points over the bench city (fixed seed)
python3 - "$out/points.csv" <<'EOF'
import random, sys
random.seed(1)
with open(sys.argv[1], "w") as f:
    f.write("id,x,y,z,nx,ny,nz\n")
    for i in range(1_000_000):
        x, y = 389940 + random.random() * 1720, 5818940 + random.random() * 1120
        f.write(f"p{i},{x:.3f},{y:.3f},36.0,0,0,1\n")
EOF

printf '| run | wall s | CPU s | peak MB | texel m | texels | rays | visibility |\n'
printf '|---|---|---|---|---|---|---|---|\n'
row() {
    local name="$1"
    shift
    local log="$out/log"
    /usr/bin/time -f '%e %U %S %M' -o "$out/time" "$bin" "$@" >"$log" 2>&1 || {
        echo "| $name | failed: $(tail -1 "$log") |"
        return
    }
    read -r wall user sys rss <"$out/time"
    local texel texels rays vis
    # a probe's summary has no texels: a grep that finds nothing is no failure
    texel="$(grep -o 'texel [0-9.]* m' "$log" | head -1 | awk '{print $2}' || true)"
    texels="$(grep -oE '[0-9]+ texels,' "$log" | head -1 | awk '{print $1}' || true)"
    rays="$(grep -oE '[0-9]+ rays' "$log" | head -1 | awk '{print $1}' || true)"
    vis="$(grep -oE 'visibility +[a-z-]+' "$log" | head -1 | awk '{print $2}' || true)"
    [ -n "$vis" ] || vis="$(grep -oE 'visibility [a-z-]+\)' "$log" | head -1 | tr -d ')' | awk '{print $2}' || true)"
    printf '| %s | %.1f | %.1f | %d | %s | %s | %s | %s |\n' "$name" "$wall" \
        "$(awk "BEGIN{print $user + $sys}")" "$((rss / 1024))" "${texel:--}" "${texels:--}" "${rays:--}" "${vis:--}"
}

load="$(cut -d' ' -f1-3 /proc/loadavg)"
row "bench city, defaults" bake "$city" -o "$out/city.glb" --quiet
row "bench city, defaults, --visibility parallel" bake "$city" -o "$out/city.glb" --quiet --visibility parallel
row "bench city, --per-point (the earlier default's sampling and backend), 0.855 m" \
    bake "$city" -o "$out/city.glb" --quiet --per-point --texel-size 0.855
row "NRW tile, defaults" bake "$nrw" -o "$out/nrw.glb" --quiet
row "example district, defaults (README)" bake examples/district.gml -o "$out/district.glb" --quiet
row "probe, 1 M points, 64 per-point rays" probe "$city" --points "$out/points.csv" --rays 64 -o "$out/probe.csv"
row "probe, 1 M points, 64 rays, global sets" probe "$city" --points "$out/points.csv" --rays 64 --global-directions -o "$out/probe.csv"
printf '\nload average at the start: %s; at the end: %s; %s\n' "$load" "$(cut -d' ' -f1-3 /proc/loadavg)" "$("$bin" --version)"
