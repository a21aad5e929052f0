//! Points through a per-direction backend with directions and weights of
//! the caller's own, not a sky's direction set: the sun's positions of a
//! period (sun hours, direct irradiation) or the centres of sky patches
//! (diffuse irradiation). One direction is one sun position, so a year's
//! steps are one global set, traced once for all points (ADR 0006).

use glam::Vec3;
use skylit_visibility::directional::{
    bit_words, DirectionalBackend, DirectionalJob, DirectionalStats, JobError, PointSums,
};
use skylit_visibility::offset_ray_origin;

/// Each point's sums over `dirs` (unit, above the horizon) with `weights`
/// ([`PointSums`]: `Σ w cos` over the free directions in front of the
/// surface, and their count), against `occluders` through `backend`;
/// `None` for a point that has no finite place or normal. Points `(p, n)`
/// lie on their surface; the origins are moved off it here.
pub fn weighted_sums(
    backend: &dyn DirectionalBackend,
    occluders: &[[Vec3; 3]],
    points: &[(Vec3, Vec3)],
    dirs: &[Vec3],
    weights: &[f32],
) -> Result<(Vec<Option<PointSums>>, DirectionalStats), JobError> {
    let Placed {
        origins,
        normals,
        slot,
    } = placed(points);
    let job = DirectionalJob::new(occluders, &origins, &normals, dirs, weights, f32::INFINITY)?;
    let mut sums = vec![PointSums::default(); origins.len()];
    let stats = if dirs.is_empty() || origins.is_empty() {
        DirectionalStats::default()
    } else {
        backend.accumulate(&job, &mut sums)
    };
    Ok((
        slot.into_iter().map(|s| s.map(|k| sums[k])).collect(),
        stats,
    ))
}

/// Each point's visibility bits over `dirs` (unit, above the horizon)
/// against `occluders` through `backend`, kept rather than added up:
/// [`bit_words`]`(dirs.len())` words a point, point after point, bit `j %
/// 64` of word `j / 64` set where direction `j` faces the point and is
/// free ([`DirectionalBackend::lit_bits`]); a point without a finite place
/// or normal gets no bits. Points `(p, n)` lie on their surface; the
/// origins are moved off it here.
pub fn visibility_bits(
    backend: &dyn DirectionalBackend,
    occluders: &[[Vec3; 3]],
    points: &[(Vec3, Vec3)],
    dirs: &[Vec3],
) -> Result<(Vec<u64>, DirectionalStats), JobError> {
    let words = bit_words(dirs.len());
    let Placed {
        origins,
        normals,
        slot,
    } = placed(points);
    let weights = vec![1.0f32; dirs.len()];
    let job = DirectionalJob::new(occluders, &origins, &normals, dirs, &weights, f32::INFINITY)?;
    let mut bits = vec![0u64; origins.len() * words];
    let stats = if dirs.is_empty() || origins.is_empty() {
        DirectionalStats::default()
    } else {
        backend.lit_bits(&job, &mut bits)
    };
    let mut out = vec![0u64; points.len() * words];
    for (i, s) in slot.into_iter().enumerate() {
        if let Some(k) = s {
            out[i * words..(i + 1) * words].copy_from_slice(&bits[k * words..(k + 1) * words]);
        }
    }
    Ok((out, stats))
}

/// The ray origins and unit normals of the points that have a finite place
/// and a normal, and per point its index among them (`None`: skipped).
struct Placed {
    origins: Vec<Vec3>,
    normals: Vec<Vec3>,
    slot: Vec<Option<usize>>,
}

/// Points `(p, n)` on their surface, their origins moved off it.
fn placed(points: &[(Vec3, Vec3)]) -> Placed {
    let mut placed = Placed {
        origins: Vec::new(),
        normals: Vec::new(),
        slot: Vec::with_capacity(points.len()),
    };
    for &(p, n) in points {
        let n = n.normalize_or_zero();
        if !p.is_finite() || n == Vec3::ZERO {
            placed.slot.push(None);
            continue;
        }
        placed.slot.push(Some(placed.origins.len()));
        placed.origins.push(offset_ray_origin(p, n));
        placed.normals.push(n);
    }
    placed
}
