//! `skylit probe`: AO (under the uniform sky: the sky view factor) and its
//! standard error at points in the model's own CRS.
//!
//! [`probe_points`] takes the points as numbers and returns typed values;
//! [`probe`] is the layer over it that reads a CSV file (`crate::points`)
//! and writes one, repeating the input columns and adding
//! `ao,std_error`. Points inside a solid or under the ground get values
//! near 0: their rays hit the geometry around them.

use std::path::Path;
use std::time::Instant;

use glam::{DVec3, Vec3};
use skylit_bake::ao::{AoEngine, AoSettings, Estimate};
use skylit_read::ReadOptions;
use skylit_visibility::Bvh;

use crate::points::PointsFile;
use crate::progress::Progress;
use crate::Error;

/// Everything a probe needs but the points, typed. The default is
/// `skylit probe` with no options (and no models yet).
#[derive(Debug, Clone, Default)]
pub struct ProbeOptions {
    /// Model files that form one scene.
    pub models: Vec<std::path::PathBuf>,
    /// What to read.
    pub read: ReadOptions,
    /// Sky, sampling, rays, maximum distance.
    pub ao: AoSettings,
    /// Which visibility backend answers the rays (`--visibility`).
    pub visibility: crate::visibility::VisibilityChoice,
    /// Sun hours (`--sun-hours`, `--step`, `--location`, `--utc-offset`).
    pub sun: crate::sun::SunOptions,
}

/// What [`probe_points`] found, in the order of its points.
#[derive(Debug, Clone)]
pub struct ProbeOutput {
    /// The estimates.
    pub estimates: Vec<Estimate>,
    /// Sun hours per point, with sun hours asked for.
    pub sun_hours: Option<Vec<f64>>,
    /// Irradiation per point, with a weather file.
    pub irradiation: Option<Vec<crate::sun::Irradiation>>,
    /// The sun's run, for the summary.
    pub sun: Option<SunSummary>,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Rays traced.
    pub rays: u64,
    /// The visibility backend that answered them (`bvh`, `parallel`, …).
    pub visibility: &'static str,
    /// Why that backend.
    pub visibility_reason: &'static str,
    /// Points far outside the model (also a line in `warnings`).
    pub far_points: Option<FarPoints>,
    /// Seconds by stage (`points` and `csv` are the CSV layer's, 0 here).
    pub stages: ProbeSeconds,
    /// Diagnostics of reading and warnings about the points, one line each.
    pub warnings: Vec<String>,
}

/// What [`probe`] did: the output CSV and the typed values under it.
#[derive(Debug, Clone)]
pub struct ProbeResult {
    /// The output CSV (header and one line per point).
    pub csv: String,
    /// The values and counts.
    pub probe: ProbeOutput,
    /// Seconds for reading, BVH, tracing and formatting, all stages.
    pub seconds: f64,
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

/// A point that cannot be probed: its index in the slice given to
/// [`probe_points`] and what is wrong (the CSV layer names its line).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("point {index}: {message}")]
pub struct PointError {
    /// 0-based index of the point.
    pub index: usize,
    /// What is wrong.
    pub message: String,
}

/// AO, and sun hours or irradiation where `options.sun` asks for them, at
/// `points`: `(position, normal)` with the position in the model's CRS and
/// axis order and the normal in its east, north, up (any length but 0).
/// The models are read and the BVH built here; the values come in the
/// order of `points`.
pub fn probe_points(
    options: &ProbeOptions,
    points: &[(DVec3, DVec3)],
    progress: &dyn Progress,
) -> Result<ProbeOutput, Error> {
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
    let (backend, reason) = options
        .visibility
        .for_points(&options.ao, points.len() as u64)?;

    // the scene and its occluders
    progress.stage("reading", 0);
    let (scene, _) = skylit_scene::load(&options.models, &options.read)?;
    stages.model = took();
    crate::progress::check(progress)?;
    let occluders = scene.triangle_corners();
    let engine = AoEngine::new(Bvh::build(&occluders), options.ao)?;

    // points and normals into the local frame; refuse what has no finite place there
    let mut local: Vec<(Vec3, Vec3)> = Vec::with_capacity(points.len());
    for (index, &(p, n)) in points.iter().enumerate() {
        let refuse = |message: String| Error::Point(PointError { index, message });
        if !(p.is_finite() && n.is_finite()) {
            return Err(refuse(format!("({p}, {n}) is not finite")));
        }
        let p_local = scene.frame.to_local(p);
        // scaled first: a normal of 1e300 is a direction like any other
        let n_local = scene.frame.normal_to_local(n / n.abs().max_element());
        if !p_local.is_finite() {
            return Err(refuse(format!(
                "point ({:?}, {:?}, {:?}) lies too far from the model to be placed in its local frame",
                p.x, p.y, p.z
            )));
        }
        if !(n_local.is_finite() && n_local.length() > 0.5) {
            return Err(refuse(format!(
                "normal ({:?}, {:?}, {:?}) has no direction",
                n.x, n.y, n.z
            )));
        }
        local.push((p_local, n_local));
    }
    let mut warnings = crate::diagnostic_lines(&scene.diagnostics);
    warnings.extend(crate::plausible::scene_warnings(&scene));
    let far_points = far_points(&scene, &local);
    warnings.extend(far_points.map(|f| f.line(&format!("point {}", f.first))));
    stages.setup = took();

    // trace
    progress.stage("probing", 0);
    let estimates = crate::visibility::estimate_many_with(backend, &engine, &local)?;
    progress.done();
    crate::progress::check(progress)?;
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
    Ok(ProbeOutput {
        estimates,
        sun_hours,
        irradiation,
        sun,
        triangles: scene.triangles.len(),
        rays,
        visibility: backend.name(),
        visibility_reason: reason,
        far_points,
        stages,
        warnings,
    })
}

/// A probe of the points in the CSV file `points` ([`crate::points`]): the
/// values of [`probe_points`] and the output CSV. A point that cannot be
/// probed is named by its line.
pub fn probe(
    options: &ProbeOptions,
    points: &Path,
    progress: &dyn Progress,
) -> Result<ProbeResult, Error> {
    let start = Instant::now();
    options.ao.check()?;
    options.sun.validate()?;
    let file = crate::points::read_points(points)?;
    let read = start.elapsed().as_secs_f64();
    let mut probe =
        probe_points(options, &file.positions_normals(), progress).map_err(|e| match e {
            Error::Point(PointError { index, message }) => {
                Error::Points(crate::points::PointsError {
                    file: points.display().to_string(),
                    line: file.points[index].line,
                    message,
                })
            }
            e => e,
        })?;
    if let Some(far) = &probe.far_points {
        // the warning names the first point by its line
        let first = format!("{}:{}", points.display(), file.points[far.first].line);
        if let Some(w) = probe.warnings.iter_mut().find(|w| w.contains(FAR_WARNING)) {
            *w = far.line(&first);
        }
    }
    probe.stages.points = read;
    let lap = Instant::now();
    let csv = render_csv_with(
        &file,
        &probe.estimates,
        probe.sun_hours.as_deref(),
        probe.irradiation.as_deref(),
    );
    probe.stages.csv = lap.elapsed().as_secs_f64();
    Ok(ProbeResult {
        csv,
        probe,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The far-points warning's kind.
const FAR_WARNING: &str = "probe-far-outside";

/// Points that lie far outside the model: nothing of it can shade them,
/// which usually means another CRS or axis order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarPoints {
    /// How many.
    pub count: usize,
    /// Of how many points.
    pub of: usize,
    /// The first one's index.
    pub first: usize,
    /// How far outside the model's bounds it lies, metres.
    pub first_distance_m: f64,
}

impl FarPoints {
    /// The warning line, naming the first point as `first`.
    pub fn line(&self, first: &str) -> String {
        format!(
            "warning {FAR_WARNING}: {} of {} points lie more than {:.0} km outside the model \
             (first: {first}, {:.1} km away), where nothing of it can shade them; are they in \
             the model's reference system and axis order?",
            self.count,
            self.of,
            crate::plausible::FAR_OUTSIDE_M / 1000.0,
            self.first_distance_m / 1000.0
        )
    }
}

/// The points more than [`crate::plausible::FAR_OUTSIDE_M`] outside the
/// scene's bounds, if any.
fn far_points(scene: &skylit_scene::Scene, local: &[(Vec3, Vec3)]) -> Option<FarPoints> {
    let bounds = scene.bounds();
    let mut far = local
        .iter()
        .map(|(p, _)| crate::plausible::outside_m(bounds, p.as_dvec3()))
        .enumerate()
        .filter(|&(_, d)| d > crate::plausible::FAR_OUTSIDE_M);
    let (first, first_distance_m) = far.next()?;
    Some(FarPoints {
        count: 1 + far.count(),
        of: local.len(),
        first,
        first_distance_m,
    })
}

/// The output CSV: input columns as written, then `ao,std_error`.
pub fn render_csv(points: &PointsFile, estimates: &[Estimate]) -> String {
    render_csv_with(points, estimates, None, None)
}

/// The output CSV, with a `sun_hours` column (hours, 4 decimals) where
/// `sun_hours` is given and `direct_kwh_m2,diffuse_kwh_m2,global_kwh_m2`
/// (3 decimals) where `irradiation` is. Input fields that need quotes
/// (a comma, a quote, a line break) get them.
pub fn render_csv_with(
    points: &PointsFile,
    estimates: &[Estimate],
    sun_hours: Option<&[f64]>,
    irradiation: Option<&[crate::sun::Irradiation]>,
) -> String {
    use std::fmt::Write;
    let mut out = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::with_capacity(points.points.len() * 64));
    // writing into a Vec cannot fail
    let mut header: Vec<&str> = points.header.iter().map(String::as_str).collect();
    header.extend(["ao", "std_error"]);
    if sun_hours.is_some() {
        header.push("sun_hours");
    }
    if irradiation.is_some() {
        header.extend(["direct_kwh_m2", "diffuse_kwh_m2", "global_kwh_m2"]);
    }
    let _ = out.write_record(&header);
    let mut number = String::new();
    let mut field = |out: &mut csv::Writer<Vec<u8>>, args: std::fmt::Arguments<'_>| {
        number.clear();
        let _ = number.write_fmt(args);
        let _ = out.write_field(&number);
    };
    for (i, e) in estimates.iter().enumerate().take(points.points.len()) {
        for f in points.fields(i) {
            let _ = out.write_field(f);
        }
        field(&mut out, format_args!("{:.4}", e.value));
        field(&mut out, format_args!("{:.4}", e.std_error));
        if let Some(h) = sun_hours {
            field(&mut out, format_args!("{:.4}", h[i]));
        }
        if let Some(r) = irradiation {
            let r = r[i];
            field(&mut out, format_args!("{:.3}", r.direct_kwh_m2));
            field(&mut out, format_args!("{:.3}", r.diffuse_kwh_m2));
            field(&mut out, format_args!("{:.3}", r.global_kwh_m2));
        }
        let _ = out.write_record(None::<&[u8]>);
    }
    let bytes = out.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}
