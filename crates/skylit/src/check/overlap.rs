//! Buildings that overlap each other, and duplicates (the same footprint
//! and height twice), from the footprint triangles: a [`Grid`] over them,
//! each pair of triangles of different buildings that share a cell
//! clipped once (in the cell that holds the lower corner of their boxes'
//! overlap), the overlap areas summed per pair of buildings. No pair of
//! buildings is looked at unless their triangles share a cell.

use std::collections::HashMap;

use skylit_scene::Scene;

use super::footprint::Footprint;
use super::grid::{Box2, Grid};
use super::plane::{clip_convex, signed_area};

/// Footprints that overlap by less than this are not reported, m²: shared
/// walls of a terrace touch without overlapping, and digitising leaves
/// slivers along them.
pub const OVERLAP_MIN_M2: f64 = 1.0;
/// ... nor by less than this share of the smaller footprint.
pub const OVERLAP_MIN_SHARE: f64 = 0.02;
/// Two buildings whose footprints overlap by at least this share of each
/// (and whose base and top agree within the tolerance) are duplicates.
pub const DUPLICATE_SHARE: f64 = 0.99;

/// Two footprints that overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overlap {
    /// The earlier footprint (index into the footprints).
    pub first: usize,
    /// The later one.
    pub second: usize,
    /// Overlap area, m².
    pub area_m2: f64,
    /// Same footprint and height.
    pub duplicate: bool,
}

/// Pairs of buildings whose footprints overlap by more than
/// [`OVERLAP_MIN_M2`] and [`OVERLAP_MIN_SHARE`] and whose heights overlap
/// by more than `tolerance_m`; parts of one building are not compared
/// with each other (they may stack). Sorted by the pair.
pub fn overlaps(scene: &Scene, footprints: &[Footprint], tolerance_m: f64) -> Vec<Overlap> {
    // every footprint triangle, with its footprint
    let mut owner = Vec::new();
    let mut boxes = Vec::new();
    for (fi, f) in footprints.iter().enumerate() {
        for (ti, t) in f.triangles.iter().enumerate() {
            owner.push((fi as u32, ti as u32));
            boxes.push(Box2::around(*t));
        }
    }
    let grid = Grid::build(&boxes);

    // overlap areas per pair of footprints
    let mut area: HashMap<(u32, u32), f64> = HashMap::new();
    for c in 0..grid.cells() {
        let items = grid.cell_items(c);
        for (k, &i) in items.iter().enumerate() {
            for &j in &items[k + 1..] {
                let ((fa, ta), (fb, tb)) = (owner[i as usize], owner[j as usize]);
                if fa == fb {
                    continue;
                }
                let (bi, bj) = (&boxes[i as usize], &boxes[j as usize]);
                if !bi.touches(bj) || grid.cell_of(bi.lo.max(bj.lo)) != Some(c) {
                    continue;
                }
                let ta = &footprints[fa as usize].triangles[ta as usize];
                let tb = &footprints[fb as usize].triangles[tb as usize];
                let piece = clip_convex(ta, tb);
                if piece.len() < 3 {
                    continue;
                }
                let a = signed_area(&piece);
                if a > 0.0 {
                    *area.entry((fa.min(fb), fa.max(fb))).or_default() += a;
                }
            }
        }
    }

    // keep real overlaps of unrelated buildings
    let mut out: Vec<Overlap> = area
        .into_iter()
        .filter_map(|((a, b), area_m2)| {
            let (fa, fb) = (&footprints[a as usize], &footprints[b as usize]);
            let smaller = fa.area_m2.min(fb.area_m2);
            let heights_overlap = fa.top_m.min(fb.top_m) - fa.base_m.max(fb.base_m) > tolerance_m;
            if area_m2 < OVERLAP_MIN_M2
                || area_m2 < OVERLAP_MIN_SHARE * smaller
                || !heights_overlap
                || same_building(scene, fa.object, fb.object)
            {
                return None;
            }
            let duplicate = area_m2 >= DUPLICATE_SHARE * fa.area_m2.max(fb.area_m2)
                && (fa.base_m - fb.base_m).abs() <= tolerance_m
                && (fa.top_m - fb.top_m).abs() <= tolerance_m;
            Some(Overlap {
                first: a as usize,
                second: b as usize,
                area_m2,
                duplicate,
            })
        })
        .collect();
    out.sort_by_key(|o| (o.first, o.second));
    out
}

/// True when both objects belong to one building: the same object, or
/// parts under the same top-level object. Parts of one building may stack
/// (a tower on its podium, a dormer on the roof), which footprints and
/// height ranges cannot tell from an intersection, so they are not pairs.
pub(crate) fn same_building(scene: &Scene, a: u32, b: u32) -> bool {
    root(scene, a) == root(scene, b)
}

/// The top-level object above `o` (itself when it has no parent).
fn root(scene: &Scene, mut o: u32) -> u32 {
    // parent chains are short; a cycle in bad data ends at the bound
    for _ in 0..64 {
        match scene.objects[o as usize].parent {
            Some(p) => o = p,
            None => break,
        }
    }
    o
}
