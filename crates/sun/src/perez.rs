//! Diffuse sky radiation on sky patches: the Perez all-weather sky model
//! (Perez, Seals & Michalsky 1993, "All-weather model for sky luminance
//! distribution", Solar Energy 50(3), Table 1 with its erratum) on the
//! Tregenza (145) or Reinhart (577) patches, as Radiance's `gendaymtx`
//! and Ladybug use it.
//!
//! Each hour's relative radiance distribution is scaled so that the
//! patches give the weather file's diffuse horizontal radiation on open
//! horizontal ground: `Σ_p L_p Ω_p sin(alt_p) = DHI`. The hours add up to
//! one cumulative sky, `W_p = Σ_h L_p,h Ω_p` (kWh/m² per unit cosine), so
//! a point's diffuse irradiation is `Σ_p W_p cos θ_p V_p` over the patches
//! it sees: one global direction set of 145 or 577 directions.

use std::f64::consts::{FRAC_PI_2, TAU};

use glam::DVec3;

/// A division of the sky above the horizon into patches.
///
/// Invariant: unit centre directions above the horizon (ENU), positive
/// solid angles summing to 2π.
#[derive(Debug, Clone, PartialEq)]
pub struct Patches {
    /// Name (`tregenza`, `reinhart`).
    pub name: &'static str,
    dirs: Vec<DVec3>,
    solid_angles: Vec<f64>,
}

impl Patches {
    /// Tregenza's 145 patches: seven 12° bands of 30, 30, 24, 24, 18, 12
    /// and 6 patches and a zenith cap from 84°.
    pub fn tregenza() -> Patches {
        Patches::bands("tregenza", 12.0, &[30, 30, 24, 24, 18, 12, 6])
    }

    /// Reinhart's 577 patches: Tregenza's divided in two both ways
    /// (fourteen 6° bands) and one zenith cap from 84°.
    pub fn reinhart() -> Patches {
        Patches::bands(
            "reinhart",
            6.0,
            &[60, 60, 60, 60, 48, 48, 48, 48, 36, 36, 24, 24, 12, 12],
        )
    }

    /// Bands of `band_deg` from the horizon with `counts` patches each
    /// (the first centred on north), then a cap to the zenith.
    fn bands(name: &'static str, band_deg: f64, counts: &[u32]) -> Patches {
        let (mut dirs, mut solid_angles) = (Vec::new(), Vec::new());
        for (b, &n) in counts.iter().enumerate() {
            let lo = (b as f64 * band_deg).to_radians();
            let hi = ((b + 1) as f64 * band_deg).to_radians();
            let alt = (lo + hi) / 2.0;
            let omega = TAU * (hi.sin() - lo.sin()) / f64::from(n);
            for k in 0..n {
                let az = TAU * f64::from(k) / f64::from(n);
                dirs.push(enu(alt, az));
                solid_angles.push(omega);
            }
        }
        let cap = (counts.len() as f64 * band_deg).to_radians();
        dirs.push(DVec3::Z);
        solid_angles.push(TAU * (1.0 - cap.sin()));
        Patches {
            name,
            dirs,
            solid_angles,
        }
    }

    /// Number of patches.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// Whether there are none (never: both divisions have patches).
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }

    /// The centre directions, unit, true east-north-up.
    pub fn dirs(&self) -> &[DVec3] {
        &self.dirs
    }

    /// The solid angles, sr.
    pub fn solid_angles(&self) -> &[f64] {
        &self.solid_angles
    }
}

/// The unit ENU direction at altitude `alt` and azimuth `az` (clockwise
/// from north), radians.
fn enu(alt: f64, az: f64) -> DVec3 {
    DVec3::new(az.sin() * alt.cos(), az.cos() * alt.cos(), alt.sin())
}

/// Perez 1993, Table 1: per sky-clearness bin, a1..a4, b1..b4, c1..c4,
/// d1..d4, e1..e4.
const PEREZ: [[f64; 20]; 8] = [
    [
        1.3525, -0.2576, -0.2690, -1.4366, -0.7670, 0.0007, 1.2734, -0.1233, 2.8000, 0.6004,
        1.2375, 1.0000, 1.8734, 0.6297, 0.9738, 0.2809, 0.0356, -0.1246, -0.5718, 0.9938,
    ],
    [
        -1.2219, -0.7730, 1.4148, 1.1016, -0.2054, 0.0367, -3.9128, 0.9156, 6.9750, 0.1774, 6.4477,
        -0.1239, -1.5798, -0.5081, -1.7812, 0.1080, 0.2624, 0.0672, -0.2190, -0.4285,
    ],
    [
        -1.1000, -0.2515, 0.8952, 0.0156, 0.2782, -0.1812, -4.5000, 1.1766, 24.7219, -13.0812,
        -37.7000, 34.8438, -5.0000, 1.5218, 3.9229, -2.6204, -0.0156, 0.1597, 0.4199, -0.5562,
    ],
    [
        -0.5484, -0.6654, -0.2672, 0.7117, 0.7234, -0.6219, -5.6812, 2.6297, 33.3389, -18.3000,
        -62.2500, 52.0781, -3.5000, 0.0016, 1.1477, 0.1062, 0.4659, -0.3296, -0.0876, -0.0329,
    ],
    [
        -0.6000, -0.3566, -2.5000, 2.3250, 0.2937, 0.0496, -5.6812, 1.8415, 21.0000, -4.7656,
        -21.5906, 7.2492, -3.5000, -0.1554, 1.4062, 0.3988, 0.0032, 0.0766, -0.0656, -0.1294,
    ],
    [
        -1.0156, -0.3670, 1.0078, 1.4051, 0.2875, -0.5328, -3.8500, 3.3750, 14.0000, -0.9999,
        -7.1406, 7.5469, -3.4000, -0.1078, -1.0750, 1.5702, -0.0672, 0.4016, 0.3017, -0.4844,
    ],
    [
        -1.0000, 0.0211, 0.5025, -0.5119, -0.3000, 0.1922, 0.7023, -1.6317, 19.0000, -5.0000,
        1.2438, -1.9094, -4.0000, 0.0250, 0.3844, 0.2656, 1.0468, -0.3788, -2.4517, 1.4656,
    ],
    [
        -1.0500, 0.0289, 0.4260, 0.3590, -0.3250, 0.1156, 0.7781, 0.0025, 31.0625, -14.5000,
        -46.1148, 55.3750, -7.2312, 0.4050, 13.3500, 0.6234, 1.5000, -0.6426, 1.8564, 0.5636,
    ],
];

/// Upper bounds of the sky-clearness bins (the last is open).
const CLEARNESS_BINS: [f64; 7] = [1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200];

/// The sky's condition in one hour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkyHour {
    /// Unit direction to the sun, ENU (its apparent position; below the
    /// horizon in twilight, when only the diffuse part is used).
    pub sun: DVec3,
    /// Direct normal radiation, Wh/m².
    pub dni: f64,
    /// Diffuse horizontal radiation, Wh/m².
    pub dhi: f64,
    /// Extraterrestrial direct normal radiation, Wh/m².
    pub extra_dni: f64,
}

/// Relative air mass (Kasten & Young 1989) at zenith angle `z` (radians).
pub fn air_mass(z: f64) -> f64 {
    let z_deg = z.to_degrees().min(90.0);
    1.0 / (z.cos().max(0.0) + 0.50572 * (96.07995 - z_deg).powf(-1.6364))
}

/// The Perez coefficients a..e for an hour, with its sky clearness ε and
/// brightness Δ (clamped as `gendaymtx` does: ε ≤ 11.9, Δ ≥ 0.01; the
/// sun's zenith angle between 3° and 90°).
pub fn perez_coefficients(hour: &SkyHour) -> [f64; 5] {
    let z = hour
        .sun
        .z
        .clamp(-1.0, 1.0)
        .acos()
        .clamp(3f64.to_radians(), FRAC_PI_2);
    let k = 1.041 * z.powi(3);
    let epsilon = (((hour.dhi + hour.dni) / hour.dhi + k) / (1.0 + k)).min(11.9);
    let delta = (hour.dhi * air_mass(z) / hour.extra_dni).max(0.01);
    let bin = CLEARNESS_BINS.iter().take_while(|&&b| epsilon >= b).count();
    let c = &PEREZ[bin];
    let lin = |i: usize| c[i] + c[i + 1] * z + delta * (c[i + 2] + c[i + 3] * z);
    let (a, b, e) = (lin(0), lin(4), lin(16));
    let (cc, d) = if bin == 0 {
        // the overcast bin's own forms for c and d (Perez 1993, eq. 8 and 9)
        (
            (delta * (c[8] + c[9] * z)).powf(c[10]).exp() - c[11],
            -(delta * (c[12] + c[13] * z)).exp() + c[14] + delta * c[15],
        )
    } else {
        (lin(8), lin(12))
    };
    [a, b, cc, d, e]
}

/// The relative radiance of direction `dir` (ENU, above the horizon)
/// under coefficients `k` with the sun at `sun`: (1 + a e^{b/cos ζ}) (1 +
/// c e^{d γ} + e cos² γ), never negative.
pub fn relative_radiance(k: &[f64; 5], dir: DVec3, sun: DVec3) -> f64 {
    let [a, b, c, d, e] = *k;
    let cos_zeta = dir.z.max(0.01);
    let cos_gamma = dir.dot(sun).clamp(-1.0, 1.0);
    let gamma = cos_gamma.acos();
    let lv = (1.0 + a * (b / cos_zeta).exp())
        * (1.0 + c * (d * gamma).exp() + e * cos_gamma * cos_gamma);
    lv.max(0.0)
}

/// A cumulative sky: per patch, `Σ_h L_p,h Ω_p` over the hours added, kWh/m²
/// per unit cosine; a point's diffuse irradiation is `Σ_p W_p cos θ_p V_p`.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchSky {
    /// The patches.
    pub patches: Patches,
    /// Each patch's cumulative weight, kWh/m².
    pub weights_kwh: Vec<f64>,
    /// Diffuse horizontal radiation added, kWh/m² (`Σ_p W_p sin(alt_p)`).
    pub dhi_kwh: f64,
    /// Hours added with diffuse light.
    pub hours: usize,
}

impl PatchSky {
    /// A dark sky on `patches`.
    pub fn new(patches: Patches) -> PatchSky {
        let n = patches.len();
        PatchSky {
            patches,
            weights_kwh: vec![0.0; n],
            dhi_kwh: 0.0,
            hours: 0,
        }
    }

    /// Adds one hour's Perez sky, scaled to give its DHI on open
    /// horizontal ground; a sky whose distribution vanishes is taken as
    /// uniform.
    pub fn add_hour(&mut self, hour: &SkyHour) {
        if !(hour.dhi > 0.0 && hour.extra_dni > 0.0) {
            return;
        }
        let k = perez_coefficients(hour);
        let lv: Vec<f64> = self
            .patches
            .dirs
            .iter()
            .map(|&d| relative_radiance(&k, d, hour.sun))
            .collect();
        let horizontal = |lv: &dyn Fn(usize) -> f64| -> f64 {
            (0..self.patches.len())
                .map(|p| lv(p) * self.patches.solid_angles[p] * self.patches.dirs[p].z)
                .sum()
        };
        let mut norm = horizontal(&|p| lv[p]);
        let uniform = norm <= 1e-12;
        if uniform {
            norm = horizontal(&|_| 1.0);
        }
        let scale = hour.dhi / 1000.0 / norm;
        for ((w, &l), omega) in self
            .weights_kwh
            .iter_mut()
            .zip(&lv)
            .zip(&self.patches.solid_angles)
        {
            let l = if uniform { 1.0 } else { l };
            *w += l * omega * scale;
        }
        self.dhi_kwh += hour.dhi / 1000.0;
        self.hours += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patches_cover_the_sky_once() {
        for (p, n) in [(Patches::tregenza(), 145), (Patches::reinhart(), 577)] {
            assert_eq!(p.len(), n);
            let total: f64 = p.solid_angles().iter().sum();
            assert!((total - TAU).abs() < 1e-9, "{}: {total}", p.name);
            assert!(p
                .dirs()
                .iter()
                .all(|d| d.z > 0.0 && (d.length() - 1.0).abs() < 1e-12));
            // cosine-weighted at the centres: π up to the patches' size
            // (Tregenza +0.55 %); the sky's scaling to DHI
            // uses the same sum, so open ground is exact all the same
            let cos: f64 = p
                .dirs()
                .iter()
                .zip(p.solid_angles())
                .map(|(d, w)| d.z * w)
                .sum();
            assert!(
                (cos / std::f64::consts::PI - 1.0).abs() < 0.006,
                "{}: {cos}",
                p.name
            );
        }
    }

    #[test]
    fn every_hour_gives_its_diffuse_horizontal_on_open_ground() {
        let mut sky = PatchSky::new(Patches::tregenza());
        let hours = [
            // overcast, intermediate, clear; low and high sun; twilight
            (20.0, 0.0, 150.0),
            (45.0, 300.0, 200.0),
            (60.0, 850.0, 90.0),
            (3.0, 50.0, 30.0),
            (-2.0, 0.0, 10.0),
        ];
        let mut dhi = 0.0;
        for (el, dni, d) in hours {
            let el: f64 = f64::to_radians(el);
            sky.add_hour(&SkyHour {
                sun: enu(el, 2.5),
                dni,
                dhi: d,
                extra_dni: 1360.0,
            });
            dhi += d / 1000.0;
        }
        let horizontal: f64 = sky
            .weights_kwh
            .iter()
            .zip(sky.patches.dirs())
            .map(|(w, d)| w * d.z)
            .sum();
        assert!((horizontal - dhi).abs() < 1e-12, "{horizontal} vs {dhi}");
        assert_eq!(sky.hours, 5);
        // a clear sky is brightest round the sun
        let clear = SkyHour {
            sun: enu(0.8, 3.0),
            dni: 850.0,
            dhi: 90.0,
            extra_dni: 1360.0,
        };
        let k = perez_coefficients(&clear);
        let near = relative_radiance(&k, enu(0.8, 3.05), clear.sun);
        let far = relative_radiance(&k, enu(0.8, 0.0), clear.sun);
        assert!(near > 5.0 * far, "{near} {far}");
    }
}
