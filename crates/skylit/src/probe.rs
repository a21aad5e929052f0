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
    /// Sun hours (`--sun-hours`, `--step`, `--location`, `--utc-offset`).
    pub sun: crate::sun::SunOptions,
}

/// The result: the CSV text and counts for the summary.
#[derive(Debug, Clone)]
pub struct ProbeResult {
    /// The output CSV (header and one line per point).
    pub csv: String,
    /// The estimates, in input order.
    pub estimates: Vec<Estimate>,
    /// Sun hours per point, in input order, with `--sun-hours`.
    pub sun_hours: Option<Vec<f64>>,
    /// Irradiation per point, in input order, with `--weather`.
    pub irradiation: Option<Vec<crate::sun::Irradiation>>,
    /// The sun's run, for the summary (`--sun-hours`, `--weather`).
    pub sun: Option<SunSummary>,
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

/// What the sun part of a probe did.
#[derive(Debug, Clone, PartialEq)]
pub struct SunSummary {
    /// Where the sun was placed.
    pub placement: crate::sun::Placement,
    /// Steps of the period, and the directions with the sun up.
    pub steps: usize,
    /// Sun directions traced.
    pub directions: usize,
    /// Hours with the sun up over the period.
    pub hours_up: f64,
    /// The backend that answered them.
    pub visibility: &'static str,
    /// The weather's line, with `--weather`.
    pub weather: Option<String>,
}

impl SunSummary {
    /// One line for the summary.
    pub fn render(&self) -> String {
        let l = self.placement.location;
        let mut line = format!(
            "sun at {:.5}, {:.5} ({}): {} steps, {} with the sun up ({:.2} h), visibility {}",
            l.lat_deg(),
            l.lon_deg(),
            self.placement.source,
            self.steps,
            self.directions,
            self.hours_up,
            self.visibility
        );
        if let Some(w) = &self.weather {
            line.push_str("\n  ");
            line.push_str(w);
        }
        line
    }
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
    options.sun.validate()?;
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

    // sun hours and irradiation: the period's sun positions and the
    // weather's hours, each one direction set for all points
    let (mut sun_hours, mut irradiation, mut sun) = (None, None, None);
    if let Some(job) = crate::sun::SunJob::new(&scene, &options.sun)? {
        let backend = crate::sun::sun_backend(options.visibility, engine.bvh(), local.len());
        (sun_hours, irradiation) = job.values(&*backend, &occluders, &local)?;
        sun = Some(SunSummary {
            placement: job.placement,
            steps: job.sun_hours.as_ref().map_or(0, |d| d.steps),
            directions: job.sun_hours.as_ref().map_or(0, |d| d.len()),
            hours_up: job.sun_hours.as_ref().map_or(0.0, |d| d.hours_up),
            visibility: backend.name(),
            weather: job.weather_line(),
        });
    }
    stages.trace += took();
    let csv = render_csv_with(
        &points,
        &estimates,
        sun_hours.as_deref(),
        irradiation.as_deref(),
    );
    stages.csv = took();
    Ok(ProbeResult {
        visibility: backend.name(),
        csv,
        estimates,
        sun_hours,
        irradiation,
        sun,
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
    render_csv_with(points, estimates, None, None)
}

/// The output CSV, with a `sun_hours` column (hours, 4 decimals) where
/// `sun_hours` is given and `direct_kwh_m2,diffuse_kwh_m2,global_kwh_m2`
/// (3 decimals) where `irradiation` is.
pub fn render_csv_with(
    points: &PointsFile,
    estimates: &[Estimate],
    sun_hours: Option<&[f64]>,
    irradiation: Option<&[crate::sun::Irradiation]>,
) -> String {
    let mut out = Vec::new();
    let mut extra = String::new();
    if sun_hours.is_some() {
        extra.push_str(",sun_hours");
    }
    if irradiation.is_some() {
        extra.push_str(",direct_kwh_m2,diffuse_kwh_m2,global_kwh_m2");
    }
    let _ = writeln!(out, "{},ao,std_error{extra}", points.header.join(","));
    for (i, (p, e)) in points.points.iter().zip(estimates).enumerate() {
        let _ = write!(
            out,
            "{},{:.4},{:.4}",
            p.fields.join(","),
            e.value,
            e.std_error
        );
        if let Some(h) = sun_hours {
            let _ = write!(out, ",{:.4}", h[i]);
        }
        if let Some(r) = irradiation {
            let r = r[i];
            let _ = write!(
                out,
                ",{:.3},{:.3},{:.3}",
                r.direct_kwh_m2, r.diffuse_kwh_m2, r.global_kwh_m2
            );
        }
        let _ = writeln!(out);
    }
    String::from_utf8(out).unwrap_or_default()
}
