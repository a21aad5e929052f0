//! Sun hours and irradiation at points of a scene: where the model stands
//! on the globe (its CRS through `skylit-crs`, or `--location`), the sun's
//! path over a period or a weather file's hours (`skylit-sun`), and each
//! point's hours of unblocked sun in front of its surface, or its direct,
//! diffuse and global irradiation, through a per-direction backend (ADR
//! 0012).
//!
//! Irradiation, kWh/m² on the surface: direct = Σ DNI × cos(incidence) ×
//! V(sun) over the hours, the sun at each hour's middle; diffuse = the
//! Perez all-weather sky on Tregenza or Reinhart patches, Σ_p W_p cos θ_p
//! V_p (sky only: below the horizon is dark, ADR 0003); ground-reflected
//! = albedo × GHI × (1 − n_up) / 2, the isotropic view of open ground
//! below the horizon, unshaded (no ground is traced); global = their sum.
//!
//! The local frame's axes are the source CRS's grid axes (ADR 0001), so
//! the sun's true east-north-up direction is turned into them by the grid
//! frame at the model's origin ([`skylit_crs::Georef::grid_frame`]: grid
//! north is not true north). A model whose CRS cannot be placed needs
//! `--location`; its axes are then taken as east-north-up.

use std::path::PathBuf;

use glam::{DMat3, DVec3, Vec3};
use skylit_bake::weighted::weighted_sums;
use skylit_crs::Georef;
use skylit_scene::Scene;
use skylit_sun::perez::SkyHour;
pub use skylit_sun::{Location, Period, Step, UtcOffset};
use skylit_sun::{PatchSky, Patches, SunPath, Weather};
use skylit_visibility::directional::{BvhDirectional, DirectionalBackend};
use skylit_visibility::parallel::ParallelProjection;
use skylit_visibility::Bvh;

use crate::visibility::{VisibilityChoice, AUTO_PARALLEL_MIN_POINTS};
use crate::Error;

/// Which sky patches carry the diffuse sky (`--sky-patches`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkyPatches {
    /// Tregenza's 145.
    #[default]
    Tregenza,
    /// Reinhart's 577.
    Reinhart,
}

impl SkyPatches {
    /// The patches.
    pub fn patches(self) -> Patches {
        match self {
            SkyPatches::Tregenza => Patches::tregenza(),
            SkyPatches::Reinhart => Patches::reinhart(),
        }
    }
}

/// Ground albedo of the reflected term unless `--albedo` says otherwise
/// (Ladybug's default).
pub const DEFAULT_ALBEDO: f64 = 0.2;

/// What sun work a run does, typed (`--sun-hours`, `--step`,
/// `--location`, `--utc-offset`, `--weather`, `--period`,
/// `--sky-patches`, `--albedo`).
#[derive(Debug, Clone, PartialEq)]
pub struct SunOptions {
    /// Overrides the location from the model's CRS (`--location LAT,LON`).
    pub location: Option<Location>,
    /// Offset of local standard time from UTC (`--utc-offset`); `None`:
    /// UTC.
    pub utc_offset: Option<UtcOffset>,
    /// The period whose sun hours are counted (`--sun-hours`); `None`: no
    /// sun hours.
    pub sun_hours: Option<Period>,
    /// Time step (`--step`, default 10 min).
    pub step: Step,
    /// Weather file for irradiation (`--weather FILE.epw`); `None`: no
    /// irradiation.
    pub weather: Option<PathBuf>,
    /// The weather hours used (`--period`); `None`: the whole file. A
    /// typical year mixes years, so hours are chosen by month, day and time
    /// (a period of a year or longer takes every hour).
    pub period: Option<Period>,
    /// The diffuse sky's patches.
    pub sky_patches: SkyPatches,
    /// Ground albedo of the reflected term, 0..=1 (0: none).
    pub albedo: f64,
    /// Sun directions binned into sky cells of about this many degrees
    /// (`--sun-bin`; 0: every step and hour traced on its own). A bin's
    /// weight is the vector sum of its hours (DNI × direction), so only
    /// the shadows move, by at most the cell's half diagonal.
    pub sun_bin_deg: f64,
    /// Keep each texel's visibility to every sky patch and to the cells of
    /// the year's sun (`bake --sky-patches`), for `skylit relight`.
    pub relightable: bool,
}

impl Default for SunOptions {
    fn default() -> SunOptions {
        SunOptions {
            location: None,
            utc_offset: None,
            sun_hours: None,
            step: Step::default(),
            weather: None,
            period: None,
            sky_patches: SkyPatches::default(),
            albedo: DEFAULT_ALBEDO,
            sun_bin_deg: 0.0,
            relightable: false,
        }
    }
}

/// The bake's sun cells unless `--sun-bin` says otherwise: 1°, at most
/// 0.73° between a step's sun and the direction traced for it.
pub const DEFAULT_BAKE_SUN_BIN_DEG: f64 = 1.0;

impl SunOptions {
    /// Whether any sun work is asked for.
    pub fn any(&self) -> bool {
        self.sun_hours.is_some() || self.weather.is_some() || self.relightable
    }

    /// Checks what the types cannot: a period that its step can cover
    /// in a bounded number of steps (at most a million: about 19 years at
    /// 10 min).
    pub fn validate(&self) -> Result<(), Error> {
        if !(0.0..=1.0).contains(&self.albedo) {
            return Err(Error::BadOption {
                what: format!("--albedo {} must lie between 0 and 1", self.albedo),
            });
        }
        if !(0.0..=10.0).contains(&self.sun_bin_deg) {
            return Err(Error::BadOption {
                what: format!(
                    "--sun-bin {} must lie between 0 (every sun position traced) and 10 degrees",
                    self.sun_bin_deg
                ),
            });
        }
        if self.period.is_some() && self.weather.is_none() {
            return Err(Error::BadOption {
                what: "--period chooses weather hours and needs --weather FILE.epw (sun hours take their period from --sun-hours)".into(),
            });
        }
        if let Some(p) = &self.sun_hours {
            let steps = p.hours() * 3600.0 / f64::from(self.step.seconds());
            if steps > MAX_STEPS as f64 {
                return Err(Error::BadOption {
                    what: format!(
                        "--sun-hours {p} at --step {} is {steps:.0} steps; at most {MAX_STEPS} (a longer step, or a shorter period)",
                        self.step
                    ),
                });
            }
        }
        Ok(())
    }

    /// The offset in use: `--utc-offset`, else UTC.
    pub fn offset(&self) -> UtcOffset {
        self.utc_offset.unwrap_or(UtcOffset::UTC)
    }
}

/// Most time steps of one run.
pub const MAX_STEPS: usize = 1_000_000;

/// Where a scene stands: the sun's place, and the turn from true
/// east-north-up into the local frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Latitude, longitude, height of the model's origin.
    pub location: Location,
    /// ENU → local axes (the grid frame's transpose; the identity where
    /// the axes are taken as east-north-up).
    pub enu_to_local: DMat3,
    /// Where the location came from, for the summary.
    pub source: &'static str,
}

impl Placement {
    /// A unit ENU direction in the local frame.
    pub fn to_local(&self, enu: DVec3) -> DVec3 {
        self.enu_to_local * enu
    }
}

/// Places `scene` as [`place`] does, with the weather file's `LOCATION`
/// as the last resort where neither `--location` nor the CRS places it.
pub fn place_with_weather(
    scene: &Scene,
    location: Option<Location>,
    weather: Option<&Weather>,
) -> Result<Placement, Error> {
    match (place(scene, location), weather) {
        (Err(_), Some(w)) => Ok(Placement {
            location: Location::new(w.lat_deg, w.lon_deg, w.elevation_m)?,
            enu_to_local: DMat3::IDENTITY,
            source: "the weather file's LOCATION, axes taken as east-north-up",
        }),
        (placed, _) => placed,
    }
}

/// Places `scene`: its origin through its CRS, unless `location` says
/// where it is (then the CRS, where it can be placed, still turns the
/// axes; otherwise they are taken as east-north-up).
pub fn place(scene: &Scene, location: Option<Location>) -> Result<Placement, Error> {
    let origin = scene.frame.origin;
    let georef = Georef::new(&scene.frame.crs, None);
    let turn =
        |g: &Georef| -> Result<DMat3, Error> { Ok(g.grid_frame(origin)?.grid_to_enu.transpose()) };
    match (location, georef) {
        (Some(location), Ok(g)) => Ok(Placement {
            location,
            enu_to_local: turn(&g)?,
            source: "--location, axes from the CRS",
        }),
        (Some(location), Err(_)) => Ok(Placement {
            location,
            enu_to_local: DMat3::IDENTITY,
            source: "--location, axes taken as east-north-up",
        }),
        (None, Ok(g)) => {
            let here = g.geodetic(origin)?;
            Ok(Placement {
                location: Location::new(here.lat_deg, here.lon_deg, here.h_m)?,
                enu_to_local: turn(&g)?,
                source: "the model's CRS",
            })
        }
        (None, Err(e)) => Err(Error::BadOption {
            what: format!("sun positions need the model's place on the globe: {e}; or give --location LAT,LON"),
        }),
    }
}

/// The sun directions of a period in the local frame, grouped by step
/// length (every step but perhaps the last has the period's step).
#[derive(Debug, Clone, PartialEq)]
pub struct SunDirections {
    /// Per step length: its hours and the unit local directions of the
    /// steps of that length with the sun up and above the local horizon.
    pub groups: Vec<(f64, Vec<Vec3>)>,
    /// Steps in the period.
    pub steps: usize,
    /// Hours of the period with the sun up (an open horizontal point's sun
    /// hours).
    pub hours_up: f64,
}

impl SunDirections {
    /// The sun over `period` at `step` for `placement`.
    pub fn new(
        placement: &Placement,
        offset: UtcOffset,
        period: &Period,
        step: Step,
    ) -> Result<SunDirections, Error> {
        let path = SunPath::new(&placement.location, offset, period, step)?;
        let mut groups: Vec<(f64, Vec<Vec3>)> = Vec::new();
        for s in &path.samples {
            let d = placement.to_local(s.enu).as_vec3().normalize();
            // the turn keeps up; a sun a hair above the horizon can still
            // round to it in f32, and then lights nothing
            if d.z <= 0.0 {
                continue;
            }
            let hours = s.step.hours();
            match groups.iter_mut().find(|(h, _)| *h == hours) {
                Some((_, dirs)) => dirs.push(d),
                None => groups.push((hours, vec![d])),
            }
        }
        Ok(SunDirections {
            groups,
            steps: path.steps,
            hours_up: path.hours_up(),
        })
    }

    /// Directions in all groups.
    pub fn len(&self) -> usize {
        self.groups.iter().map(|(_, d)| d.len()).sum()
    }

    /// Whether the sun is never up.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The per-direction backend for sun work over `points` points: `bvh`
/// asked for, or `auto` with few points, traces ray by ray; otherwise the
/// exact parallel projection (sun hours stay exact: no depth images).
pub fn sun_backend<'a>(
    choice: VisibilityChoice,
    bvh: &'a Bvh,
    points: usize,
) -> Box<dyn DirectionalBackend + 'a> {
    let ray_by_ray = match choice {
        VisibilityChoice::Bvh => true,
        VisibilityChoice::Auto => (points as u64) < AUTO_PARALLEL_MIN_POINTS,
        _ => false,
    };
    if ray_by_ray {
        Box::new(BvhDirectional { bvh })
    } else {
        Box::new(ParallelProjection)
    }
}

/// Each point's sun hours (`(p, n)` on their surface, local frame): hours
/// of the steps in which the sun is up, in front of the surface and not
/// blocked by `occluders`; NaN for a point without a finite place or
/// normal.
pub fn sun_hours(
    backend: &dyn DirectionalBackend,
    occluders: &[[Vec3; 3]],
    points: &[(Vec3, Vec3)],
    sun: &SunDirections,
) -> Result<Vec<f64>, Error> {
    let mut hours = vec![0.0f64; points.len()];
    for (step_h, dirs) in &sun.groups {
        let weights = vec![1.0f32; dirs.len()];
        let (sums, _) = weighted_sums(backend, occluders, points, dirs, &weights)?;
        for (h, s) in hours.iter_mut().zip(sums) {
            match s {
                Some(s) => *h += f64::from(s.visible) * step_h,
                None => *h = f64::NAN,
            }
        }
    }
    Ok(hours)
}

/// A weather file's hours as two global direction sets in the local
/// frame: the sun of each hour with direct light, weighted by its DNI, and
/// the cumulative Perez sky on its patches.
#[derive(Debug, Clone, PartialEq)]
pub struct WeatherSky {
    /// Sun directions (unit, local, above the horizon), one per hour with
    /// the sun up and DNI > 0.
    pub sun_dirs: Vec<Vec3>,
    /// Their DNI, kWh/m².
    pub sun_kwh: Vec<f32>,
    /// Patch centres, unit, local.
    pub patch_dirs: Vec<Vec3>,
    /// Cumulative patch weights, kWh/m² per unit cosine.
    pub patch_kwh: Vec<f32>,
    /// Sums over the hours used: GHI, DNI, DHI, kWh/m².
    pub ghi_kwh: f64,
    /// See `ghi_kwh`.
    pub dni_kwh: f64,
    /// See `ghi_kwh`.
    pub dhi_kwh: f64,
    /// Hours used.
    pub hours: usize,
    /// The patches' name.
    pub patches: &'static str,
    /// The sun of every hour of the file with the sun up (any DNI, any
    /// period): the directions a relightable bake keeps.
    pub year_dirs: Vec<Vec3>,
}

impl WeatherSky {
    /// The hours of `weather` in `period` (by month, day and time; all for
    /// `None` or a year or longer) at `placement`, their stamps read at
    /// `offset`.
    pub fn new(
        placement: &Placement,
        weather: &Weather,
        offset: skylit_sun::UtcOffset,
        period: Option<&Period>,
        patches: SkyPatches,
    ) -> Result<WeatherSky, Error> {
        let mut sky = PatchSky::new(patches.patches());
        let (mut sun_dirs, mut sun_kwh) = (Vec::new(), Vec::new());
        let (mut ghi, mut dni, mut dhi, mut hours) = (0.0, 0.0, 0.0, 0);
        let mut year_dirs = Vec::new();
        for h in &weather.hours {
            let sun = skylit_sun::sun_position(&placement.location, offset, h.middle_s())?;
            let enu = sun.enu();
            if sun.is_up() {
                let d = placement.to_local(enu).as_vec3().normalize();
                if d.z > 0.0 {
                    year_dirs.push(d);
                }
            }
            if !period.is_none_or(|p| in_season(p, h.start)) {
                continue;
            }
            hours += 1;
            ghi += h.ghi / 1000.0;
            dni += h.dni / 1000.0;
            dhi += h.dhi / 1000.0;
            sky.add_hour(&SkyHour {
                sun: enu,
                dni: h.dni,
                dhi: h.dhi,
                extra_dni: h.extra_dni,
            });
            if sun.is_up() && h.dni > 0.0 {
                let d = placement.to_local(enu).as_vec3().normalize();
                if d.z > 0.0 {
                    sun_dirs.push(d);
                    sun_kwh.push((h.dni / 1000.0) as f32);
                }
            }
        }
        let patch_dirs = sky
            .patches
            .dirs()
            .iter()
            .map(|&d| placement.to_local(d).as_vec3().normalize())
            .collect();
        Ok(WeatherSky {
            sun_dirs,
            sun_kwh,
            patch_dirs,
            patch_kwh: sky.weights_kwh.iter().map(|&w| w as f32).collect(),
            ghi_kwh: ghi,
            dni_kwh: dni,
            dhi_kwh: dhi,
            hours,
            patches: sky.patches.name,
            year_dirs,
        })
    }
}

/// Whether the hour starting at `t` lies in `period` by month, day and
/// time of day (a typical year's rows come from different years): all
/// hours for a period of 365 days or more; a period that runs into the
/// next year wraps.
pub(crate) fn in_season(period: &Period, t: skylit_sun::LocalTime) -> bool {
    if period.hours() >= 365.0 * 24.0 {
        return true;
    }
    let key = |t: skylit_sun::LocalTime| {
        let c = t.civil();
        (c.month, c.day, c.second_of_day)
    };
    let (a, b, k) = (key(period.start()), key(period.end()), key(t));
    if a < b {
        a <= k && k < b
    } else {
        k >= a || k < b
    }
}

/// One point's irradiation over the weather hours, kWh/m².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Irradiation {
    /// Direct: Σ DNI cos(incidence) V(sun).
    pub direct_kwh_m2: f64,
    /// Diffuse from the sky, plus the ground-reflected term.
    pub diffuse_kwh_m2: f64,
    /// The ground-reflected part of `diffuse_kwh_m2`.
    pub ground_kwh_m2: f64,
    /// Direct + diffuse.
    pub global_kwh_m2: f64,
}

/// Each point's irradiation (`(p, n)` on their surface, local frame) under
/// `sky` with ground albedo `albedo`; NaN for a point without a finite
/// place or normal.
pub fn irradiation(
    backend: &dyn DirectionalBackend,
    occluders: &[[Vec3; 3]],
    points: &[(Vec3, Vec3)],
    sky: &WeatherSky,
    albedo: f64,
) -> Result<Vec<Irradiation>, Error> {
    let (direct, _) = weighted_sums(backend, occluders, points, &sky.sun_dirs, &sky.sun_kwh)?;
    let (diffuse, _) = weighted_sums(backend, occluders, points, &sky.patch_dirs, &sky.patch_kwh)?;
    let total = |s: &skylit_visibility::directional::PointSums| {
        s.num.iter().map(|&v| f64::from(v)).sum::<f64>()
    };
    Ok(points
        .iter()
        .zip(direct.iter().zip(&diffuse))
        .map(|(&(_, n), sums)| match sums {
            (Some(a), Some(b)) => {
                let up = f64::from(n.normalize().z);
                let ground = albedo * sky.ghi_kwh * (1.0 - up) / 2.0;
                let direct = total(a);
                let diffuse = total(b) + ground;
                Irradiation {
                    direct_kwh_m2: direct,
                    diffuse_kwh_m2: diffuse,
                    ground_kwh_m2: ground,
                    global_kwh_m2: direct + diffuse,
                }
            }
            _ => Irradiation {
                direct_kwh_m2: f64::NAN,
                diffuse_kwh_m2: f64::NAN,
                ground_kwh_m2: f64::NAN,
                global_kwh_m2: f64::NAN,
            },
        })
        .collect())
}

/// Everything a run's sun work needs once the scene is read: where the
/// model stands, the sun's steps of `--sun-hours`, the weather's sky.
#[derive(Debug, Clone)]
pub struct SunJob {
    /// Where the sun was placed.
    pub placement: Placement,
    /// The sun over `--sun-hours`.
    pub sun_hours: Option<SunDirections>,
    /// The weather's hours (`--weather`).
    pub sky: Option<WeatherSky>,
    /// The weather file, as given.
    pub weather_file: Option<String>,
    /// Ground albedo.
    pub albedo: f64,
    /// Sun cells' size, degrees (0: every direction traced).
    pub sun_bin_deg: f64,
    /// The sky patches.
    pub sky_patches: SkyPatches,
    /// With `relightable`: the sun of every hour of a year (the weather
    /// file's, else 2026 at the hours' middles), local, above the horizon.
    pub relight_year: Option<Vec<Vec3>>,
}

impl SunJob {
    /// Sets up `options`' sun work for `scene` (`None` where none is asked).
    pub fn new(scene: &Scene, options: &SunOptions) -> Result<Option<SunJob>, Error> {
        if !options.any() {
            return Ok(None);
        }
        options.validate()?;
        let weather = match &options.weather {
            Some(path) => Some(Weather::read(path)?),
            None => None,
        };
        let placement = place_with_weather(scene, options.location, weather.as_ref())?;
        let offset = options
            .utc_offset
            .or(weather.as_ref().map(|w| w.utc_offset))
            .unwrap_or(UtcOffset::UTC);
        let sun_hours = match &options.sun_hours {
            Some(period) => Some(SunDirections::new(
                &placement,
                offset,
                period,
                options.step,
            )?),
            None => None,
        };
        let sky = match &weather {
            Some(w) => Some(WeatherSky::new(
                &placement,
                w,
                offset,
                options.period.as_ref(),
                options.sky_patches,
            )?),
            None => None,
        };
        let relight_year = match (&sky, options.relightable) {
            (_, false) => None,
            (Some(sky), true) => Some(sky.year_dirs.clone()),
            (None, true) => {
                let year = Period::parse("2026-01-01/2026-12-31")?;
                let path = SunPath::new(&placement.location, offset, &year, Step::parse("1h")?)?;
                Some(
                    path.samples
                        .iter()
                        .map(|s| placement.to_local(s.enu).as_vec3().normalize())
                        .filter(|d| d.z > 0.0)
                        .collect(),
                )
            }
        };
        Ok(Some(SunJob {
            placement,
            sun_hours,
            sky,
            weather_file: weather.map(|w| w.file),
            albedo: options.albedo,
            sun_bin_deg: options.sun_bin_deg,
            sky_patches: options.sky_patches,
            relight_year,
        }))
    }

    /// Sun hours and irradiation of `points` through `backend`.
    #[allow(clippy::type_complexity)]
    pub fn values(
        &self,
        backend: &dyn DirectionalBackend,
        occluders: &[[Vec3; 3]],
        points: &[(Vec3, Vec3)],
    ) -> Result<(Option<Vec<f64>>, Option<Vec<Irradiation>>), Error> {
        let hours = match &self.sun_hours {
            Some(d) => Some(sun_hours(backend, occluders, points, d)?),
            None => None,
        };
        let irradiation = match &self.sky {
            Some(sky) => Some(irradiation(backend, occluders, points, sky, self.albedo)?),
            None => None,
        };
        Ok((hours, irradiation))
    }

    /// One line for the summary of the weather part.
    pub fn weather_line(&self) -> Option<String> {
        let sky = self.sky.as_ref()?;
        Some(format!(
            "weather {}: {} hours (GHI {:.1}, DNI {:.1}, DHI {:.1} kWh/m²), {} sun directions, {} {} patches, albedo {}",
            self.weather_file.as_deref().unwrap_or(""),
            sky.hours,
            sky.ghi_kwh,
            sky.dni_kwh,
            sky.dhi_kwh,
            sky.sun_dirs.len(),
            sky.patch_dirs.len(),
            sky.patches,
            self.albedo
        ))
    }
}

/// Sun hours per PNG level of the sun-hours maps (16 bits: up to 6553.5 h,
/// more than a year of daylight anywhere).
pub const SUN_HOURS_SCALE: f64 = 0.1;

/// kWh/m² per PNG level of the irradiation maps (16 bits: up to 3276.75
/// kWh/m², above any annual global irradiation on Earth).
pub const IRRADIATION_SCALE: f64 = 0.05;

/// Per-texel sun maps of an atlas: one value per texel of each page
/// (dilated into gutters and empty space, as the light maps are).
#[derive(Debug, Clone, PartialEq)]
pub struct SunMaps {
    /// Sun hours per page, row-major, with `--sun-hours`.
    pub sun_hours: Option<Vec<Vec<f32>>>,
    /// Global irradiation (kWh/m²) per page, with `--weather`.
    pub global_kwh_m2: Option<Vec<Vec<f32>>>,
    /// Page sizes, `[width, height]`.
    pub sizes: Vec<[u32; 2]>,
    /// Sample points traced (one a texel).
    pub samples: u64,
    /// Directions traced for each.
    pub directions: usize,
    /// The kept visibility (`SunOptions::relightable`).
    pub visibility: Option<crate::relight::SkyVisibility>,
}

/// Texels per batch of the texel sun bake (their bits, a few hundred
/// bytes each, and their points).
const SUN_BATCH_TEXELS: usize = 1 << 18;

/// What the texel sun bake traces: the sky patches (with weather or kept
/// visibility), the irradiation cells (the weather's sun, or the year's
/// cells when kept), the sun-hours cells; and the weights of each.
struct Traced {
    dirs: Vec<Vec3>,
    weights: crate::relight::Weights,
    /// The kept part: patches and irradiation cells.
    keep: Option<crate::relight::SunCells>,
    irradiation: bool,
    hours: bool,
}

impl Traced {
    fn new(job: &SunJob) -> Traced {
        use crate::relight::{SunCells, Weights};
        let deg = job.sun_bin_deg;
        let mut w = Weights::default();
        let mut dirs = Vec::new();
        let patch_dirs: Vec<Vec3> = match &job.sky {
            Some(sky) => sky.patch_dirs.clone(),
            None if job.relight_year.is_some() => job
                .sky_patches
                .patches()
                .dirs()
                .iter()
                .map(|&d| job.placement.to_local(d).as_vec3().normalize())
                .collect(),
            None => Vec::new(),
        };
        for (k, d) in patch_dirs.iter().enumerate() {
            let weight = job.sky.as_ref().map_or(0.0, |s| f64::from(s.patch_kwh[k]));
            w.patches.push((d.as_dvec3(), weight));
        }
        dirs.extend(&patch_dirs);
        let cells = match (&job.relight_year, &job.sky) {
            (Some(year), _) => Some(SunCells::new(year, deg)),
            (None, Some(sky)) => Some(SunCells::new(&sky.sun_dirs, deg)),
            (None, None) => None,
        };
        if let Some(cells) = &cells {
            w.cells = match &job.sky {
                Some(sky) => {
                    cells
                        .sums(
                            sky.sun_dirs
                                .iter()
                                .zip(&sky.sun_kwh)
                                .map(|(&d, &k)| (d, f64::from(k))),
                        )
                        .0
                }
                None => vec![DVec3::ZERO; cells.len()],
            };
            dirs.extend(&cells.dirs);
        }
        if let Some(sky) = &job.sky {
            w.ground_kwh = job.albedo * sky.ghi_kwh;
        }
        if let Some(sun) = &job.sun_hours {
            let all: Vec<(Vec3, f64)> = sun
                .groups
                .iter()
                .flat_map(|(h, d)| d.iter().map(move |&d| (d, *h)))
                .collect();
            let hour_dirs: Vec<Vec3> = all.iter().map(|a| a.0).collect();
            let hour_cells = SunCells::new(&hour_dirs, deg);
            w.hours = hour_cells.totals(all);
            dirs.extend(&hour_cells.dirs);
        }
        Traced {
            dirs,
            weights: w,
            keep: job.relight_year.as_ref().and(cells),
            irradiation: job.sky.is_some(),
            hours: job.sun_hours.is_some(),
        }
    }
}

/// Bakes `job` per texel of `atlas`: each texel's centre through
/// `backend` (one sample: the sun's maps are sharp enough at the texel's
/// size, and a texel's visibility bits are those of one point), the bits
/// weighted into sun hours and global irradiation; with
/// `SunOptions::relightable` the bits of the patches and the year's sun
/// cells are kept for [`crate::relight`].
pub fn bake_sun_maps(
    scene: &Scene,
    atlas: &skylit_atlas::Atlas,
    backend: &dyn DirectionalBackend,
    occluders: &[[Vec3; 3]],
    job: &SunJob,
) -> Result<SunMaps, Error> {
    use rayon::prelude::*;
    use skylit_visibility::directional::bit_words;

    let traced = Traced::new(job);
    let words = bit_words(traced.dirs.len());
    let sizes: Vec<[u32; 2]> = atlas.pages.iter().map(|p| [p.width, p.height]).collect();
    let blank = || -> Vec<Vec<f32>> {
        sizes
            .iter()
            .map(|s| vec![0.0; (s[0] * s[1]) as usize])
            .collect()
    };
    let mut hours_pages = traced.hours.then(blank);
    let mut global_pages = traced.irradiation.then(blank);
    let mut kept: Option<Vec<crate::relight::PageBits>> = traced.keep.as_ref().map(|_| {
        (0..atlas.pages.len() as u32)
            .map(|p| crate::relight::PageBits {
                size: sizes[p as usize],
                slots: atlas.page_slots(p),
                covered: atlas.coverage(scene, p),
                ..Default::default()
            })
            .collect()
    });
    let keep_words = traced
        .keep
        .as_ref()
        .map_or(0, |c| bit_words(traced.weights.patches.len() + c.len()));
    let keep_count = traced.weights.patches.len() + traced.keep.as_ref().map_or(0, |c| c.len());
    // the texel centres: the atlas with one sample a texel
    let mut centres = atlas.clone();
    centres.options.samples_per_texel = 1;
    let mut texels: Vec<skylit_atlas::TexelRef> = Vec::new();
    let mut points: Vec<(Vec3, Vec3)> = Vec::new();
    let mut flush = |texels: &mut Vec<skylit_atlas::TexelRef>,
                     points: &mut Vec<(Vec3, Vec3)>|
     -> Result<(), Error> {
        let (bits, _) =
            skylit_bake::weighted::visibility_bits(backend, occluders, points, &traced.dirs)?;
        let values: Vec<(f64, f64)> = points
            .par_iter()
            .enumerate()
            .map(|(k, &(_, n))| {
                let b = &bits[k * words..(k + 1) * words];
                let n = n.normalize_or_zero();
                (traced.weights.sun_hours(b), traced.weights.global(b, n))
            })
            .collect();
        for (k, (t, (h, g))) in texels.iter().zip(values).enumerate() {
            let i = (t.y * sizes[t.page as usize][0] + t.x) as usize;
            if let Some(pages) = hours_pages.as_mut() {
                pages[t.page as usize][i] = h as f32;
            }
            if let Some(pages) = global_pages.as_mut() {
                pages[t.page as usize][i] = g as f32;
            }
            if let Some(pages) = kept.as_mut() {
                let page = &mut pages[t.page as usize];
                page.texels.push(i as u32);
                page.normals.push(points[k].1.normalize_or_zero());
                let b = &bits[k * words..(k + 1) * words];
                // the kept directions come first: their words, the bits
                // past them cleared
                for (w, &word) in b.iter().enumerate().take(keep_words) {
                    let mut word = word;
                    let past = keep_count.saturating_sub(64 * w);
                    if past < 64 {
                        word &= (1u64 << past) - 1;
                    }
                    page.bits.push(word);
                }
            }
        }
        texels.clear();
        points.clear();
        Ok(())
    };
    let mut samples = 0u64;
    for chart in 0..atlas.charts.len() as u32 {
        centres.for_each_texel(scene, chart, |t, s| {
            texels.push(t);
            points.push((s[0].p, s[0].n));
        });
        if points.len() >= SUN_BATCH_TEXELS {
            samples += points.len() as u64;
            flush(&mut texels, &mut points)?;
        }
    }
    samples += points.len() as u64;
    flush(&mut texels, &mut points)?;
    for pages in [hours_pages.as_mut(), global_pages.as_mut()]
        .into_iter()
        .flatten()
    {
        for (i, page) in pages.iter_mut().enumerate() {
            atlas.dilate_page(scene, i as u32, page);
        }
    }
    let visibility = match (kept, traced.keep) {
        (Some(pages), Some(cells)) => Some(crate::relight::SkyVisibility {
            fingerprint: String::new(),
            placement: job.placement,
            patches: job.sky_patches,
            cells,
            gutter: atlas.options.gutter_texels,
            pages,
        }),
        _ => None,
    };
    Ok(SunMaps {
        sun_hours: hours_pages,
        global_kwh_m2: global_pages,
        sizes,
        samples,
        directions: traced.dirs.len(),
        visibility,
    })
}

impl SunMaps {
    /// The maps as 16-bit grey PNGs (value = scale × level,
    /// [`SUN_HOURS_SCALE`], [`IRRADIATION_SCALE`]), named
    /// `<stem>_sun_hours_<page>.png` and `<stem>_irradiation_<page>.png`.
    pub fn pngs(&self, stem: &str) -> Result<Vec<(String, Vec<u8>)>, Error> {
        use skylit_export::{encode_grey_png, GreyImage, PngDepth};
        let mut out = Vec::new();
        for (kind, scale, pages) in [
            ("sun_hours", SUN_HOURS_SCALE, &self.sun_hours),
            ("irradiation", IRRADIATION_SCALE, &self.global_kwh_m2),
        ] {
            let Some(pages) = pages else { continue };
            for (i, page) in pages.iter().enumerate() {
                let levels: Vec<f32> = page
                    .iter()
                    .map(|&v| (f64::from(v) / (scale * 65535.0)) as f32)
                    .collect();
                let image = GreyImage {
                    width: self.sizes[i][0],
                    height: self.sizes[i][1],
                    values: &levels,
                };
                out.push((
                    format!("{stem}_{kind}_{i}.png"),
                    encode_grey_png(image, PngDepth::Sixteen)?,
                ));
            }
        }
        Ok(out)
    }
}
