// The compute-shader rasteriser: one invocation per (triangle, view)
// draws the triangle into the view's depth layer, a storage buffer of
// 32-bit words, with the CPU depth-map backend's rule exactly: a pixel is
// covered when its centre lies inside the triangle's projection or on an
// edge, its depth is the triangle plane's s at the centre, clamped to the
// corners' range; the image keeps the largest s. Words hold the bits of
// (s - s_min) / range (> 0, so the bits order as the values), 0 where
// nothing is drawn; atomicMax makes the result independent of the order.
// Triangles arrive split so that none spans more than a few dozen pixels.

// x: views in this chunk; y: triangles; z: words per layer; w: words per row
@group(0) @binding(1) var<uniform> chunk: vec4<u32>;
// nine floats a triangle
@group(0) @binding(2) var<storage, read> tris: array<f32>;
@group(0) @binding(3) var<storage, read_write> image: array<atomic<u32>>;

fn corner(t: u32, c: u32) -> vec3<f32> {
    let b = 9u * t + 3u * c;
    return vec3<f32>(tris[b], tris[b + 1u], tris[b + 2u]);
}

@compute @workgroup_size(64)
fn raster(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = id.y;
    if (k >= chunk.x) {
        return;
    }
    let view = views[k];
    let a_m = view.u.w;
    let s_min = view.d.w - view.depth.x;
    let base = k * chunk.z;
    let stride = groups.x * 64u;
    for (var t = id.x; t < chunk.y; t += stride) {
        // project: pixel units of the tile, depth in metres
        var q: array<vec3<f32>, 3>;
        for (var c = 0u; c < 3u; c++) {
            let p = corner(t, c);
            q[c] = vec3<f32>(
                dot(p, view.u.xyz) / a_m - f32(view.tile.x),
                dot(p, view.v.xyz) / a_m - f32(view.tile.y),
                dot(p, view.d.xyz),
            );
        }
        var area2 = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
        if (area2 == 0.0) {
            continue;
        }
        // counter-clockwise
        if (area2 < 0.0) {
            let swap = q[1];
            q[1] = q[2];
            q[2] = swap;
            area2 = -area2;
        }
        let lo = min(min(q[0], q[1]), q[2]);
        let hi = max(max(q[0], q[1]), q[2]);
        let col0 = max(i32(floor(lo.x)), 0);
        let col1 = min(i32(floor(hi.x)), view.tile.z - 1);
        let row0 = max(i32(floor(lo.y)), 0);
        let row1 = min(i32(floor(hi.y)), view.tile.w - 1);
        // the plane s = s0 + gx (x - x0) + gy (y - y0)
        let e1 = q[1] - q[0];
        let e2 = q[2] - q[0];
        let gx = (e1.z * e2.y - e2.z * e1.y) / area2;
        let gy = (e2.z * e1.x - e1.z * e2.x) / area2;
        for (var row = row0; row <= row1; row++) {
            let y = f32(row) + 0.5;
            for (var col = col0; col <= col1; col++) {
                let x = f32(col) + 0.5;
                // edge functions (b - a) x (p - a) of the three edges, all >= 0
                var inside = true;
                for (var e = 0u; e < 3u; e++) {
                    let a = q[e];
                    let b = q[(e + 1u) % 3u];
                    if ((b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x) < 0.0) {
                        inside = false;
                    }
                }
                if (!inside) {
                    continue;
                }
                let s = clamp(q[0].z + gx * (x - q[0].x) + gy * (y - q[0].y), lo.z, hi.z);
                let value = max((s - s_min) / view.depth.x, 1e-30);
                let word = base + u32(row) * chunk.w + u32(col);
                atomicMax(&image[word], bitcast<u32>(value));
            }
        }
    }
}
