//! The one place local (east, north, up) vectors become glTF axes.
//!
//! glTF is right-handed with +y up; skylit's local frame is right-handed
//! east-north-up. The mapping `(e, n, u) -> (x, y, z) = (e, u, -n)` is the
//! rotation by -90 degrees about the east axis (determinant +1), so
//! counter-clockwise triangles stay counter-clockwise and indices are
//! written unchanged. DESIGN.md: "glTF (x, y, z) = (east, up, -north)".

/// Text written to `asset.extras.skylit.axes`.
pub const AXES_NOTE: &str = "glTF x=east, y=up, z=-north of the local frame";

/// A position or direction in the local frame, in glTF axes.
pub fn enu_to_gltf(v_local: [f32; 3]) -> [f32; 3] {
    let [e, n, u] = v_local;
    [e, u, -n]
}

/// A glTF-axes vector back in the local frame (the inverse of [`enu_to_gltf`]).
pub fn gltf_to_enu(v_gltf: [f32; 3]) -> [f32; 3] {
    let [x, y, z] = v_gltf;
    [x, -z, y]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    #[test]
    fn mapping_is_a_rotation_so_winding_is_kept() {
        let (e, n, u) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        // east x north = up must still hold after the mapping
        assert_eq!(cross(enu_to_gltf(e), enu_to_gltf(n)), enu_to_gltf(u));
        assert_eq!(enu_to_gltf(u), [0.0, 1.0, 0.0]);
    }

    #[test]
    fn inverse_undoes_the_mapping() {
        let v = [3.5, -2.25, 7.0];
        assert_eq!(gltf_to_enu(enu_to_gltf(v)), v);
    }
}
