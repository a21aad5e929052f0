// Renders one tile of one direction's depth image: the instance index picks
// the view. Orthographic: framebuffer x = p.u / pixel_m - i0 (so pixel
// centres are the CPU rule's (i + 1/2) pixel_m), z = (s_max - s) / range,
// so the depth test `less` keeps the largest s (the surface nearest the
// sky).

@vertex
fn vs(@location(0) p: vec3<f32>, @builtin(instance_index) k: u32) -> @builtin(position) vec4<f32> {
    let view = views[k];
    let x = dot(p, view.u.xyz) / view.u.w - f32(view.tile.x);
    let y = dot(p, view.v.xyz) / view.u.w - f32(view.tile.y);
    let z = (view.d.w - dot(p, view.d.xyz)) / view.depth.x;
    return vec4<f32>(
        2.0 * x / f32(view.tile.z) - 1.0,
        1.0 - 2.0 * y / f32(view.tile.w),
        z,
        1.0,
    );
}
