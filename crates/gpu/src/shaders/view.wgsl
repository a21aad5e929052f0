// One tile of one direction's depth image (the Rust side is
// `grid::ViewUniform`). The rule is the CPU depth-map backend's
// (`skylit_visibility::depthmap`): a point p projects to x = p.u, y = p.v
// and depth s = p.d (towards the sky); pixel (i, j) covers
// [i a, (i+1) a) x [j a, (j+1) a), a = pixel_m; the image keeps the
// largest s per pixel.
struct View {
    // xyz: the image's column axis u (unit); w: pixel_m (m)
    u: vec4<f32>,
    // xyz: the image's row axis v (unit); w: unused
    v: vec4<f32>,
    // xyz: the direction towards the sky (unit); w: s_max, the near plane (m)
    d: vec4<f32>,
    // x: s_max - s_min (m); y: the direction's weight; z, w: unused
    depth: vec4<f32>,
    // x: bias_px; y: slope_px; z: max_slope; w: unused
    bias: vec4<f32>,
    // x, y: the tile's first column and row of the global pixel grid;
    // z, w: its size in pixels
    tile: vec4<i32>,
    // x: direction index; y: 1 on the direction's first tile; z, w: unused
    index: vec4<u32>,
}

@group(0) @binding(0) var<uniform> views: array<View, MAX_VIEWS>;
