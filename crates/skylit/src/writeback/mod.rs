//! Writing the baked light back into the city model it came from
//! (`skylit bake --format citygml` / `cityjson`): the light-map pages as an
//! appearance theme (texture coordinates per ring) and the area-weighted
//! mean sky view as an attribute per surface and per city object.
//!
//! - [`Light`]: what every writer needs from a bake: per scene polygon its
//!   chart (so each ring vertex gets its light-map coordinate), per
//!   surface and per object the mean of its texels.
//! - `citygml`: a streamed copy of a CityGML file with the appearance,
//!   the attributes and the missing ring / polygon ids inserted (ADR 0014).
//! - `cityjson`: a copy of a CityJSON document (member by member) or
//!   CityJSONSeq (line by line) with textures, texture vertices, texture
//!   values and attributes inserted.

mod citygml;
mod cityjson;

pub use citygml::{write_citygml, CityGmlReport};
pub use cityjson::{write_cityjson, CityJsonReport};

use std::path::PathBuf;

use glam::{DVec3, Vec3};
use skylit_atlas::Atlas;
use skylit_bake::lightmap::LightMaps;
use skylit_scene::Scene;

/// The generic attribute name of the mean sky view, on surfaces and objects.
pub const ATTRIBUTE: &str = "skylit_sky_view";

/// Why the light could not be written into a model.
#[derive(Debug, thiserror::Error)]
pub enum WriteBackError {
    /// The input is not well-formed where the copy reads it.
    #[error("{file}:{line}: {message}")]
    Malformed {
        /// The input.
        file: PathBuf,
        /// 1-based line.
        line: u64,
        /// What the XML parser found.
        message: String,
    },
    /// The input cannot take the light as asked.
    #[error("{file}: {message}")]
    Unsupported {
        /// The input.
        file: PathBuf,
        /// What is in the way.
        message: String,
    },
    /// Reading the input or writing the copy failed.
    #[error("{file}: {source}")]
    Io {
        /// The file read or written.
        file: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

/// Where a scene polygon's light is: its chart, and the index in the
/// chart's triangle list of one of its triangles (which tells the piece of
/// a wall strip).
#[derive(Debug, Clone, Copy, PartialEq)]
struct PolygonChart {
    chart: u32,
    k: u32,
}

/// What a writer needs from a texel bake, computed once.
///
/// Invariant: `polygon_chart[p]` is `Some` only when every triangle of
/// polygon `p` lies in that one chart (building polygons always do; a
/// relief polygon of many triangles may be cut over several charts and is
/// then not textured).
pub struct Light<'a> {
    scene: &'a Scene,
    atlas: &'a Atlas,
    polygon_chart: Vec<Option<PolygonChart>>,
    /// Area-weighted mean light per scene surface; `None` without texels.
    pub surface_mean: Vec<Option<f64>>,
    /// The same over every baked surface of the object.
    pub object_mean: Vec<Option<f64>>,
    /// Baked polygons whose triangles lie in more than one chart.
    pub split_polygons: usize,
}

impl<'a> Light<'a> {
    /// Charts per polygon and the means per surface and object: per chart
    /// the mean of its covered texels, weighted by the chart's area (the
    /// weighting of the GLB's per-object `sky_view`).
    pub fn new(scene: &'a Scene, atlas: &'a Atlas, maps: &LightMaps) -> Light<'a> {
        // which chart (and which entry of it) each triangle is in
        let mut tri_k = vec![u32::MAX; scene.triangles.len()];
        for chart in &atlas.charts {
            for (k, &t) in chart.triangles.iter().enumerate() {
                tri_k[t as usize] = k as u32;
            }
        }
        let mut split_polygons = 0;
        let polygon_chart = scene
            .polygons
            .iter()
            .map(|p| {
                let first = p.triangles.start;
                let chart = atlas.chart_of(first)?;
                if p.triangles
                    .clone()
                    .any(|t| atlas.chart_of(t) != Some(chart))
                {
                    split_polygons += 1;
                    return None;
                }
                Some(PolygonChart {
                    chart,
                    k: tri_k[first as usize],
                })
            })
            .collect();

        // per chart: mean of its texels, its area
        let mut surface_sum = vec![(0.0f64, 0.0f64); scene.surfaces.len()];
        let mut object_sum = vec![(0.0f64, 0.0f64); scene.objects.len()];
        for (ci, chart) in atlas.charts.iter().enumerate() {
            let Some(page) = maps.pages.get(chart.page as usize) else {
                continue;
            };
            let (mut sum, mut count) = (0.0f64, 0u64);
            atlas.for_each_covered_texel(scene, ci as u32, |t| {
                sum += f64::from(page.values[(t.y * page.width + t.x) as usize]);
                count += 1;
            });
            if count == 0 {
                continue;
            }
            let mean = sum / count as f64;
            let area: f64 = chart
                .triangles
                .iter()
                .map(|&t| {
                    let p = scene.triangles[t as usize].p;
                    f64::from((p[1] - p[0]).cross(p[2] - p[0]).length()) * 0.5
                })
                .sum();
            let s = &mut surface_sum[chart.surface as usize];
            s.0 += area * mean;
            s.1 += area;
            let o = &mut object_sum[chart.object as usize];
            o.0 += area * mean;
            o.1 += area;
        }
        let mean = |(sum, area): (f64, f64)| (area > 0.0).then(|| sum / area);
        Light {
            scene,
            atlas,
            polygon_chart,
            surface_mean: surface_sum.into_iter().map(mean).collect(),
            object_mean: object_sum.into_iter().map(mean).collect(),
            split_polygons,
        }
    }

    /// The light-map page of a scene polygon, when it has one chart.
    pub fn page_of(&self, polygon: u32) -> Option<u32> {
        let pc = self.polygon_chart.get(polygon as usize).copied()??;
        Some(self.atlas.charts[pc.chart as usize].page)
    }

    /// Texture coordinates of a point of the polygon (source CRS) on its
    /// page, as CityGML and CityJSON write them: s to the right, t up from
    /// the image's bottom row (the atlas counts rows from the top).
    pub fn texture_coordinates(&self, polygon: u32, p_source: DVec3) -> Option<[f64; 2]> {
        let pc = self.polygon_chart.get(polygon as usize).copied()??;
        let chart = &self.atlas.charts[pc.chart as usize];
        let page = &self.atlas.pages[chart.page as usize];
        let p_local: Vec3 = self.scene.frame.to_local(p_source);
        let [x, y] = chart.page_texel_coords(pc.k as usize, p_local);
        Some([
            f64::from(x) / f64::from(page.width),
            1.0 - f64::from(y) / f64::from(page.height),
        ])
    }
}

/// `name` as a relative URI: every byte outside the unreserved set
/// (`A-Z a-z 0-9 - . _ ~`) percent-encoded.
pub fn uri_escape(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// `text` for XML character data and attribute values.
pub(crate) fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}
