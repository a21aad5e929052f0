//! Relightable visibility: the sun's directions binned into sky cells,
//! each texel's visibility kept as bits over the sky patches and the cells
//! of the year's sun, written beside a bake as `<stem>_sky_visibility.bin`,
//! and `skylit relight`, which applies another weather file, period or
//! albedo to those bits without tracing (daylight coefficients; ADR 0012).
//!
//! # Sun cells
//!
//! The sky above the horizon is cut into bands of `deg` degrees of
//! altitude, each band into `round(360 cos(mid) / deg)` (at least one)
//! azimuth cells of equal width. A cell is traced once, along its centre.
//! The hours that fall into a cell add their DNI × direction into one
//! vector `S`; a surface with normal `n` gets `max(0, S · n)` where the
//! centre is free. Unshaded, that is Σ DNI cos θ exactly (while all the
//! cell's hours face the surface); only the shadows move, by at most the
//! cell's half diagonal (0.73° for 1° cells). `deg = 0` traces every
//! direction on its own.
//!
//! # The file (version 1, little-endian)
//!
//! ```text
//! magic     8 bytes  "SKYLTVIS"
//! version   u32      1
//! fingerprint  u32 length + UTF-8: the bake's options and inputs, hashed
//! location  f64 × 3  latitude, longitude (degrees), height (m)
//! turn      f64 × 9  ENU → local axes, row-major
//! patches   u32      145 (Tregenza) or 577 (Reinhart)
//! cell deg  f64      the sun cells' size (0: one direction a cell)
//! cells     u32 count, then per cell: u64 id, f32 × 3 traced direction
//! gutter    u32      the atlas's gutter texels
//! pages     u32 count, then per page:
//!   width, height    u32 × 2
//!   slots            u32 count, then [x, y, w, h] u32 × 4 each
//!   coverage         ceil(w h / 64) u64 words, bit i = texel i covered
//!   texels           u32 count, then per texel: u32 index (y w + x),
//!                    f32 × 3 unit normal, ceil((patches + cells) / 64)
//!                    u64 words of visibility bits, patches first
//! ```
//!
//! A bit is set where its direction faces the texel (`d · n > 0`) and is
//! free. The texel's point is its centre, one sample.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3, Vec3};
use skylit_sun::{PatchSky, Weather};

use crate::sun::{Placement, SkyPatches, UtcOffset};
use crate::Error;

/// The file's first bytes.
pub const MAGIC: &[u8; 8] = b"SKYLTVIS";

/// The format version this build writes and reads.
pub const VERSION: u32 = 1;

/// The file name beside a bake whose outputs are named after `stem`.
pub fn file_name(stem: &str) -> String {
    format!("{stem}_sky_visibility.bin")
}

/// The cell of unit direction `d` (above the horizon) in cells of `deg`
/// degrees: band in the high 32 bits, azimuth cell in the low ones.
pub fn cell_id(d: Vec3, deg: f64) -> u64 {
    let d = d.as_dvec3().normalize();
    let alt = d.z.clamp(-1.0, 1.0).asin().to_degrees();
    let bands = (90.0 / deg).ceil() as u64;
    let band = ((alt / deg).floor().max(0.0) as u64).min(bands - 1);
    let n = band_cells(band, deg);
    let az = d.y.atan2(d.x).to_degrees().rem_euclid(360.0);
    let k = ((az / 360.0 * n as f64).floor() as u64).min(n - 1);
    band << 32 | k
}

/// Azimuth cells of altitude band `band`.
fn band_cells(band: u64, deg: f64) -> u64 {
    let mid = ((band as f64 + 0.5) * deg).min(90.0).to_radians();
    ((360.0 * mid.cos() / deg).round() as u64).max(1)
}

/// The direction traced for cell `id`: its centre, unit, above the
/// horizon.
pub fn cell_centre(id: u64, deg: f64) -> Vec3 {
    let (band, k) = (id >> 32, id & 0xffff_ffff);
    let n = band_cells(band, deg);
    let top = ((band as f64 + 1.0) * deg).min(90.0);
    let alt = ((band as f64 * deg + top) / 2.0).to_radians();
    let az = ((k as f64 + 0.5) * 360.0 / n as f64).to_radians();
    DVec3::new(alt.cos() * az.cos(), alt.cos() * az.sin(), alt.sin())
        .normalize()
        .as_vec3()
}

/// The traced directions of a set of sun positions.
#[derive(Debug, Clone, PartialEq)]
pub struct SunCells {
    /// Cell size, degrees (0: every direction its own cell).
    pub deg: f64,
    /// Cell ids, ascending (with `deg = 0`: 0, 1, …).
    pub ids: Vec<u64>,
    /// The direction traced per cell.
    pub dirs: Vec<Vec3>,
}

impl SunCells {
    /// The cells that `dirs` (unit, above the horizon) fall into.
    pub fn new(dirs: &[Vec3], deg: f64) -> SunCells {
        if deg <= 0.0 {
            return SunCells {
                deg: 0.0,
                ids: (0..dirs.len() as u64).collect(),
                dirs: dirs.to_vec(),
            };
        }
        let mut ids: Vec<u64> = dirs.iter().map(|&d| cell_id(d, deg)).collect();
        ids.sort_unstable();
        ids.dedup();
        let dirs = ids.iter().map(|&id| cell_centre(id, deg)).collect();
        SunCells { deg, ids, dirs }
    }

    /// Cells.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The cell that direction `d` belongs to, and whether it is its own
    /// (`false`: no cell holds it and the nearest traced direction stands
    /// in). `None` when there are no cells.
    pub fn find(&self, d: Vec3) -> Option<(usize, bool)> {
        if self.deg > 0.0 {
            if let Ok(k) = self.ids.binary_search(&cell_id(d, self.deg)) {
                return Some((k, true));
            }
        }
        let (k, dot) = self
            .dirs
            .iter()
            .map(|c| c.dot(d))
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        Some((k, self.deg <= 0.0 && dot >= 1.0 - 1e-7))
    }

    /// [`SunCells::find`], with the shortcut that the `i`-th of the
    /// directions the cells were made from is the `i`-th cell when every
    /// direction is its own.
    fn find_at(&self, i: usize, d: Vec3) -> Option<(usize, bool)> {
        if self.deg <= 0.0 && self.dirs.get(i) == Some(&d) {
            return Some((i, true));
        }
        self.find(d)
    }

    /// Each cell's `Σ w d` over `items` (direction, weight), and the
    /// number of items that no cell held.
    pub fn sums(&self, items: impl IntoIterator<Item = (Vec3, f64)>) -> (Vec<DVec3>, usize) {
        let mut sums = vec![DVec3::ZERO; self.len()];
        let mut strays = 0;
        for (i, (d, w)) in items.into_iter().enumerate() {
            if let Some((k, own)) = self.find_at(i, d) {
                sums[k] += w * d.as_dvec3();
                strays += usize::from(!own);
            }
        }
        (sums, strays)
    }

    /// Each cell's `Σ w` over `items`.
    pub fn totals(&self, items: impl IntoIterator<Item = (Vec3, f64)>) -> Vec<f64> {
        let mut totals = vec![0.0; self.len()];
        for (i, (d, w)) in items.into_iter().enumerate() {
            if let Some((k, _)) = self.find_at(i, d) {
                totals[k] += w;
            }
        }
        totals
    }
}

/// What a texel's bits are weighted with: the traced directions are the
/// patches, then the irradiation cells, then the sun-hours cells.
#[derive(Debug, Clone, Default)]
pub struct Weights {
    /// Patch centres and their cumulative weights, kWh/m² per unit cosine.
    pub patches: Vec<(DVec3, f64)>,
    /// Irradiation cells: `Σ DNI d`, kWh/m².
    pub cells: Vec<DVec3>,
    /// Sun-hours cells (after the irradiation cells): hours.
    pub hours: Vec<f64>,
    /// Ground-reflected term: albedo × GHI, kWh/m².
    pub ground_kwh: f64,
}

impl Weights {
    /// Global irradiation, kWh/m², of a texel with unit normal `n` and
    /// visibility `bits` (patches from bit 0, then the cells).
    pub fn global(&self, bits: &[u64], n: Vec3) -> f64 {
        let n = n.as_dvec3();
        let bit = |j: usize| bits[j / 64] >> (j % 64) & 1 == 1;
        let mut sky = 0.0;
        for (j, &(d, w)) in self.patches.iter().enumerate() {
            if bit(j) {
                sky += w * d.dot(n).max(0.0);
            }
        }
        let mut direct = 0.0;
        let first = self.patches.len();
        for (j, s) in self.cells.iter().enumerate() {
            if bit(first + j) {
                direct += s.dot(n).max(0.0);
            }
        }
        direct + sky + self.ground_kwh * (1.0 - n.z) / 2.0
    }

    /// Sun hours of a texel with visibility `bits`.
    pub fn sun_hours(&self, bits: &[u64]) -> f64 {
        let first = self.patches.len() + self.cells.len();
        self.hours
            .iter()
            .enumerate()
            .filter(|&(j, _)| bits[(first + j) / 64] >> ((first + j) % 64) & 1 == 1)
            .map(|(_, h)| h)
            .sum()
    }
}

/// The patches' weights under `weather`'s hours in `period` (by month,
/// day and time; all for `None`), its cells' sums of the same hours, GHI,
/// and the hours used and the hours that fell outside every cell.
pub struct Relit {
    /// The weights.
    pub weights: Weights,
    /// Hours used.
    pub hours: usize,
    /// Hours with direct sun whose cell was not kept (the nearest kept
    /// cell stands in).
    pub strays: usize,
    /// GHI summed, kWh/m².
    pub ghi_kwh: f64,
}

/// The light of `weather`'s hours (in `period`, all for `None`) on kept
/// `patch_dirs` (local) and `cells`.
pub fn relight_weights(
    placement: &Placement,
    weather: &Weather,
    offset: UtcOffset,
    period: Option<&skylit_sun::Period>,
    patches: SkyPatches,
    cells: &SunCells,
    albedo: f64,
) -> Result<Relit, Error> {
    let mut sky = PatchSky::new(patches.patches());
    let mut ghi = 0.0;
    let mut hours = 0;
    let mut suns = Vec::new();
    for h in &weather.hours {
        if !period.is_none_or(|p| crate::sun::in_season(p, h.start)) {
            continue;
        }
        hours += 1;
        ghi += h.ghi / 1000.0;
        let sun = skylit_sun::sun_position(&placement.location, offset, h.middle_s())?;
        let enu = sun.enu();
        sky.add_hour(&skylit_sun::perez::SkyHour {
            sun: enu,
            dni: h.dni,
            dhi: h.dhi,
            extra_dni: h.extra_dni,
        });
        if sun.is_up() && h.dni > 0.0 {
            let d = placement.to_local(enu).as_vec3().normalize();
            if d.z > 0.0 {
                suns.push((d, h.dni / 1000.0));
            }
        }
    }
    let (sums, strays) = cells.sums(suns);
    let patches = sky
        .patches
        .dirs()
        .iter()
        .zip(&sky.weights_kwh)
        .map(|(&d, &w)| (placement.to_local(d).normalize(), w))
        .collect();
    Ok(Relit {
        weights: Weights {
            patches,
            cells: sums,
            hours: Vec::new(),
            ground_kwh: albedo * ghi,
        },
        hours,
        strays,
        ghi_kwh: ghi,
    })
}

/// One page's kept texels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PageBits {
    /// `[width, height]`.
    pub size: [u32; 2],
    /// Chart slots, `[x, y, w, h]`.
    pub slots: Vec<[u32; 4]>,
    /// Coverage, one bool a texel.
    pub covered: Vec<bool>,
    /// Kept texels: index `y × width + x`.
    pub texels: Vec<u32>,
    /// Their unit normals.
    pub normals: Vec<Vec3>,
    /// Their bits, `words` a texel.
    pub bits: Vec<u64>,
}

/// A bake's relightable visibility.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyVisibility {
    /// The bake's fingerprint.
    pub fingerprint: String,
    /// Where the sun was placed.
    pub placement: Placement,
    /// The sky patches.
    pub patches: SkyPatches,
    /// The kept sun cells.
    pub cells: SunCells,
    /// The atlas's gutter texels.
    pub gutter: u32,
    /// Pages.
    pub pages: Vec<PageBits>,
}

impl SkyVisibility {
    /// Words of bits a texel.
    pub fn words(&self) -> usize {
        (self.patches.patches().len() + self.cells.len()).div_ceil(64)
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        put_u32(&mut b, self.fingerprint.len() as u32);
        b.extend_from_slice(self.fingerprint.as_bytes());
        let l = self.placement.location;
        for v in [l.lat_deg(), l.lon_deg(), l.height_m()] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in self.placement.enu_to_local.transpose().to_cols_array() {
            b.extend_from_slice(&v.to_le_bytes());
        }
        put_u32(&mut b, self.patches.patches().len() as u32);
        b.extend_from_slice(&self.cells.deg.to_le_bytes());
        put_u32(&mut b, self.cells.len() as u32);
        for (id, d) in self.cells.ids.iter().zip(&self.cells.dirs) {
            b.extend_from_slice(&id.to_le_bytes());
            put_vec3(&mut b, *d);
        }
        put_u32(&mut b, self.gutter);
        put_u32(&mut b, self.pages.len() as u32);
        let words = self.words();
        for p in &self.pages {
            put_u32(&mut b, p.size[0]);
            put_u32(&mut b, p.size[1]);
            put_u32(&mut b, p.slots.len() as u32);
            for s in &p.slots {
                for v in s {
                    put_u32(&mut b, *v);
                }
            }
            for chunk in p.covered.chunks(64) {
                let mut w = 0u64;
                for (i, &c) in chunk.iter().enumerate() {
                    w |= u64::from(c) << i;
                }
                b.extend_from_slice(&w.to_le_bytes());
            }
            put_u32(&mut b, p.texels.len() as u32);
            for (k, (&t, &n)) in p.texels.iter().zip(&p.normals).enumerate() {
                put_u32(&mut b, t);
                put_vec3(&mut b, n);
                for w in &p.bits[k * words..(k + 1) * words] {
                    b.extend_from_slice(&w.to_le_bytes());
                }
            }
        }
        b
    }

    /// Reads the file at `path` (errors name it and what is wrong).
    pub fn read(path: &Path) -> Result<SkyVisibility, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::BadOption {
            what: format!("cannot read {}: {e}", path.display()),
        })?;
        SkyVisibility::from_bytes(&bytes).map_err(|what| Error::BadOption {
            what: format!("{}: {what}", path.display()),
        })
    }

    /// Parses the file's bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<SkyVisibility, String> {
        let mut r = Reader { b: bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err("not a skylit sky-visibility file (no SKYLTVIS at its start)".into());
        }
        let version = r.u32()?;
        if version != VERSION {
            return Err(format!(
                "format version {version}; this skylit reads version {VERSION}"
            ));
        }
        let n = r.u32()? as usize;
        let fingerprint = String::from_utf8(r.take(n)?.to_vec())
            .map_err(|_| "the fingerprint is not UTF-8".to_string())?;
        let (lat, lon, h) = (r.f64()?, r.f64()?, r.f64()?);
        let location = skylit_sun::Location::new(lat, lon, h).map_err(|e| e.to_string())?;
        let mut m = [0.0; 9];
        for v in &mut m {
            *v = r.f64()?;
        }
        let enu_to_local = DMat3::from_cols_array(&m).transpose();
        let patches = match r.u32()? {
            145 => SkyPatches::Tregenza,
            577 => SkyPatches::Reinhart,
            other => return Err(format!("{other} sky patches; 145 or 577 expected")),
        };
        let deg = r.f64()?;
        if !(0.0..=10.0).contains(&deg) {
            return Err(format!("sun cells of {deg} degrees"));
        }
        let cells_n = r.u32()? as usize;
        r.need(cells_n, 20)?;
        let (mut ids, mut dirs) = (Vec::new(), Vec::new());
        for _ in 0..cells_n {
            ids.push(r.u64()?);
            dirs.push(r.vec3()?);
        }
        if ids.windows(2).any(|w| w[0] >= w[1]) {
            return Err("sun cells out of order".into());
        }
        let gutter = r.u32()?;
        let words = (patches.patches().len() + cells_n).div_ceil(64);
        let pages_n = r.u32()? as usize;
        let mut pages = Vec::new();
        for page in 0..pages_n {
            let size = [r.u32()?, r.u32()?];
            let texels = size[0] as usize * size[1] as usize;
            if size[0] == 0 || size[1] == 0 || texels > 1 << 28 {
                return Err(format!("page {page} of {} × {} texels", size[0], size[1]));
            }
            let slots_n = r.u32()? as usize;
            r.need(slots_n, 16)?;
            let mut slots = Vec::new();
            for _ in 0..slots_n {
                let s = [r.u32()?, r.u32()?, r.u32()?, r.u32()?];
                if s[0] as u64 + s[2] as u64 > size[0] as u64
                    || s[1] as u64 + s[3] as u64 > size[1] as u64
                {
                    return Err(format!("page {page}: chart slot {s:?} outside the page"));
                }
                slots.push(s);
            }
            let mut covered = Vec::with_capacity(texels);
            r.need(texels.div_ceil(64), 8)?;
            for _ in 0..texels.div_ceil(64) {
                let w = r.u64()?;
                for i in 0..64 {
                    if covered.len() < texels {
                        covered.push(w >> i & 1 == 1);
                    }
                }
            }
            let kept = r.u32()? as usize;
            r.need(kept, 16 + 8 * words)?;
            let mut p = PageBits {
                size,
                slots,
                covered,
                texels: Vec::with_capacity(kept),
                normals: Vec::with_capacity(kept),
                bits: Vec::with_capacity(kept * words),
            };
            for _ in 0..kept {
                let t = r.u32()?;
                if t as usize >= texels {
                    return Err(format!("page {page}: texel {t} outside the page"));
                }
                p.texels.push(t);
                p.normals.push(r.vec3()?);
                for _ in 0..words {
                    p.bits.push(r.u64()?);
                }
            }
            pages.push(p);
        }
        if r.at != bytes.len() {
            return Err(format!("{} bytes after the last page", bytes.len() - r.at));
        }
        Ok(SkyVisibility {
            fingerprint,
            placement: Placement {
                location,
                enu_to_local,
                source: "the sky-visibility file",
            },
            patches,
            cells: SunCells { deg, ids, dirs },
            gutter,
            pages,
        })
    }

    /// The global irradiation maps (kWh/m², one per page, dilated as the
    /// bake dilates) under `weights`.
    pub fn maps(&self, weights: &Weights) -> Vec<Vec<f32>> {
        use rayon::prelude::*;
        let words = self.words();
        self.pages
            .iter()
            .map(|p| {
                let mut values = vec![0.0f32; p.covered.len()];
                let got: Vec<f32> = p
                    .normals
                    .par_iter()
                    .enumerate()
                    .map(|(k, &n)| weights.global(&p.bits[k * words..(k + 1) * words], n) as f32)
                    .collect();
                for (&t, v) in p.texels.iter().zip(got) {
                    values[t as usize] = v;
                }
                skylit_atlas::dilate_page_with(
                    &mut values,
                    &p.covered,
                    &p.slots,
                    p.size,
                    self.gutter,
                );
                values
            })
            .collect()
    }
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_vec3(b: &mut Vec<u8>, v: Vec3) {
    for c in v.to_array() {
        b.extend_from_slice(&c.to_le_bytes());
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(format!("ends at byte {} inside a record", self.b.len()));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    /// Refuses counts whose records cannot fit in what is left (before
    /// anything is allocated for them).
    fn need(&self, count: usize, each: usize) -> Result<(), String> {
        match count.checked_mul(each) {
            Some(n) if n <= self.b.len() - self.at => Ok(()),
            _ => Err(format!(
                "{count} records of {each} bytes at byte {} do not fit in the file",
                self.at
            )),
        }
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn f64(&mut self) -> Result<f64, String> {
        let v = f64::from_le_bytes(self.take(8)?.try_into().unwrap_or_default());
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!(
                "a number that is not finite before byte {}",
                self.at
            ))
        }
    }
    fn vec3(&mut self) -> Result<Vec3, String> {
        let mut c = [0.0f32; 3];
        for v in &mut c {
            *v = f32::from_le_bytes(self.take(4)?.try_into().unwrap_or_default());
        }
        let v = Vec3::from_array(c);
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!(
                "a direction that is not finite before byte {}",
                self.at
            ))
        }
    }
}

/// What `skylit relight` is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct RelightOptions {
    /// The bake's GLB (its `<stem>_sky_visibility.bin` lies beside it).
    pub baked: PathBuf,
    /// Weather file.
    pub weather: PathBuf,
    /// Weather hours (by month, day and time); `None`: all.
    pub period: Option<skylit_sun::Period>,
    /// Offset of the file's stamps from UTC; `None`: the file's.
    pub utc_offset: Option<UtcOffset>,
    /// Ground albedo.
    pub albedo: f64,
    /// Where the maps go: `<stem>_irradiation_<page>.png` after this
    /// path's stem, in its folder; `None`: beside `baked`, replacing the
    /// bake's.
    pub output: Option<PathBuf>,
}

/// What `skylit relight` did.
#[derive(Debug, Clone, PartialEq)]
pub struct RelightSummary {
    /// Files written.
    pub outputs: Vec<PathBuf>,
    /// The maps, kWh/m², per page (row-major).
    pub maps: Vec<Vec<f32>>,
    /// Texels relit.
    pub texels: usize,
    /// Weather hours used.
    pub hours: usize,
    /// Hours with direct sun outside every kept cell.
    pub strays: usize,
    /// GHI over the hours, kWh/m².
    pub ghi_kwh: f64,
    /// Seconds: reading the visibility, relighting, writing.
    pub seconds: [f64; 3],
    /// The bake's fingerprint.
    pub fingerprint: String,
}

/// Relights a bake's kept visibility under another weather file, period
/// or albedo and writes its irradiation maps (16-bit PNG,
/// [`crate::sun::IRRADIATION_SCALE`] kWh/m² a level).
pub fn relight(options: &RelightOptions) -> Result<RelightSummary, Error> {
    use std::time::Instant;
    if !(0.0..=1.0).contains(&options.albedo) {
        return Err(Error::BadOption {
            what: format!("--albedo {} must lie between 0 and 1", options.albedo),
        });
    }
    let t = Instant::now();
    let stem_of = |p: &Path| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let dir_of = |p: &Path| {
        p.parent()
            .filter(|d| !d.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    };
    let vis_path = dir_of(&options.baked).join(file_name(&stem_of(&options.baked)));
    if !vis_path.exists() {
        return Err(Error::BadOption {
            what: format!(
                "{} has no kept sky visibility: {} is missing (bake with --sky-patches tregenza|reinhart)",
                options.baked.display(),
                vis_path.display()
            ),
        });
    }
    let vis = SkyVisibility::read(&vis_path)?;
    let weather = Weather::read(&options.weather)?;
    let read_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let offset = options.utc_offset.unwrap_or(weather.utc_offset);
    let relit = relight_weights(
        &vis.placement,
        &weather,
        offset,
        options.period.as_ref(),
        vis.patches,
        &vis.cells,
        options.albedo,
    )?;
    let maps = vis.maps(&relit.weights);
    let relight_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let out = options.output.as_deref().unwrap_or(&options.baked);
    let (dir, stem) = (dir_of(out), stem_of(out));
    let mut set = skylit_export::OutputSet::new();
    let mut outputs = Vec::new();
    for (i, (page, p)) in maps.iter().zip(&vis.pages).enumerate() {
        let levels: Vec<f32> = page
            .iter()
            .map(|&v| (f64::from(v) / (crate::sun::IRRADIATION_SCALE * 65535.0)) as f32)
            .collect();
        let png = skylit_export::encode_grey_png(
            skylit_export::GreyImage {
                width: p.size[0],
                height: p.size[1],
                values: &levels,
            },
            skylit_export::PngDepth::Sixteen,
        )?;
        let path = dir.join(format!("{stem}_irradiation_{i}.png"));
        set.write(&path, &png)?;
        outputs.push(path);
    }
    set.commit()?;
    Ok(RelightSummary {
        outputs,
        texels: vis.pages.iter().map(|p| p.texels.len()).sum(),
        maps,
        hours: relit.hours,
        strays: relit.strays,
        ghi_kwh: relit.ghi_kwh,
        seconds: [read_s, relight_s, t.elapsed().as_secs_f64()],
        fingerprint: vis.fingerprint,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(alt_deg: f64, az_deg: f64) -> Vec3 {
        let (a, z) = (alt_deg.to_radians(), az_deg.to_radians());
        DVec3::new(a.cos() * z.cos(), a.cos() * z.sin(), a.sin()).as_vec3()
    }

    #[test]
    fn a_direction_lies_within_half_a_diagonal_of_its_cell_centre() {
        for deg in [0.5, 1.0, 3.0] {
            let mut worst = 0.0f64;
            for i in 0..20_000 {
                // a deterministic spread over the sky above the horizon
                let alt = 90.0 * ((i as f64 * 0.618_034) % 1.0);
                let az = 360.0 * ((i as f64 * 0.414_214) % 1.0);
                let d = dir(alt.max(1e-3), az);
                let c = cell_centre(cell_id(d, deg), deg);
                assert!(c.z > 0.0);
                assert_eq!(
                    cell_id(c, deg),
                    cell_id(d, deg),
                    "the centre is in its cell"
                );
                let angle = f64::from(d.dot(c)).clamp(-1.0, 1.0).acos().to_degrees();
                worst = worst.max(angle);
            }
            // a cell is deg tall and about deg wide; the few cells of the
            // band next to the zenith are wider (round() of a short circle)
            eprintln!("{deg}° cells: farthest direction {worst:.3}° from its centre");
            assert!(worst <= 1.2 * deg, "{deg}°: {worst}°");
        }
    }

    #[test]
    fn cells_sum_the_hours_and_find_their_own() {
        let d = [dir(30.3, 10.2), dir(30.5, 10.3), dir(60.5, 200.2)];
        let cells = SunCells::new(&d, 1.0);
        assert_eq!(cells.len(), 2);
        let (sums, strays) = cells.sums(d.iter().map(|&d| (d, 2.0)));
        assert_eq!(strays, 0);
        let total: DVec3 = sums.iter().sum();
        let want: DVec3 = d.iter().map(|d| 2.0 * d.as_dvec3()).sum();
        assert!((total - want).length() < 1e-6);
        // a direction no cell holds: the nearest stands in, counted
        let (_, strays) = cells.sums([(dir(31.5, 10.2), 1.0)]);
        assert_eq!(strays, 1);
        // every direction its own cell
        let exact = SunCells::new(&d, 0.0);
        assert_eq!(exact.dirs, d.to_vec());
        assert_eq!(exact.find(d[1]), Some((1, true)));
    }

    fn small() -> SkyVisibility {
        let cells = SunCells::new(&[dir(30.0, 10.0), dir(50.0, 100.0)], 1.0);
        let words = (145 + cells.len()).div_ceil(64);
        SkyVisibility {
            fingerprint: "skylit test".into(),
            placement: Placement {
                location: skylit_sun::Location::new(36.1, -79.95, 12.0).unwrap(),
                enu_to_local: DMat3::from_rotation_z(0.01),
                source: "test",
            },
            patches: SkyPatches::Tregenza,
            cells,
            gutter: 2,
            pages: vec![PageBits {
                size: [8, 4],
                slots: vec![[0, 0, 4, 4]],
                covered: (0..32).map(|i| i % 8 < 3).collect(),
                texels: vec![0, 9],
                normals: vec![Vec3::Z, Vec3::X],
                bits: (0..2 * words as u64).map(|w| w * 0x9E37_79B9).collect(),
            }],
        }
    }

    #[test]
    fn the_file_reads_back_as_written() {
        let v = small();
        let bytes = v.to_bytes();
        assert_eq!(&bytes[..8], MAGIC);
        let back = SkyVisibility::from_bytes(&bytes).unwrap();
        assert_eq!(back.fingerprint, v.fingerprint);
        assert_eq!(back.cells, v.cells);
        assert_eq!(back.pages, v.pages);
        assert!((back.placement.enu_to_local - v.placement.enu_to_local)
            .to_cols_array()
            .iter()
            .all(|e| e.abs() < 1e-15));
        assert_eq!(back.to_bytes(), bytes);
    }

    #[test]
    fn damaged_files_say_what_is_wrong() {
        let bytes = small().to_bytes();
        let err = |b: &[u8]| SkyVisibility::from_bytes(b).unwrap_err();
        assert!(err(b"PNG").contains("inside a record"), "{}", err(b"PNG"));
        assert!(err(b"NOTSKYLITFILE").contains("not a skylit"));
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert!(err(&v2).contains("version 2"), "{}", err(&v2));
        // cut anywhere: an error, never a panic
        for n in 0..bytes.len() {
            assert!(SkyVisibility::from_bytes(&bytes[..n]).is_err());
        }
        let mut long = bytes.clone();
        long.push(0);
        assert!(err(&long).contains("after the last page"));
        // a huge count is refused before anything is allocated for it
        let at = 8 + 4 + 4 + "skylit test".len() + 24 + 72 + 4 + 8;
        let mut huge = bytes;
        huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(err(&huge).contains("do not fit"), "{}", err(&huge));
    }
}
