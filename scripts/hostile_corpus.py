#!/usr/bin/env python3
"""Writes the hostile-input corpus into a folder: files small on disk
(gzip, PNG) that are large when expanded, each aimed at one memory cap
or at a step that must not grow quadratically.

    python3 scripts/hostile_corpus.py OUT_DIR [--scale S]

Python 3, standard library only, deterministic. The memory tests
(crates/skylit/tests/hostile_memory.rs) run it and read every file with the caps
in force, asserting the error and the peak memory. `--scale` shrinks the
expanded sizes (1.0: each file is 160 MiB or more when expanded, past the
default 128 MiB text cap).
"""

import gzip
import math
import os
import struct
import sys
import zlib

MIB = 1 << 20

GML_HEAD = (
    b'<?xml version="1.0" encoding="UTF-8"?>\n'
    b'<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" '
    b'xmlns:bldg="http://www.opengis.net/citygml/building/2.0" '
    b'xmlns:gen="http://www.opengis.net/citygml/generics/2.0" '
    b'xmlns:app="http://www.opengis.net/citygml/appearance/2.0" '
    b'xmlns:xlink="http://www.w3.org/1999/xlink" '
    b'xmlns:gml="http://www.opengis.net/gml">\n'
    b'<gml:boundedBy><gml:Envelope srsName="EPSG:25833" srsDimension="3">'
    b'<gml:lowerCorner>0 0 0</gml:lowerCorner><gml:upperCorner>10 10 10</gml:upperCorner>'
    b'</gml:Envelope></gml:boundedBy>\n'
)
GML_TAIL = b"</core:CityModel>\n"


def roof(gid, ring="0 0 10 10 0 10 10 10 10 0 10 10 0 0 10"):
    return (
        b'<bldg:boundedBy><bldg:RoofSurface><bldg:lod2MultiSurface><gml:MultiSurface>'
        b'<gml:surfaceMember><gml:Polygon gml:id="' + gid + b'"><gml:exterior>'
        b'<gml:LinearRing gml:id="' + gid + b'-ring">'
        b"<gml:posList>" + ring.encode() + b"</gml:posList>"
        b"</gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember>"
        b"</gml:MultiSurface></bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>\n"
    )


def write_gz(path, parts):
    """parts: bytes, or (bytes, count) for a run repeated count times."""
    with open(path, "wb") as raw:
        with gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0) as f:
            for p in parts:
                if isinstance(p, tuple):
                    chunk, count = p
                    for _ in range(count):
                        f.write(chunk)
                else:
                    f.write(p)


def png(path, width, height):
    """A grey PNG of one colour, streamed row by row."""
    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    z = zlib.compressobj(9)
    row = b"\x00" + b"\x80" * width
    body = b"".join(z.compress(row) for _ in range(height)) + z.flush()
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)))
        f.write(chunk(b"IDAT", body))
        f.write(chunk(b"IEND", b""))


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    scale = float(sys.argv[3]) if len(sys.argv) > 3 and sys.argv[2] == "--scale" else 1.0
    big = max(1, int(160 * scale))  # MiB of expanded text
    os.makedirs(out, exist_ok=True)
    mib_spaces = b" " * MIB
    mib_letters = b"A" * MIB

    # CityGML: a coordinate list of whitespace, an attribute, a text node
    building = b'<core:cityObjectMember><bldg:Building gml:id="B1">\n'
    write_gz(
        os.path.join(out, "poslist-whitespace.gml.gz"),
        [GML_HEAD, building, b"<bldg:boundedBy><bldg:RoofSurface><bldg:lod2MultiSurface>"
         b"<gml:MultiSurface><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing>"
         b"<gml:posList>0 0 10 10 0 10 10 10 10", (mib_spaces, big), b"</gml:posList>",
         b"</gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember></gml:MultiSurface>"
         b"</bldg:lod2MultiSurface></bldg:RoofSurface></bldg:boundedBy>",
         b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )
    write_gz(
        os.path.join(out, "attribute-value.gml.gz"),
        [GML_HEAD, b'<core:cityObjectMember><bldg:Building gml:id="', (mib_letters, big),
         b'">', roof(b"P1"), b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )
    write_gz(
        os.path.join(out, "string-attribute.gml.gz"),
        [GML_HEAD, building, b'<gen:stringAttribute name="note"><gen:value>',
         (mib_letters, big), b"</gen:value></gen:stringAttribute>", roof(b"P1"),
         b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )

    # CityJSON: a document with one huge attribute; CityJSONSeq: one huge line
    head = (b'{"type":"CityJSON","version":"2.0","transform":{"scale":[1,1,1],'
            b'"translate":[0,0,0]},"CityObjects":{"B1":{"type":"Building",'
            b'"attributes":{"note":"')
    tail = (b'"},"geometry":[{"type":"MultiSurface","lod":"2",'
            b'"boundaries":[[[0,1,2,3]]]}]}},"vertices":[[0,0,10],[10,0,10],[10,10,10],[0,10,10]]}\n')
    write_gz(os.path.join(out, "attribute.city.json.gz"), [head, (mib_letters, big), tail])
    seq_head = (b'{"type":"CityJSON","version":"2.0","transform":{"scale":[1,1,1],'
                b'"translate":[0,0,0]},"CityObjects":{},"vertices":[]}\n')
    feature = (b'{"type":"CityJSONFeature","id":"B1","CityObjects":{"B1":{"type":"Building",'
               b'"attributes":{"note":"')
    feature_tail = (b'"},"geometry":[{"type":"MultiSurface","lod":"2",'
                    b'"boundaries":[[[0,1,2,3]]]}]}},"vertices":[[0,0,10],[10,0,10],[10,10,10],[0,10,10]]}\n')
    write_gz(os.path.join(out, "line.city.jsonl.gz"),
             [seq_head, feature, (mib_letters, big), feature_tail])

    # geometry that is small as text and large as a scene: one polygon named
    # 100 000 times by xlink (in its own object and from another one), one
    # polygon shared by 100 000 objects, 10 000 copies of one polygon in a
    # building
    refs = max(10, int(100_000 * min(1.0, scale)))
    copies = max(10, int(10_000 * min(1.0, scale)))
    member = b'<gml:surfaceMember xlink:href="#P1"/>\n'
    solid_open = b"<bldg:lod2MultiSurface><gml:MultiSurface>"
    solid_close = b"</gml:MultiSurface></bldg:lod2MultiSurface>"
    write_gz(
        os.path.join(out, "xlink-local.gml.gz"),
        [GML_HEAD, building, roof(b"P1"), solid_open, (member, refs), solid_close,
         b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )
    write_gz(
        os.path.join(out, "xlink-other-object.gml.gz"),
        [GML_HEAD, building, roof(b"P1"), b"</bldg:Building></core:cityObjectMember>\n",
         b'<core:cityObjectMember><bldg:Building gml:id="B2">', solid_open, (member, refs),
         solid_close, b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )
    write_gz(
        os.path.join(out, "xlink-shared.gml.gz"),
        [GML_HEAD, building, roof(b"P1"), b"</bldg:Building></core:cityObjectMember>\n"]
        + [b'<core:cityObjectMember><bldg:Building gml:id="S%d">' % k + solid_open + member
           + solid_close + b"</bldg:Building></core:cityObjectMember>\n" for k in range(refs)]
        + [GML_TAIL],
    )
    write_gz(
        os.path.join(out, "identical-polygons.gml.gz"),
        [GML_HEAD, building]
        + [roof(b"C%d" % k) for k in range(copies)]
        + [b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )
    one = roof(b"D")
    cut = one.index(b"<gml:surfaceMember>")
    end = one.index(b"</gml:MultiSurface>")
    write_gz(
        os.path.join(out, "identical-polygons-one-surface.gml.gz"),
        [GML_HEAD, building, one[:cut]]
        + [one[cut:end].replace(b'"D', b'"D%d' % k) for k in range(copies)]
        + [one[end:], b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )

    # a roof that is one star-shaped polygon of 100 000 vertices (radii
    # 1000 m and 500 m alternating): quadratic for ear clipping, and a
    # fan of overlapping triangles when the fallback takes it
    spikes = max(100, int(100_000 * min(1.0, scale))) // 2 * 2
    star = []
    for k in range(spikes + 1):
        a = 2 * math.pi * (k % spikes) / spikes
        r = 1000.0 if k % 2 == 0 else 500.0
        star.append("%.3f %.3f 10" % (r * math.cos(a), r * math.sin(a)))
    star_head = GML_HEAD.replace(b"<gml:lowerCorner>0 0 0", b"<gml:lowerCorner>-1000 -1000 0")
    star_head = star_head.replace(b"<gml:upperCorner>10 10 10", b"<gml:upperCorner>1000 1000 10")
    write_gz(
        os.path.join(out, "star-roof.gml.gz"),
        [star_head, building, roof(b"STAR", " ".join(star)),
         b"</bldg:Building></core:cityObjectMember>", GML_TAIL],
    )

    # a texture of 16384 x 16384 pixels (800 kB as PNG, 256 MiB as grey,
    # 1 GiB as RGBA) on a small model
    side = max(64, int(16384 * min(1.0, scale)))
    png(os.path.join(out, "huge.png"), side, side)
    with open(os.path.join(out, "huge-texture.gml"), "wb") as f:
        f.write(GML_HEAD + building + roof(b"P1") + b"</bldg:Building></core:cityObjectMember>\n")
        f.write(
            b"<app:appearanceMember><app:Appearance><app:theme>visual</app:theme>"
            b"<app:surfaceDataMember><app:ParameterizedTexture><app:imageURI>huge.png</app:imageURI>"
            b'<app:target uri="#P1"><app:TexCoordList><app:textureCoordinates ring="#P1-ring">'
            b"0 0 1 0 1 1 0 1 0 0</app:textureCoordinates></app:TexCoordList></app:target>"
            b"</app:ParameterizedTexture></app:surfaceDataMember></app:Appearance></app:appearanceMember>\n"
        )
        f.write(GML_TAIL)


if __name__ == "__main__":
    main()
