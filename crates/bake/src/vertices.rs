//! The per-vertex bake (the paper's section 7.1): AO at triangle corners,
//! written as vertex colour and interpolated by the viewer.
//!
//! City triangles are large, so corner values alone are wrong in between
//! (a wall's foot is dark, its top bright, and a two-triangle wall shows
//! only its corners). With a maximum edge length, a triangle is split 1 → 4
//! at its edge midpoints while an edge is longer than that *and* the AO at
//! the midpoints differs from the mean of the corners by more than the
//! noise — so flat open roofs stay two triangles and canyon walls get
//! detail where the light changes.
//!
//! A corner lies on the polygon's edge, where the neighbouring wall or roof
//! blocks half the sky; the value is taken a little inside the triangle
//! (towards its centroid, at most [`CORNER_INSET_M`]) so that the corner
//! shows the surface, not the crease.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_scene::Scene;
use skylit_visibility::TraceStats;

use crate::ao::AoEngine;
use crate::lightmap::OpenSky;

/// How far a corner's sample point moves into its triangle, metres.
pub const CORNER_INSET_M: f32 = 0.05;

/// Subdivision stops at this depth whatever the edge length (4^8 = 65536
/// triangles from one).
const MAX_DEPTH: u32 = 8;

/// A midpoint whose AO differs from the mean of its edge's ends by more
/// than this (plus twice their standard error) splits the triangle.
const SPLIT_TOLERANCE: f32 = 0.02;

/// One output triangle with AO at its corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexTriangle {
    /// Corners in local metres, wound like the source triangle.
    pub p: [Vec3; 3],
    /// AO at each corner.
    pub ao: [f32; 3],
    /// Index of the source triangle in `Scene::triangles`.
    pub source: u32,
}

/// What a vertex bake did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VertexStats {
    /// Source triangles baked.
    pub source_triangles: u64,
    /// Triangles written (after subdivision).
    pub triangles: u64,
    /// AO estimates made.
    pub samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// Traversal work.
    pub trace: TraceStats,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Bakes AO at the corners of every baked triangle, subdividing down to
/// `max_edge_m` where the light varies. Deterministic: every estimate
/// depends only on its point and normal.
pub fn bake_vertices(
    scene: &Scene,
    engine: &AoEngine,
    max_edge_m: Option<f32>,
    relative: Option<&OpenSky>,
    progress: &(dyn Fn(u64) + Sync),
) -> (Vec<VertexTriangle>, VertexStats) {
    let start = Instant::now();
    let done = AtomicU64::new(0);
    let baked: Vec<u32> = (0..scene.triangles.len() as u32)
        .filter(|&t| scene.is_baked(&scene.triangles[t as usize]))
        .collect();
    let per_triangle: Vec<(Vec<VertexTriangle>, VertexStats)> = baked
        .par_iter()
        .map(|&t| {
            let tri = &scene.triangles[t as usize];
            let n = scene.polygons[tri.polygon as usize].normal;
            let mut stats = VertexStats {
                source_triangles: 1,
                ..VertexStats::default()
            };
            let mut out = Vec::new();
            let mut ctx = Ctx {
                engine,
                relative,
                n,
                centroid: centroid(&tri.p),
                stats: &mut stats,
            };
            let corners = tri.p.map(|p| ctx.ao(p));
            ctx.subdivide(tri.p, corners, t, max_edge_m, 0, &mut out);
            stats.triangles = out.len() as u64;
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if d.is_multiple_of(256) {
                progress(d);
            }
            (out, stats)
        })
        .collect();
    let mut stats = VertexStats::default();
    let mut triangles = Vec::new();
    for (tris, s) in per_triangle {
        stats.source_triangles += s.source_triangles;
        stats.triangles += s.triangles;
        stats.samples += s.samples;
        stats.rays += s.rays;
        stats.trace.merge(s.trace);
        triangles.extend(tris);
    }
    stats.seconds = start.elapsed().as_secs_f64();
    (triangles, stats)
}

fn centroid(p: &[Vec3; 3]) -> Vec3 {
    (p[0] + p[1] + p[2]) / 3.0
}

/// One source triangle's bake: engine, normal, counters.
struct Ctx<'a> {
    engine: &'a AoEngine,
    relative: Option<&'a OpenSky>,
    n: Vec3,
    centroid: Vec3,
    stats: &'a mut VertexStats,
}

/// An AO value with its standard error.
#[derive(Debug, Clone, Copy)]
struct Value {
    ao: f32,
    se: f32,
}

impl Ctx<'_> {
    /// AO at `p`, taken slightly inside the source triangle.
    fn ao(&mut self, p: Vec3) -> Value {
        let to_centre = self.centroid - p;
        let len = to_centre.length();
        let q = if len > 1e-6 {
            p + to_centre * (CORNER_INSET_M.min(0.02 * len) / len)
        } else {
            p
        };
        let e = self
            .engine
            .estimate_counted(q, self.n, &mut self.stats.trace);
        self.stats.samples += 1;
        self.stats.rays += u64::from(e.rays_traced);
        let open = self.relative.map_or(1.0, |o| o.value(self.n).max(1e-3));
        if e.value.is_finite() {
            Value {
                ao: (e.value / open).min(1.0),
                se: e.std_error / open,
            }
        } else {
            Value { ao: 0.0, se: 0.0 }
        }
    }

    /// Splits `p` 1 → 4 while an edge is longer than `max_edge` and the light
    /// varies along it; pushes the leaves.
    fn subdivide(
        &mut self,
        p: [Vec3; 3],
        v: [Value; 3],
        source: u32,
        max_edge: Option<f32>,
        depth: u32,
        out: &mut Vec<VertexTriangle>,
    ) {
        let leaf = VertexTriangle {
            p,
            ao: v.map(|x| x.ao),
            source,
        };
        let Some(max_edge) = max_edge.filter(|m| *m > 0.0) else {
            out.push(leaf);
            return;
        };
        let longest = (0..3)
            .map(|i| (p[(i + 1) % 3] - p[i]).length())
            .fold(0.0f32, f32::max);
        if depth >= MAX_DEPTH || longest <= max_edge {
            out.push(leaf);
            return;
        }
        // AO at the edge midpoints: split only where it departs from linear
        let m = [
            (p[0] + p[1]) * 0.5,
            (p[1] + p[2]) * 0.5,
            (p[2] + p[0]) * 0.5,
        ];
        let mv = m.map(|q| self.ao(q));
        let ends = [(0, 1), (1, 2), (2, 0)];
        let varies = ends.iter().zip(&mv).any(|(&(a, b), mid)| {
            let linear = (v[a].ao + v[b].ao) * 0.5;
            let noise = 2.0 * (v[a].se.max(v[b].se).max(mid.se));
            (mid.ao - linear).abs() > SPLIT_TOLERANCE + noise
        });
        if !varies {
            out.push(leaf);
            return;
        }
        // four children, wound like the parent
        let children = [
            ([p[0], m[0], m[2]], [v[0], mv[0], mv[2]]),
            ([m[0], p[1], m[1]], [mv[0], v[1], mv[1]]),
            ([m[2], m[1], p[2]], [mv[2], mv[1], v[2]]),
            ([m[0], m[1], m[2]], [mv[0], mv[1], mv[2]]),
        ];
        for (cp, cv) in children {
            self.subdivide(cp, cv, source, Some(max_edge), depth + 1, out);
        }
    }
}
