#!/usr/bin/env bash
# Seeds corpus/<target>/ for cargo fuzz: the example city, small files of
# the shared data, the regression inputs, and a baked GLB.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
data=../../shared/data
mkdir -p corpus/{citygml,cityjson,glb,probe_csv}
for t in citygml cityjson glb probe_csv; do cp regressions/$t/* corpus/$t/ 2>/dev/null || true; done
cp ../examples/district.gml corpus/citygml/
printf '\x00' | cat - ../examples/district.city.json > corpus/cityjson/district.json
if [ -d "$data" ]; then
    find "$data" -size -200k \( -name '*.gml' -o -name '*.xml' \) | head -20 | while read -r f; do
        cp "$f" "corpus/citygml/$(basename "$f")"; done
    find "$data" -size -200k -name '*.json' | head -20 | while read -r f; do
        printf '\x00' | cat - "$f" > "corpus/cityjson/$(basename "$f")"; done
    find "$data" -size -200k -name '*.jsonl' | head -20 | while read -r f; do
        printf '\x01' | cat - "$f" > "corpus/cityjson/$(basename "$f")"; done
fi
printf 'id,x,y,z,nx,ny,nz\nA,391000,5820000,40,0,0,1\n# c\n\nB,1,2,3,1,0,0\n' > corpus/probe_csv/seed.csv
printf 'x,y,z\n1,2,3\n' > corpus/probe_csv/plain.csv
if [ ! -f corpus/glb/district.glb ]; then
    cargo run -q -p skylit-cli --manifest-path ../Cargo.toml -- \
        bake ../examples/district.city.json --texel-size 4 --rays 8 -q -o "$PWD/corpus/glb/district.glb"
    rm -f corpus/glb/*.png
fi
