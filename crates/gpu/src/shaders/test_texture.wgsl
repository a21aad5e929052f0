// The depth layers of the fixed-function rasteriser: z = (s_max - s) / range,
// 1 (the clear value) where nothing is drawn (depth -inf).
@group(0) @binding(2) var depth: texture_depth_2d_array;

fn occluder_above(k: u32, col: i32, row: i32, view: View, s: f32) -> bool {
    let z = textureLoad(depth, vec2<i32>(col, row), i32(k), 0);
    return z < 1.0 && view.d.w - z * view.depth.x > s;
}
