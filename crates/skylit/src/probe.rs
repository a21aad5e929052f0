//! `skylit probe`: AO (under the uniform sky: the sky view factor) and its
//! standard error at points given in a CSV file, in the model's own CRS.
//!
//! The output repeats the input columns and adds `ao,std_error`. Points
//! inside a solid or under the ground get values near 0: their rays hit the
//! geometry around them.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use glam::{DVec3, Vec3};
use skylit_bake::ao::{AoEngine, AoSettings, Estimate};
use skylit_read::ReadOptions;
use skylit_visibility::Bvh;

use crate::points::PointsFile;
use crate::progress::Progress;
use crate::Error;

/// Everything a probe run needs, typed.
#[derive(Debug, Clone)]
pub struct ProbeOptions {
    /// Model files that form one scene.
    pub models: Vec<PathBuf>,
    /// The points file.
    pub points: PathBuf,
    /// What to read.
    pub read: ReadOptions,
    /// Sky, sampling, rays, maximum distance.
    pub ao: AoSettings,
    /// Which visibility backend answers the rays (`--visibility`).
    pub visibility: crate::visibility::VisibilityChoice,
}

/// The result: the CSV text and counts for the summary.
#[derive(Debug, Clone)]
pub struct ProbeResult {
    /// The output CSV (header and one line per point).
    pub csv: String,
    /// The estimates, in input order.
    pub estimates: Vec<Estimate>,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Rays traced.
    pub rays: u64,
    /// The visibility backend that answered them (`bvh`, `parallel`, …).
    pub visibility: &'static str,
    /// Seconds for reading, BVH, tracing and formatting, all stages.
    pub seconds: f64,
    /// The same seconds by stage.
    pub stages: ProbeSeconds,
    /// Diagnostics of reading, one line per kind.
    pub warnings: Vec<String>,
}

/// Seconds of each stage of a probe run: where a large points file spends
/// its time (reading and writing text, or tracing).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProbeSeconds {
    /// Reading and parsing the points file.
    pub points: f64,
    /// Reading the models into the scene.
    pub model: f64,
    /// The BVH, and the points placed in the local frame.
    pub setup: f64,
    /// Tracing (the visibility backend's work).
    pub trace: f64,
    /// Formatting the output CSV.
    pub csv: f64,
}

impl ProbeSeconds {
    /// One line for the summary.
    pub fn render(&self) -> String {
        format!(
            "points file {:.2} s, model {:.2} s, BVH and placing {:.2} s, tracing {:.2} s, output CSV {:.2} s",
            self.points, self.model, self.setup, self.trace, self.csv
        )
    }
}

/// Runs a probe.
pub fn probe(options: &ProbeOptions, progress: &dyn Progress) -> Result<ProbeResult, Error> {
    let start = Instant::now();
    let mut stages = ProbeSeconds::default();
    let mut lap = Instant::now();
    let mut took = || {
        let now = Instant::now();
        let secs = (now - lap).as_secs_f64();
        lap = now;
        secs
    };
    options.ao.check()?;
    let points = crate::points::read_points(&options.points)?;
    stages.points = took();

    // the scene and its occluders
    progress.stage("reading", 0);
    let (scene, _) = skylit_scene::load(&options.models, &options.read)?;
    stages.model = took();
    let occluders = scene.triangle_corners();
    let (backend, _) = options
        .visibility
        .for_points(&options.ao, points.points.len() as u64)?;
    let engine = AoEngine::new(Bvh::build(&occluders), options.ao)?;

    // points and normals into the local frame; refuse what has no finite place there
    let mut local: Vec<(Vec3, Vec3)> = Vec::with_capacity(points.points.len());
    for p in &points.points {
        let p_local = scene.frame.to_local(DVec3::from_array(p.p_source));
        // scaled first: a normal of 1e300 is a direction like any other
        let n = DVec3::from_array(p.n_enu);
        let n_local = scene.frame.normal_to_local(n / n.abs().max_element());
        let refuse = |message: String| crate::points::PointsError {
            file: options.points.display().to_string(),
            line: p.line,
            message,
        };
        let [x, y, z] = p.p_source;
        if !p_local.is_finite() {
            return Err(refuse(format!(
                "point ({x}, {y}, {z}) lies too far from the model to be placed in its local frame"
            ))
            .into());
        }
        if !(n_local.is_finite() && n_local.length() > 0.5) {
            let [nx, ny, nz] = p.n_enu;
            return Err(refuse(format!("normal ({nx}, {ny}, {nz}) has no direction")).into());
        }
        local.push((p_local, n_local));
    }
    let mut warnings = crate::diagnostic_lines(&scene.diagnostics);
    warnings.extend(crate::plausible::scene_warnings(&scene));
    warnings.extend(far_points_warning(&scene, &points, &local, &options.points));

    stages.setup = took();

    // trace
    progress.stage("probing", 0);
    let estimates = crate::visibility::estimate_many_with(backend, &engine, &local)?;
    progress.done();
    stages.trace = took();
    let rays = estimates.iter().map(|e| u64::from(e.rays_traced)).sum();
    let csv = render_csv(&points, &estimates);
    stages.csv = took();
    Ok(ProbeResult {
        visibility: backend.name(),
        csv,
        estimates,
        triangles: scene.triangles.len(),
        rays,
        seconds: start.elapsed().as_secs_f64(),
        stages,
        warnings,
    })
}

/// One line when points lie far outside the model: nothing of it can
/// shade them, which usually means another CRS or axis order.
fn far_points_warning(
    scene: &skylit_scene::Scene,
    points: &PointsFile,
    local: &[(Vec3, Vec3)],
    file: &std::path::Path,
) -> Option<String> {
    let bounds = scene.bounds();
    let far: Vec<(usize, f64)> = local
        .iter()
        .enumerate()
        .map(|(i, (p, _))| (i, crate::plausible::outside_m(bounds, p.as_dvec3())))
        .filter(|&(_, d)| d > crate::plausible::FAR_OUTSIDE_M)
        .collect();
    let &(first, distance) = far.first()?;
    Some(format!(
        "warning probe-far-outside: {} of {} points lie more than {:.0} km outside the model \
         (first: {}:{}, {:.1} km away), where nothing of it can shade them; are they in the \
         model's reference system and axis order?",
        far.len(),
        points.points.len(),
        crate::plausible::FAR_OUTSIDE_M / 1000.0,
        file.display(),
        points.points[first].line,
        distance / 1000.0
    ))
}

/// The output CSV: input columns as written, then `ao,std_error`.
pub fn render_csv(points: &PointsFile, estimates: &[Estimate]) -> String {
    let mut out = Vec::new();
    let _ = writeln!(out, "{},ao,std_error", points.header.join(","));
    for (p, e) in points.points.iter().zip(estimates) {
        let _ = writeln!(
            out,
            "{},{:.4},{:.4}",
            p.fields.join(","),
            e.value,
            e.std_error
        );
    }
    String::from_utf8(out).unwrap_or_default()
}
