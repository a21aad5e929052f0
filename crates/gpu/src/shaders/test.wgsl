// Tests every sample point against the chunk's depth images and adds the
// free directions to the point's sums. One invocation owns one point and
// loops over the views in direction order, so the float sums are added in
// the same order on every run (no atomics).

// x: views in this chunk
@group(0) @binding(1) var<uniform> chunk: vec4<u32>;
@group(0) @binding(2) var depth: texture_depth_2d_array;
@group(0) @binding(3) var<storage, read> origins: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> normals: array<vec4<f32>>;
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
    let o = origins[i].xyz;
    let n = normals[i].xyz;
    var lo = sums[2u * i];
    var hi = sums[2u * i + 1u];
    var c = counts[i];
    for (var k = 0u; k < chunk.x; k++) {
        let view = views[k];
        let cos = dot(view.d.xyz, n);
        if (cos <= 0.0) {
            continue;
        }
        // the image texel the point falls in, then the tile's: integer
        // texel indices, so that a direction's tiles take each point once
        let col = i32(floor((dot(o, view.u.xyz) - view.u.w) * view.depth.x)) - i32(view.tile.x);
        let row = i32(floor((dot(o, view.v.xyz) - view.v.w) * view.depth.x)) - i32(view.tile.y);
        if (col < 0 || row < 0 || col >= i32(view.tile.z) || row >= i32(view.tile.w)) {
            continue;
        }
        c.y += 1u;
        let z = textureLoad(depth, vec2<i32>(col, row), i32(k), 0);
        let s_p = dot(o, view.d.xyz);
        let s_occ = view.d.w - z * view.depth.y;
        let slope = min(sqrt(max(1.0 - cos * cos, 0.0)) / cos, view.bias.z);
        let bias = view.bias.x + view.bias.y * slope;
        let free = z >= 1.0 || s_occ <= s_p + bias || s_occ - s_p >= view.bias.w;
        if (free) {
            c.x += 1u;
            let w = view.depth.z * cos;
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
