#!/usr/bin/env python3
"""Writes small fuzz seeds (at most 4096 bytes each) into fuzz/seeds/<target>/.

    python3 fuzz/seeds.py [SHARED_DATA_DIR]

Two kinds of seed, so that every execution stays cheap (a few kB read per
run, thousands of runs a second):
- hand-written documents, one per feature the readers handle (CityGML 1.0,
  2.0 and 3.0 namespaces, solids and xlinks, holes, orientation, TINs,
  implicit geometry, materials and textures, CRS names; CityJSON 1.0 to 2.0
  with transform, semantics, appearance, templates; CityJSONSeq);
- the first city object of each file in the shared data, cut out with its
  header and the closing tags (CityGML), or with only the vertices it uses
  (CityJSON), where that fits in 4096 bytes.

Python 3, standard library only, deterministic. cityjson seeds start with
the byte the target reads to choose the format (even: CityJSON, odd:
CityJSONSeq).
"""

import json
import os
import re
import sys

MAX = 4096
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "seeds")

NS2 = (
    'xmlns:core="http://www.opengis.net/citygml/2.0" '
    'xmlns:bldg="http://www.opengis.net/citygml/building/2.0" '
    'xmlns:dem="http://www.opengis.net/citygml/relief/2.0" '
    'xmlns:app="http://www.opengis.net/citygml/appearance/2.0" '
    'xmlns:gen="http://www.opengis.net/citygml/generics/2.0" '
    'xmlns:veg="http://www.opengis.net/citygml/vegetation/2.0" '
    'xmlns:tran="http://www.opengis.net/citygml/transportation/2.0" '
    'xmlns:gml="http://www.opengis.net/gml" xmlns:xlink="http://www.w3.org/1999/xlink"'
)
NS1 = NS2.replace("citygml/2.0", "citygml/1.0").replace("/2.0\"", "/1.0\"")
NS3 = (
    'xmlns="http://www.opengis.net/citygml/3.0" '
    'xmlns:bldg="http://www.opengis.net/citygml/building/3.0" '
    'xmlns:con="http://www.opengis.net/citygml/construction/3.0" '
    'xmlns:app="http://www.opengis.net/citygml/appearance/3.0" '
    'xmlns:gml="http://www.opengis.net/gml/3.2" xmlns:xlink="http://www.w3.org/1999/xlink"'
)

SQUARE = "0 0 10 10 0 10 10 10 10 0 10 10 0 0 10"


def ring(gid, pts=SQUARE, tag="posList"):
    return (f'<gml:LinearRing gml:id="{gid}-r"><gml:{tag} srsDimension="3">{pts}'
            f"</gml:{tag}></gml:LinearRing>")


def polygon(gid, pts=SQUARE, holes=()):
    inner = "".join(f"<gml:interior>{ring(gid + '-h' + str(k), h)}</gml:interior>"
                    for k, h in enumerate(holes))
    return (f'<gml:Polygon gml:id="{gid}"><gml:exterior>{ring(gid, pts)}</gml:exterior>'
            f"{inner}</gml:Polygon>")


def surface(kind, gid, poly, lod=2, pre="bldg"):
    return (f"<{pre}:boundedBy><{pre}:{kind} gml:id=\"{gid}-s\"><{pre}:lod{lod}MultiSurface>"
            f"<gml:MultiSurface><gml:surfaceMember>{poly}</gml:surfaceMember></gml:MultiSurface>"
            f"</{pre}:lod{lod}MultiSurface></{pre}:{kind}></{pre}:boundedBy>")


def gml_doc(ns, body, srs="EPSG:25833", env=True):
    head = f'<?xml version="1.0" encoding="UTF-8"?>\n<core:CityModel {ns}>\n'
    if env:
        head += (f'<gml:boundedBy><gml:Envelope srsName="{srs}" srsDimension="3">'
                 "<gml:lowerCorner>0 0 0</gml:lowerCorner><gml:upperCorner>10 10 10</gml:upperCorner>"
                 "</gml:Envelope></gml:boundedBy>\n")
    return head + body + "</core:CityModel>\n"


def member(obj):
    return f"<core:cityObjectMember>{obj}</core:cityObjectMember>\n"


def box_building(gid, lod=2, with_solid=True):
    roof = polygon(gid + "-roof", "0 0 10 10 0 10 10 10 10 0 10 10 0 0 10")
    wall = polygon(gid + "-wall", "0 0 0 10 0 0 10 0 10 0 0 10 0 0 0")
    ground = polygon(gid + "-ground", "0 0 0 0 10 0 10 10 0 10 0 0 0 0 0")
    solid = ""
    if with_solid:
        refs = "".join(f'<gml:surfaceMember xlink:href="#{gid}-{p}"/>' for p in ("roof", "wall", "ground"))
        solid = (f"<bldg:lod{lod}Solid><gml:Solid><gml:exterior><gml:CompositeSurface>{refs}"
                 f"</gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod{lod}Solid>")
    return (f'<bldg:Building gml:id="{gid}"><bldg:measuredHeight uom="m">10</bldg:measuredHeight>'
            f"{solid}{surface('RoofSurface', gid + 'r', roof)}{surface('WallSurface', gid + 'w', wall)}"
            f"{surface('GroundSurface', gid + 'g', ground)}</bldg:Building>")


def citygml_seeds():
    s = {}
    s["box-2.0.gml"] = gml_doc(NS2, member(box_building("B1")))
    s["box-1.0.gml"] = gml_doc(NS1, member(box_building("B1")), srs="urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::7837")
    s["hole-pos.gml"] = gml_doc(NS2, member(
        '<bldg:Building gml:id="H">' + surface("RoofSurface", "h", polygon(
            "p", "0 0 5 20 0 5 20 20 5 0 20 5 0 0 5", holes=["5 5 5 5 10 5 10 10 5 10 5 5 5 5 5"])) +
        surface("WallSurface", "w", '<gml:OrientableSurface orientation="-"><gml:baseSurface>'
                + polygon("q") + "</gml:baseSurface></gml:OrientableSurface>") + "</bldg:Building>"),
        srs="urn:ogc:def:crs:EPSG::6697")
    s["pos-coordinates.gml"] = gml_doc(NS2, member(
        '<bldg:Building gml:id="P"><bldg:lod1MultiSurface><gml:MultiSurface><gml:surfaceMember>'
        '<gml:Polygon><gml:exterior><gml:LinearRing><gml:pos>0 0 1</gml:pos><gml:pos>1 0 1</gml:pos>'
        "<gml:pos>1 1 1</gml:pos><gml:pos>0 0 1</gml:pos></gml:LinearRing></gml:exterior></gml:Polygon>"
        "</gml:surfaceMember><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing>"
        "<gml:coordinates>0,0,2 1,0,2 1,1,2 0,0,2</gml:coordinates></gml:LinearRing></gml:exterior>"
        "</gml:Polygon></gml:surfaceMember></gml:MultiSurface></bldg:lod1MultiSurface></bldg:Building>"),
        srs="EPSG:4326", env=False)
    s["tin.gml"] = gml_doc(NS2, member(
        '<dem:ReliefFeature gml:id="R"><dem:lod>2</dem:lod><dem:reliefComponent><dem:TINRelief gml:id="T">'
        "<dem:lod>2</dem:lod><dem:tin><gml:TriangulatedSurface><gml:trianglePatches>"
        "<gml:Triangle><gml:exterior><gml:LinearRing><gml:posList>0 0 0 10 0 1 0 10 2 0 0 0</gml:posList>"
        "</gml:LinearRing></gml:exterior></gml:Triangle><gml:Triangle><gml:exterior><gml:LinearRing>"
        "<gml:posList>10 0 1 10 10 3 0 10 2 10 0 1</gml:posList></gml:LinearRing></gml:exterior></gml:Triangle>"
        "</gml:trianglePatches></gml:TriangulatedSurface></dem:tin></dem:TINRelief></dem:reliefComponent>"
        "</dem:ReliefFeature>"))
    s["appearance.gml"] = gml_doc(NS2, member(box_building("A")) + (
        "<app:appearanceMember><app:Appearance><app:theme>visual</app:theme>"
        "<app:surfaceDataMember><app:X3DMaterial><app:diffuseColor>0.8 0.2 0.1</app:diffuseColor>"
        "<app:transparency>0.5</app:transparency><app:target>#A-wall</app:target></app:X3DMaterial>"
        "</app:surfaceDataMember><app:surfaceDataMember><app:ParameterizedTexture>"
        "<app:imageURI>tex/roof.png</app:imageURI><app:mimeType>image/png</app:mimeType>"
        '<app:target uri="#A-roof"><app:TexCoordList><app:textureCoordinates ring="#A-roof-r">'
        "0 0 1 0 1 1 0 1 0 0</app:textureCoordinates></app:TexCoordList></app:target>"
        "</app:ParameterizedTexture></app:surfaceDataMember><app:surfaceDataMember>"
        "<app:GeoreferencedTexture><app:imageURI>ortho.jpg</app:imageURI><app:target>#A-ground</app:target>"
        "</app:GeoreferencedTexture></app:surfaceDataMember></app:Appearance></app:appearanceMember>\n"))
    s["implicit.gml"] = gml_doc(NS2, member(
        '<veg:SolitaryVegetationObject gml:id="V"><veg:lod2ImplicitRepresentation><core:ImplicitGeometry>'
        "<core:transformationMatrix>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</core:transformationMatrix>"
        "<core:relativeGMLGeometry><gml:MultiSurface gml:id=\"tmpl\"><gml:surfaceMember>"
        + polygon("t") + "</gml:surfaceMember></gml:MultiSurface></core:relativeGMLGeometry>"
        "<core:referencePoint><gml:Point><gml:pos>100 200 3</gml:pos></gml:Point></core:referencePoint>"
        "</core:ImplicitGeometry></veg:lod2ImplicitRepresentation></veg:SolitaryVegetationObject>")
        + member('<veg:SolitaryVegetationObject gml:id="V2"><veg:lod2ImplicitRepresentation>'
                 "<core:ImplicitGeometry><core:transformationMatrix>2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1"
                 '</core:transformationMatrix><core:relativeGMLGeometry xlink:href="#tmpl"/>'
                 "<core:referencePoint><gml:Point><gml:pos>5 5 0</gml:pos></gml:Point></core:referencePoint>"
                 "</core:ImplicitGeometry></veg:lod2ImplicitRepresentation></veg:SolitaryVegetationObject>"))
    s["xlinks.gml"] = gml_doc(NS2, member(
        '<bldg:Building gml:id="X"><bldg:lod2MultiSurface><gml:MultiSurface gml:id="a">'
        '<gml:surfaceMember xlink:href="#c"/><gml:surfaceMember xlink:href="#later"/></gml:MultiSurface>'
        "</bldg:lod2MultiSurface><bldg:lod2Solid><gml:Solid><gml:exterior><gml:CompositeSurface gml:id=\"c\">"
        '<gml:surfaceMember xlink:href="#a"/><gml:surfaceMember>' + polygon("own") +
        "</gml:surfaceMember></gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod2Solid>"
        "<bldg:consistsOfBuildingPart><bldg:BuildingPart gml:id=\"XP\">"
        + surface("RoofSurface", "xp", polygon("later")) +
        "</bldg:BuildingPart></bldg:consistsOfBuildingPart></bldg:Building>"))
    s["generic.gml"] = gml_doc(NS2, member(
        '<gen:GenericCityObject gml:id="G"><gen:stringAttribute name="n"><gen:value>&lt;x&gt; &#27;'
        "</gen:value></gen:stringAttribute><gen:lod2Geometry><gml:MultiSurface><gml:surfaceMember>"
        + polygon("g") + "</gml:surfaceMember></gml:MultiSurface></gen:lod2Geometry></gen:GenericCityObject>")
        + member('<tran:Road gml:id="Rd"><tran:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember>'
                 + polygon("rd", "0 0 0 50 0 0 50 5 0 0 5 0 0 0 0") +
                 "</gml:surfaceMember></gml:MultiSurface></tran:lod2MultiSurface></tran:Road>"))
    s["citygml-3.0.gml"] = (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<CityModel {NS3}>\n<cityObjectMember>'
        '<bldg:Building gml:id="B3"><boundary><con:RoofSurface gml:id="rs"><lod2MultiSurface>'
        '<gml:MultiSurface srsName="EPSG:25832" srsDimension="3"><gml:surfaceMember>'
        + polygon("r3") + "</gml:surfaceMember></gml:MultiSurface></lod2MultiSurface></con:RoofSurface>"
        '</boundary><lod2Solid><gml:Solid><gml:exterior><gml:Shell><gml:surfaceMember xlink:href="#r3"/>'
        "</gml:Shell></gml:exterior></gml:Solid></lod2Solid><appearance><app:Appearance><app:theme>t</app:theme>"
        "<app:surfaceData><app:X3DMaterial><app:diffuseColor>0 1 0</app:diffuseColor>"
        '<app:target xlink:href="#r3"/></app:X3DMaterial></app:surfaceData></app:Appearance></appearance>'
        "</bldg:Building></cityObjectMember>\n</CityModel>\n")
    return s


def cityjson_seeds():
    verts = [[0, 0, 0], [1000, 0, 0], [1000, 1000, 0], [0, 1000, 0],
             [0, 0, 1000], [1000, 0, 1000], [1000, 1000, 1000], [0, 1000, 1000]]
    solid = [[[[0, 3, 2, 1]], [[4, 5, 6, 7]], [[0, 1, 5, 4]], [[1, 2, 6, 5]], [[2, 3, 7, 6]], [[3, 0, 4, 7]]]]
    sem = {"surfaces": [{"type": "GroundSurface"}, {"type": "RoofSurface"}, {"type": "WallSurface"}],
           "values": [[0, 1, 2, 2, 2, 2]]}
    s = {}
    base = {"type": "CityJSON", "version": "2.0",
            "transform": {"scale": [0.01, 0.01, 0.01], "translate": [390000, 5819000, 30]},
            "metadata": {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/25833",
                         "geographicalExtent": [390000, 5819000, 30, 390010, 5819010, 40]},
            "CityObjects": {"B1": {"type": "Building", "attributes": {"h": 10},
                                   "geometry": [{"type": "Solid", "lod": "2", "boundaries": solid,
                                                 "semantics": sem}],
                                   "children": ["P1"]},
                            "P1": {"type": "BuildingPart", "parents": ["B1"],
                                   "geometry": [{"type": "MultiSurface", "lod": "1",
                                                 "boundaries": [[[0, 1, 2, 3], [0, 1, 2]]]}]}},
            "vertices": verts}
    s["solid-2.0.json"] = b"\x00" + json.dumps(base, separators=(",", ":")).encode()
    v11 = json.loads(json.dumps(base))
    v11["version"] = "1.1"
    v11["appearance"] = {
        "materials": [{"name": "m", "diffuseColor": [0.5, 0.5, 0.5], "transparency": 0.2}],
        "textures": [{"type": "PNG", "image": "appearances/t.png"}],
        "vertices-texture": [[0, 0], [1, 0], [1, 1], [0, 1]]}
    g = v11["CityObjects"]["B1"]["geometry"][0]
    g["material"] = {"visual": {"values": [[0, 0, 0, None, 0, 0]]}}
    g["texture"] = {"visual": {"values": [[[[0, 0, 1, 2, 3]], [[None]], [[0, 0, 1, 2, 3]], [[None]],
                                           [[None]], [[0, 3, 2, 1, 0]]]]}}
    s["appearance-1.1.json"] = b"\x00" + json.dumps(v11, separators=(",", ":")).encode()
    v10 = {"type": "CityJSON", "version": "1.0",
           "metadata": {"referenceSystem": "urn:ogc:def:crs:EPSG::2056"},
           "CityObjects": {"T": {"type": "SolitaryVegetationObject",
                                 "geometry": [{"type": "GeometryInstance", "template": 0,
                                               "boundaries": [0],
                                               "transformationMatrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0,
                                                                        0, 0, 0, 1]}]},
                           "D": {"type": "TINRelief",
                                 "geometry": [{"type": "CompositeSurface", "lod": 1,
                                               "boundaries": [[[0, 1, 2]], [[0, 2, 3], [0, 1, 3]]]}]}},
           "geometry-templates": {"templates": [{"type": "MultiSurface", "lod": 2,
                                                 "boundaries": [[[0, 1, 2]]]}],
                                  "vertices-templates": [[0, 0, 0], [1, 0, 0], [0, 1, 5]]},
           "vertices": [[2600000.5, 1200000.25, 400.0], [2600010, 1200000, 401],
                        [2600010, 1200010, 402], [2600000, 1200010, 403]]}
    s["template-1.0.json"] = b"\x00" + json.dumps(v10, separators=(",", ":")).encode()
    multi = {"type": "CityJSON", "version": "2.0",
             "transform": {"scale": [1, 1, 1], "translate": [0, 0, 0]},
             "CityObjects": {"C": {"type": "Bridge", "geometry": [
                 {"type": "CompositeSolid", "lod": "2.2", "boundaries": [solid, solid]},
                 {"type": "MultiSolid", "lod": "3", "boundaries": [solid]}]}},
             "vertices": [[x // 1000 for x in v] for v in verts]}
    s["composite-solid.json"] = b"\x00" + json.dumps(multi, separators=(",", ":")).encode()
    head = {"type": "CityJSON", "version": "2.0",
            "transform": {"scale": [0.001, 0.001, 0.001], "translate": [85000, 446000, 0]},
            "metadata": {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/7415"},
            "CityObjects": {}, "vertices": []}
    feat = {"type": "CityJSONFeature", "id": "F",
            "CityObjects": {"F": {"type": "Building", "geometry": [
                {"type": "Solid", "lod": "2.2", "boundaries": solid, "semantics": sem}]}},
            "vertices": verts}
    s["seq-2.0.jsonl"] = b"\x01" + "\n".join(
        json.dumps(x, separators=(",", ":")) for x in (head, feat, feat)).encode() + b"\n"
    return s


def first_gml_object(path):
    """Header, first cityObjectMember, closing tag; None if over MAX."""
    with open(path, "rb") as f:
        text = f.read(4 << 20).decode("utf-8", "replace")
    m = re.search(r"<((?:\w+:)?cityObjectMember)\b", text)
    if not m:
        return None
    tag = m.group(1)
    end = text.find(f"</{tag}>", m.end())
    root = re.search(r"<((?:\w+:)?CityModel)\b", text)
    if end < 0 or not root:
        return None
    head = re.sub(r">\s+<", "><", text[:m.start()])
    obj = re.sub(r">\s+<", "><", text[m.start():end + len(tag) + 3])
    # too big: leave out boundary surfaces from the end, then geometry members
    for pattern in (r"<(\w+:)?boundedBy>.*?</(\w+:)?boundedBy>", r"<gml:surfaceMember>.*?</gml:surfaceMember>",
                    r"<(\w+:)?boundary>.*?</(\w+:)?boundary>"):
        while len(head) + len(obj) > MAX - 64:
            found = list(re.finditer(pattern, obj, re.S))
            if len(found) < 2:
                break
            last = found[-1]
            obj = obj[:last.start()] + obj[last.end():]
    doc = head + obj + f"\n</{root.group(1)}>\n"
    data = doc.encode()
    return data if len(data) <= MAX else None


def first_cityjson_object(path):
    with open(path, "rb") as f:
        raw = f.read()
    try:
        doc = json.loads(raw)
    except ValueError:
        return None
    objs = doc.get("CityObjects", {})
    verts = doc.get("vertices", [])
    for oid, obj in objs.items():
        used = sorted({i for g in obj.get("geometry", []) for i in flatten(g.get("boundaries", []))})
        if any(not isinstance(i, int) or i >= len(verts) for i in used):
            continue
        new = {old: k for k, old in enumerate(used)}
        obj = json.loads(json.dumps(obj))
        obj.pop("children", None)
        obj.pop("parents", None)
        for g in obj.get("geometry", []):
            g["boundaries"] = remap(g.get("boundaries", []), new)
            g.pop("texture", None)
            g.pop("material", None)
        small = {k: v for k, v in doc.items() if k not in ("CityObjects", "vertices", "appearance",
                                                            "geometry-templates", "extensions")}
        small.setdefault("metadata", {})
        small["metadata"] = {k: v for k, v in small["metadata"].items()
                             if k in ("referenceSystem", "geographicalExtent")}
        small["CityObjects"] = {oid: obj}
        small["vertices"] = [verts[i] for i in used]
        data = b"\x00" + json.dumps(small, separators=(",", ":")).encode()
        if len(data) <= MAX:
            return data
    return None


def flatten(x):
    if isinstance(x, list):
        for y in x:
            yield from flatten(y)
    else:
        yield x


def remap(x, new):
    if isinstance(x, list):
        return [remap(y, new) for y in x]
    return new.get(x, x)


def first_jsonl_lines(path):
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    out = lines[0]
    for line in lines[1:]:
        if len(out) + len(line) + 2 > MAX - 1:
            break
        out += b"\n" + line
    data = b"\x01" + out + b"\n"
    return data if len(data) <= MAX and len(lines) > 1 else None


def write(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    assert len(data) <= MAX, (name, len(data))
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def main():
    data_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "..", "shared", "data")
    for name, doc in citygml_seeds().items():
        write("citygml", name, doc)
    for name, doc in cityjson_seeds().items():
        write("cityjson", name, doc)
    write("probe_csv", "full.csv", "id,x,y,z,nx,ny,nz\nA,391000,5820000,40,0,0,1\n# c\n\nB,1,2,3,1,0,0\n")
    write("probe_csv", "plain.csv", "x,y,z\n1,2,3\n")
    write("probe_csv", "normals.csv", "x,y,z,nx,ny,nz\n1e3,-2.5,3E-2,0,-1,0\n")
    write("probe_csv", "ids.csv", 'id,x,y,z\n"q,1",1,2,3\n')
    if os.path.isdir(data_dir):
        for root, _, files in sorted(os.walk(data_dir)):
            for f in sorted(files):
                path = os.path.join(root, f)
                base = os.path.relpath(path, data_dir).replace(os.sep, "_")
                if f.endswith((".gml", ".xml")):
                    seed = first_gml_object(path)
                    if seed:
                        write("citygml", base, seed)
                elif f.endswith(".jsonl"):
                    seed = first_jsonl_lines(path)
                    if seed:
                        write("cityjson", base, seed)
                elif f.endswith(".json"):
                    seed = first_cityjson_object(path)
                    if seed:
                        write("cityjson", base, seed)


if __name__ == "__main__":
    main()
