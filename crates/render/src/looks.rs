//! What each triangle looks like: its base colour, its facade texture and
//! where its light comes from. The renderer reads only this, so a scene
//! baked in memory and a GLB read back render the same way.

use crate::image::{LightMap, Texture};

/// Where a triangle's sky light A comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Not baked (GroundSurface): open sky, A = 1.
    Open,
    /// A light-map page and the light-map UVs of the corners.
    Map {
        /// Index into [`Looks::light_maps`].
        page: u32,
        /// UV per corner, 0..1 on the page.
        uv: [[f32; 2]; 3],
    },
    /// A per corner (per-vertex bake), interpolated across the triangle.
    Vertex([f32; 3]),
}

/// One triangle's appearance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleLook {
    /// Linear RGB base colour; multiplies the texture where there is one.
    pub base: [f32; 3],
    /// Facade texture: index into [`Looks::textures`] and the UV per corner
    /// (glTF convention, v down from the image's top).
    pub texture: Option<(u32, [[f32; 2]; 3])>,
    /// The sky light.
    pub light: Light,
}

/// The appearance of a whole scene.
///
/// Invariant (checked by the renderer before it starts): every texture and
/// light-map index points into the lists here, and `triangles` is
/// parallel to the scene's triangles.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Looks {
    /// One per scene triangle, in scene order.
    pub triangles: Vec<TriangleLook>,
    /// Decoded facade textures.
    pub textures: Vec<Texture>,
    /// Light-map pages.
    pub light_maps: Vec<LightMap>,
}

impl Looks {
    /// The first triangle that refers to a missing texture or page.
    pub(crate) fn first_bad_index(&self) -> Option<usize> {
        self.triangles.iter().position(|t| {
            t.texture
                .is_some_and(|(i, _)| i as usize >= self.textures.len())
                || matches!(t.light, Light::Map { page, .. } if page as usize >= self.light_maps.len())
        })
    }
}
