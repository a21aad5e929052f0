//! The atlas validator ([`Atlas::assert_no_overlap`]) and summary figures
//! ([`Atlas::stats`]).

use skylit_scene::Scene;

use crate::texel_size::slot_side;
use crate::{Atlas, BLOCK_TEXELS};

/// Summary figures of an atlas.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasStats {
    /// Pages.
    pub pages: u32,
    /// Texels of all pages.
    pub page_texels: u64,
    /// Charts.
    pub charts: u32,
    /// Texels covered by charts (their footprint touches a triangle).
    pub covered_texels: u64,
    /// Texels of all chart slots (chart rectangle, gutter, block rounding).
    pub slot_texels: u64,
    /// `covered_texels / page_texels`: how much of the pages carries light.
    pub utilisation: f64,
    /// `slot_texels / page_texels`: how well the packer filled the pages.
    pub slot_utilisation: f64,
    /// The scene's texel size (metres).
    pub texel_size_m: f32,
    /// Charts that got a coarser texel size than the scene's.
    pub coarsened_charts: u32,
}

impl Atlas {
    /// Summary figures: pages, utilisation, charts, texels, texel size.
    pub fn stats(&self) -> AtlasStats {
        let page_texels: u64 = self.pages.iter().map(|p| p.texels() as u64).sum();
        let covered: u64 = self.charts.iter().map(|c| c.covered_texels as u64).sum();
        let slots: u64 = self
            .charts
            .iter()
            .map(|c| c.slot[2] as u64 * c.slot[3] as u64)
            .sum();
        let frac = |x: u64| {
            if page_texels == 0 {
                0.0
            } else {
                x as f64 / page_texels as f64
            }
        };
        AtlasStats {
            pages: self.pages.len() as u32,
            page_texels,
            charts: self.charts.len() as u32,
            covered_texels: covered,
            slot_texels: slots,
            utilisation: frac(covered),
            slot_utilisation: frac(slots),
            texel_size_m: self.texel_size_m,
            coarsened_charts: self
                .charts
                .iter()
                .filter(|c| c.texel_size_m > self.texel_size_m)
                .count() as u32,
        }
    }

    /// Panics unless the atlas is a unique parameterization of `scene`'s baked
    /// triangles: each baked triangle (with finite corners) in exactly one
    /// chart and no other
    /// triangle in any; slots block aligned, inside their page and disjoint;
    /// every chart at least half a gutter from its slot's edges (so
    /// `gutter_texels` between charts); every baked triangle's UVs inside its
    /// chart; and no two triangles of a chart covering the same texel centre.
    pub fn assert_no_overlap(&self, scene: &Scene) {
        let g = self.options.gutter_texels;

        // every baked triangle in exactly one chart, nothing else in any
        let mut owner = vec![u32::MAX; scene.triangles.len()];
        for (ci, c) in self.charts.iter().enumerate() {
            for (k, &t) in c.triangles.iter().enumerate() {
                assert!(
                    owner[t as usize] == u32::MAX,
                    "triangle {t} in charts {} and {ci}",
                    owner[t as usize]
                );
                owner[t as usize] = ci as u32;
                let tri = &scene.triangles[t as usize];
                assert!(
                    scene.is_baked(tri),
                    "triangle {t} of chart {ci} is not baked"
                );
                let surface = scene.polygons[tri.polygon as usize].surface;
                assert_eq!(
                    scene.surfaces[surface as usize].object, c.object,
                    "triangle {t} of chart {ci} from another object"
                );
                assert_eq!(
                    surface,
                    c.piece_of(k).surface,
                    "triangle {t} of chart {ci} from another surface"
                );
            }
        }
        for (t, tri) in scene.triangles.iter().enumerate() {
            // triangles with non-finite corners are left out (with a warning)
            if scene.is_baked(tri) && tri.p.iter().all(|p| p.is_finite()) {
                assert!(owner[t] != u32::MAX, "baked triangle {t} in no chart");
            }
        }
        assert_eq!(
            owner, self.triangle_chart,
            "triangle → chart table out of date"
        );

        // slots: aligned, inside the page, chart inside slot with margins
        for (ci, c) in self.charts.iter().enumerate() {
            let page = self.pages[c.page as usize];
            let [x, y, w, h] = c.slot;
            assert!(
                [x, y, w, h].iter().all(|v| v % BLOCK_TEXELS == 0),
                "chart {ci}: slot {:?} not aligned to {BLOCK_TEXELS}-texel blocks",
                c.slot
            );
            assert!(
                x + w <= page.width && y + h <= page.height,
                "chart {ci}: slot outside page"
            );
            assert_eq!(w, slot_side(c.size[0], g), "chart {ci}: slot width");
            assert_eq!(h, slot_side(c.size[1], g), "chart {ci}: slot height");
            assert!(
                c.offset[0] >= x + g / 2 && c.offset[1] >= y + g / 2,
                "chart {ci}: gutter before the chart too narrow"
            );
            assert!(
                c.offset[0] + c.size[0] + g.div_ceil(2) <= x + w
                    && c.offset[1] + c.size[1] + g.div_ceil(2) <= y + h,
                "chart {ci}: gutter after the chart too narrow"
            );
        }

        // slots disjoint, per page: sweep over x
        let mut by_page: Vec<Vec<usize>> = vec![Vec::new(); self.pages.len()];
        for (ci, c) in self.charts.iter().enumerate() {
            by_page[c.page as usize].push(ci);
        }
        for list in &mut by_page {
            list.sort_by_key(|&i| self.charts[i].slot[0]);
            let mut open: Vec<usize> = Vec::new();
            for &i in list.iter() {
                let a = self.charts[i].slot;
                open.retain(|&j| {
                    let b = self.charts[j].slot;
                    b[0] + b[2] > a[0]
                });
                for &j in &open {
                    let b = self.charts[j].slot;
                    let overlap_y = a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
                    assert!(
                        !overlap_y,
                        "slots of charts {i} and {j} overlap: {a:?} {b:?}"
                    );
                }
                open.push(i);
            }
        }

        // UVs inside their chart, and no texel centre inside two triangles
        for (ci, c) in self.charts.iter().enumerate() {
            let page = self.pages[c.page as usize];
            let (pw, ph) = (page.width as f32, page.height as f32);
            // f32 local coordinates of a few km carry ~0.1 mm of rounding
            let eps = 1e-2;
            let (x0, y0) = (c.offset[0] as f32, c.offset[1] as f32);
            let (x1, y1) = (x0 + c.size[0] as f32, y0 + c.size[1] as f32);
            for &t in &c.triangles {
                let (page, uv) = self.triangle_uv(t).expect("baked triangle has UVs");
                assert_eq!(page, c.page);
                for [u, v] in uv {
                    let (px, py) = (u * pw, v * ph);
                    assert!(
                        px >= x0 + 0.5 - eps && px <= x1 + eps,
                        "triangle {t}: u {px} outside chart {ci} [{x0}, {x1}]"
                    );
                    assert!(
                        py >= y0 + 0.5 - eps && py <= y1 + eps,
                        "triangle {t}: v {py} outside chart {ci} [{y0}, {y1}]"
                    );
                }
            }
            self.assert_chart_injective(scene, ci);
        }
    }

    /// No texel centre strictly inside two triangles of one chart.
    fn assert_chart_injective(&self, scene: &Scene, ci: usize) {
        let c = &self.charts[ci];
        let (w, h) = (c.size[0] as usize, c.size[1] as usize);
        let mut hits = vec![u32::MAX; w * h];
        for (k, &t) in c.triangles.iter().enumerate() {
            let q = scene.triangles[t as usize]
                .p
                .map(|p| c.chart_texel_coords(k, p));
            let d = crate::geom2::cross2(q[0], q[1], q[2]);
            if d.abs() < 1e-6 {
                continue;
            }
            let lo = q[0].min(q[1]).min(q[2]);
            let hi = q[0].max(q[1]).max(q[2]);
            let xs = (lo.x - 0.5).ceil().max(0.0) as usize
                ..=((hi.x - 0.5).floor().max(0.0) as usize).min(w - 1);
            let ys = (lo.y - 0.5).ceil().max(0.0) as usize
                ..=((hi.y - 0.5).floor().max(0.0) as usize).min(h - 1);
            for y in ys {
                for x in xs.clone() {
                    let p = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let Some(b) = crate::geom2::barycentric(&q, p) else {
                        continue;
                    };
                    // strictly inside, by a margin: shared edges are not overlaps
                    if b.iter().all(|&v| v > 1e-3) {
                        let other = hits[y * w + x];
                        assert!(
                            other == u32::MAX,
                            "chart {ci}: triangles {other} and {t} cover texel ({x}, {y})"
                        );
                        hits[y * w + x] = t;
                    }
                }
            }
        }
    }
}
