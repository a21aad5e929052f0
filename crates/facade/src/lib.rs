//! Facade texture atlases: the parts of the source images that textured
//! polygons use, cropped and re-packed onto shared colour pages, so that a
//! textured city needs one material per page instead of one per image.
//!
//! In: a [`Scene`] (polygons with their texture and per-corner source
//! coordinates) and [`FacadeOptions`]. Out: a [`FacadeAtlas`] — page sizes,
//! one [`Region`] per group of polygons (crop of one source image and its
//! place on a page), the new texture coordinates of every corner
//! ([`FacadeAtlas::map_uv`]) and the page pixels, painted one page at a time
//! ([`FacadeAtlas::paint_page`]).
//!
//! Map of the crate:
//! - `layout`: footprints, gutters, repeating textures, regions, packing.
//! - `paint`: page pixels from the source images.
//! - `light`: the baked look: page pixels times the light of the surface
//!   point each texel shows ([`FacadeAtlas::bake_light`]).
//! - [`decode`]: PNG / JPEG to 8-bit sRGB RGB, and the page PNG.
//! - [`check`]: how closely the pages reproduce the sources at the texel
//!   centres and the promised mip levels (tests and benchmarks).
//!
//! Gutters and mip levels: a region's crop is its polygons' footprint
//! widened by half a texel of the coarsest promised mip level (bilinear
//! filtering reaches that far), then aligned outward to whole texels of
//! that level, and placed on the page at a position aligned the same way.
//! Every texel of mip levels `0..=mip_levels` of a page is then the same
//! box average of the same source texels as in the source's own mip chain:
//! no neighbour bleeds in at those levels, by construction
//! ([`check::compare_page`] measures it).
//!
//! Repeating textures: a polygon whose coordinates leave 0..1 is unrolled
//! (its crop copies the repeated image); a footprint beyond
//! [`FacadeOptions::unroll_limit`] times the image's area is averaged down
//! by powers of two until it is within it (a brick texture tiled 50 times
//! costs at most twice its texels, at a quarter of its resolution), so
//! repeating images add no draw calls of their own. Only a footprint that
//! 256-fold averaging cannot bring within the limit and a page keeps its
//! texture whole as a repeating material ([`PolygonLook::Repeating`]).
//!
//! Memory: the layout reads each image once to learn its size (one decoded
//! image at a time); painting holds one page (`width × height × 3` bytes,
//! 48 MiB at 4096²) and one decoded source image (at most
//! [`decode::MAX_IMAGE_SIDE`]², 192 MiB; facade photographs are far
//! smaller) plus its file bytes. Nothing grows with the number of images
//! but the layout (about 100 bytes per region and 8 per polygon).

pub mod check;
pub mod decode;
mod layout;
mod light;
mod paint;

use skylit_scene::Scene;

pub use layout::FacadeError;

/// How the facade atlas is laid out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FacadeOptions {
    /// Largest page side, texels; a power of two.
    pub page_side: u32,
    /// Mip levels (1 = half size, 2 = quarter, …) whose texels mix no
    /// neighbouring region; the gutters and alignment grow as 2^levels.
    pub mip_levels: u32,
    /// A polygon with repeating coordinates is unrolled into the atlas while
    /// its footprint is at most this many times its image's area.
    pub unroll_limit: f32,
    /// Finest facade texel kept, metres on the surface; finer sources are
    /// averaged down by powers of two. `None`: the source's density.
    pub facade_texel_m: Option<f32>,
    /// Pages written as JPEG of this quality (1 to 100); `None`: PNG.
    pub jpeg_quality: Option<u8>,
    /// Every polygon gets texels of its own: polygons of one image whose
    /// texture triangles overlap are cropped apart (the image's texels
    /// copied once per polygon) instead of sharing a region. The baked look
    /// needs it, since each texel then carries its own surface's light.
    pub unique_texels: bool,
}

impl Default for FacadeOptions {
    fn default() -> Self {
        FacadeOptions {
            page_side: 4096,
            mip_levels: 2,
            unroll_limit: 2.0,
            facade_texel_m: None,
            jpeg_quality: None,
            unique_texels: false,
        }
    }
}

/// The size of one colour page, texels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PageSize {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
}

/// A crop of one source image, placed on a page.
///
/// Invariant: `src` is aligned to `2^(mip_levels + shrink)` source pixels
/// and `at` to `2^mip_levels` page texels; the region covers
/// `size()` texels at `at` and no other region's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    /// Index into [`Scene::textures`].
    pub texture: u32,
    /// Source pixels `[x0, y0, x1, y1)`, first row on top; may extend past
    /// the image, which then repeats.
    pub src: [i64; 4],
    /// log2 of the source pixels per page texel along each side (0: kept).
    pub shrink: u32,
    /// The page it is on.
    pub page: u32,
    /// Top-left corner on the page, texels.
    pub at: [u32; 2],
}

impl Region {
    /// Width and height on the page, texels.
    pub fn size(&self) -> [u32; 2] {
        [
            ((self.src[2] - self.src[0]) >> self.shrink) as u32,
            ((self.src[3] - self.src[1]) >> self.shrink) as u32,
        ]
    }
}

/// How a polygon's colour reaches the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolygonLook {
    /// No usable texture: its material or semantic colour.
    Untextured,
    /// In the atlas: this region (index into [`FacadeAtlas::regions`]).
    Atlas(u32),
    /// Its texture kept whole as a repeating material.
    Repeating(u32),
}

/// Counts for the run summary and the benchmarks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FacadeStats {
    /// Source images that decoded.
    pub images: usize,
    /// Source images that could not be read or decoded (listed in `problems`).
    pub broken_images: usize,
    /// Texels of the decoded source images.
    pub source_texels: u64,
    /// Polygons in the atlas.
    pub polygons: usize,
    /// Polygons kept on a repeating material.
    pub repeating_polygons: usize,
    /// Texels of the regions, gutters included.
    pub region_texels: u64,
    /// Texels of the pages.
    pub page_texels: u64,
    /// Regions averaged down (by `--facade-texel` or to fit a page).
    pub shrunk_regions: usize,
}

impl FacadeStats {
    /// Share of the page texels that regions cover.
    pub fn occupancy(&self) -> f64 {
        if self.page_texels == 0 {
            return 0.0;
        }
        self.region_texels as f64 / self.page_texels as f64
    }
}

/// The facade atlas of a scene: where every textured polygon's texels went.
#[derive(Debug, Clone)]
pub struct FacadeAtlas {
    /// The options it was laid out with.
    pub options: FacadeOptions,
    /// Colour pages.
    pub pages: Vec<PageSize>,
    /// Regions, in packing order.
    pub regions: Vec<Region>,
    /// Per scene polygon, how it looks.
    pub polygons: Vec<PolygonLook>,
    /// Per scene texture, its decoded size; `None` when unusable.
    pub sizes: Vec<Option<[u32; 2]>>,
    /// What went wrong with which image or polygon (the run goes on).
    pub problems: Vec<String>,
    /// Counts.
    pub stats: FacadeStats,
}

impl FacadeAtlas {
    /// Lays out the atlas: reads every image the scene uses once (one at a
    /// time) for its size, crops and packs. Fails only on invalid options.
    pub fn build(scene: &Scene, options: &FacadeOptions) -> Result<FacadeAtlas, FacadeError> {
        layout::build(scene, options, None)
    }

    /// [`FacadeAtlas::build`], with the pages filled in the order of
    /// `rank` (per scene polygon `(group, rank)`, lower first, `u32::MAX`
    /// last; a packing cluster never spans two groups) instead of tallest
    /// first. Given each polygon's light page and light chart, colour
    /// pages follow light pages: the (colour page, light page) pairs of
    /// the polygons form a staircase, at most colour pages + light pages −
    /// 1 of them (but for regions whose polygons lie on several light
    /// pages), so a GLB needs that many textured materials per surface
    /// type rather than the product.
    pub fn build_in_order(
        scene: &Scene,
        options: &FacadeOptions,
        rank: &[(u32, u32)],
    ) -> Result<FacadeAtlas, FacadeError> {
        layout::build(scene, options, Some(rank))
    }

    /// Whether any polygon is in the atlas.
    pub fn is_empty(&self) -> bool {
        self.regions.is_empty()
    }

    /// The look of scene polygon `polygon`.
    pub fn look(&self, polygon: u32) -> PolygonLook {
        self.polygons
            .get(polygon as usize)
            .copied()
            .unwrap_or(PolygonLook::Untextured)
    }

    /// The page and the page coordinates (glTF: u right, v down, 0..1) of
    /// source coordinates `st` (CityGML / CityJSON: t up) of a polygon in
    /// the atlas; `None` for other polygons. Affine per region, so it maps
    /// interpolated coordinates too.
    pub fn map_uv(&self, polygon: u32, st: [f32; 2]) -> Option<(u32, [f32; 2])> {
        let PolygonLook::Atlas(r) = self.look(polygon) else {
            return None;
        };
        let region = &self.regions[r as usize];
        let [w, h] = self.sizes[region.texture as usize]?;
        let page = self.pages[region.page as usize];
        let f = f64::from(1u32 << region.shrink);
        let x =
            (f64::from(st[0]) * f64::from(w) - region.src[0] as f64) / f + f64::from(region.at[0]);
        let y = ((1.0 - f64::from(st[1])) * f64::from(h) - region.src[1] as f64) / f
            + f64::from(region.at[1]);
        Some((
            region.page,
            [
                (x / f64::from(page.width)) as f32,
                (y / f64::from(page.height)) as f32,
            ],
        ))
    }

    /// The pixels of page `page`, painted from the source images of its
    /// regions, one decoded image at a time; an image that no longer
    /// decodes leaves its regions grey and is named in the returned list.
    pub fn paint_page(&self, scene: &Scene, page: u32) -> (decode::Rgb8, Vec<String>) {
        paint::paint_page(self, scene, page)
    }

    /// Multiplies the painted pixels of page `page` by the light of the
    /// surface point each texel shows: `light(triangle, barycentric)` for
    /// the texel centres inside a triangle of the page's polygons (at least
    /// one texel per triangle), the nearest such value for the other texels
    /// of a region (its gutters), in linear light. The layout should have
    /// been built with [`FacadeOptions::unique_texels`], or polygons
    /// sharing texels share one light.
    pub fn bake_light(
        &self,
        scene: &Scene,
        page: u32,
        pixels: &mut decode::Rgb8,
        light: &dyn Fn(u32, [f64; 3]) -> f32,
    ) {
        light::bake_light(self, scene, page, pixels, light)
    }
}
