//! The per-texel bake with a per-direction visibility backend
//! ([`skylit_visibility::directional::DirectionalBackend`]: the paper's
//! parallel projection, exact or as depth images, or the BVH answering the
//! same question ray by ray).
//!
//! Such a backend answers a direction set for many points at once, so the
//! bake gathers the sample points first, in batches of at most
//! `batch_points`, and hands each batch to the backend. Charts go in the
//! Morton order of their centres, so a batch covers a compact part of the
//! scene (small depth images, few triangles over the points); a chart with
//! more samples than a batch is split between texels.
//!
//! A texel sees one of the interleaved global sets, and its set is split
//! among its samples ([`crate::shares`]): sample k of every texel of a
//! batch that sees set g goes into one backend job with the directions
//! `j ≡ k (mod samples)` of set g, so a texel costs the set's size in
//! pairs, not that times its samples. Each texel's value is then the
//! global-set estimator over its shares ([`TexelShares::texel_value`]),
//! and the pages are written and dilated by the same code as the ray
//! path's. With [`skylit_visibility::directional::BvhDirectional`] the
//! pages are bit-identical to [`crate::lightmap::bake_lightmaps`] with
//! `Sampling::Global` of the same sets.
//!
//! Memory: a batch holds about 80 bytes per sample point (position and
//! normal 24, sums 36, slot 4, its texel list 4, and the running share
//! job's origins, normals and members, 7 a point of the batch) and the
//! backend's own working set for one share of it; nothing grows with the
//! bake's size except the pages themselves.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use skylit_atlas::{Atlas, TexelRef};
use skylit_scene::Scene;
use skylit_sky::{DirectionSets, Directions};
use skylit_visibility::directional::{
    DirectionalBackend, DirectionalJob, DirectionalStats, JobError, PointSums, SUBSETS,
};
use skylit_visibility::offset_ray_origin;

use crate::ao::{estimate_from_sums, global_denominators, morton_order, Estimate, NO_ESTIMATE};
use crate::lightmap::{
    dilate_pages, empty_pages, put_texel, BakedTexel, LightMapStats, LightMaps, OpenCache, OpenSky,
};
use crate::shares::TexelShares;

/// Default sample points per batch: about 150 MB for the batch and a
/// comparable working set per backend thread.
pub const DEFAULT_BATCH_POINTS: usize = 2_000_000;

/// How a per-direction texel bake runs.
#[derive(Clone, Copy)]
pub struct DirectionalBake<'a> {
    /// The visibility backend.
    pub backend: &'a dyn DirectionalBackend,
    /// The occluding triangles ([`Scene::triangle_corners`]; a BVH backend
    /// must have been built over the same ones).
    pub occluders: &'a [[Vec3; 3]],
    /// The interleaved global direction sets (with their sky weights).
    pub sets: &'a DirectionSets,
    /// Occluders farther than this (metres) are ignored; `None`: any.
    pub max_distance: Option<f32>,
    /// Sample points per batch (at least one texel's worth).
    pub batch_points: usize,
}

impl DirectionalBake<'_> {
    /// Whether its jobs will be valid: its directions with `max_distance`
    /// as `t_max`, checked once before a bake's work (the points' normals
    /// are made unit by the bake itself).
    fn check(&self) -> Result<(), JobError> {
        for set in self.sets.iter() {
            DirectionalJob::new(
                &[],
                &[],
                &[],
                set.dirs(),
                set.weights(),
                self.max_distance.unwrap_or(f32::INFINITY),
            )?;
        }
        Ok(())
    }
}

/// Points per task when the sums become estimates.
const ESTIMATE_BLOCK: usize = 4096;

/// Sample points of whole texels, waiting for the backend.
#[derive(Default)]
struct Batch {
    /// Texel and its first sample in `points`.
    texels: Vec<(TexelRef, u32)>,
    /// Position and normal of each sample, as the atlas gave them.
    points: Vec<(Vec3, Vec3)>,
}

impl Batch {
    fn clear(&mut self) {
        self.texels.clear();
        self.points.clear();
    }
}

/// Bakes every covered texel of `atlas` with `bake`'s backend and
/// direction sets, each texel's set split among its samples as the ray
/// path with global sets does ([`crate::shares`]). With `relative`, each texel's A is
/// divided by the mean open-sky value of its samples. `progress` gets the
/// texels done so far. Fails (before any work) where `bake` cannot make a
/// valid backend job, such as a `max_distance` that is no positive number.
pub fn bake_lightmaps_directional(
    scene: &Scene,
    atlas: &Atlas,
    bake: &DirectionalBake<'_>,
    relative: Option<&OpenSky>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<LightMaps, JobError> {
    bake.check()?;
    let start = Instant::now();
    let shares = TexelShares::new(bake.sets, atlas.options.samples_per_texel);
    let spt = atlas.options.samples_per_texel.max(1) as usize;
    let batch_points = bake.batch_points.max(spt);
    let mut pages = empty_pages(atlas);
    let mut stats = LightMapStats::default();
    let done = AtomicU64::new(0);

    // charts in the Morton order of their centres
    let order = chart_order(scene, atlas);

    // gather whole texels into batches; bake each batch when full
    let mut batch = Batch::default();
    let mut window: Vec<u32> = Vec::new();
    let mut window_points = 0usize;
    let mut failed: Option<JobError> = None;
    let mut flush = |batch: &mut Batch, pages: &mut Vec<_>, stats: &mut LightMapStats| {
        match bake_batch(batch, bake, &shares, relative, stats) {
            Ok(texels) => texels.into_iter().for_each(|t| put_texel(pages, t)),
            Err(e) => {
                failed.get_or_insert(e);
            }
        }
        let n = batch.texels.len() as u64;
        progress(done.fetch_add(n, Ordering::Relaxed) + n);
        batch.clear();
    };
    for (k, &chart) in order.iter().enumerate() {
        let points = atlas.charts[chart as usize].covered_texels as usize * spt;
        window.push(chart);
        window_points += points;
        let last = k + 1 == order.len();
        let next = order.get(k + 1).map_or(0, |&c| {
            atlas.charts[c as usize].covered_texels as usize * spt
        });
        if !last && window_points + next <= batch_points {
            continue;
        }
        if window.len() == 1 && window_points > batch_points {
            // one large chart: streamed texel by texel
            atlas.for_each_texel(scene, chart, |texel, samples| {
                if batch.points.len() + samples.len() > batch_points {
                    flush(&mut batch, &mut pages, &mut stats);
                }
                batch.texels.push((texel, batch.points.len() as u32));
                batch.points.extend(samples.iter().map(|s| (s.p, s.n)));
            });
        } else {
            // small charts gathered in parallel
            let gathered: Vec<Batch> = window
                .par_iter()
                .map(|&c| {
                    let mut b = Batch::default();
                    atlas.for_each_texel(scene, c, |texel, samples| {
                        b.texels.push((texel, b.points.len() as u32));
                        b.points.extend(samples.iter().map(|s| (s.p, s.n)));
                    });
                    b
                })
                .collect();
            for b in gathered {
                if !batch.points.is_empty() && batch.points.len() + b.points.len() > batch_points {
                    flush(&mut batch, &mut pages, &mut stats);
                }
                let base = batch.points.len() as u32;
                batch
                    .texels
                    .extend(b.texels.iter().map(|&(t, first)| (t, base + first)));
                batch.points.extend(b.points);
            }
        }
        window.clear();
        window_points = 0;
    }
    if !batch.texels.is_empty() {
        flush(&mut batch, &mut pages, &mut stats);
    }
    if let Some(e) = failed {
        return Err(e);
    }

    // dilate into gutters and empty space
    dilate_pages(scene, atlas, &mut pages);
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(LightMaps { pages, stats })
}

/// The values of `texels` (each with its sample points `(p, n)`, in
/// sample order), baked as [`bake_lightmaps_directional`] bakes a batch,
/// in batches of `bake.batch_points`: what benchmarks and tests measure
/// when they take a part of a bake. Returns each texel with its value and
/// standard error, in input order, and the counts.
pub fn bake_texels<'t>(
    bake: &DirectionalBake<'_>,
    samples_per_texel: u32,
    texels: impl IntoIterator<Item = (TexelRef, &'t [(Vec3, Vec3)])>,
    relative: Option<&OpenSky>,
) -> Result<(Vec<BakedTexel>, LightMapStats), JobError> {
    bake.check()?;
    let shares = TexelShares::new(bake.sets, samples_per_texel);
    let mut stats = LightMapStats::default();
    let mut out = Vec::new();
    let mut batch = Batch::default();
    for (t, samples) in texels {
        if !batch.points.is_empty() && batch.points.len() + samples.len() > bake.batch_points {
            out.extend(bake_batch(&batch, bake, &shares, relative, &mut stats)?);
            batch.clear();
        }
        batch.texels.push((t, batch.points.len() as u32));
        batch.points.extend_from_slice(samples);
    }
    if !batch.texels.is_empty() {
        out.extend(bake_batch(&batch, bake, &shares, relative, &mut stats)?);
    }
    Ok((out, stats))
}

/// Chart indices in the order the bake gathers them: sorted by the Morton
/// code of their first triangle's centre, so that consecutive charts lie
/// close together (benchmarks take a run of them as one batch).
pub fn chart_order(scene: &Scene, atlas: &Atlas) -> Vec<u32> {
    let centres: Vec<(Vec3, Vec3)> = atlas
        .charts
        .iter()
        .map(|c| {
            let centre = c.triangles.first().map_or(Vec3::ZERO, |&t| {
                let p = scene.triangles[t as usize].p;
                (p[0] + p[1] + p[2]) / 3.0
            });
            (centre, Vec3::Z)
        })
        .collect();
    morton_order(&centres)
}

/// Runs the backend on one batch, one job per set and share; returns its
/// texels' values.
fn bake_batch(
    batch: &Batch,
    bake: &DirectionalBake<'_>,
    shares: &TexelShares,
    relative: Option<&OpenSky>,
    stats: &mut LightMapStats,
) -> Result<Vec<BakedTexel>, JobError> {
    let end = batch.points.len() as u32;
    let span = |t: usize| {
        let first = batch.texels[t].1;
        (first, batch.texels.get(t + 1).map_or(end, |x| x.1))
    };
    // the texels of each set
    let spt = shares.samples();
    let set_of: Vec<usize> = batch
        .texels
        .iter()
        .map(|&(t, _)| shares.set_of(t))
        .collect();
    let mut of_set: Vec<Vec<u32>> = vec![Vec::new(); shares.sets()];
    for (t, &g) in set_of.iter().enumerate() {
        of_set[g].push(t as u32);
    }
    // one job per set and share: sample k of every texel that sees set g,
    // with share k of set g (job g · samples + k)
    let mut slot = vec![u32::MAX; batch.points.len()];
    let mut sums = Vec::with_capacity(shares.sets() * spt);
    for (g, texels) in of_set.iter().enumerate() {
        for k in 0..spt {
            let share = shares.share(g, k);
            if share.dirs().is_empty() || texels.is_empty() {
                sums.push(Vec::new());
                continue;
            }
            let members: Vec<u32> = texels
                .iter()
                .flat_map(|&t| {
                    let (first, last) = span(t as usize);
                    (first + k as u32..last).step_by(spt)
                })
                .collect();
            let points = members.iter().map(|&i| batch.points[i as usize]);
            let job = run_job(bake, share.dirs(), share.weights(), points)?;
            for (&i, &s) in members.iter().zip(&job.slot) {
                slot[i as usize] = s;
            }
            stats.rays += job.stats.pairs;
            stats.trace.merge(job.stats.trace);
            sums.push(job.sums);
        }
    }
    stats.samples += batch.points.len() as u64;
    stats.texels += batch.texels.len() as u64;

    // each texel over its shares
    Ok((0..batch.texels.len())
        .into_par_iter()
        .map_init(
            || relative.map(OpenCache::new),
            |open, t| {
                let (first, last) = span(t);
                let g = set_of[t];
                let samples = (first..last).enumerate().filter_map(|(k, i)| {
                    let s = slot[i as usize];
                    (s != u32::MAX).then(|| {
                        let num = sums[g * spt + k % spt][s as usize].num;
                        (k, num, batch.points[i as usize].1)
                    })
                });
                let (value, se) = shares.texel_value(g, samples, open.as_mut());
                (batch.texels[t].0, value, se)
            },
        )
        .collect())
}

/// AO of surface points `(p, n)` (normals need not be unit) with `bake`'s
/// backend and direction sets, in batches of `bake.batch_points`: the
/// per-direction counterpart of [`crate::ao::AoEngine::estimate_many`]
/// (same values as it with those global sets, for exact backends; every
/// point sees the whole set its position hashes to,
/// [`DirectionSets::of_point`]). Points that cannot be estimated get NaN.
/// Fails where `bake` cannot make a valid backend job.
pub fn estimate_points(
    bake: &DirectionalBake<'_>,
    points: &[(Vec3, Vec3)],
) -> Result<(Vec<Estimate>, DirectionalStats), JobError> {
    bake.check()?;
    let mut out = vec![NO_ESTIMATE; points.len()];
    let mut stats = DirectionalStats::default();
    // the points of each set, a job per set and batch
    let mut of_set: Vec<Vec<u32>> = vec![Vec::new(); bake.sets.len()];
    for (i, &(p, _)) in points.iter().enumerate() {
        of_set[bake.sets.of_point(p)].push(i as u32);
    }
    for (g, members) in of_set.iter().enumerate() {
        let set = bake.sets.get(g);
        let den = global_denominators(set);
        for chunk in members.chunks(bake.batch_points.max(1)) {
            let batch: Vec<(Vec3, Vec3)> = chunk.iter().map(|&i| points[i as usize]).collect();
            let (e, s) = estimate_with(bake, set, &den, &batch)?;
            for (&i, e) in chunk.iter().zip(e) {
                out[i as usize] = e;
            }
            stats.pairs += s.pairs;
            stats.trace.merge(s.trace);
        }
    }
    Ok((out, stats))
}

/// A backend's answer for a list of points.
struct JobSums {
    /// Each point's index in `sums` and `normals`; `u32::MAX` for a point
    /// that cannot be estimated (non-finite, or a normal that cannot be
    /// normalised).
    slot: Vec<u32>,
    /// The unit normals of the estimated points.
    normals: Vec<Vec3>,
    /// Their sums over the job's directions.
    sums: Vec<PointSums>,
    /// What the backend did.
    stats: DirectionalStats,
}

/// Points `(p, n)` through `bake`'s backend with the directions `dirs`.
fn run_job(
    bake: &DirectionalBake<'_>,
    dirs: &[Vec3],
    weights: &[f32],
    points: impl Iterator<Item = (Vec3, Vec3)>,
) -> Result<JobSums, JobError> {
    // the job: offset origins and unit normals of the points that are points
    let (mut origins, mut normals, mut slot) = (Vec::new(), Vec::new(), Vec::new());
    for (p, n) in points {
        let n = n.normalize_or_zero();
        if !p.is_finite() || n == Vec3::ZERO {
            slot.push(u32::MAX);
            continue;
        }
        slot.push(origins.len() as u32);
        origins.push(offset_ray_origin(p, n));
        normals.push(n);
    }
    let job = DirectionalJob::new(
        bake.occluders,
        &origins,
        &normals,
        dirs,
        weights,
        bake.max_distance.unwrap_or(f32::INFINITY),
    )?;
    let mut sums = vec![PointSums::default(); origins.len()];
    let stats = bake.backend.accumulate(&job, &mut sums);
    Ok(JobSums {
        slot,
        normals,
        sums,
        stats,
    })
}

/// One batch of points through the backend with the whole `set`, then
/// the estimator.
fn estimate_with(
    bake: &DirectionalBake<'_>,
    set: &Directions,
    den: &[f32; SUBSETS],
    points: &[(Vec3, Vec3)],
) -> Result<(Vec<Estimate>, DirectionalStats), JobError> {
    let job = run_job(bake, set.dirs(), set.weights(), points.iter().copied())?;
    let (normals, sums) = (&job.normals, &job.sums);
    // the estimator's formula, point by point; the directions in front of
    // a normal are counted once per run of points with that normal
    let estimates = job
        .slot
        .par_chunks(ESTIMATE_BLOCK)
        .flat_map_iter(|block| {
            let mut last: Option<(Vec3, u32)> = None;
            block.iter().map(move |&k| {
                if k == u32::MAX {
                    return NO_ESTIMATE;
                }
                let n = normals[k as usize];
                let traced = match last {
                    Some((m, traced)) if m == n => traced,
                    _ => {
                        let traced = set.dirs().iter().filter(|d| d.dot(n) > 0.0).count() as u32;
                        last = Some((n, traced));
                        traced
                    }
                };
                estimate_from_sums(&sums[k as usize], den, set.len(), traced)
            })
        })
        .collect();
    Ok((estimates, job.stats))
}
