//! What every successful read promises, checked by the fuzz targets
//! (`fuzz/`) and by the replay of their findings in the test suite.

use skylit_read::{CollectedModel, ReadReport, Ring};

/// Diagnostic kinds under which the readers report a ring of fewer than
/// three distinct points that they keep (CityGML keeps it as written, and
/// the scene later drops it as a degenerate polygon).
const SHORT_RING_KINDS: [&str; 3] = [
    "ring-degenerate",
    "ring-too-few-points",
    "hole-too-few-points",
];

/// Panics unless `model` keeps the readers' contract: every ring of every
/// polygon has at least one point, all points are finite, and a ring of
/// fewer than three points was reported in `report`.
pub fn assert_read_contract(model: &CollectedModel, report: &ReadReport) {
    let reported: u64 = SHORT_RING_KINDS
        .iter()
        .map(|k| report.diagnostics.count_of(k))
        .sum();
    for o in &model.objects {
        for s in &o.surfaces {
            for p in &s.polygons {
                for ring in std::iter::once(&p.exterior).chain(&p.interiors) {
                    check_ring(ring, &o.id, reported);
                }
            }
        }
    }
}

fn check_ring(ring: &Ring, object: &str, reported: u64) {
    assert!(!ring.points.is_empty(), "object {object}: an empty ring");
    assert!(
        ring.points.iter().all(|q| q.is_finite()),
        "object {object}: a point that is not finite"
    );
    assert!(
        ring.points.len() >= 3 || reported > 0,
        "object {object}: a ring of {} points that no diagnostic reports",
        ring.points.len()
    );
}
