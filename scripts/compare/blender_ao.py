"""Blender's Cycles AO bake against skylit bake at the same texels.

    blender_ao.py SKYLIT MODEL.gml [--texel-size 2] [--samples 64] [--threads 2]

skylit bakes MODEL once (its GLB gives Blender the triangles and the light-
map UVs, one set, and the page sizes); then the same texels are baked
three ways, each timed alone: Blender 5 Cycles (the `bpy` module from PyPI)
`bake(type='AO')` at --samples with unlimited AO distance into images of
the GLB's page sizes (margin 4 texels, as skylit's gutters), and `skylit
bake` at --rays = samples with its default backend and with
`--visibility parallel`. Prints the times (bake stage only on both sides:
Blender's `object.bake` call, skylit's `bake` figure) and their ratios, and
the mean absolute difference of the pages over texels both cover.
"""

import argparse
import json
import os
import re
import struct
import subprocess
import tempfile
import time

import numpy as np


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    return struct.unpack(">II", head[16:24])


def read_page(bpy, path):
    """A light-map page as stored (linear occlusion, docs/adr/0004), rows bottom-up."""
    img = bpy.data.images.load(path)
    img.colorspace_settings.name = "Non-Color"
    w, h = img.size
    return np.array(img.pixels[:], np.float64).reshape(h, w, 4)[..., 0]


def skylit_bake(skylit, model, out, texel, rays, extra):
    run = subprocess.run(
        [skylit, "bake", model, "-o", out, "--texel-size", str(texel), "--rays", str(rays), *extra],
        capture_output=True, text=True, check=True,
    )
    text = run.stdout + run.stderr
    bake_s = float(re.search(r"bake ([0-9.]+) \(", text).group(1))
    texels = int(re.search(r"([0-9]+) texels,", text).group(1))
    backend = re.search(r"visibility\s+([a-z-]+)", text).group(1)
    return bake_s, texels, backend


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("skylit")
    ap.add_argument("model")
    ap.add_argument("--texel-size", type=float, default=2.0)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    import bpy

    tmp = tempfile.mkdtemp(prefix="skylit-blender-")
    glb = os.path.join(tmp, "city.glb")
    rows = []
    for name, extra in [("skylit (default backend)", []),
                        ("skylit --visibility parallel", ["--visibility", "parallel"])]:
        env_note = f"{args.threads} threads"
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
        bake_s, texels, backend = skylit_bake(args.skylit, args.model, glb, args.texel_size,
                                              args.samples, extra)
        rows.append((f"{name} [{backend}]", bake_s, texels))
    pages = sorted(f for f in os.listdir(tmp) if re.match(r"city_lightmap_\d+\.png$", f))

    # Blender: the GLB's triangles and UVs, one image per page
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=glb)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.render.threads_mode = "FIXED"
    scene.render.threads = args.threads
    scene.render.bake.margin = 4
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    scene.world.light_settings.distance = 1e5
    images = []
    for i, page in enumerate(pages):
        w, h = png_size(os.path.join(tmp, page))
        images.append(bpy.data.images.new(f"bake_page_{i}", w, h, float_buffer=True))
    for mat in bpy.data.materials:
        m = re.search(r"_page_(\d+)", mat.name)
        if not m or mat.node_tree is None:
            continue
        node = mat.node_tree.nodes.new("ShaderNodeTexImage")
        node.image = images[int(m.group(1))]
        mat.node_tree.nodes.active = node
    bpy.ops.object.select_all(action="DESELECT")
    meshes = [o for o in scene.objects if o.type == "MESH"]
    for o in meshes:
        o.select_set(True)
    bpy.context.view_layer.objects.active = meshes[0]
    t0 = time.perf_counter()
    bpy.ops.object.bake(type="AO", margin=4)
    blender_s = time.perf_counter() - t0

    # agreement over texels both cover (skylit's page: > 0 where covered)
    diffs = []
    for i, page in enumerate(pages):
        ours = read_page(bpy, os.path.join(tmp, page))
        px = np.array(images[i].pixels[:], np.float64).reshape(ours.shape[0], ours.shape[1], 4)[..., 0]
        both = (ours > 0) & (px > 0)
        diffs.append(ours[both] - px[both])
    d = np.concatenate(diffs) if diffs else np.zeros(1)

    texels = rows[0][2]
    print(f"| {os.path.basename(args.model)}, texel {args.texel_size} m, {texels} texels, "
          f"{args.samples} samples/rays a texel, {args.threads} threads | bake s | Blender / this |")
    print("|---|---|---|")
    print(f"| Blender {bpy.app.version_string} Cycles AO bake | {blender_s:.1f} | 1.0 |")
    for name, s, _ in rows:
        print(f"| {name} | {s:.1f} | {blender_s / s:.1f}x |")
    print(f"| skylit's --visibility parallel page minus Blender's, over texels both cover: "
          f"mean {d.mean():+.3f}, mean abs {np.abs(d).mean():.3f} (skylit's sky is dark below "
          f"the horizon, docs/adr/0003; Blender's rays that leave downwards are open) | | |")


if __name__ == "__main__":
    main()
