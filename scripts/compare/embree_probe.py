"""skylit probe against Intel Embree (embreex, PyPI) on the same points.

    embree_probe.py SKYLIT MODEL.gml [--points N] [--rays R] [--threads T]

The scene: the triangles of a GLB that skylit bakes from MODEL (the same
triangles its probe traces). The points: N random points over the bench
city's extent (seed 1, as scripts/bench-defaults.sh), normal up, R
cosine-weighted directions each (numpy, seed 2), so that the unblocked
share is A under the uniform sky (docs/adr/0002). Embree answers each ray
with rtcOccluded1 (embreex loops over the rays in compiled code, on one
thread); skylit probe runs with --visibility bvh (per-point directions)
on T threads (RAYON_NUM_THREADS). Prints rays/s of the tracing alone for
both, the whole-process time of skylit probe, and the mean A of both as a
check that they trace the same scene.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
import glb  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("skylit")
    ap.add_argument("model")
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--rays", type=int, default=64)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    import embreex.mesh_construction as mc
    import embreex.rtcore_scene as rs

    with tempfile.TemporaryDirectory() as tmp:
        model_glb = os.path.join(tmp, "scene.glb")
        subprocess.run(
            [args.skylit, "bake", args.model, "-o", model_glb, "-q",
             "--texel-size", "2", "--rays", "1", "--visibility", "bvh"],
            check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        tris, origin = glb.triangles(model_glb)

        rng = np.random.default_rng(1)
        n = args.points
        xy = np.stack([389940 + rng.random(n) * 1720, 5818940 + rng.random(n) * 1120], 1)
        pts = np.concatenate([xy, np.full((n, 1), 36.0)], 1)
        csv = os.path.join(tmp, "points.csv")
        with open(csv, "w") as f:
            f.write("x,y,z,nx,ny,nz\n")
            np.savetxt(f, np.concatenate([pts, np.tile([0.0, 0.0, 1.0], (n, 1))], 1),
                       fmt=["%.3f", "%.3f", "%.3f", "%g", "%g", "%g"], delimiter=",")

        # skylit probe: per-point directions (bvh, as Embree here), then one
        # global direction set answered per direction (its way at scale)
        env = dict(os.environ, RAYON_NUM_THREADS=str(args.threads))
        runs = []
        for name, extra in [("bvh", ["--visibility", "bvh"]),
                            ("global directions", ["--global-directions"])]:
            out_csv = os.path.join(tmp, "out.csv")
            t0 = time.perf_counter()
            run = subprocess.run(
                [args.skylit, "probe", args.model, "--points", csv, "--rays", str(args.rays),
                 *extra, "-o", out_csv],
                env=env, capture_output=True, text=True, check=True,
            )
            wall = time.perf_counter() - t0
            text = run.stdout + run.stderr
            trace_s = float(re.search(r"tracing ([0-9.]+) s", text).group(1))
            rays = int(re.search(r"([0-9]+) rays in", text).group(1))
            backend = re.search(r"visibility ([a-z-]+)", text).group(1)
            ao = np.loadtxt(out_csv, delimiter=",", skiprows=1, usecols=6)
            runs.append((f"{name} [{backend}]", trace_s, rays, wall, float(np.nanmean(ao))))

    # Embree: the same points in the GLB's axes, up = +y
    t0 = time.perf_counter()
    scene = rs.EmbreeScene()
    mc.TriangleMesh(scene, tris)
    origins = glb.to_gltf(pts, origin)
    build_s = time.perf_counter() - t0
    drng = np.random.default_rng(2)
    open_rays = 0
    total = 0
    chunk = max(1, 1_000_000 // args.rays)
    trace = 0.0
    for start in range(0, n, chunk):
        o = origins[start:start + chunk]
        m = len(o) * args.rays
        u1, u2 = drng.random(m), drng.random(m)
        r, phi = np.sqrt(u1), 2 * np.pi * u2
        d = np.stack([r * np.cos(phi), np.sqrt(1 - u1), r * np.sin(phi)], 1).astype(np.float32)
        oo = np.repeat(o, args.rays, axis=0) + np.float32(1e-3) * np.array([0, 1, 0], np.float32)
        t0 = time.perf_counter()
        hit = scene.run(oo, d, query="OCCLUDED")
        trace += time.perf_counter() - t0
        open_rays += int(np.count_nonzero(hit < 0))
        total += m
        # the first call also commits the scene (BVH build)
    embree_ao = open_rays / total

    embree_rate = total / trace
    print(f"| scene | {len(tris)} triangles, {n} points x {args.rays} directions, "
          f"{args.threads} thread(s) | rays/s of the tracing | vs Embree |")
    print("|---|---|---|")
    print(f"| Embree 4 (embreex rtcOccluded1, 1 thread): tracing {trace:.2f} s, "
          f"scene set-up {build_s:.2f} s, mean A {embree_ao:.4f} | "
          f"{embree_rate / 1e6:.2f} M | 1.00 |")
    for name, trace_s, rays, wall, mean in runs:
        rate = rays / trace_s
        print(f"| skylit probe, {name}: tracing {trace_s:.2f} s, whole process {wall:.2f} s, "
              f"mean A {mean:.4f} | {rate / 1e6:.2f} M | {rate / embree_rate:.2f} |")


if __name__ == "__main__":
    main()
