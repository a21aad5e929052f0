#!/usr/bin/env bash
# Facade atlas figures: draw calls, pages, occupancy, GLB size, the
# facade step's seconds and the bake's peak memory, for the PLATEAU file
# and the generated textured cities, without the atlas, with it (occlusion
# look: two coordinate sets) and with --look baked (one coordinate set on
# the facades, colour x light in the pages).
#
# Usage: scripts/bench-facade.sh SKYLIT OUT_DIR CITY500.json CITY5000.json
# (the cities from `cargo run --release -p skylit-facade --example
# textured_city -- DIR 500` and `-- DIR 5000 2`).
set -euo pipefail
skylit=$1; out=$2; city500=$3; city5000=$4
mkdir -p "$out"
plateau="$(dirname "$0")/../../shared/data/plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml"
[ -f "$plateau" ] || plateau=/work/shared/data/plateau_yokosuka_textured_dem_citygml20/udx/bldg/52397519_bldg_6697_op.gml

draws() {
  python3 - "$1" <<'PY'
import json, struct, sys
b = open(sys.argv[1], 'rb').read()
n = struct.unpack('<I', b[12:16])[0]
d = json.loads(b[20:20 + n])
prims = [p for m in d['meshes'] for p in m['primitives']]
tex = sum(1 for p in prims if 'baseColorTexture' in d['materials'][p['material']].get('pbrMetallicRoughness', {}))
print(f"{len(prims)} draw calls ({tex} textured), {len(d['materials'])} materials, {len(d.get('images', []))} images")
PY
}

run() {
  local name=$1 input=$2; shift 2
  local glb="$out/$name.glb"
  /usr/bin/time -f "%e s wall, %M KB peak" -o "$out/$name.time" \
    "$skylit" bake "$input" -o "$glb" "$@" > "$out/$name.log" 2>&1
  printf '%-22s %10d bytes  %s  %s\n' "$name" "$(stat -c %s "$glb")" "$(draws "$glb")" "$(cat "$out/$name.time")"
  grep -h "facades" "$out/$name.log" | sed 's/^ */    /' || true
}

echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
for look in off on baked; do
  case $look in
    off) extra=(--no-facade-atlas) ;;
    on) extra=() ;;
    baked) extra=(--look baked) ;;
  esac
  run "plateau_$look" "$plateau" --rays 16 "${extra[@]}"
  run "city500_$look" "$city500" --texel-size 1 --rays 16 "${extra[@]}"
  run "city5000_$look" "$city5000" --texel-size 2 --rays 16 "${extra[@]}"
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
