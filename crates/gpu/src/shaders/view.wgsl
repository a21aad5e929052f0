// One depth image tile of one direction (the Rust side is `grid::ViewUniform`).
// The image plane has axes u (columns) and v (rows); depth s = p . d grows
// towards the sky, and the image keeps the largest s per texel.
struct View {
    // xyz: the image's column axis (unit); w: u of the image's first column edge (m)
    u: vec4<f32>,
    // xyz: the image's row axis (unit); w: v of the image's first row edge (m)
    v: vec4<f32>,
    // xyz: the direction towards the sky (unit); w: s_max, the near plane (m)
    d: vec4<f32>,
    // x: texels per metre; y: s_max - s_min (m); z: the direction's weight
    depth: vec4<f32>,
    // x: bias constant (m); y: bias per unit tan(slope) (m); z: largest tan(slope);
    // w: t_max (m)
    bias: vec4<f32>,
    // x, y: the tile's first column and row in the image; z, w: its size (texels)
    tile: vec4<u32>,
    // x: direction index; y, z, w: unused
    index: vec4<u32>,
}

@group(0) @binding(0) var<uniform> views: array<View, MAX_VIEWS>;
