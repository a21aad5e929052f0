//! The look stage: renders a baked scene to an image on the CPU, with and
//! without its sky light.
//!
//! In: a [`View`] — the [`skylit_scene::Scene`], the BVH of all scene
//! triangles and the [`Looks`]: per triangle its base colour, facade
//! texture and light (a light-map page, per-vertex values or open sky) —
//! plus a [`Camera`] and [`RenderSettings`]. Out: an [`Image`] of linear
//! RGB pixels (the caller encodes it, e.g. as an sRGB PNG) and
//! [`RenderStats`]. The looks come from a bake in memory (the `skylit`
//! crate fills them) or from a GLB that `skylit bake` wrote ([`read_glb`]).
//!
//! - `camera.rs`: [`Camera`] — perspective look-at, the automatic oblique
//!   view from the south-west, the plan view; [`Camera::project`] maps
//!   local points to pixels (tests use it to find known places).
//! - `shade.rs`: [`Look`], [`Sun`], [`RenderSettings`] and the shading
//!   formula `base × (ambient × A + sun × max(0, n·s) × V_sun)`.
//! - `trace.rs`: [`render`] and [`render_compare`] — primary rays (nearest
//!   hit), jittered samples per pixel, rows in parallel.
//! - `looks.rs`: [`Looks`], [`TriangleLook`], [`Light`].
//! - `image.rs`: [`Texture`] (sRGB, mip levels, trilinear), [`LightMap`]
//!   (linear, bilinear, clamped) and [`decode_image`] (PNG, JPEG).
//! - `glb.rs`: [`read_glb`] — a GLB of `skylit bake` back into a scene and
//!   its looks, in the local frame (z up).
//! - `font.rs`: a tiny bitmap font for the labels of the comparison.
//!
//! Light maps are read as a GPU would: bilinear at the hit's interpolated
//! light-map UV, clamped to the edge, so seams and bleeding show. Facade
//! textures are sRGB-decoded to linear and filtered trilinearly at a level
//! of detail from the sample's footprint. Every pixel depends only on its
//! own deterministic samples: the same inputs give the same image whatever
//! the thread count.

mod camera;
mod font;
mod glb;
mod image;
mod looks;
mod shade;
mod trace;

pub use camera::{Camera, Projection};
pub use glb::{read_glb, read_glb_bytes, GlbModel};
pub use image::{decode_image, Decoded, LightMap, Texture, Wrap, MAX_IMAGE_SIDE};
pub use looks::{Light, Looks, TriangleLook};
pub use shade::{Look, RenderSettings, Sun};
pub use trace::{render, render_compare, Image, RenderStats, View};

/// Why an image could not be rendered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// The image has no pixels or is absurdly large.
    #[error("image size {width}x{height}: each side must be 1 to 16384 pixels")]
    BadSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The camera's eye and target are the same point or not finite.
    #[error("camera: eye {eye:?} and target {target:?} must be finite and distinct")]
    BadCamera {
        /// Eye, local metres.
        eye: [f32; 3],
        /// Target, local metres.
        target: [f32; 3],
    },
    /// A field of view outside (0°, 170°).
    #[error("field of view {0}° must be between 0 and 170")]
    BadFov(f32),
    /// The scene has no triangles to frame.
    #[error("the scene has no triangles to look at")]
    EmptyScene,
    /// The looks or the BVH are not parallel to the scene's triangles.
    #[error("{looks} looks and a BVH of {bvh} triangles for {triangles} scene triangles")]
    LooksMismatch {
        /// Looks given.
        looks: usize,
        /// Triangles in the BVH.
        bvh: usize,
        /// Triangles in the scene.
        triangles: usize,
    },
    /// A triangle's look names a texture or light-map page that is not there.
    #[error("triangle {triangle}: its texture or light-map page is missing")]
    BadLook {
        /// Index of the triangle.
        triangle: usize,
    },
    /// A sun outside the sky.
    #[error(
        "sun at azimuth {azimuth_deg}°, elevation {elevation_deg}°: azimuth must be 0 to 360 \
         (clockwise from north), elevation more than 0 and at most 90"
    )]
    BadSun {
        /// Azimuth asked for, degrees.
        azimuth_deg: f32,
        /// Elevation asked for, degrees.
        elevation_deg: f32,
    },
    /// A GLB that cannot be read back (not written by skylit, or broken).
    #[error("{file}: {what}")]
    Glb {
        /// The file.
        file: String,
        /// What is wrong, naming the glTF object (`accessor 3`, `image 1`).
        what: String,
    },
}
