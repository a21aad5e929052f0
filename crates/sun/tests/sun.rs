//! skylit-sun against an independent reference: pvlib's `spa_python`
//! (NREL SPA in NumPy), installed by scripts/test into target/pyenv.

use skylit_sun::position::{delta_t_s, sun_position_utc};
use skylit_sun::{LocalTime, Location, Period, Step, SunPath, UtcOffset};

/// Runs a Python snippet with pvlib; its stdout as lines of numbers
/// (`None` with the testkit's note where pvlib is missing).
fn pvlib(script: &str) -> Option<Vec<Vec<f64>>> {
    skylit_testkit::python_numbers(&["pvlib"], script)
}

#[test]
fn sun_positions_agree_with_pvlib_spa_python_within_a_hundredth_of_a_degree() {
    // places north and south, east and west, high and low; dates round the
    // year; times of day from dawn to dusk (UTC seconds)
    let places = [
        (36.1, -79.95, 273.0),   // Greensboro
        (51.51, 7.46, 90.0),     // Dortmund
        (-33.87, 151.21, 20.0),  // Sydney
        (64.15, -21.94, 30.0),   // Reykjavík
        (1.29, 103.85, 15.0),    // Singapore
        (35.68, 139.69, 2000.0), // Tokyo, raised
    ];
    let mut cases = Vec::new();
    for (k, &(lat, lon, h)) in places.iter().enumerate() {
        for (month, day) in [(1, 15), (3, 20), (6, 21), (9, 23), (12, 21)] {
            for hour in [0u32, 5, 9, 12, 15, 19] {
                let t =
                    LocalTime::from_civil(2020 + k as i32, month, day, hour * 3600 + 1234).unwrap();
                cases.push((lat, lon, h, t.0));
            }
        }
    }
    let mut script = String::from(
        "import numpy as np, pandas as pd, pvlib\n\
         cases = [\n",
    );
    for &(lat, lon, h, t) in &cases {
        let dt = delta_t_s(t as f64).unwrap();
        script.push_str(&format!("({lat}, {lon}, {h}, {t}, {dt}),\n"));
    }
    // one spa_python call per place, all its times at once
    script.push_str(
        "]\n\
         import itertools\n\
         for (lat, lon, h), group in itertools.groupby(cases, key=lambda c: c[:3]):\n\
         \x20   group = list(group)\n\
         \x20   i = pd.DatetimeIndex([pd.Timestamp(c[3], unit='s', tz='UTC') for c in group])\n\
         \x20   dt = np.array([c[4] for c in group])\n\
         \x20   p = pvlib.solarposition.spa_python(i, lat, lon, altitude=h, pressure=101325, temperature=12, delta_t=dt)\n\
         \x20   for k in range(len(group)):\n\
         \x20       print(p['azimuth'].iloc[k], p['elevation'].iloc[k], p['apparent_elevation'].iloc[k])\n",
    );
    let Some(reference) = pvlib(&script) else {
        return;
    };
    assert_eq!(reference.len(), cases.len());
    let mut worst = [0.0f64; 3];
    for (&(lat, lon, h, t), r) in cases.iter().zip(&reference) {
        let place = Location::new(lat, lon, h).unwrap();
        let ours = sun_position_utc(&place, t as f64, delta_t_s(t as f64).unwrap()).unwrap();
        let daz = ((ours.azimuth_deg - r[0] + 540.0) % 360.0 - 180.0).abs();
        let del = (ours.elevation_deg - r[1]).abs();
        let dap = (ours.apparent_elevation_deg - r[2]).abs();
        // azimuth is ill-defined at the zenith; none of these cases is there
        assert!(
            daz <= 0.01,
            "{lat} {lon} {t}: azimuth {} vs {}",
            ours.azimuth_deg,
            r[0]
        );
        assert!(
            del <= 0.01,
            "{lat} {lon} {t}: elevation {} vs {}",
            ours.elevation_deg,
            r[1]
        );
        // refraction: SPA's formula in both, above the horizon
        if r[1] > 0.0 {
            assert!(
                dap <= 0.01,
                "{lat} {lon} {t}: apparent {} vs {}",
                ours.apparent_elevation_deg,
                r[2]
            );
            worst[2] = worst[2].max(dap);
        }
        worst[0] = worst[0].max(daz);
        worst[1] = worst[1].max(del);
    }
    eprintln!(
        "{} cases: worst azimuth {:.2e}°, elevation {:.2e}°, apparent elevation {:.2e}°",
        cases.len(),
        worst[0],
        worst[1],
        worst[2]
    );
}

#[test]
fn local_standard_time_and_step_middles_place_the_sun() {
    // Greensboro, EPW's UTC-5: the sun at 12:30 local is the sun at 17:30 UTC
    let place = Location::new(36.1, -79.95, 0.0).unwrap();
    let offset = UtcOffset::parse("-05:00").unwrap();
    let local = LocalTime::parse("2026-06-21T12:30").unwrap().0;
    let utc = LocalTime::parse("2026-06-21T17:30").unwrap().0;
    let a = skylit_sun::sun_position(&place, offset, local.0 as f64).unwrap();
    let b = sun_position_utc(&place, utc.0 as f64, delta_t_s(utc.0 as f64).unwrap()).unwrap();
    assert_eq!(a, b);
    // the hour 12:00–13:00 at a 1 h step: its position is 12:30's
    let period = Period::parse("2026-06-21T12:00/2026-06-21T13:00").unwrap();
    let path = SunPath::new(&place, offset, &period, Step::parse("1h").unwrap()).unwrap();
    assert_eq!(path.samples.len(), 1);
    assert_eq!(path.samples[0].position, a);
    assert!((path.samples[0].enu.length() - 1.0).abs() < 1e-12);
    assert!(a.elevation_deg > 70.0, "{a:?}");
}
