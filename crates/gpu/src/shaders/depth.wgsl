// Renders one tile of one direction's depth image: the instance index picks
// the view. Orthographic: x, y from the image axes, z = (s_max - s) / range,
// so the depth test `less` keeps the largest s (the surface nearest the sky).

@vertex
fn vs(@location(0) p: vec3<f32>, @builtin(instance_index) k: u32) -> @builtin(position) vec4<f32> {
    let view = views[k];
    // image texels, then the tile's (whole texels: exact in f32)
    let x = (dot(p, view.u.xyz) - view.u.w) * view.depth.x - f32(view.tile.x);
    let y = (dot(p, view.v.xyz) - view.v.w) * view.depth.x - f32(view.tile.y);
    let z = (view.d.w - dot(p, view.d.xyz)) / view.depth.y;
    return vec4<f32>(
        2.0 * x / f32(view.tile.z) - 1.0,
        1.0 - 2.0 * y / f32(view.tile.w),
        z,
        1.0,
    );
}
