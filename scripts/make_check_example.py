#!/usr/bin/env python3
"""Write the example for `skylit check`: a small town with misplaced buildings.

    python3 scripts/make_check_example.py            # writes examples/misplaced.city.json
    python3 scripts/make_check_example.py --out DIR  # writes DIR/misplaced.city.json
    python3 scripts/make_check_example.py --tiles 8 --out DIR  # 8 x 8 towns, for timing

One CityJSON 2.0 file (transform scale 0.001, EPSG:25833, around
x = 392000, y = 5821000), byte-identical on every run:

- terrain: one TINRelief on a 10 m grid over 240 m x 160 m, exactly the
  surface z = 40 + 0.15 |x - 120| + 0.05 y (local metres): a valley along
  x = 120 whose sides rise 15 % and which climbs 5 % to the north. Every
  grid line x = 120 is a TIN edge, so the TIN is that surface exactly.
- LoD2 box buildings (GroundSurface, WallSurface, RoofSurface; closed
  solids, rings counter-clockwise seen from outside). Each one's base is
  the lowest terrain height under its footprint plus the offset in the
  table below; for a footprint that is an axis-aligned rectangle the
  lowest point is at the corner (or, across the valley, the edge point)
  nearest the valley and to the south.

The table (BUILDINGS) says what `skylit check` must find: well-placed ones
on the slopes and across the valley (offsets 0 and within the 0.2 m
tolerance), three floating ones (0.5, 1.5 and 4 m), one sunk by 1 m, a
building of two parts of which one floats by 0.8 m, one off the terrain,
a duplicated building, two that overlap, and one 20 km east of the
town (outside the declared extent, and off the terrain too). The tests in
crates/skylit/tests/check.rs read the same numbers.

Python 3 standard library only.
"""

import argparse
import json
import os
import sys

X0 = 392000.0  # UTM 33N easting of the local origin (m)
Y0 = 5821000.0  # UTM 33N northing of the local origin (m)
CRS = "https://www.opengis.net/def/crs/EPSG/0/25833"

TERRAIN_X = (0.0, 240.0)
TERRAIN_Y = (0.0, 160.0)
TERRAIN_STEP = 10.0
VALLEY_X = 120.0
# --tiles: copies of the town this far apart (the terrain's copies meet
# only at their corners' x; the gaps between them are off the terrain)
TILE_STEP = 300.0


def terrain_z(x, y):
    """The terrain surface, local metres."""
    return 40.0 + 0.15 * abs(x - VALLEY_X) + 0.05 * y


def lowest_terrain(x0, y0, x1, y1):
    """Lowest terrain over the rectangle [x0, x1] x [y0, y1] (on the terrain)."""
    x = min(max(VALLEY_X, x0), x1)  # nearest the valley
    return terrain_z(x, y0)  # the surface climbs north


# id, parent, (x0, y0, x1, y1), height, offset of the base above the lowest
# terrain (None: off the terrain, base given by `base`), what check finds
BUILDINGS = [
    # well placed: base at the lowest terrain point, or within the tolerance
    dict(id="slope-west", box=(20, 20, 36, 32), height=9, offset=0.0),
    dict(id="valley", box=(112, 60, 128, 72), height=12, offset=0.0),
    dict(id="slope-north", box=(60, 100, 76, 112), height=8, offset=0.1),
    dict(id="slope-east", box=(160, 20, 176, 34), height=10, offset=-0.1),
    dict(id="terrace-1", box=(60, 20, 70, 32), height=11, offset=0.0),
    dict(id="terrace-2", box=(140, 130, 152, 142), height=7, offset=0.0),
    # floating
    dict(id="float-0.5", box=(40, 60, 56, 72), height=9, offset=0.5),
    dict(id="float-1.5", box=(150, 100, 166, 114), height=10, offset=1.5),
    dict(id="float-4", box=(190, 50, 206, 62), height=8, offset=4.0),
    # sunk
    dict(id="sunk-1", box=(80, 20, 96, 32), height=9, offset=-1.0),
    # a building of two parts: one well placed, one floating
    dict(id="two-parts", parts=["two-parts-main", "two-parts-annex"]),
    dict(id="two-parts-main", parent="two-parts", box=(200, 100, 216, 112), height=10, offset=0.0),
    dict(id="two-parts-annex", parent="two-parts", box=(216, 100, 226, 108), height=5, offset=0.8),
    # off the terrain (east of it)
    dict(id="off-terrain", box=(260, 40, 276, 52), height=9, base=55.0),
    # the same building twice
    dict(id="copy-a", box=(100, 130, 110, 140), height=9, offset=0.0),
    dict(id="copy-b", box=(100, 130, 110, 140), height=9, offset=0.0),
    # two buildings that overlap by 6 m x 8 m
    dict(id="overlap-a", box=(20, 120, 34, 134), height=8, offset=0.0),
    dict(id="overlap-b", box=(28, 126, 42, 140), height=8, offset=0.0),
    # a building 20 km east of the town
    dict(id="far-away", box=(20000, 40, 20012, 50), height=8, base=45.0),
]


class Vertices:
    """CityJSON vertices as integer millimetres, shared by value."""

    def __init__(self):
        self.index = {}
        self.list = []

    def add(self, x, y, z):
        key = (round(x * 1000), round(y * 1000), round(z * 1000))
        if key not in self.index:
            self.index[key] = len(self.list)
            self.list.append(list(key))
        return self.index[key]


def box_solid(v, box, base, top):
    """A closed box: ground (facing down), four walls, roof (facing up)."""
    x0, y0, x1, y1 = box
    b = [v.add(x0, y0, base), v.add(x1, y0, base), v.add(x1, y1, base), v.add(x0, y1, base)]
    t = [v.add(x0, y0, top), v.add(x1, y0, top), v.add(x1, y1, top), v.add(x0, y1, top)]
    ground = [[b[0], b[3], b[2], b[1]]]
    walls = [[[b[i], b[(i + 1) % 4], t[(i + 1) % 4], t[i]]] for i in range(4)]
    roof = [[t[0], t[1], t[2], t[3]]]
    return {
        "type": "Solid",
        "lod": "2",
        "boundaries": [[ground] + walls + [roof]],
        "semantics": {
            "surfaces": [
                {"type": "GroundSurface"},
                {"type": "WallSurface"},
                {"type": "RoofSurface"},
            ],
            "values": [[0, 1, 1, 1, 1, 2]],
        },
    }


def terrain(v, dx=0.0, dy=0.0):
    """The TIN: each grid cell as two triangles, counter-clockwise from above
    (shifted by dx, dy: the same heights, for the copies of --tiles)."""
    tris = []
    nx = int((TERRAIN_X[1] - TERRAIN_X[0]) / TERRAIN_STEP)
    ny = int((TERRAIN_Y[1] - TERRAIN_Y[0]) / TERRAIN_STEP)
    for j in range(ny):
        for i in range(nx):
            x0 = TERRAIN_X[0] + i * TERRAIN_STEP
            y0 = TERRAIN_Y[0] + j * TERRAIN_STEP
            x1, y1 = x0 + TERRAIN_STEP, y0 + TERRAIN_STEP
            corners = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
            c = [v.add(x + dx, y + dy, terrain_z(x, y)) for x, y in corners]
            tris.append([[c[0], c[1], c[2]]])
            tris.append([[c[0], c[2], c[3]]])
    return {"type": "CompositeSurface", "lod": "1", "boundaries": tris}


def shifted(box, dx, dy):
    x0, y0, x1, y1 = box
    return (x0 + dx, y0 + dy, x1 + dx, y1 + dy)


def model(tiles=1):
    """The town; with `tiles` > 1, tiles x tiles copies of it side by side
    (TILE_STEP apart, ids suffixed with the copy), the terrain one TIN."""
    v = Vertices()
    objects = {}
    copies = [(i, j) for j in range(tiles) for i in range(tiles)]
    tin = {"type": "CompositeSurface", "lod": "1", "boundaries": []}
    for i, j in copies:
        tin["boundaries"] += terrain(v, i * TILE_STEP, j * TILE_STEP)["boundaries"]
    objects["terrain"] = {"type": "TINRelief", "geometry": [tin]}
    for i, j in copies:
        dx, dy = i * TILE_STEP, j * TILE_STEP
        name = (lambda id: id) if tiles == 1 else (lambda id: f"{id}@{i},{j}")
        for b in BUILDINGS:
            if "parts" in b:
                objects[name(b["id"])] = {"type": "Building", "children": [name(p) for p in b["parts"]]}
                continue
            if "base" in b:
                base = b["base"]
            else:
                base = lowest_terrain(*b["box"]) + b["offset"]
            o = {
                "type": "BuildingPart" if "parent" in b else "Building",
                "geometry": [box_solid(v, shifted(b["box"], dx, dy), base, base + b["height"])],
            }
            if "parent" in b:
                o["parents"] = [name(b["parent"])]
            objects[name(b["id"])] = o
    # the declared extent: the town (not the building 20 km away)
    zs = [p[2] / 1000 for p in v.list]
    reach = (tiles - 1) * TILE_STEP
    extent = [
        X0 + TERRAIN_X[0], Y0 + TERRAIN_Y[0], min(zs),
        X0 + 280.0 + reach, Y0 + TERRAIN_Y[1] + reach, max(zs),
    ]
    return {
        "type": "CityJSON",
        "version": "2.0",
        "transform": {"scale": [0.001, 0.001, 0.001], "translate": [X0, Y0, 0.0]},
        "metadata": {
            "title": "skylit check example: a town with misplaced buildings (made up)",
            "referenceSystem": CRS,
            "geographicalExtent": [round(e, 3) for e in extent],
        },
        "CityObjects": objects,
        "vertices": v.list,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--out", default=os.path.join(here, "..", "examples"))
    parser.add_argument("--tiles", type=int, default=1, help="N x N copies of the town (timing)")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "misplaced.city.json")
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        json.dump(model(args.tiles), f, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {os.path.relpath(path)}", file=sys.stderr)


if __name__ == "__main__":
    main()
