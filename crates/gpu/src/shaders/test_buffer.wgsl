// The depth layers of the compute rasteriser (raster.wgsl): the bits of
// (s - s_min) / range, 0 where nothing is drawn (depth -inf).
@group(0) @binding(2) var<storage, read> image: array<u32>;

fn occluder_above(k: u32, col: i32, row: i32, view: View, s: f32) -> bool {
    let bits = image[k * chunk.z + u32(row) * chunk.w + u32(col)];
    let s_min = view.d.w - view.depth.x;
    return bits != 0u && s_min + bitcast<f32>(bits) * view.depth.x > s;
}
