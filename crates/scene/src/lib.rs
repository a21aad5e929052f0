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
//!
//! - [`load`]: files → [`Scene`] in one call (reader + builder).
//! - [`SceneBuilder`]: the [`skylit_read::ModelSink`] that triangulates
//!   polygons as they stream in (`builder.rs`).
//! - [`LocalFrame`]: origin and CRS; the only f64 → f32 step (`frame.rs`,
//!   `docs/adr/0001-local-frame.md`).

mod builder;
mod frame;

pub use builder::SceneBuilder;
pub use frame::{FrameTransform, LocalFrame};

use std::ops::Range;
use std::path::PathBuf;

use glam::Vec3;
use skylit_read::{
    Diagnostics, Lod, Material, ReadError, ReadOptions, ReadReport, SurfaceType, Texture,
};

/// Why a scene could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// A file could not be read at all (not one broken object: those are
    /// diagnostics). The reader's message already names the file.
    #[error("{source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// What the reader found.
        source: ReadError,
    },
    /// No input file was given.
    #[error("no input files")]
    NoInputs,
}

/// Reads every file into one scene: the first file's header fixes the
/// frame, later files join it (or are skipped with an Error diagnostic when
/// their CRS differs). The scene's diagnostics hold the readers' and the
/// triangulation's; the reports are returned too, one per file.
pub fn load(
    paths: &[PathBuf],
    options: &ReadOptions,
) -> Result<(Scene, Vec<ReadReport>), SceneError> {
    if paths.is_empty() {
        return Err(SceneError::NoInputs);
    }
    let mut builder = SceneBuilder::new();
    let mut reports = Vec::with_capacity(paths.len());
    for path in paths {
        builder.begin_input(path);
        let report = skylit_read::read_path(path, options, &mut builder).map_err(|source| {
            SceneError::Read {
                file: path.clone(),
                source,
            }
        })?;
        builder.merge_diagnostics(report.diagnostics.clone());
        reports.push(report);
    }
    Ok((builder.build(), reports))
}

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
    /// Only occludes: an object of a tile's halo, whose light belongs to
    /// another tile. Its surfaces block rays but get no texels and are not
    /// written ([`Scene::surface_is_baked`]).
    pub occluder_only: bool,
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
    /// Where it is in its input file ([`skylit_read::Polygon::source`]):
    /// the byte offset past its start tag in CityGML, geometry and polygon
    /// index in CityJSON, `None` for polygons made in memory.
    pub source: Option<u64>,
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

    /// The corners of every triangle: the occluders a BVH is built from
    /// (all kept surfaces occlude; ClosureSurface never reached the scene).
    pub fn triangle_corners(&self) -> Vec<[Vec3; 3]> {
        self.triangles.iter().map(|t| t.p).collect()
    }

    /// True when the triangle gets light-map texels (not GroundSurface,
    /// not an occluder-only object).
    pub fn is_baked(&self, triangle: &Triangle) -> bool {
        self.surface_is_baked(self.surface_of(triangle))
    }

    /// True when the surface gets light: a visible kind
    /// ([`SurfaceType::is_baked`]) of an object that is not occluder-only.
    pub fn surface_is_baked(&self, surface: &SceneSurface) -> bool {
        surface.kind.is_baked()
            && !self
                .objects
                .get(surface.object as usize)
                .is_some_and(|o| o.occluder_only)
    }

    /// The object a triangle belongs to.
    pub fn object_of(&self, triangle: &Triangle) -> &SceneObject {
        &self.objects[self.surface_of(triangle).object as usize]
    }

    /// Smallest and largest corner of all triangles in local metres;
    /// `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.triangles.iter().flat_map(|t| t.p);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Checks the table invariants (every index in range, each polygon's
    /// triangle range inside the table and pointing back at it, `uvs`
    /// parallel to `triangles`) and panics with the first broken one. For
    /// tests and debug builds.
    pub fn assert_well_formed(&self) {
        assert_eq!(
            self.uvs.len(),
            self.triangles.len(),
            "uvs parallel to triangles"
        );
        for (i, o) in self.objects.iter().enumerate() {
            assert!(
                (o.input as usize) < self.inputs.len().max(1),
                "object {i}: input out of range"
            );
            if let Some(p) = o.parent {
                assert!(
                    (p as usize) < self.objects.len(),
                    "object {i}: parent out of range"
                );
            }
        }
        for (i, s) in self.surfaces.iter().enumerate() {
            assert!(
                (s.object as usize) < self.objects.len(),
                "surface {i}: object out of range"
            );
            assert!(s.kind.occludes(), "surface {i}: {} kept", s.kind.name());
        }
        for (i, p) in self.polygons.iter().enumerate() {
            assert!(
                (p.surface as usize) < self.surfaces.len(),
                "polygon {i}: surface out of range"
            );
            assert!(
                p.triangles.end as usize <= self.triangles.len(),
                "polygon {i}: triangles out of range"
            );
            for t in p.triangles.clone() {
                assert_eq!(
                    self.triangles[t as usize].polygon as usize, i,
                    "triangle {t}: wrong polygon"
                );
            }
            if let Some(m) = p.material {
                assert!(
                    (m as usize) < self.materials.len(),
                    "polygon {i}: material out of range"
                );
            }
            if let Some(t) = p.texture {
                assert!(
                    (t as usize) < self.textures.len(),
                    "polygon {i}: texture out of range"
                );
            }
        }
        for (i, t) in self.triangles.iter().enumerate() {
            assert!(
                (t.polygon as usize) < self.polygons.len(),
                "triangle {i}: polygon out of range"
            );
            assert!(
                t.p.iter().all(|p| p.is_finite()),
                "triangle {i}: not finite"
            );
        }
    }
}
