//! Wall strips: vertical walls of one object whose plan edges meet (one
//! wall's right end is the next one's left end) are unrolled side by side
//! into one chart, one [`Piece`] per wall, while the strip's box stays
//! [`MIN_FILL`] covered. u runs around the building without a seam at the
//! corners, v is the height; the building needs one gutter instead of four.

use skylit_scene::Scene;

use crate::chart::{Chart, MIN_FILL};
#[cfg(doc)]
use crate::Piece;

/// Free walls at a corner that a strip looks at for its next wall.
const NEXT_WALLS_LOOKED_AT: usize = 16;

/// Walls (|n.z| below this) may join a wall strip.
pub const STRIP_MAX_NZ: f32 = 1e-3;

/// Joins wall charts of one object into strips: a wall whose left edge
/// (plan position of u = 0) is another's right edge follows it along u.
/// Walls of a closed ring start at the lowest chart index. A strip stays
/// within `max_extent_m`.
pub(crate) fn build_strips(scene: &Scene, charts: Vec<Chart>, max_extent_m: f32) -> Vec<Chart> {
    let area: Vec<f32> = charts
        .iter()
        .map(|c| {
            c.triangles
                .iter()
                .map(|&t| {
                    let p = scene.triangles[t as usize].p;
                    (p[1] - p[0]).cross(p[2] - p[0]).length() * 0.5
                })
                .sum()
        })
        .collect();
    // plan position of a wall chart's left (a = 0) or right (a = extent) edge, 1 cm grid
    let end_key = |c: &Chart, right: bool| {
        let p = &c.pieces[0];
        let a = if right { c.extent_m[0] } else { 0.0 } + p.plane_offset_m[0];
        let q = p.origin + p.axis_u * a;
        (
            c.object,
            (q.x * 100.0).round() as i64,
            (q.y * 100.0).round() as i64,
        )
    };
    let is_wall = |c: &Chart| c.pieces.len() == 1 && c.normal.z.abs() < STRIP_MAX_NZ;
    let mut by_left: std::collections::HashMap<(u32, i64, i64), Vec<usize>> = Default::default();
    let mut rights: std::collections::HashMap<(u32, i64, i64), usize> = Default::default();
    for (i, c) in charts.iter().enumerate() {
        if is_wall(c) {
            by_left.entry(end_key(c, false)).or_default().push(i);
            *rights.entry(end_key(c, true)).or_default() += 1;
        }
    }
    // a wall has a predecessor when another wall's right end is its left
    // end (counted, not paired: stacked copies of a wall would be k²)
    let mut has_pred = vec![false; charts.len()];
    for (key, walls) in &by_left {
        let n_right = rights.get(key).copied().unwrap_or(0);
        for &j in walls {
            let own = usize::from(end_key(&charts[j], true) == *key);
            has_pred[j] = n_right > own;
        }
    }
    // chains: heads first (walls nobody precedes), then what is left (rings)
    let mut used = vec![false; charts.len()];
    let mut chains: Vec<Vec<usize>> = Vec::new();
    for pass in 0..2 {
        for start in 0..charts.len() {
            if used[start] || !is_wall(&charts[start]) || (pass == 0 && has_pred[start]) {
                continue;
            }
            used[start] = true;
            let mut chain = vec![start];
            let mut length = charts[start].extent_m[0];
            let mut zs = z_range(&charts[start]);
            let mut covered = area[start];
            loop {
                let cur = *chain.last().expect("chain has a start");
                // the next wall, if the strip stays short enough and its box
                // stays filled (walls of very different heights stay apart)
                // the first few free walls at the corner (stacked copies
                // of one wall would make this scan quadratic)
                let next = by_left
                    .get(&end_key(&charts[cur], true))
                    .into_iter()
                    .flatten()
                    .copied()
                    .filter(|&j| !used[j])
                    .take(NEXT_WALLS_LOOKED_AT)
                    .find(|&j| {
                        let c = &charts[j];
                        let z = z_range(c);
                        let (lo, hi) = (zs.0.min(z.0), zs.1.max(z.1));
                        let fill =
                            (covered + area[j]) / ((length + c.extent_m[0]) * (hi - lo)).max(1e-9);
                        !used[j] && length + c.extent_m[0] <= max_extent_m && fill >= MIN_FILL
                    });
                let Some(j) = next else { break };
                used[j] = true;
                let z = z_range(&charts[j]);
                zs = (zs.0.min(z.0), zs.1.max(z.1));
                length += charts[j].extent_m[0];
                covered += area[j];
                chain.push(j);
            }
            chains.push(chain);
        }
    }
    // merge each chain into its first chart's slot; keep the order of firsts
    let mut slots: Vec<Option<Chart>> = charts.into_iter().map(Some).collect();
    let mut merged_into: Vec<Option<Chart>> = (0..slots.len()).map(|_| None).collect();
    for chain in chains {
        if chain.len() == 1 {
            continue;
        }
        let first = chain[0];
        let parts: Vec<Chart> = chain
            .iter()
            .map(|&i| slots[i].take().expect("a chart is in one chain"))
            .collect();
        merged_into[first] = Some(merge_strip(parts));
    }
    slots
        .into_iter()
        .zip(merged_into)
        .filter_map(|(single, merged)| merged.or(single))
        .collect()
}

/// Lowest and highest z of a one-piece wall chart.
fn z_range(c: &Chart) -> (f32, f32) {
    let p = &c.pieces[0];
    let z0 = p.origin.z + p.plane_offset_m[1] * p.axis_v.z;
    (z0, z0 + c.extent_m[1] * p.axis_v.z)
}

/// One chart from walls in strip order: u offsets add up, v is the height
/// above the strip's lowest point.
fn merge_strip(parts: Vec<Chart>) -> Chart {
    // the strip's lowest and highest points: v of each wall measures height
    let (zmin, zmax) = parts.iter().fold((f32::MAX, f32::MIN), |(lo, hi), c| {
        let z = z_range(c);
        (lo.min(z.0), hi.max(z.1))
    });
    let mut out = parts[0].clone();
    out.triangles.clear();
    out.pieces.clear();
    let mut u = 0.0f32;
    for c in parts {
        let mut p = c.pieces[0].clone();
        p.start = out.triangles.len() as u32;
        p.plane_offset_m[0] -= u;
        // b = (p - origin)·v - offset = z - zmin for v = up
        p.plane_offset_m[1] = (zmin - p.origin.z) / p.axis_v.z;
        u += c.extent_m[0];
        out.triangles.extend(c.triangles);
        out.pieces.push(p);
    }
    out.extent_m = [u, (zmax - zmin).max(0.0)];
    out
}
