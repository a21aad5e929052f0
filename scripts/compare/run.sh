#!/usr/bin/env bash
# skylit against Blender's Cycles AO bake and Intel Embree, for a quiet
# machine (these are timings: never part of the tests). Installs Blender 5
# as a Python module (PyPI `bpy`, ~370 MB) and Embree 4 (PyPI `embreex`)
# into target/bench-pyenv once, builds skylit (release) if missing, then:
#   1. the bench city at --texel-size 2, 64 samples a texel, 2 threads:
#      Blender's AO bake vs skylit bake (default backend, parallel);
#   2. 1 M probe points x 64 directions, one thread: Embree's rtcOccluded1
#      vs skylit probe --visibility bvh, rays/s of the tracing alone.
#
#   scripts/compare/run.sh [SKYLIT_BINARY] [MODEL]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."

bin="${1:-target/release/skylit}"
model="${2:-../shared/bench/city.gml}"
[ -x "$bin" ] || cargo build --release -p skylit-cli
env=target/bench-pyenv
stamp="$env/.skylit-requirements-stamp"
if [ ! -f "$stamp" ] || ! cmp -s scripts/compare/requirements.txt "$stamp"; then
    rm -rf "$env"
    python3 -m venv "$env"
    "$env/bin/pip" install --quiet --disable-pip-version-check -r scripts/compare/requirements.txt
    cp scripts/compare/requirements.txt "$stamp"
fi
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores; $(date -u +%FT%TZ)"
"$env/bin/python" scripts/compare/blender_ao.py "$bin" "$model" --texel-size 2 --samples 64 --threads 2 2>/dev/null |
    grep '^|'
"$env/bin/python" scripts/compare/embree_probe.py "$bin" "$model" --points 1000000 --rays 64 --threads 1
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
