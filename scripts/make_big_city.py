#!/usr/bin/env python3
"""Writes a large test city: the bench city (../shared/bench/city.gml, 1,000
buildings on 1,720 m x 1,120 m with its TIN) repeated NX x NY times side by
side, every gml:id made unique with a _<i>_<j> suffix. Deterministic;
Python 3 standard library only; streams the output (memory is one copy).

    python3 scripts/make_big_city.py 3 3 /tmp/city9k.gml       #   9,000 buildings, 71 MB
    python3 scripts/make_big_city.py 10 10 /tmp/city100k.gml   # 100,000 buildings, 780 MB

The copies' terrain borders meet exactly, so the terrain is continuous.
"""

import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.join(HERE, "..", "..", "shared", "bench", "city.gml")

# extent of one copy: its envelope (lots plus a 60 m terrain border)
POS = re.compile(r"(<gml:(?:posList|pos|lowerCorner|upperCorner)[^>]*>)([^<]*)(</gml:)")
ID = re.compile(r'(gml:id=")([^"]+)(")')
ENVELOPE = re.compile(
    r"<gml:lowerCorner>([^<]*)</gml:lowerCorner><gml:upperCorner>([^<]*)</gml:upperCorner>"
)


def shift(text, dx, dy):
    """Adds (dx, dy) to every x y of a whitespace-separated triple list."""
    v = text.split()
    out = []
    for k in range(0, len(v) - 2, 3):
        out.append("%.3f %.3f %s" % (float(v[k]) + dx, float(v[k + 1]) + dy, v[k + 2]))
    return " ".join(out)


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    nx, ny, out_path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    with open(BENCH, encoding="utf-8") as f:
        text = f.read()
    first = text.index("<cityObjectMember>")
    last = text.rindex("</cityObjectMember>") + len("</cityObjectMember>")
    head, body, tail = text[:first], text[first:last], text[last:]
    (lower, upper) = ENVELOPE.search(head).groups()
    lo = [float(c) for c in lower.split()]
    hi = [float(c) for c in upper.split()]
    w, h = hi[0] - lo[0], hi[1] - lo[1]

    # the envelope of the whole city
    whole_hi = "%.3f %.3f %.3f" % (lo[0] + nx * w, lo[1] + ny * h, hi[2])
    head = ENVELOPE.sub(
        "<gml:lowerCorner>%s</gml:lowerCorner><gml:upperCorner>%s</gml:upperCorner>"
        % (lower, whole_hi),
        head,
        count=1,
    )
    tmp = out_path + ".part"
    with open(tmp, "w", encoding="utf-8", newline="\n") as out:
        out.write(head)
        for j in range(ny):
            for i in range(nx):
                dx, dy = i * w, j * h
                suffix = "_%d_%d" % (i, j)
                copy = ID.sub(lambda m: m.group(1) + m.group(2) + suffix + m.group(3), body)
                copy = POS.sub(lambda m: m.group(1) + shift(m.group(2), dx, dy) + m.group(3), copy)
                out.write(copy)
        out.write(tail)
    os.replace(tmp, out_path)
    print("%s: %d buildings (%d x %d copies)" % (out_path, 1000 * nx * ny, nx, ny))


if __name__ == "__main__":
    main()
