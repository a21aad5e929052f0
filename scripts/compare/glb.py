"""The triangles of a GLB written by skylit, for the comparison scripts.

Reads the JSON and BIN chunks, every primitive's POSITION and indices (no
node transforms: skylit writes one node without one), and the local origin
from `asset.extras.skylit.origin`. Positions are in glTF axes (x east, y up,
z -north of the local frame, docs/adr/0001).
"""

import json
import struct

import numpy as np

COMPONENT = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def read(path):
    """(json, bin bytes) of a GLB."""
    data = open(path, "rb").read()
    magic, _version, _length = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        raise SystemExit(f"{path}: not a GLB")
    n, kind = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20 : 20 + n])
    at = 20 + n
    m, _ = struct.unpack_from("<II", data, at)
    return doc, data[at + 8 : at + 8 + m]


def accessor(doc, binary, index):
    a = doc["accessors"][index]
    view = doc["bufferViews"][a["bufferView"]]
    dtype = COMPONENT[a["componentType"]]
    width = WIDTH[a["type"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    count = a["count"] * width
    stride = view.get("byteStride")
    if stride and stride != width * np.dtype(dtype).itemsize:
        raise SystemExit("interleaved buffer views are not read here")
    values = np.frombuffer(binary, dtype=dtype, count=count, offset=start)
    return values.reshape(a["count"], width) if width > 1 else values


def triangles(path):
    """(triangles as float32 (n, 3, 3) in glTF axes, origin [x, y, z])."""
    doc, binary = read(path)
    out = []
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            if prim.get("mode", 4) != 4:
                continue
            pos = accessor(doc, binary, prim["attributes"]["POSITION"])
            idx = accessor(doc, binary, prim["indices"]).astype(np.int64)
            out.append(pos[idx.reshape(-1, 3)])
    origin = doc["asset"]["extras"]["skylit"]["origin"]
    return np.concatenate(out).astype(np.float32), origin


def to_gltf(points_crs, origin):
    """Points of a metric projected CRS (x east, y north, z up) in the GLB's axes."""
    local = points_crs - np.asarray(origin)
    return np.stack([local[:, 0], local[:, 2], -local[:, 1]], axis=1).astype(np.float32)
