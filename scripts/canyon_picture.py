#!/usr/bin/env python3
"""The canyon picture of ADR 0006 (docs/images/global-vs-per-point-canyon.png).

Renders the example district from the top with the sky light alone, three
times at the same texels and rays (per-point directions, one global set,
the default interleaved sets), crops each to the long street canyon,
doubles it (nearest neighbour) and stacks the three, top to bottom, with a
white line between. Python 3, standard library only; deterministic.

    python3 scripts/canyon_picture.py [--skylit target/release/skylit] [-o PNG]
"""

import argparse
import os
import struct
import subprocess
import tempfile
import zlib

# the canyon between the two terraced rows in the 800x800 top view
CROP = (100, 290, 380, 133)  # x, y, width, height
SCALE = 2
WAYS = [
    ("per-point", ["--per-point"]),
    ("one global set", ["--direction-sets", "1"]),
    ("three interleaved sets", ["--direction-sets", "3"]),
]


def read_png(path):
    """8-bit grey, grey+alpha, RGB or RGBA, not interlaced: rows of grey."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, colour, _, _, interlace = header
    assert depth == 8 and interlace == 0, (path, depth, interlace)
    channels = {0: 1, 4: 2, 2: 3, 6: 4}[colour]
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        prev = line
        if channels >= 3:
            grey = [
                (299 * line[x * channels] + 587 * line[x * channels + 1] + 114 * line[x * channels + 2] + 500) // 1000
                for x in range(width)
            ]
        else:
            grey = [line[x * channels] for x in range(width)]
        rows.append(grey)
    return rows


def write_png(path, rows):
    width, height = len(rows[0]), len(rows)
    raw = b"".join(b"\x00" + bytes(r) for r in rows)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    parser = argparse.ArgumentParser()
    parser.add_argument("--skylit", default=os.path.join(root, "target/release/skylit"))
    parser.add_argument("-o", "--output", default=os.path.join(root, "docs/images/global-vs-per-point-canyon.png"))
    parser.add_argument("--texel-size", default="0.15")
    args = parser.parse_args()
    x0, y0, w, h = CROP
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, flags) in enumerate(WAYS):
            png = os.path.join(tmp, f"{k}.png")
            command = [args.skylit, "render", os.path.join(root, "examples/district.gml"), "--top", "--ao-only",
                       "--size", "800x800", "--texel-size", args.texel_size, "--quiet", "-o", png] + flags
            print(name + ": " + " ".join(command[1:]))
            subprocess.run(command, check=True)
            rows = read_png(png)
            crop = [row[x0 : x0 + w] for row in rows[y0 : y0 + h]]
            if k:
                out += [[255] * (w * SCALE)] * 8
            for row in crop:
                wide = [v for v in row for _ in range(SCALE)]
                out += [wide] * SCALE
    write_png(args.output, out)
    print("wrote " + args.output)


if __name__ == "__main__":
    main()
