//! Texel → surface points.
//!
//! A texel is covered when its square footprint touches one of its chart's
//! triangles (a conservative raster: texels on polygon edges are covered, so
//! bilinear filtering at an edge never reads an unbaked texel). Each covered
//! texel gets `samples_per_texel` points: the texel centre for one sample,
//! else stratified jittered points (seed from page and texel coordinates).
//! Points outside the chart's polygons move to the nearest point of the
//! triangles touching the texel. Points are generated chart by chart, on
//! demand: nothing per texel is stored in the atlas.

use glam::{Vec2, Vec3};
use skylit_geom::hash::{splitmix64, unit_f32};
use skylit_scene::Scene;

use crate::geom2::{barycentric, closest_on_triangle};
use crate::Atlas;

/// A texel of a page.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TexelRef {
    /// Page index.
    pub page: u32,
    /// Column (0 = left).
    pub x: u32,
    /// Row (0 = first row of the image).
    pub y: u32,
}

/// A point a texel stands for, on one of its chart's triangles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Point in local metres, on the triangle.
    pub p: Vec3,
    /// Unit normal of the triangle (the side it faces).
    pub n: Vec3,
    /// Index into `Scene::triangles`.
    pub triangle: u32,
}

/// A chart's triangle in chart texel coordinates, with its 3D corners.
struct Tri {
    index: u32,
    t2: [Vec2; 3],
    p: [Vec3; 3],
    n: Vec3,
    lo: Vec2,
    hi: Vec2,
}

/// A hash of texel coordinates and sample number to two numbers in [0, 1).
fn jitter(page: u32, x: u32, y: u32, k: u32) -> Vec2 {
    let h = splitmix64((page as u64) << 48 ^ (x as u64) << 32 ^ (y as u64) << 8 ^ k as u64);
    Vec2::new(unit_f32(h), unit_f32(h << 24))
}

impl Atlas {
    /// Calls `f` once per covered texel of `chart`, row by row, with the
    /// texel's sample points. Memory: one row of candidate lists; callers run
    /// charts in parallel.
    pub fn for_each_texel<F: FnMut(TexelRef, &[Sample])>(
        &self,
        scene: &Scene,
        chart: u32,
        mut f: F,
    ) {
        let n = self.options.samples_per_texel;
        let mut samples = Vec::with_capacity(n as usize);
        let page = self.charts[chart as usize].page;
        let off = self.charts[chart as usize].offset;
        self.visit(scene, chart, |x, y, tris, cands| {
            let t = TexelRef {
                page,
                x: off[0] + x,
                y: off[1] + y,
            };
            samples.clear();
            let s = (n as f32).sqrt().ceil() as u32;
            for k in 0..n {
                let q = if n == 1 {
                    Vec2::new(x as f32 + 0.5, y as f32 + 0.5)
                } else {
                    let j = jitter(page, t.x, t.y, k);
                    let cell = Vec2::new((k % s) as f32, (k / s) as f32);
                    Vec2::new(x as f32, y as f32) + (cell + j) / s as f32
                };
                samples.push(sample_at(tris, cands, q));
            }
            f(t, &samples);
        });
    }

    /// Calls `f` once per covered texel of `chart` (page coordinates), without
    /// samples, row by row.
    pub fn for_each_covered_texel<F: FnMut(TexelRef)>(&self, scene: &Scene, chart: u32, mut f: F) {
        let c = &self.charts[chart as usize];
        let (page, off) = (c.page, c.offset);
        self.for_each_covered_span(scene, chart, |y, x0, x1| {
            for x in x0..=x1 {
                f(TexelRef {
                    page,
                    x: off[0] + x,
                    y: off[1] + y,
                });
            }
        });
    }

    /// The covered texels of a page, row-major (`width × height`).
    pub fn coverage(&self, scene: &Scene, page: u32) -> Vec<bool> {
        let p = self.pages[page as usize];
        let mut mask = vec![false; p.texels()];
        for c in self.charts_on_page(page) {
            self.for_each_covered_texel(scene, c, |t| {
                mask[t.y as usize * p.width as usize + t.x as usize] = true;
            });
        }
        mask
    }

    pub(crate) fn count_covered(&self, scene: &Scene, chart: u32) -> u32 {
        let mut n = 0;
        self.for_each_covered_span(scene, chart, |_, x0, x1| n += x1 - x0 + 1);
        n
    }

    /// Calls `f(y, x0, x1)` for each run of covered chart texels of each row,
    /// runs disjoint and left to right.
    fn for_each_covered_span<F: FnMut(u32, u32, u32)>(&self, scene: &Scene, chart: u32, mut f: F) {
        let mut spans: Vec<(u32, u32)> = Vec::new();
        self.sweep_rows(scene, chart, |y, _, hits| {
            spans.clear();
            spans.extend(hits.iter().map(|h| (h.0, h.1)));
            spans.sort_unstable();
            let mut run: Option<(u32, u32)> = None;
            for &(x0, x1) in &spans {
                match &mut run {
                    Some((_, e)) if x0 <= *e + 1 => *e = (*e).max(x1),
                    _ => {
                        if let Some((a, b)) = run {
                            f(y, a, b);
                        }
                        run = Some((x0, x1));
                    }
                }
            }
            if let Some((a, b)) = run {
                f(y, a, b);
            }
        });
    }

    /// Calls `f(x, y, tris, candidates)` per covered chart texel, candidates
    /// being the triangles touching it.
    fn visit<F: FnMut(u32, u32, &[Tri], &[u32])>(&self, scene: &Scene, chart: u32, mut f: F) {
        let mut hits: Vec<(u32, u32)> = Vec::new();
        let mut cands: Vec<u32> = Vec::new();
        self.sweep_rows(scene, chart, |y, tris, spans| {
            hits.clear();
            for &(x0, x1, ti) in spans {
                hits.extend((x0..=x1).map(|x| (x, ti)));
            }
            hits.sort_unstable();
            let mut k = 0;
            while k < hits.len() {
                let x = hits[k].0;
                cands.clear();
                while k < hits.len() && hits[k].0 == x {
                    cands.push(hits[k].1);
                    k += 1;
                }
                f(x, y, tris, &cands);
            }
        });
    }

    /// Row-by-row raster of a chart: calls `f(y, tris, spans)` per row with
    /// the span `(x0, x1, triangle)` of texels each triangle touches.
    fn sweep_rows<F: FnMut(u32, &[Tri], &[(u32, u32, u32)])>(
        &self,
        scene: &Scene,
        chart: u32,
        mut f: F,
    ) {
        let c = &self.charts[chart as usize];
        // prepare the triangles in chart texel coordinates, sorted by lowest row
        let mut tris: Vec<Tri> = c
            .triangles
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let tri = &scene.triangles[i as usize];
                let t2 = tri.p.map(|p| c.chart_texel_coords(k, p));
                let poly_n = scene.polygons[tri.polygon as usize].normal;
                let g = (tri.p[1] - tri.p[0]).cross(tri.p[2] - tri.p[0]);
                let n = match g.try_normalize() {
                    Some(g) if g.dot(poly_n) >= 0.0 || !poly_n.is_finite() => g,
                    _ => poly_n.try_normalize().unwrap_or(c.normal),
                };
                Tri {
                    index: i,
                    lo: t2[0].min(t2[1]).min(t2[2]),
                    hi: t2[0].max(t2[1]).max(t2[2]),
                    t2,
                    p: tri.p,
                    n,
                }
            })
            .collect();
        tris.sort_by(|a, b| a.lo.y.total_cmp(&b.lo.y).then(a.index.cmp(&b.index)));
        let (w, h) = (c.size[0], c.size[1]);
        let mut next = 0;
        let mut active: Vec<u32> = Vec::new();
        let mut spans: Vec<(u32, u32, u32)> = Vec::new();
        for y in 0..h {
            let (ylo, yhi) = (y as f32, y as f32 + 1.0);
            while next < tris.len() && tris[next].lo.y <= yhi {
                active.push(next as u32);
                next += 1;
            }
            active.retain(|&t| tris[t as usize].hi.y >= ylo);
            spans.clear();
            for &ti in &active {
                if let Some((x0, x1)) = row_span(&tris[ti as usize].t2, ylo, yhi, w) {
                    spans.push((x0, x1, ti));
                }
            }
            if !spans.is_empty() {
                f(y, &tris, &spans);
            }
        }
    }
}

/// The texels `x0..=x1` of row strip `[ylo, yhi]` that triangle `t` touches
/// (closed sets: touching an edge counts), clipped to `0..w`. Exact: the
/// triangle's part in the strip is convex, so it touches a texel of the row
/// exactly when its x-range meets the texel's.
fn row_span(t: &[Vec2; 3], ylo: f32, yhi: f32, w: u32) -> Option<(u32, u32)> {
    let (mut xmin, mut xmax) = (f32::INFINITY, f32::NEG_INFINITY);
    for i in 0..3 {
        let (a, b) = (t[i], t[(i + 1) % 3]);
        if a.y >= ylo && a.y <= yhi {
            xmin = xmin.min(a.x);
            xmax = xmax.max(a.x);
        }
        for yl in [ylo, yhi] {
            if (a.y - yl) * (b.y - yl) < 0.0 {
                let x = a.x + (b.x - a.x) * (yl - a.y) / (b.y - a.y);
                xmin = xmin.min(x);
                xmax = xmax.max(x);
            }
        }
    }
    if xmin > xmax {
        return None;
    }
    let x0 = (xmin.ceil() - 1.0).max(0.0) as u32;
    let x1 = (xmax.floor().max(0.0) as u32).min(w - 1);
    (x0 <= x1).then_some((x0, x1))
}

/// The sample for chart texel point `q`: on the candidate containing it, else
/// the nearest point of the candidates.
fn sample_at(tris: &[Tri], cands: &[u32], q: Vec2) -> Sample {
    let lift = |t: &Tri, w: [f32; 3]| Sample {
        p: t.p[0] * w[0] + t.p[1] * w[1] + t.p[2] * w[2],
        n: t.n,
        triangle: t.index,
    };
    for &ci in cands {
        let t = &tris[ci as usize];
        if let Some(w) = barycentric(&t.t2, q) {
            if w.iter().all(|&x| x >= -1e-6) {
                return lift(t, w.map(|x| x.max(0.0)));
            }
        }
    }
    let mut best: Option<(f32, &Tri, [f32; 3])> = None;
    for &ci in cands {
        let t = &tris[ci as usize];
        let (w, d2) = closest_on_triangle(&t.t2, q);
        if best.is_none_or(|b| d2 < b.0) {
            best = Some((d2, t, w));
        }
    }
    let (_, t, w) = best.expect("a covered texel has a candidate");
    lift(t, w)
}
