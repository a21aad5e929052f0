//! Atlas stage: the unique light-map parameterization of a [`Scene`] (the
//! paper's section 7).
//!
//! In: a [`Scene`] and [`AtlasOptions`]. Out: an [`Atlas`] — [`Chart`]s
//! (groups of baked triangles projected orthographically onto one plane),
//! packed into square [`Page`]s, with light-map UVs for every baked triangle
//! ([`Atlas::triangle_uv`]) and, on demand, the surface points each texel
//! stands for ([`Atlas::for_each_texel`]).
//!
//! Steps, one module each:
//! - `chart`: group adjacent (near-)coplanar facets of one surface into
//!   charts and give each a plane frame (walls: u horizontal, v up; roofs and
//!   terrain: a minimal-area bounding rectangle, long side along u); unroll
//!   the walls around a building into wall strips (`strip`: [`Piece`]s side
//!   by side).
//! - `texel_size`: choose the texel size that fits the texel budget.
//! - `pack`: skyline bottom-left packing into pages, charts in Morton order
//!   of their building, every chart slot aligned to 4-texel blocks.
//! - `samples`: texel → surface points (conservative, jittered, clipped).
//! - `dilate`: fill gutters so bilinear filtering and mip levels see no black.
//! - `validate`: [`Atlas::assert_no_overlap`] and [`Atlas::stats`].
//!
//! Page texel `(x, y)` is row `y` of a row-major image (row 0 first, as PNG
//! and glTF store them); its centre has UV `((x + 0.5) / width, (y + 0.5) /
//! height)`. Pages are `page_size` squares except the last, the smallest
//! power-of-two square or half square (2:1, 1:2) that holds its charts ([`Page`]).
//!
//! Gutters: each chart sits in a slot with `gutter_texels / 2` texels on every
//! side, slots aligned to [`BLOCK_TEXELS`]. After [`Atlas::dilate_page`],
//! bilinear filtering of mip levels 0 and 1 never reads another chart, and no
//! texel of mip level 2 mixes two charts; `gutter_texels = 8` keeps bilinear
//! filtering of mip level 2 clean too.
//!
//! Memory: the atlas holds nothing per texel — per chart about 150 bytes plus
//! 4 bytes per triangle, and 28 bytes per scene triangle (chart index and
//! UVs). Sample points are generated chart by chart ([`Atlas::for_each_texel`]
//! keeps one row of candidate lists), so a bake needs only its own output per
//! texel (one f32: 64 MiB for a 4096² page).

mod chart;
mod dilate;
mod geom2;
mod pack;
mod samples;
mod strip;
mod texel_size;
mod validate;

pub use chart::{Chart, Piece};
pub use dilate::{dilate, dilate_page_with};
pub use pack::Skyline;
pub use samples::{Sample, TexelRef};
pub use validate::AtlasStats;

use skylit_scene::Scene;

/// Side of the blocks that chart slots are aligned to, in texels: mip level 2
/// of a page then never mixes two charts in one texel.
pub const BLOCK_TEXELS: u32 = 4;

/// How to build the atlas. Stages never choose defaults; [`Default`] holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasOptions {
    /// Texel size in metres; `None` chooses it from `texel_budget`.
    pub texel_size_m: Option<f32>,
    /// Texels the whole bake may use, padding included (automatic texel size).
    pub texel_budget: u64,
    /// Side of a page in texels (a multiple of 4, at least 64).
    pub page_size: u32,
    /// Texels between the content of two charts (half on each side of a slot).
    pub gutter_texels: u32,
    /// Sample points per texel handed to [`Atlas::for_each_texel`].
    pub samples_per_texel: u32,
    /// Most texels a build may lay out (slots, gutters included): the bake's
    /// memory grows with them (`--limit texels=N`).
    pub max_texels: u64,
}

impl Default for AtlasOptions {
    fn default() -> Self {
        AtlasOptions {
            texel_size_m: None,
            texel_budget: DEFAULT_TEXEL_BUDGET,
            page_size: 4096,
            gutter_texels: 4,
            samples_per_texel: 4,
            max_texels: DEFAULT_MAX_TEXELS,
        }
    }
}

/// Texels the automatic texel size aims for by default (8 Mi, padding
/// included): chosen by the time a bake costs. The bench city (1,002
/// buildings) gets 1 m texels, 4.3 M of them covered, whose bake with the
/// default sky sampling takes about 20 s on two cores (`docs/bench/`).
pub const DEFAULT_TEXEL_BUDGET: u64 = 8 * 1024 * 1024;

/// Default [`AtlasOptions::max_texels`]: 256 M texels, 32 times the default
/// budget (a texel bake holds about 40 bytes per texel at its peak, so about
/// 10 GiB).
pub const DEFAULT_MAX_TEXELS: u64 = 256 * 1024 * 1024;

/// Smallest automatic texel size, metres.
pub const MIN_TEXEL_SIZE_M: f32 = 0.1;
/// Largest automatic texel size, metres.
pub const MAX_TEXEL_SIZE_M: f32 = 2.0;

/// Factor by which an automatic texel size grows while the packed pages
/// exceed the budget (each step about 2 % fewer texels).
const PACK_STEP: f32 = 1.01;

/// An atlas page: `page_size` square, except the last one, which is the
/// smallest power-of-two square or half square (2:1 or 1:2) that holds
/// its charts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Page {
    /// Width in texels.
    pub width: u32,
    /// Height in texels (`width`, `width / 2` or `2 width`).
    pub height: u32,
}

impl Page {
    /// A `size × size` page.
    pub fn square(size: u32) -> Page {
        Page {
            width: size,
            height: size,
        }
    }

    /// Texels on the page, `width × height`.
    pub fn texels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Something the atlas survived but the caller should know.
#[derive(Debug, Clone, PartialEq)]
pub enum AtlasWarning {
    /// The automatic texel size left 0.1–2 m; the clamp won over the budget.
    TexelSizeClamped {
        /// The size the budget asked for (metres).
        wanted_m: f32,
        /// The size used (metres).
        used_m: f32,
        /// Texels the bake needs at the used size, padding included.
        texels: u64,
    },
    /// A chart was larger than a page and got a coarser texel size.
    ChartCoarsened {
        /// Index into [`Atlas::charts`].
        chart: u32,
        /// The object the chart belongs to (its id).
        object: String,
        /// The chart's texel size (metres).
        texel_size_m: f32,
    },
    /// Triangles of one chart overlapped in its plane (a folded or
    /// self-overlapping polygon, a duplicated face); the chart was split.
    OverlappingTriangles {
        /// The object's id.
        object: String,
        /// Triangles of the chart before the split.
        triangles: u32,
        /// Charts it became.
        charts: u32,
    },
    /// Triangles of a polygon had non-finite coordinates; they get no texels.
    NonFiniteTriangles {
        /// Index into `Scene::polygons`.
        polygon: u32,
    },
    /// Triangle indices of a polygon pointed outside the scene's triangles.
    BadTriangleRange {
        /// Index into `Scene::polygons`.
        polygon: u32,
    },
}

impl std::fmt::Display for AtlasWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AtlasWarning::TexelSizeClamped {
                wanted_m,
                used_m,
                texels,
            } => write!(
                f,
                "texel size {wanted_m:.3} m would fit the budget; clamped to {used_m:.3} m \
                 ({texels} texels)"
            ),
            AtlasWarning::ChartCoarsened {
                chart,
                object,
                texel_size_m,
            } => write!(
                f,
                "object {object}: chart {chart} larger than a page; texel size {texel_size_m:.3} m"
            ),
            AtlasWarning::OverlappingTriangles {
                object,
                triangles,
                charts,
            } => write!(
                f,
                "object {object}: {triangles} triangles overlap in their plane; split into \
                 {charts} charts"
            ),
            AtlasWarning::NonFiniteTriangles { polygon } => {
                write!(
                    f,
                    "polygon {polygon}: triangles with non-finite coordinates left out"
                )
            }
            AtlasWarning::BadTriangleRange { polygon } => {
                write!(f, "polygon {polygon}: triangle range outside the scene")
            }
        }
    }
}

/// Why no atlas could be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AtlasError {
    /// An option is out of range.
    #[error("{option} {value}: {reason}")]
    InvalidOption {
        /// The option in words, as a user knows it ("texel size").
        option: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: &'static str,
    },
    /// The texel size would need more texels than the cap allows.
    #[error("texel size {texel_size_m} m needs {texels} texels, more than the cap of {limit}; choose a larger --texel-size or raise the cap with --limit texels=N")]
    TooManyTexels {
        /// The texel size asked for.
        texel_size_m: f32,
        /// Texels it needs (slots and gutters).
        texels: u64,
        /// [`AtlasOptions::max_texels`].
        limit: u64,
    },
}

/// The light-map atlas of a scene: charts on pages, and UVs per baked triangle.
///
/// Invariant (checked by [`Atlas::assert_no_overlap`]): every baked triangle
/// belongs to exactly one chart, no texel belongs to two charts, chart slots
/// are aligned to [`BLOCK_TEXELS`] and keep `gutter_texels` between charts.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// The options it was built with.
    pub options: AtlasOptions,
    /// The texel size chosen for the scene (some charts may be coarser).
    pub texel_size_m: f32,
    /// Charts, ordered by page and then packing order.
    pub charts: Vec<Chart>,
    /// Pages.
    pub pages: Vec<Page>,
    /// What the build survived.
    pub warnings: Vec<AtlasWarning>,
    /// Per scene triangle: its chart, or `u32::MAX` when not baked.
    triangle_chart: Vec<u32>,
    /// Per scene triangle: light-map UVs of its corners (zero when not baked).
    uvs: Vec<[[f32; 2]; 3]>,
}

impl Atlas {
    /// Builds charts, chooses the texel size, packs pages and computes UVs.
    pub fn build(scene: &Scene, options: &AtlasOptions) -> Result<Atlas, AtlasError> {
        check_options(options)?;
        let mut warnings = Vec::new();

        // group triangles into charts, sized in metres
        let estimate = texel_size::estimate(scene, options);
        let mut charts = chart::build_charts(scene, options, estimate, &mut warnings);

        // choose one texel size for the scene, coarser ones for giant charts,
        // and pack the chart slots onto pages; with an automatic size, grow it
        // in small steps until the pages fit the budget
        let mut texel_size_m = texel_size::choose(&charts, options, &mut warnings);
        let texels = texel_size::slot_texels(&charts, texel_size_m, options);
        if texels > options.max_texels {
            return Err(AtlasError::TooManyTexels {
                texel_size_m,
                texels,
                limit: options.max_texels,
            });
        }
        let chosen_m = texel_size_m;
        let (charts, pages, chart_warnings) = loop {
            let mut chart_warnings = Vec::new();
            texel_size::apply(
                scene,
                &mut charts,
                texel_size_m,
                options,
                &mut chart_warnings,
            );
            let (packed, pages, old_of_new) = pack::pack(scene, charts.clone(), options);
            let page_texels: u64 = pages.iter().map(|p| p.texels() as u64).sum();
            let done = options.texel_size_m.is_some()
                || page_texels <= options.texel_budget
                || texel_size_m >= MAX_TEXEL_SIZE_M;
            if done {
                // coarsened-chart warnings name charts by their packed index
                let mut new_of_old = vec![0u32; old_of_new.len()];
                for (new, &old) in old_of_new.iter().enumerate() {
                    new_of_old[old as usize] = new as u32;
                }
                for w in &mut chart_warnings {
                    if let AtlasWarning::ChartCoarsened { chart, .. } = w {
                        *chart = new_of_old[*chart as usize];
                    }
                }
                break (packed, pages, chart_warnings);
            }
            texel_size_m = (texel_size_m * PACK_STEP).min(MAX_TEXEL_SIZE_M);
        };
        if texel_size_m != chosen_m {
            // the pages did not fit the budget at the clamped size, so the
            // budget, not the clamp, set the size: the clamp note (a finer
            // size "would fit the budget") is not true
            warnings.retain(|w| {
                !matches!(w, AtlasWarning::TexelSizeClamped { used_m, .. } if *used_m == chosen_m)
            });
        }
        warnings.extend(chart_warnings);

        // light-map UVs and coverage counts
        let mut atlas = Atlas {
            options: options.clone(),
            texel_size_m,
            charts,
            pages,
            warnings,
            triangle_chart: vec![u32::MAX; scene.triangles.len()],
            uvs: vec![[[0.0; 2]; 3]; scene.triangles.len()],
        };
        atlas.compute_uvs(scene);
        for i in 0..atlas.charts.len() {
            let covered = atlas.count_covered(scene, i as u32);
            atlas.charts[i].covered_texels = covered;
        }
        Ok(atlas)
    }

    /// The light-map UVs (normalised 0..1 on the page) of a triangle's corners
    /// and its page; `None` for triangles that are not baked.
    pub fn triangle_uv(&self, triangle: u32) -> Option<(u32, [[f32; 2]; 3])> {
        let chart = *self.triangle_chart.get(triangle as usize)?;
        if chart == u32::MAX {
            return None;
        }
        Some((
            self.charts[chart as usize].page,
            self.uvs[triangle as usize],
        ))
    }

    /// The chart a triangle belongs to; `None` for triangles that are not baked.
    pub fn chart_of(&self, triangle: u32) -> Option<u32> {
        match self.triangle_chart.get(triangle as usize) {
            Some(&c) if c != u32::MAX => Some(c),
            _ => None,
        }
    }

    /// Indices of the charts on a page.
    pub fn charts_on_page(&self, page: u32) -> impl Iterator<Item = u32> + '_ {
        self.charts
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.page == page)
            .map(|(i, _)| i as u32)
    }

    fn compute_uvs(&mut self, scene: &Scene) {
        for (ci, chart) in self.charts.iter().enumerate() {
            let page = self.pages[chart.page as usize];
            let (w, h) = (page.width as f32, page.height as f32);
            for (k, &t) in chart.triangles.iter().enumerate() {
                self.triangle_chart[t as usize] = ci as u32;
                let tri = &scene.triangles[t as usize];
                let mut uv = [[0.0f32; 2]; 3];
                for (j, p) in tri.p.iter().enumerate() {
                    let [x, y] = chart.page_texel_coords(k, *p);
                    uv[j] = [x / w, y / h];
                }
                self.uvs[t as usize] = uv;
            }
        }
    }
}

fn check_options(o: &AtlasOptions) -> Result<(), AtlasError> {
    if o.page_size < 64 || !o.page_size.is_multiple_of(BLOCK_TEXELS) || o.page_size > 1 << 15 {
        return Err(AtlasError::InvalidOption {
            option: "page size",
            value: o.page_size.to_string(),
            reason: "must be a multiple of 4 between 64 and 32768",
        });
    }
    if let Some(t) = o.texel_size_m {
        if !(t.is_finite() && t > 0.0) {
            return Err(AtlasError::InvalidOption {
                option: "texel size",
                value: t.to_string(),
                reason: "must be a positive number of metres",
            });
        }
    }
    if o.texel_budget == 0 {
        return Err(AtlasError::InvalidOption {
            option: "texel budget",
            value: "0".into(),
            reason: "must be positive",
        });
    }
    if o.gutter_texels > o.page_size / 8 {
        return Err(AtlasError::InvalidOption {
            option: "gutter",
            value: o.gutter_texels.to_string(),
            reason: "must be at most an eighth of the page size",
        });
    }
    if o.samples_per_texel == 0 || o.samples_per_texel > 64 {
        return Err(AtlasError::InvalidOption {
            option: "samples per texel",
            value: o.samples_per_texel.to_string(),
            reason: "must be between 1 and 64",
        });
    }
    Ok(())
}
