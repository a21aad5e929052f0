#!/usr/bin/env python3
"""Write skylit's example city: a made-up district in Berlin.

    python3 scripts/make_example_city.py            # writes examples/district.*
    python3 scripts/make_example_city.py --out DIR  # writes DIR/district.*

Outputs (same content twice, byte-identical on every run):

- district.gml       CityGML 2.0, EPSG:25833 + DHHN2016 heights (EPSG:7837)
- district.city.json CityJSON 2.0, transform scale 0.001

Content, in UTM zone 33N coordinates around x = 391000, y = 5820000:

- a street canyon: two terraced rows of flat-roofed buildings, 15-20 m tall,
  on both sides of a 12 m wide street running east-west;
- a perimeter block with a 30 m x 30 m inner courtyard as one building whose
  roof and ground polygons have a hole;
- a second perimeter block made of four separate wings;
- detached houses with gabled and hipped roofs, slightly rotated;
- a 60 m tower with a low podium modelled as a BuildingPart;
- terrain: a gently sloped TIN that covers the district plus a margin and
  passes under every building;
- X3DMaterial / CityJSON materials on a few roofs (theme "visual").

Every building is a closed LoD2 solid: rings counter-clockwise seen from
outside, every edge shared by exactly two polygons. A building's ground
polygon lies at the lowest terrain height of its footprint corners, so the
terrain never shows a gap below a building (on the uphill side the terrain
covers the wall foot by at most a few centimetres).

All coordinates are integer millimetres inside this script; the CityGML
prints them with three decimals and the CityJSON stores the same integers,
so both files hold exactly the same numbers. Python 3 standard library only;
the layout comes from a fixed seed.
"""

import argparse
import json
import math
import os
import random
import sys

SEED = 20261214
X0 = 391000.0  # district origin, UTM 33N easting (m)
Y0 = 5820000.0  # district origin, UTM 33N northing (m)

SRS_NAME = "urn:ogc:def:crs,crs:EPSG::25833,crs:EPSG::7837"
CITYJSON_CRS = "https://www.opengis.net/def/crs/EPSG/0/25833"
THEME = "visual"

# Terrain: a plane, so the TIN is exact and the lowest terrain point of a
# footprint is one of its corners.
TERRAIN_Z0 = 34.2  # m DHHN2016 at the district origin
TERRAIN_SLOPE_X = 0.004  # rise per metre east
TERRAIN_SLOPE_Y = 0.0025  # rise per metre north
TERRAIN_X = (-20.0, 320.0)  # local extent, metres from X0
TERRAIN_Y = (-10.0, 270.0)  # local extent, metres from Y0
TERRAIN_STEP = 20.0


def mm(v):
    """Round metres to integer millimetres."""
    return int(round(v * 1000.0))


def terrain_z(x_local, y_local):
    """Terrain height (m) at a local position (m from X0, Y0)."""
    return TERRAIN_Z0 + TERRAIN_SLOPE_X * x_local + TERRAIN_SLOPE_Y * y_local


class Surface:
    """One planar polygon of a solid: kind, exterior ring, interior rings.

    Rings are lists of (x, y, z) integer millimetre tuples, not closed, in
    world coordinates, counter-clockwise seen from outside the solid
    (interior rings the other way round).
    """

    def __init__(self, kind, exterior, interiors=()):
        self.kind = kind  # "roof" | "wall" | "ground"
        self.exterior = exterior
        self.interiors = list(interiors)


class Solid:
    """A closed building (or building part) solid with its attributes."""

    def __init__(self, ident, name, roof_type, height, storeys, surfaces, children=()):
        self.ident = ident
        self.name = name
        self.roof_type = roof_type  # SIG3D code: 1000 flat, 1030 gabled, 1040 hipped
        self.height = height  # m, top minus ground
        self.storeys = storeys
        self.surfaces = surfaces
        self.children = list(children)  # BuildingParts
        self.material = None  # material name for its roof polygons, or None


# ---------------------------------------------------------------------------
# Shapes. Local 2D coordinates are metres from (X0, Y0); heights in metres.
# ---------------------------------------------------------------------------


def world(x, y, z):
    """Local metres -> world integer millimetres."""
    return (mm(X0 + x), mm(Y0 + y), mm(z))


def ground_height(footprint):
    """Lowest terrain height under the footprint corners, floored to mm."""
    lowest = min(terrain_z(x, y) for x, y in footprint)
    return math.floor(lowest * 1000.0) / 1000.0


def prism(footprint, holes, height):
    """Flat-roofed solid over a footprint (CCW seen from above) with holes (CW).

    Returns (surfaces, z_base): roof, walls, ground.
    """
    z_base = ground_height(footprint)
    z_top = z_base + height
    roof = Surface(
        "roof",
        [world(x, y, z_top) for x, y in footprint],
        [[world(x, y, z_top) for x, y in hole] for hole in holes],
    )
    ground = Surface(
        "ground",
        [world(x, y, z_base) for x, y in reversed(footprint)],
        [[world(x, y, z_base) for x, y in reversed(hole)] for hole in holes],
    )
    walls = []
    for ring in [footprint] + list(holes):
        # Walking a CCW outer ring (or a CW hole), the outside of the solid is
        # on the right; the quad (a, b, b_top, a_top) then faces outward.
        for i, (ax, ay) in enumerate(ring):
            bx, by = ring[(i + 1) % len(ring)]
            walls.append(
                Surface(
                    "wall",
                    [
                        world(ax, ay, z_base),
                        world(bx, by, z_base),
                        world(bx, by, z_top),
                        world(ax, ay, z_top),
                    ],
                )
            )
    return [roof] + walls + [ground], z_base


def rect(x, y, w, d):
    """Axis-aligned rectangle, CCW seen from above."""
    return [(x, y), (x + w, y), (x + w, y + d), (x, y + d)]


def house(cx, cy, length, width, angle_deg, eaves, ridge, hipped):
    """Detached house, ridge along its length, rotated about its centre.

    Returns (surfaces, z_base).
    """
    a = math.radians(angle_deg)
    ca, sa = math.cos(a), math.sin(a)

    def place(u, v):
        # (u, v) in the house frame, origin at the centre.
        return (cx + u * ca - v * sa, cy + u * sa + v * ca)

    hl, hw = length / 2.0, width / 2.0
    corners = [place(-hl, -hw), place(hl, -hw), place(hl, hw), place(-hl, hw)]
    z_base = ground_height(corners)
    z_eaves = z_base + eaves
    z_ridge = z_base + ridge
    inset = hw if hipped else 0.0  # hip length: equal pitch on all four sides
    r0 = place(-hl + inset, 0.0)
    r1 = place(hl - inset, 0.0)

    def at(p, z):
        return world(p[0], p[1], z)

    c0, c1, c2, c3 = corners
    b = [at(c, z_base) for c in corners]
    e = [at(c, z_eaves) for c in corners]
    R0, R1 = at(r0, z_ridge), at(r1, z_ridge)

    surfaces = []
    if hipped:
        surfaces += [
            Surface("roof", [e[0], e[1], R1, R0]),  # long side, -v
            Surface("roof", [e[1], e[2], R1]),  # hip, +u
            Surface("roof", [e[2], e[3], R0, R1]),  # long side, +v
            Surface("roof", [e[3], e[0], R0]),  # hip, -u
        ]
        for i in range(4):
            j = (i + 1) % 4
            surfaces.append(Surface("wall", [b[i], b[j], e[j], e[i]]))
    else:
        surfaces += [
            Surface("roof", [e[0], e[1], R1, R0]),
            Surface("roof", [e[2], e[3], R0, R1]),
            Surface("wall", [b[0], b[1], e[1], e[0]]),
            Surface("wall", [b[1], b[2], e[2], R1, e[1]]),  # gable, +u
            Surface("wall", [b[2], b[3], e[3], e[2]]),
            Surface("wall", [b[3], b[0], e[0], R0, e[3]]),  # gable, -u
        ]
    surfaces.append(Surface("ground", [b[3], b[2], b[1], b[0]]))
    return surfaces, z_base


# ---------------------------------------------------------------------------
# The district.
# ---------------------------------------------------------------------------


def district():
    """All buildings of the district, in a fixed order."""
    rng = random.Random(SEED)

    def uniform(lo, hi):
        return lo + (hi - lo) * rng.random()

    buildings = []

    # Street canyon: street axis y = 150, width 12 m, rows 14 m deep.
    for side, y_row in (("S", 130.0), ("N", 156.0)):
        for k in range(9):
            height = round(uniform(15.0, 20.0), 1)
            surfaces, _ = prism(rect(20.0 + 18.0 * k, y_row, 18.0, 14.0), [], height)
            ident = "canyon_%s_%02d" % (side, k + 1)
            name = "Canyon row %s, house %d" % (side, k + 1)
            buildings.append(Solid(ident, name, "1000", height, int(height // 3.2), surfaces))

    # Perimeter block with an inner courtyard: one solid, roof with a hole.
    height = 18.0
    outer = rect(200.0, 30.0, 60.0, 60.0)
    court = list(reversed(rect(215.0, 45.0, 30.0, 30.0)))  # CW seen from above
    surfaces, _ = prism(outer, [court], height)
    buildings.append(
        Solid("courtyard_block", "Perimeter block with courtyard", "1000", height, 5, surfaces)
    )

    # Perimeter block of four separate wings around a 26 m x 26 m courtyard.
    wings = [
        ("N", rect(20.0, 68.0, 50.0, 12.0)),
        ("E", rect(58.0, 42.0, 12.0, 26.0)),
        ("S", rect(20.0, 30.0, 50.0, 12.0)),
        ("W", rect(20.0, 42.0, 12.0, 26.0)),
    ]
    for side, footprint in wings:
        height = round(uniform(14.0, 19.0), 1)
        surfaces, _ = prism(footprint, [], height)
        ident = "wing_block_%s" % side
        name = "Wing block, %s wing" % side
        buildings.append(Solid(ident, name, "1000", height, int(height // 3.2), surfaces))

    # Detached houses, two rows north of the canyon.
    n = 0
    for row, y_row in enumerate((200.0, 226.0)):
        for k in range(7):
            n += 1
            length = round(uniform(10.0, 13.0), 2)
            width = round(uniform(7.5, 9.0), 2)
            angle = round(uniform(-12.0, 12.0), 1)
            eaves = round(uniform(5.5, 6.5), 2)
            pitch = uniform(35.0, 45.0)
            ridge = round(eaves + width / 2.0 * math.tan(math.radians(pitch)), 2)
            hipped = (k + row) % 3 == 1
            cx = 26.0 + 25.0 * k + uniform(-1.5, 1.5)
            cy = y_row + uniform(-1.0, 1.0)
            surfaces, _ = house(cx, cy, length, width, angle, eaves, ridge, hipped)
            ident = "house_%02d" % n
            kind = "hipped" if hipped else "gabled"
            name = "Detached house %d (%s roof)" % (n, kind)
            roof_type = "1040" if hipped else "1030"
            buildings.append(Solid(ident, name, roof_type, ridge, 2, surfaces))

    # Tower with a podium as BuildingPart.
    tower_fp = rect(250.0, 180.0, 20.0, 20.0)
    podium_fp = rect(250.0, 168.0, 20.0, 12.0)
    tower_surfaces, _ = prism(tower_fp, [], 60.0)
    podium_surfaces, _ = prism(podium_fp, [], 8.0)
    podium = Solid("tower_podium", "Tower podium", "1000", 8.0, 2, podium_surfaces)
    tower = Solid("tower", "Tower", "1000", 60.0, 18, tower_surfaces, [podium])
    buildings.append(tower)

    # Materials on a few roofs.
    by_id = {b.ident: b for b in buildings}
    for ident in ("house_01", "house_02", "house_03", "house_04", "house_08", "house_09"):
        by_id[ident].material = "roof_tiles_red"
    for ident in ("house_05", "house_06", "house_10"):
        by_id[ident].material = "roof_tiles_anthracite"
    for ident in ("tower", "courtyard_block"):
        by_id[ident].material = "roof_gravel"
    return buildings


MATERIALS = {
    # name: (diffuse RGB, shininess)
    "roof_tiles_red": ((0.62, 0.24, 0.16), 0.1),
    "roof_tiles_anthracite": ((0.22, 0.23, 0.25), 0.2),
    "roof_gravel": ((0.55, 0.54, 0.5), 0.0),
}


def terrain_triangles():
    """TIN triangles (world mm), CCW seen from above, row by row."""
    nx = int(round((TERRAIN_X[1] - TERRAIN_X[0]) / TERRAIN_STEP))
    ny = int(round((TERRAIN_Y[1] - TERRAIN_Y[0]) / TERRAIN_STEP))

    def node(i, j):
        x = TERRAIN_X[0] + i * TERRAIN_STEP
        y = TERRAIN_Y[0] + j * TERRAIN_STEP
        return world(x, y, terrain_z(x, y))

    triangles = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)
            triangles.append([a, b, c])
            triangles.append([a, c, d])
    return triangles


def all_solids(buildings):
    """Buildings followed by their parts, in document order."""
    out = []
    for b in buildings:
        out.append(b)
        out.extend(b.children)
    return out


def extent(buildings, triangles):
    """(min, max) world mm corners over everything."""
    points = [p for t in triangles for p in t]
    for s in all_solids(buildings):
        for surf in s.surfaces:
            points.extend(surf.exterior)
            for ring in surf.interiors:
                points.extend(ring)
    lo = tuple(min(p[k] for p in points) for k in range(3))
    hi = tuple(max(p[k] for p in points) for k in range(3))
    return lo, hi


# ---------------------------------------------------------------------------
# Checks on the geometry we write: closed, consistently oriented solids.
# ---------------------------------------------------------------------------


def newell_normal(ring):
    """Unnormalised polygon normal (twice the area vector)."""
    n = [0, 0, 0]
    for i, a in enumerate(ring):
        b = ring[(i + 1) % len(ring)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    return n


def check_solid(solid):
    """Closed, outward-oriented, planar: stop the script if not.

    Every directed edge must appear exactly once and its reverse exactly once
    (closed and consistently oriented), the signed volume must be positive
    (outward), and every vertex must lie within 2 mm of its polygon's plane.
    """
    edges = {}
    volume6 = 0
    ref = solid.surfaces[0].exterior[0]
    for surf in solid.surfaces:
        n = newell_normal(surf.exterior)
        length = math.sqrt(sum(c * c for c in n))
        for ring in [surf.exterior] + surf.interiors:
            for i, a in enumerate(ring):
                b = ring[(i + 1) % len(ring)]
                edges[(a, b)] = edges.get((a, b), 0) + 1
                off = sum(n[k] * (a[k] - surf.exterior[0][k]) for k in range(3)) / length
                if abs(off) > 2:
                    sys.exit("%s: polygon is not planar (%.1f mm off)" % (solid.ident, off))
            # Signed volume by the divergence theorem, one fan per ring (holes
            # run the other way and subtract).
            o = [ring[0][k] - ref[k] for k in range(3)]
            for i in range(1, len(ring) - 1):
                p = [ring[i][k] - ref[k] for k in range(3)]
                q = [ring[i + 1][k] - ref[k] for k in range(3)]
                volume6 += (
                    o[0] * (p[1] * q[2] - p[2] * q[1])
                    + o[1] * (p[2] * q[0] - p[0] * q[2])
                    + o[2] * (p[0] * q[1] - p[1] * q[0])
                )
    for (a, b), count in edges.items():
        if count != 1 or edges.get((b, a), 0) != 1:
            sys.exit("%s: edge %s -> %s is not shared by exactly two faces" % (solid.ident, a, b))
    if volume6 <= 0:
        sys.exit("%s: solid is inside out (signed volume %d)" % (solid.ident, volume6))


# ---------------------------------------------------------------------------
# CityGML 2.0
# ---------------------------------------------------------------------------


def fmt(v):
    """Integer millimetres -> metres with three decimals, without float noise."""
    sign = "-" if v < 0 else ""
    v = abs(v)
    return "%s%d.%03d" % (sign, v // 1000, v % 1000)


def pos_list(ring):
    closed = list(ring) + [ring[0]]
    return " ".join("%s %s %s" % (fmt(p[0]), fmt(p[1]), fmt(p[2])) for p in closed)


SURFACE_ELEMENT = {"roof": "RoofSurface", "wall": "WallSurface", "ground": "GroundSurface"}


def polygon_ids(solid):
    """gml:id of each polygon, in surface order: <object>_<kind>_<n>."""
    counts = {}
    ids = []
    for surf in solid.surfaces:
        counts[surf.kind] = counts.get(surf.kind, 0) + 1
        ids.append("%s_%s_%d" % (solid.ident, surf.kind, counts[surf.kind]))
    return ids


def gml_building(solid, element, indent):
    pad = " " * indent
    out = []
    w = out.append
    ids = polygon_ids(solid)
    w('%s<bldg:%s gml:id="%s">' % (pad, element, solid.ident))
    w("%s  <gml:name>%s</gml:name>" % (pad, solid.name))
    w('%s  <bldg:roofType codeSpace="http://www.sig3d.org/codelists/standard/building/2.0/'
      '_AbstractBuilding_roofType.xml">%s</bldg:roofType>' % (pad, solid.roof_type))
    w('%s  <bldg:measuredHeight uom="m">%.2f</bldg:measuredHeight>' % (pad, solid.height))
    w("%s  <bldg:storeysAboveGround>%d</bldg:storeysAboveGround>" % (pad, solid.storeys))
    # The solid references the polygons of the thematic surfaces below, as
    # 3DCityDB exports do.
    w("%s  <bldg:lod2Solid>" % pad)
    w('%s    <gml:Solid gml:id="%s_solid">' % (pad, solid.ident))
    w("%s      <gml:exterior>" % pad)
    w("%s        <gml:CompositeSurface>" % pad)
    for pid in ids:
        w('%s          <gml:surfaceMember xlink:href="#%s"/>' % (pad, pid))
    w("%s        </gml:CompositeSurface>" % pad)
    w("%s      </gml:exterior>" % pad)
    w("%s    </gml:Solid>" % pad)
    w("%s  </bldg:lod2Solid>" % pad)
    for surf, pid in zip(solid.surfaces, ids):
        el = SURFACE_ELEMENT[surf.kind]
        w("%s  <bldg:boundedBy>" % pad)
        w('%s    <bldg:%s gml:id="%s_surface">' % (pad, el, pid))
        w("%s      <bldg:lod2MultiSurface>" % pad)
        w("%s        <gml:MultiSurface>" % pad)
        w("%s          <gml:surfaceMember>" % pad)
        w('%s            <gml:Polygon gml:id="%s">' % (pad, pid))
        w("%s              <gml:exterior>" % pad)
        w("%s                <gml:LinearRing>" % pad)
        w('%s                  <gml:posList srsDimension="3">%s</gml:posList>'
          % (pad, pos_list(surf.exterior)))
        w("%s                </gml:LinearRing>" % pad)
        w("%s              </gml:exterior>" % pad)
        for ring in surf.interiors:
            w("%s              <gml:interior>" % pad)
            w("%s                <gml:LinearRing>" % pad)
            w('%s                  <gml:posList srsDimension="3">%s</gml:posList>'
              % (pad, pos_list(ring)))
            w("%s                </gml:LinearRing>" % pad)
            w("%s              </gml:interior>" % pad)
        w("%s            </gml:Polygon>" % pad)
        w("%s          </gml:surfaceMember>" % pad)
        w("%s        </gml:MultiSurface>" % pad)
        w("%s      </bldg:lod2MultiSurface>" % pad)
        w("%s    </bldg:%s>" % (pad, el))
        w("%s  </bldg:boundedBy>" % pad)
    for part in solid.children:
        w("%s  <bldg:consistsOfBuildingPart>" % pad)
        out.extend(gml_building(part, "BuildingPart", indent + 4))
        w("%s  </bldg:consistsOfBuildingPart>" % pad)
    w("%s</bldg:%s>" % (pad, element))
    return out


def write_citygml(path, buildings, triangles):
    lo, hi = extent(buildings, triangles)
    out = []
    w = out.append
    w('<?xml version="1.0" encoding="UTF-8"?>')
    w("<!-- Generated by scripts/make_example_city.py; do not edit by hand. -->")
    w('<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0"'
      ' xmlns:bldg="http://www.opengis.net/citygml/building/2.0"'
      ' xmlns:dem="http://www.opengis.net/citygml/relief/2.0"'
      ' xmlns:app="http://www.opengis.net/citygml/appearance/2.0"'
      ' xmlns:gml="http://www.opengis.net/gml"'
      ' xmlns:xlink="http://www.w3.org/1999/xlink"'
      ' xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
      ' xsi:schemaLocation="'
      "http://www.opengis.net/citygml/building/2.0"
      " http://schemas.opengis.net/citygml/building/2.0/building.xsd"
      " http://www.opengis.net/citygml/relief/2.0"
      " http://schemas.opengis.net/citygml/relief/2.0/relief.xsd"
      " http://www.opengis.net/citygml/appearance/2.0"
      ' http://schemas.opengis.net/citygml/appearance/2.0/appearance.xsd">')
    w("  <gml:name>skylit example district (synthetic, Berlin)</gml:name>")
    w("  <gml:boundedBy>")
    w('    <gml:Envelope srsName="%s" srsDimension="3">' % SRS_NAME)
    w("      <gml:lowerCorner>%s %s %s</gml:lowerCorner>" % tuple(fmt(v) for v in lo))
    w("      <gml:upperCorner>%s %s %s</gml:upperCorner>" % tuple(fmt(v) for v in hi))
    w("    </gml:Envelope>")
    w("  </gml:boundedBy>")
    for b in buildings:
        w("  <core:cityObjectMember>")
        out.extend(gml_building(b, "Building", 4))
        w("  </core:cityObjectMember>")

    w("  <core:cityObjectMember>")
    w('    <dem:ReliefFeature gml:id="terrain">')
    w("      <gml:name>Terrain</gml:name>")
    w("      <dem:lod>2</dem:lod>")
    w("      <dem:reliefComponent>")
    w('        <dem:TINRelief gml:id="terrain_tin">')
    w("          <dem:lod>2</dem:lod>")
    w("          <dem:tin>")
    w('            <gml:TriangulatedSurface gml:id="terrain_tin_surface">')
    w("              <gml:trianglePatches>")
    for t in triangles:
        w("                <gml:Triangle>")
        w("                  <gml:exterior>")
        w("                    <gml:LinearRing>")
        w('                      <gml:posList srsDimension="3">%s</gml:posList>' % pos_list(t))
        w("                    </gml:LinearRing>")
        w("                  </gml:exterior>")
        w("                </gml:Triangle>")
    w("              </gml:trianglePatches>")
    w("            </gml:TriangulatedSurface>")
    w("          </dem:tin>")
    w("        </dem:TINRelief>")
    w("      </dem:reliefComponent>")
    w("    </dem:ReliefFeature>")
    w("  </core:cityObjectMember>")

    # One global appearance: materials targeting roof polygons by gml:id.
    w("  <app:appearanceMember>")
    w("    <app:Appearance>")
    w("      <app:theme>%s</app:theme>" % THEME)
    for name, (rgb, shininess) in MATERIALS.items():
        targets = []
        for s in all_solids(buildings):
            if s.material == name:
                for surf, pid in zip(s.surfaces, polygon_ids(s)):
                    if surf.kind == "roof":
                        targets.append(pid)
        w("      <app:surfaceDataMember>")
        w('        <app:X3DMaterial gml:id="%s">' % name)
        w("          <app:diffuseColor>%.2f %.2f %.2f</app:diffuseColor>" % rgb)
        w("          <app:shininess>%.2f</app:shininess>" % shininess)
        for pid in targets:
            w("          <app:target>#%s</app:target>" % pid)
        w("        </app:X3DMaterial>")
        w("      </app:surfaceDataMember>")
    w("    </app:Appearance>")
    w("  </app:appearanceMember>")
    w("</core:CityModel>")
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write("\n".join(out) + "\n")


# ---------------------------------------------------------------------------
# CityJSON 2.0
# ---------------------------------------------------------------------------


def write_cityjson(path, buildings, triangles):
    lo, hi = extent(buildings, triangles)
    vertices = []
    index = {}

    def vid(p):
        # Shared vertex list without duplicates (cjval warns about them).
        if p not in index:
            index[p] = len(vertices)
            vertices.append([p[0] - lo[0], p[1] - lo[1], p[2] - lo[2]])
        return index[p]

    material_names = list(MATERIALS)
    semantic_types = {"roof": 0, "wall": 1, "ground": 2}

    def city_object(solid, object_type, parent):
        shell = []
        semantics = []
        materials = []
        for surf in solid.surfaces:
            shell.append([[vid(p) for p in ring] for ring in [surf.exterior] + surf.interiors])
            semantics.append(semantic_types[surf.kind])
            if solid.material is not None and surf.kind == "roof":
                materials.append(material_names.index(solid.material))
            else:
                materials.append(None)
        geometry = {
            "type": "Solid",
            "lod": "2",
            "boundaries": [shell],
            "semantics": {
                "surfaces": [
                    {"type": "RoofSurface"},
                    {"type": "WallSurface"},
                    {"type": "GroundSurface"},
                ],
                "values": [semantics],
            },
        }
        if solid.material is not None:
            geometry["material"] = {THEME: {"values": [materials]}}
        obj = {
            "type": object_type,
            "attributes": {
                "name": solid.name,
                "roofType": solid.roof_type,
                "measuredHeight": solid.height,
                "storeysAboveGround": solid.storeys,
            },
            "geometry": [geometry],
        }
        if solid.children:
            obj["children"] = [c.ident for c in solid.children]
        if parent is not None:
            obj["parents"] = [parent]
        return obj

    city_objects = {}
    for b in buildings:
        city_objects[b.ident] = city_object(b, "Building", None)
        for part in b.children:
            city_objects[part.ident] = city_object(part, "BuildingPart", b.ident)
    city_objects["terrain"] = {
        "type": "TINRelief",
        "geometry": [
            {
                "type": "CompositeSurface",
                "lod": "2",
                "boundaries": [[[vid(p) for p in t]] for t in triangles],
            }
        ],
    }

    def metres(v):
        return v / 1000.0

    doc = {
        "type": "CityJSON",
        "version": "2.0",
        "transform": {
            "scale": [0.001, 0.001, 0.001],
            "translate": [metres(v) for v in lo],
        },
        "metadata": {
            "title": "skylit example district (synthetic, Berlin)",
            "referenceSystem": CITYJSON_CRS,
            "geographicalExtent": [metres(v) for v in lo] + [metres(v) for v in hi],
        },
        "CityObjects": city_objects,
        "vertices": vertices,
        "appearance": {
            "materials": [
                {"name": name, "diffuseColor": list(rgb), "shininess": shininess}
                for name, (rgb, shininess) in MATERIALS.items()
            ]
        },
    }
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        json.dump(doc, f, separators=(",", ":"))
        f.write("\n")


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=os.path.join(here, "..", "examples"),
                        help="output folder (default: examples/)")
    args = parser.parse_args()

    buildings = district()
    for s in all_solids(buildings):
        check_solid(s)
    triangles = terrain_triangles()

    os.makedirs(args.out, exist_ok=True)
    write_citygml(os.path.join(args.out, "district.gml"), buildings, triangles)
    write_cityjson(os.path.join(args.out, "district.city.json"), buildings, triangles)
    n_parts = sum(len(b.children) for b in buildings)
    print("wrote %d buildings (+%d parts), %d terrain triangles to %s"
          % (len(buildings), n_parts, len(triangles), os.path.normpath(args.out)))


if __name__ == "__main__":
    main()
