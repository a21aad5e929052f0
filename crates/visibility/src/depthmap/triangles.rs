//! The job's occluders in runs of [`RUN`] consecutive triangles, each run
//! with its box, made once per job: a direction projects a run's box and
//! draws its triangles only if the box may rise above a point of the image
//! ([`BlockImage::may_rise`]). Scenes keep a surface's triangles together,
//! so runs are compact; in a city most triangles of a direction lie below
//! every point near them, and the runs let the direction skip them
//! without projecting them one by one.

use glam::Vec3;

use super::image::BlockImage;
use super::params::{project, DepthMapParams};

/// Triangles per run.
const RUN: usize = 8;

/// The job's finite triangles and the boxes of their runs.
pub(super) struct Triangles {
    /// Triangles with finite corners, in the job's order.
    tris: Vec<[Vec3; 3]>,
    /// Per run of [`RUN`] triangles: the corners' box.
    boxes: Vec<(Vec3, Vec3)>,
}

impl Triangles {
    /// Groups the job's triangles.
    pub fn new(triangles: &[[Vec3; 3]]) -> Triangles {
        let tris: Vec<[Vec3; 3]> = triangles
            .iter()
            .filter(|t| t.iter().all(|c| c.is_finite()))
            .copied()
            .collect();
        let boxes = tris
            .chunks(RUN)
            .map(|run| {
                run.iter()
                    .flatten()
                    .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), c| {
                        (lo.min(*c), hi.max(*c))
                    })
            })
            .collect();
        Triangles { tris, boxes }
    }

    /// Draws into `image` the triangles, projected on the axes `(u, v, w)`,
    /// of every run whose box may rise above one of its points.
    pub fn draw(&self, p: &DepthMapParams, (u, v, w): (Vec3, Vec3, Vec3), image: &mut BlockImage) {
        for (run, &(lo, hi)) in self.tris.chunks(RUN).zip(&self.boxes) {
            // the box projected with interval arithmetic, padded well
            // beyond f32 rounding (a dot product's error is below 3.6e-7
            // of Σ |p_k a_k|)
            let range = |axis: Vec3| {
                let (a, b) = (lo * axis, hi * axis);
                let pad = 1e-5 * a.abs().max(b.abs()).element_sum() + p.pixel_m;
                (a.min(b).element_sum() - pad, a.max(b).element_sum() + pad)
            };
            let ((x0, x1), (y0, y1), (_, s1)) = (range(u), range(v), range(w));
            let cols = (p.pixel_of(x0), p.pixel_of(x1));
            let rows = (p.pixel_of(y0), p.pixel_of(y1));
            if !image.may_rise(cols, rows, s1) {
                continue;
            }
            for t in run {
                image.draw(p, &t.map(|c| project(c, u, v, w)));
            }
        }
    }
}
