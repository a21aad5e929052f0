//! Turns a city model into a [`Scene`]: f32 triangles in a [`LocalFrame`],
//! each tied to its polygon, surface and object.
//!
//! In: the reader's stream ([`skylit_read::ModelSink`] calls), one or more
//! files. Out: a [`Scene`] with flat tables (objects → surfaces → polygons →
//! triangles, each child naming its parent by index), the materials and
//! textures, and the diagnostics of reading and triangulating.
//!
//! Only surfaces that occlude are kept (ClosureSurface and interior surfaces
//! are counted and dropped); `SurfaceType::is_baked` tells which of the kept
//! ones get light.

mod frame;

pub use frame::LocalFrame;

use std::ops::Range;

use glam::Vec3;
use skylit_read::{Diagnostics, Lod, Material, SurfaceType, Texture};

/// A city object of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// gml:id or CityJSON key.
    pub id: String,
    /// Type name as the standards spell it ("Building", "TINRelief", …).
    pub kind: String,
    /// Index of the parent object in [`Scene::objects`], for nested objects.
    pub parent: Option<u32>,
    /// Index of the input file in [`Scene::inputs`].
    pub input: u32,
}

/// A surface of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSurface {
    /// Index into [`Scene::objects`].
    pub object: u32,
    /// gml:id of the thematic surface, if any.
    pub id: Option<String>,
    /// Semantic type.
    pub kind: SurfaceType,
    /// LoD of its geometry.
    pub lod: Lod,
}

/// A polygon of the scene, triangulated.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenePolygon {
    /// Index into [`Scene::surfaces`].
    pub surface: u32,
    /// gml:id of the polygon, if any.
    pub id: Option<String>,
    /// Unit normal (Newell) in the local frame; the side the polygon faces.
    pub normal: Vec3,
    /// Index into [`Scene::materials`].
    pub material: Option<u32>,
    /// Index into [`Scene::textures`]; then [`Scene::uvs`] holds coordinates.
    pub texture: Option<u32>,
    /// Its triangles: a contiguous range of [`Scene::triangles`].
    pub triangles: Range<u32>,
}

/// One triangle in the local frame, counter-clockwise seen from the side its
/// polygon faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Corners in local metres (east, north, up).
    pub p: [Vec3; 3],
    /// Index into [`Scene::polygons`].
    pub polygon: u32,
}

/// The whole scene: one local frame, flat tables.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The f64 origin and CRS; the only place coordinates become f32.
    pub frame: LocalFrame,
    /// The input files, in the order given.
    pub inputs: Vec<std::path::PathBuf>,
    /// City objects.
    pub objects: Vec<SceneObject>,
    /// Surfaces.
    pub surfaces: Vec<SceneSurface>,
    /// Polygons.
    pub polygons: Vec<ScenePolygon>,
    /// Triangles of all occluding surfaces.
    pub triangles: Vec<Triangle>,
    /// Original texture coordinates per triangle corner, parallel to
    /// `triangles`; `[[0,0];3]` where the polygon has no texture.
    pub uvs: Vec<[[f32; 2]; 3]>,
    /// Materials from all inputs.
    pub materials: Vec<Material>,
    /// Textures from all inputs.
    pub textures: Vec<Texture>,
    /// Everything skipped or repaired while reading and triangulating.
    pub diagnostics: Diagnostics,
}

impl Scene {
    /// The surface a triangle belongs to.
    pub fn surface_of(&self, triangle: &Triangle) -> &SceneSurface {
        &self.surfaces[self.polygons[triangle.polygon as usize].surface as usize]
    }

    /// True when the triangle gets light-map texels (not GroundSurface).
    pub fn is_baked(&self, triangle: &Triangle) -> bool {
        self.surface_of(triangle).kind.is_baked()
    }
}
