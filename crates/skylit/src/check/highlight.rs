//! `skylit render --highlight report.json`: a check report's findings as
//! colours of the objects they name, drawn over the normal AO picture.
//!
//! Colours (linear RGB), by a finding's kind: floating from yellow (just
//! above the tolerance) to red (a gap of [`RED_GAP_M`] or more); sunk
//! blue; no terrain magenta; intersecting cyan; duplicate violet. An
//! object with several findings takes the first in report order (ground
//! contact before the rest). Far-outside objects keep their colour: they
//! are rarely in the picture.

use std::collections::HashMap;
use std::path::Path;

use skylit_render::Looks;
use skylit_scene::Scene;

use super::report::{FindingKind, Report};
use crate::Error;

/// A floating building with this gap or more is drawn pure red, metres.
pub const RED_GAP_M: f64 = 2.0;

/// Reads a report that `skylit check --json` wrote.
pub fn read_report(path: &Path) -> Result<Report, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        file: path.display().to_string(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| Error::BadReport {
        file: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// The colour of a finding.
pub fn colour(kind: FindingKind, gap_m: Option<f64>, tolerance_m: f64) -> Option<[f32; 3]> {
    Some(match kind {
        FindingKind::Floating => {
            let gap = gap_m.unwrap_or(RED_GAP_M);
            let t =
                ((gap - tolerance_m) / (RED_GAP_M - tolerance_m).max(1e-6)).clamp(0.0, 1.0) as f32;
            let (yellow, red) = ([1.0, 0.8, 0.0], [0.9, 0.0, 0.0]);
            std::array::from_fn(|i| yellow[i] + (red[i] - yellow[i]) * t)
        }
        FindingKind::Sunk => [0.0, 0.3, 1.0],
        FindingKind::NoTerrain => [0.85, 0.0, 0.85],
        FindingKind::Intersecting => [0.0, 0.8, 0.8],
        FindingKind::Duplicate => [0.45, 0.1, 1.0],
        FindingKind::FarOutside => return None,
    })
}

/// The colour of each scene object that a finding names (parallel to
/// `scene.objects`), and how many findings named no object of the scene.
/// Objects are matched by id, and by file where the report's file names
/// one of the scene's inputs.
pub fn object_colours(scene: &Scene, report: &Report) -> (Vec<Option<[f32; 3]>>, usize) {
    let mut by_id: HashMap<&str, Vec<usize>> = HashMap::new();
    for (i, o) in scene.objects.iter().enumerate() {
        by_id.entry(o.id.as_str()).or_default().push(i);
    }
    let inputs: Vec<String> = scene
        .inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut colours = vec![None; scene.objects.len()];
    let mut missing = 0;
    for f in &report.findings {
        let Some(objects) = by_id.get(f.id.as_str()) else {
            missing += 1;
            continue;
        };
        let same_file = |&&o: &&usize| inputs.get(scene.objects[o].input as usize) == Some(&f.file);
        let chosen: Vec<usize> = if inputs.contains(&f.file) {
            objects.iter().filter(same_file).copied().collect()
        } else {
            objects.clone()
        };
        if chosen.is_empty() {
            missing += 1;
        }
        if let Some(c) = colour(f.kind, f.gap_m, report.options.tolerance_m) {
            for o in chosen {
                colours[o].get_or_insert(c);
            }
        }
    }
    (colours, missing)
}

/// Paints the objects the report names in `looks` (base colour replaced,
/// facade texture dropped, light kept). Returns the objects painted and
/// the findings that named no object of the scene.
pub fn apply(scene: &Scene, looks: &mut Looks, report: &Report) -> (usize, usize) {
    let (colours, missing) = object_colours(scene, report);
    for (t, look) in scene.triangles.iter().zip(looks.triangles.iter_mut()) {
        if let Some(c) = colours[scene.surface_of(t).object as usize] {
            look.base = c;
            look.texture = None;
        }
    }
    (colours.iter().flatten().count(), missing)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floating_goes_from_yellow_to_red_with_the_gap() {
        let small = colour(FindingKind::Floating, Some(0.2), 0.2).unwrap();
        let big = colour(FindingKind::Floating, Some(5.0), 0.2).unwrap();
        assert_eq!(small, [1.0, 0.8, 0.0]);
        assert_eq!(big, [0.9, 0.0, 0.0]);
        assert!(colour(FindingKind::FarOutside, None, 0.2).is_none());
    }
}
