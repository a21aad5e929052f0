// Tests every sample point against the chunk's depth images and adds the
// free directions to the point's sums. One invocation owns one point and
// loops over the views in direction order, so the float sums are added in
// the same order on every run (no atomics), and in the CPU backends' order.

// `occluder_above(k, col, row, view, s)` comes from test_texture.wgsl (the
// rasteriser's depth layers) or test_buffer.wgsl (the compute rasteriser's).

// x: views in this chunk; z: words per layer; w: words per row (buffer)
@group(0) @binding(1) var<uniform> chunk: vec4<u32>;
// packed xyz, three floats a point
@group(0) @binding(3) var<storage, read> origins: array<f32>;
@group(0) @binding(4) var<storage, read> normals: array<f32>;
// two per point: num[0..4], num[4..8]
@group(0) @binding(5) var<storage, read_write> sums: array<vec4<f32>>;
// x: free pairs; y: pairs asked (d . n > 0)
@group(0) @binding(6) var<storage, read_write> counts: array<vec2<u32>>;

@compute @workgroup_size(64)
fn test(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&counts)) {
        return;
    }
    let o = vec3<f32>(origins[3u * i], origins[3u * i + 1u], origins[3u * i + 2u]);
    let n = vec3<f32>(normals[3u * i], normals[3u * i + 1u], normals[3u * i + 2u]);
    var lo = sums[2u * i];
    var hi = sums[2u * i + 1u];
    var c = counts[i];
    for (var k = 0u; k < chunk.x; k++) {
        let view = views[k];
        let cos = dot(view.d.xyz, n);
        if (!(cos > 0.0)) {
            continue;
        }
        c.y += view.index.y;
        // the pixel of the global grid, then the tile's: each direction's
        // tiles take each point once
        let pixel_m = view.u.w;
        let col = i32(floor(dot(o, view.u.xyz) / pixel_m)) - view.tile.x;
        let row = i32(floor(dot(o, view.v.xyz) / pixel_m)) - view.tile.y;
        if (col < 0 || row < 0 || col >= view.tile.z || row >= view.tile.w) {
            continue;
        }
        // the bias of DepthMapParams::bias_m
        let cc = clamp(cos, 1e-6, 1.0);
        let slope = min(sqrt(max(1.0 - cc * cc, 0.0)) / cc, view.bias.z);
        let s_biased = dot(o, view.d.xyz) + pixel_m * (view.bias.x + view.bias.y * slope);
        if (!occluder_above(k, col, row, view, s_biased)) {
            c.x += 1u;
            let w = view.depth.y * cos;
            let slot = view.index.x % 8u;
            if (slot < 4u) {
                lo[slot] += w;
            } else {
                hi[slot - 4u] += w;
            }
        }
    }
    sums[2u * i] = lo;
    sums[2u * i + 1u] = hi;
    counts[i] = c;
}
