//! The look stage: renders a baked scene to an image on the CPU, with and
//! without its sky light.
//!
//! In: a [`View`] — the [`skylit_scene::Scene`], its [`skylit_atlas::Atlas`],
//! the baked [`skylit_bake::lightmap::LightMaps`], the BVH of all scene
//! triangles and one linear base colour per triangle — plus a [`Camera`] and
//! [`RenderSettings`]. Out: an [`Image`] of linear RGB pixels (the caller
//! encodes it, e.g. as an sRGB PNG) and [`RenderStats`].
//!
//! - `camera.rs`: [`Camera`] — perspective look-at, the automatic oblique
//!   view from the south-west, the plan view; [`Camera::project`] maps
//!   local points to pixels (tests use it to find known places).
//! - `shade.rs`: [`Look`], [`Sun`], [`RenderSettings`] and the shading
//!   formula `base × (ambient × A + sun × max(0, n·s) × V_sun)`.
//! - `trace.rs`: [`render`] and [`render_compare`] — primary rays (nearest
//!   hit), jittered samples per pixel, rows in parallel.
//! - `font.rs`: a tiny bitmap font for the labels of the comparison.
//!
//! Light maps are read as a GPU would: [`LightMaps::sample_bilinear`] at the
//! hit's interpolated light-map UV, so seams and bleeding show. Every pixel
//! depends only on its own deterministic samples: the same inputs give the
//! same image whatever the thread count.
//!
//! [`LightMaps::sample_bilinear`]: skylit_bake::lightmap::LightMaps::sample_bilinear

mod camera;
mod font;
mod shade;
mod trace;

pub use camera::{Camera, Projection};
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
    /// `base_colours` is not parallel to the scene's triangles.
    #[error("{colours} base colours for {triangles} triangles")]
    ColoursMismatch {
        /// Colours given.
        colours: usize,
        /// Triangles in the scene.
        triangles: usize,
    },
}
