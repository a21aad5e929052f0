//! Sun hours at probe points against pvlib (NREL SPA in NumPy, installed by
//! scripts/test into target/pyenv): the day length of an open horizontal
//! point, and the floor of a long east-west street canyon, where the sun
//! counts when tan(elevation) > H / (W/2) × |cos(azimuth)| (DESIGN.md).

use std::path::PathBuf;

use skylit::sun::{Location, Period, Step, SunOptions, UtcOffset};

use super::common::*;

/// Greensboro, North Carolina (the test weather file's place), UTC−5.
const GREENSBORO: (f64, f64) = (36.1, -79.95);

/// Runs a Python snippet with pvlib; its stdout as lines of numbers
/// (`None` with the testkit's note where pvlib is missing).
fn pvlib(script: &str) -> Option<Vec<Vec<f64>>> {
    skylit_testkit::python_numbers(&["pvlib"], script)
}

/// An east-west street canyon: street of width `w` along x (y from −w/2 to
/// w/2), two blocks of height `h`, length `len` and 10 m deep, as CityGML
/// without a CRS (so the test gives --location).
fn east_west_canyon(dir: &std::path::Path, w: f64, h: f64, len: f64) -> PathBuf {
    let gml = boxes_gml(
        [0.0; 3],
        &[
            [-len / 2.0, w / 2.0, len, 10.0, h],
            [-len / 2.0, -w / 2.0 - 10.0, len, 10.0, h],
        ],
    );
    let path = dir.join("canyon.gml");
    std::fs::write(&path, gml).unwrap();
    path
}

/// Probes `points` (CSV with header) in `models` with `sun`.
fn probe_sun(
    dir: &std::path::Path,
    models: Vec<PathBuf>,
    points: &str,
    sun: SunOptions,
    visibility: skylit::visibility::VisibilityChoice,
) -> skylit::probe::ProbeResult {
    let file = dir.join(format!("points-{}.csv", points.len()));
    std::fs::write(&file, points).unwrap();
    skylit::probe::probe(
        &skylit::probe::ProbeOptions {
            models,
            read: skylit::ReadOptions::default(),
            // global sets, which every backend answers
            ao: skylit_bake::ao::AoSettings {
                sampling: skylit_sky::Sampling::Global {
                    directions: 16,
                    sets: 1,
                },
                ..Default::default()
            },
            visibility,
            sun,
        },
        &file,
        &skylit::progress::Quiet,
    )
    .unwrap()
}

fn greensboro(period: &str, step: &str) -> SunOptions {
    SunOptions {
        location: Some(Location::new(GREENSBORO.0, GREENSBORO.1, 0.0).unwrap()),
        utc_offset: Some(UtcOffset::parse("-05:00").unwrap()),
        sun_hours: Some(Period::parse(period).unwrap()),
        step: Step::parse(step).unwrap(),
        ..Default::default()
    }
}

#[test]
fn open_horizontal_point_gets_the_day_length_from_pvlib() {
    let dir = temp_dir("sun-open");
    // a lone block 100 m away: nothing shades the point
    let model = dir.join("block.gml");
    std::fs::write(
        &model,
        boxes_gml([100.0, 0.0, 0.0], &[[0.0, 0.0, 5.0, 5.0, 5.0]]),
    )
    .unwrap();
    let days = ["2026-06-21", "2026-12-21", "2026-03-10"];
    let Some(reference) = pvlib(&format!(
        "import pandas as pd, pvlib\n\
         for d in {days:?}:\n\
         \x20   i = pd.DatetimeIndex([pd.Timestamp(d, tz='Etc/GMT+5')])\n\
         \x20   r = pvlib.solarposition.sun_rise_set_transit_spa(i, {}, {})\n\
         \x20   print((r['sunset'].iloc[0] - r['sunrise'].iloc[0]).total_seconds() / 3600)\n",
        GREENSBORO.0, GREENSBORO.1
    )) else {
        return;
    };
    for (day, r) in days.iter().zip(&reference) {
        let result = probe_sun(
            &dir,
            vec![model.clone()],
            "id,x,y,z,nx,ny,nz\nopen,0,0,0,0,0,1\n",
            greensboro(day, "1m"),
            Default::default(),
        );
        let ours = result.probe.sun_hours.as_ref().unwrap()[0];
        // pvlib's sunrise is the upper limb at -0.833°, ours the centre's
        // apparent elevation above 0° (ADR 0012): about 2 min apart a side
        assert!(
            (ours - r[0]).abs() <= 0.1,
            "{day}: {ours} h vs pvlib's {} h",
            r[0]
        );
        let sun = result.probe.sun.as_ref().unwrap();
        assert!((sun.hours_up - ours).abs() < 1e-9, "{sun:?}");
        assert!(result.csv.lines().next().unwrap().ends_with(",sun_hours"));
    }
}

#[test]
fn east_west_canyon_floor_gets_the_hours_the_sun_clears_the_walls() {
    let (w, h, len) = (12.0, 10.0, 400.0);
    let dir = temp_dir("sun-canyon");
    let model = east_west_canyon(&dir, w, h, len);
    let points = "id,x,y,z,nx,ny,nz\nfloor,0,0,0,0,0,1\n";
    for day in ["2026-06-21", "2026-12-21", "2026-04-20"] {
        // pvlib's positions at the same step middles (5 min, UTC−5)
        let period = Period::parse(day).unwrap();
        let step = Step::parse("5m").unwrap();
        let middles: Vec<i64> = period
            .steps(step)
            .map(|s| s.middle_s() as i64 + 5 * 3600)
            .collect();
        let Some(reference) = pvlib(&format!(
            "import pandas as pd, numpy as np, pvlib\n\
             t = pd.to_datetime({middles:?}, unit='s', utc=True)\n\
             p = pvlib.solarposition.spa_python(t, {}, {}, pressure=101325, temperature=12)\n\
             el, az = np.radians(p['apparent_elevation']), np.radians(p['azimuth'])\n\
             up = el > 0\n\
             clear = up & (np.tan(el) > {h} / ({w} / 2) * np.abs(np.cos(az)))\n\
             print(up.sum() * 5 / 60, clear.sum() * 5 / 60)\n",
            GREENSBORO.0, GREENSBORO.1
        )) else {
            return;
        };
        let (up, clear) = (reference[0][0], reference[0][1]);
        let mut answers = Vec::new();
        for visibility in [
            skylit::visibility::VisibilityChoice::Bvh,
            skylit::visibility::VisibilityChoice::Parallel,
        ] {
            let r = probe_sun(
                &dir,
                vec![model.clone()],
                points,
                greensboro(day, "5m"),
                visibility,
            );
            answers.push(r.probe.sun_hours.unwrap()[0]);
            assert!(
                (r.probe.sun.unwrap().hours_up - up).abs() <= 0.1,
                "{day}: sun up"
            );
        }
        assert!(
            (answers[0] - clear).abs() <= 0.1,
            "{day}: canyon floor {} h of sun, the rule with pvlib's positions {clear} h",
            answers[0]
        );
        // the exact backends agree exactly
        assert_eq!(answers[0], answers[1], "{day}");
        // a canyon that shades: in winter wholly (the noon sun at 30.5°
        // stays under the walls' 59°), in summer for hours
        if day == "2026-06-21" {
            assert!(clear > 2.0 && clear < up - 2.0, "{day}: {clear} of {up} h");
        }
    }
}

#[test]
fn the_example_city_is_placed_through_its_crs() {
    let dir = temp_dir("sun-crs");
    let z = 34.2 + 0.004 * 310.0 + 0.0025 * 5.0 + 0.01;
    let points = format!("id,x,y,z\nopen,391310,5820005,{z:.3}\n");
    let sun = SunOptions {
        sun_hours: Some(Period::parse("2026-06-21").unwrap()),
        step: Step::parse("10m").unwrap(),
        ..Default::default()
    };
    let r = probe_sun(&dir, vec![example_gml()], &points, sun, Default::default());
    let s = r.probe.sun.unwrap();
    // ETRS89 / UTM 33N at x = 391 km, y = 5820 km: Berlin
    let l = s.placement.location;
    assert!(
        (l.lat_deg() - 52.52).abs() < 0.05 && (l.lon_deg() - 13.40).abs() < 0.05,
        "{l:?}"
    );
    assert_eq!(s.placement.source, "the model's CRS");
    // 1.6° west of the central meridian grid north is 1.3° off true north:
    // the turn is no identity
    assert!(
        s.placement.enu_to_local.x_axis.y.abs() > 0.01,
        "{:?}",
        s.placement
    );
    // midsummer at 52.5° N: a day of 16.8 h; the low sun hides behind
    // the district's buildings for some of it
    assert!(s.hours_up > 16.6 && s.hours_up < 17.0, "{s:?}");
    let h = r.probe.sun_hours.unwrap()[0];
    assert!(h > 12.0 && h <= s.hours_up + 1e-9, "{h}");
}

#[test]
fn sun_options_that_cannot_run_are_refused() {
    let dir = temp_dir("sun-bad");
    let model = dir.join("block.gml");
    std::fs::write(&model, boxes_gml([0.0; 3], &[[0.0, 0.0, 5.0, 5.0, 5.0]])).unwrap();
    let file = dir.join("p.csv");
    std::fs::write(&file, "id,x,y,z\np,10,10,0\n").unwrap();
    let run = |sun: SunOptions| {
        skylit::probe::probe(
            &skylit::probe::ProbeOptions {
                models: vec![model.clone()],
                read: skylit::ReadOptions::default(),
                ao: quick_ao(16),
                visibility: Default::default(),
                sun,
            },
            &file.clone(),
            &skylit::progress::Quiet,
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    // no CRS and no --location
    let e = run(SunOptions {
        sun_hours: Some(Period::parse("2026-06-21").unwrap()),
        ..Default::default()
    });
    assert!(e.contains("--location"), "{e}");
    // a century at one second
    let e = run(SunOptions {
        sun_hours: Some(Period::parse("2000-01-01/2099-12-31").unwrap()),
        step: Step::parse("1s").unwrap(),
        ..greensboro("2026-06-21", "1s")
    });
    assert!(e.contains("--step"), "{e}");
}

/// The test weather file: Greensboro's TMY3 year as EPW.
fn greensboro_epw() -> Option<PathBuf> {
    skylit_testkit::data("weather_greensboro_tmy3/USA_NC_Greensboro.723170_TMY3.epw")
}

/// pvlib's reference for open surfaces (tilt, azimuth) over the EPW's
/// hours, the sun at each hour's middle (pvlib's `read_epw` stamps a row
/// with its hour's start, EPW with its end): Σ DNI × cos θ where the sun is up
/// (direct) and the Perez transposition's sky diffuse (albedo 0), kWh/m².
fn pvlib_open_surfaces(
    epw: &std::path::Path,
    surfaces: &[(f64, f64)],
    months: &str,
) -> Option<Vec<Vec<f64>>> {
    pvlib(&format!(
        "import pandas as pd, numpy as np, pvlib\n\
         data, meta = pvlib.iotools.read_epw({epw:?})\n\
         data = data[data.index.month.isin({months})]\n\
         t = data.index + pd.Timedelta(minutes=30)\n\
         p = pvlib.solarposition.spa_python(t, meta['latitude'], meta['longitude'], altitude=meta['altitude'], pressure=101325, temperature=12)\n\
         up = (p['apparent_elevation'] > 0).values\n\
         for tilt, az in {surfaces:?}:\n\
         \x20   aoi = pvlib.irradiance.aoi(tilt, az, p['apparent_zenith'].values, p['azimuth'].values)\n\
         \x20   direct = np.where(up, data['dni'].values * np.maximum(np.cos(np.radians(aoi)), 0), 0).sum() / 1000\n\
         \x20   r = pvlib.irradiance.get_total_irradiance(tilt, az, p['apparent_zenith'].values, p['azimuth'].values, data['dni'].values, data['ghi'].values, data['dhi'].values, dni_extra=data['etrn'].values, model='perez', albedo=0)\n\
         \x20   diffuse = np.nansum(r['poa_sky_diffuse']) / 1000\n\
         \x20   print(direct, diffuse, direct + diffuse)\n",
    ))
}

#[test]
fn open_surfaces_get_pvlib_perez_irradiation_of_the_greensboro_year() {
    let Some(epw) = greensboro_epw() else {
        return;
    };
    let dir = temp_dir("sun-irradiation");
    let model = dir.join("block.gml");
    std::fs::write(
        &model,
        boxes_gml([200.0, 0.0, 0.0], &[[0.0, 0.0, 5.0, 5.0, 5.0]]),
    )
    .unwrap();
    // horizontal, vertical south and east (pvlib: azimuth from north)
    let surfaces = [(0.0, 180.0), (90.0, 180.0), (90.0, 90.0)];
    let Some(reference) = pvlib_open_surfaces(&epw, &surfaces, "list(range(1, 13))") else {
        return;
    };
    let sun = SunOptions {
        weather: Some(epw.clone()),
        albedo: 0.0,
        ..Default::default()
    };
    let points = "id,x,y,z,nx,ny,nz\nflat,0,0,0,0,0,1\nsouth,0,0,0,0,-1,0\neast,0,0,0,1,0,0\n";
    let r = probe_sun(&dir, vec![model.clone()], points, sun, Default::default());
    let ours = r.probe.irradiation.as_ref().unwrap();
    for ((name, o), p) in ["flat", "south", "east"].iter().zip(ours).zip(&reference) {
        let (direct, global) = (p[0], p[2]);
        eprintln!(
            "{name}: direct {:.1} vs {direct:.1}, diffuse {:.1} vs {:.1}, global {:.1} vs {global:.1} kWh/m²",
            o.direct_kwh_m2, o.diffuse_kwh_m2, p[1], o.global_kwh_m2
        );
        assert!(
            (o.direct_kwh_m2 / direct - 1.0).abs() <= 0.03,
            "{name}: direct"
        );
        assert!(
            (o.global_kwh_m2 / global - 1.0).abs() <= 0.05,
            "{name}: global"
        );
        assert_eq!(o.ground_kwh_m2, 0.0);
    }
    // open horizontal ground: the file's direct and diffuse horizontal sums
    let sky_dhi = 682.2;
    assert!(
        (ours[0].diffuse_kwh_m2 - sky_dhi).abs() < 0.5,
        "{}",
        ours[0].diffuse_kwh_m2
    );
    let header = r.csv.lines().next().unwrap();
    assert!(
        header.ends_with(",direct_kwh_m2,diffuse_kwh_m2,global_kwh_m2"),
        "{header}"
    );
    // the albedo adds half of GHI × albedo to a wall, nothing to the roof
    let with_ground = probe_sun(
        &dir,
        vec![model],
        points,
        SunOptions {
            weather: Some(epw),
            ..Default::default()
        },
        Default::default(),
    );
    let g = with_ground.probe.irradiation.unwrap();
    assert_eq!(g[0].ground_kwh_m2, 0.0);
    assert!(
        (g[1].ground_kwh_m2 - 0.2 * 1566.2 / 2.0).abs() < 0.5,
        "{}",
        g[1].ground_kwh_m2
    );
}

#[test]
fn canyon_floor_gets_the_direct_light_of_the_hours_the_sun_clears_the_walls() {
    let Some(epw) = greensboro_epw() else {
        return;
    };
    let (w, h) = (12.0, 10.0);
    let dir = temp_dir("sun-canyon-direct");
    let model = east_west_canyon(&dir, w, h, 400.0);
    let Some(reference) = pvlib(&format!(
        "import pandas as pd, numpy as np, pvlib\n\
         data, meta = pvlib.iotools.read_epw({epw:?})\n\
         data = data[data.index.month.isin([5, 6])]\n\
         t = data.index + pd.Timedelta(minutes=30)\n\
         p = pvlib.solarposition.spa_python(t, meta['latitude'], meta['longitude'], altitude=meta['altitude'], pressure=101325, temperature=12)\n\
         el, az = np.radians(p['apparent_elevation'].values), np.radians(p['azimuth'].values)\n\
         clear = (el > 0) & (np.tan(el) > {h} / ({w} / 2) * np.abs(np.cos(az)))\n\
         print(np.where(clear, data['dni'].values * np.sin(el), 0).sum() / 1000)\n"
    )) else {
        return;
    };
    let sun = SunOptions {
        weather: Some(epw),
        period: Some(Period::parse("2026-05-01/2026-06-30").unwrap()),
        albedo: 0.0,
        ..Default::default()
    };
    let r = probe_sun(
        &dir,
        vec![model],
        "id,x,y,z,nx,ny,nz\nfloor,0,0,0,0,0,1\n",
        sun,
        Default::default(),
    );
    let ours = r.probe.irradiation.unwrap()[0].direct_kwh_m2;
    let clear = reference[0][0];
    eprintln!("canyon floor, May and June: direct {ours:.2} vs the rule's {clear:.2} kWh/m²");
    assert!((ours / clear - 1.0).abs() <= 0.03, "{ours} vs {clear}");
}

#[test]
fn weather_files_that_do_not_read_name_their_line() {
    let dir = temp_dir("sun-bad-epw");
    let model = dir.join("block.gml");
    std::fs::write(&model, boxes_gml([0.0; 3], &[[0.0, 0.0, 5.0, 5.0, 5.0]])).unwrap();
    let epw = dir.join("broken.epw");
    let mut text = String::from("LOCATION,X,,,,0,36.1,-79.95,-5.0,273.0\n");
    for _ in 0..7 {
        text.push_str("HEADER,0\n");
    }
    text.push_str(
        "1999,1,1,1,60,x,0,0,77,99300,0,1415,0,0,0,0\n1999,1,1,2,60,x,0,0,77,99300,0,1415,0,0,0\n",
    );
    std::fs::write(&epw, text).unwrap();
    let file = dir.join("p.csv");
    std::fs::write(&file, "id,x,y,z\np,10,10,0\n").unwrap();
    let e = skylit::probe::probe(
        &skylit::probe::ProbeOptions {
            models: vec![model],
            read: skylit::ReadOptions::default(),
            ao: quick_ao(16),
            visibility: Default::default(),
            sun: SunOptions {
                weather: Some(epw.clone()),
                ..Default::default()
            },
        },
        &file,
        &skylit::progress::Quiet,
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(e.starts_with(&format!("{}:10:", epw.display())), "{e}");
    assert!(e.contains("15 fields"), "{e}");
}

#[test]
fn bake_writes_sun_hours_and_irradiation_maps_beside_the_glb() {
    let Some(epw) = greensboro_epw() else {
        return;
    };
    let dir = temp_dir("sun-bake");
    // one block: its flat roof is open, its walls see half the sky
    let model = dir.join("block.gml");
    std::fs::write(&model, boxes_gml([0.0; 3], &[[0.0, 0.0, 8.0, 6.0, 5.0]])).unwrap();
    let output = dir.join("block.glb");
    let sun = SunOptions {
        weather: Some(epw.clone()),
        period: Some(Period::parse("2026-06-01/2026-06-07").unwrap()),
        ..greensboro("2026-06-21", "10m")
    };
    let options = skylit::bake::BakeOptions {
        sun: sun.clone(),
        ..quick_bake(vec![model.clone()], output.clone(), 1.0, 16)
    };
    let summary = run_bake(&options);
    let hours_png = dir.join("block_sun_hours_0.png");
    let irr_png = dir.join("block_irradiation_0.png");
    assert!(
        summary
            .outputs
            .iter()
            .any(|o| o.ends_with("block_sun_hours_0.png")),
        "{:?}",
        summary.outputs
    );
    if let Some(errors) = gltf_errors(&output) {
        assert_eq!(errors, 0, "glTF validator");
    }
    // the roof's centre through the probe: the same sun, the same sky
    let probe = probe_sun(
        &dir,
        vec![model],
        "id,x,y,z,nx,ny,nz\nroof,4,3,5,0,0,1\n",
        sun,
        Default::default(),
    );
    let day = probe.probe.sun.as_ref().unwrap().hours_up;
    let roof_global = probe.probe.irradiation.as_ref().unwrap()[0].global_kwh_m2;
    assert!((probe.probe.sun_hours.unwrap()[0] - day).abs() < 1e-9);
    // 16-bit pages: the roof's texels (the most common largest value) read
    // back as the open roof's sun hours and global irradiation
    for (png, scale, expected) in [
        (&hours_png, skylit::sun::SUN_HOURS_SCALE, day),
        (&irr_png, skylit::sun::IRRADIATION_SCALE, roof_global),
    ] {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        assert_eq!(reader.info().bit_depth, png::BitDepth::Sixteen);
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let levels: Vec<u16> = buf[..info.buffer_size()]
            .chunks(2)
            .map(|c| u16::from_be_bytes([c[0], c[1]]))
            .collect();
        let top = *levels.iter().max().unwrap();
        let value = f64::from(top) * scale;
        assert!(
            (value - expected).abs() <= scale,
            "{}: brightest texel {value}, the open roof {expected}",
            png.display()
        );
        // walls get less than the roof, and some texels are dark or lower
        assert!(levels
            .iter()
            .any(|&l| f64::from(l) * scale < expected * 0.8));
    }
}

/// A 16-bit grey PNG's values, `scale` a level.
fn png_values(path: &std::path::Path, scale: f64) -> Vec<f64> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    assert_eq!(reader.info().bit_depth, png::BitDepth::Sixteen);
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf[..info.buffer_size()]
        .chunks(2)
        .map(|c| f64::from(u16::from_be_bytes([c[0], c[1]])) * scale)
        .collect()
}

/// The example district's irradiation at 4 m texels with `sun`, its map
/// (kWh/m²) and the summary.
fn district_irradiation(
    dir: &std::path::Path,
    name: &str,
    sun: SunOptions,
) -> (Vec<f64>, skylit::bake::BakeSummary) {
    let output = dir.join(format!("{name}.glb"));
    let options = skylit::bake::BakeOptions {
        sun,
        ..quick_bake(vec![skylit_testkit::example_gml()], output, 4.0, 8)
    };
    let summary = run_bake(&options);
    let map = png_values(
        &dir.join(format!("{name}_irradiation_0.png")),
        skylit::sun::IRRADIATION_SCALE,
    );
    (map, summary)
}

#[test]
fn relit_maps_equal_a_direct_bake_of_the_same_weather_and_period() {
    let Some(epw) = greensboro_epw() else {
        return;
    };
    let dir = temp_dir("sun-relight");
    let may_june = Period::parse("2026-05-01/2026-06-30").unwrap();
    let base = SunOptions {
        weather: Some(epw.clone()),
        sun_bin_deg: skylit::sun::DEFAULT_BAKE_SUN_BIN_DEG,
        ..Default::default()
    };
    // the direct bake: May and June, nothing kept
    let (direct, summary) = district_irradiation(
        &dir,
        "direct",
        SunOptions {
            period: Some(may_june),
            ..base.clone()
        },
    );
    assert!(!summary
        .outputs
        .iter()
        .any(|o| o.ends_with("_sky_visibility.bin")));
    // the relightable bake: the whole year, visibility kept
    let (year, summary) = district_irradiation(
        &dir,
        "kept",
        SunOptions {
            relightable: true,
            ..base.clone()
        },
    );
    assert!(
        summary
            .outputs
            .iter()
            .any(|o| o.ends_with("kept_sky_visibility.bin")),
        "{:?}",
        summary.outputs
    );
    let relight = |period: Option<Period>, albedo: f64, name: &str| {
        let s = skylit::relight::relight(&skylit::relight::RelightOptions {
            baked: dir.join("kept.glb"),
            weather: epw.clone(),
            period,
            utc_offset: None,
            albedo,
            output: Some(dir.join(format!("{name}.glb"))),
        })
        .expect("relight");
        assert_eq!(s.strays, 0, "every hour's sun has its kept cell");
        assert!(s.fingerprint.starts_with("skylit "), "{}", s.fingerprint);
        png_values(
            &dir.join(format!("{name}_irradiation_0.png")),
            skylit::sun::IRRADIATION_SCALE,
        )
    };
    // another period than the bake's: the direct bake's maps within 0.5 %
    // (and one 16-bit level)
    let relit = relight(Some(may_june), skylit::sun::DEFAULT_ALBEDO, "relit");
    assert_eq!(relit.len(), direct.len());
    let mut worst = 0.0f64;
    for (i, (r, d)) in relit.iter().zip(&direct).enumerate() {
        let off = (r - d).abs();
        assert!(
            off <= 0.005 * d + skylit::sun::IRRADIATION_SCALE,
            "texel {i}: relit {r} vs direct {d} kWh/m²"
        );
        worst = worst.max(off / d.max(1.0));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "relight vs direct bake, May-June: mean {:.2} vs {:.2} kWh/m², worst texel {:.3} %",
        mean(&relit),
        mean(&direct),
        100.0 * worst
    );
    assert!(mean(&direct) > 100.0, "{}", mean(&direct));
    // the bake's own weather: its own maps
    let same = relight(None, skylit::sun::DEFAULT_ALBEDO, "same");
    for (r, y) in same.iter().zip(&year) {
        // one 16-bit level, and f32 against f64 rounding at its edge
        assert!(
            (r - y).abs() <= 1.01 * skylit::sun::IRRADIATION_SCALE,
            "{r} vs {y}"
        );
    }
    // albedo 0: the ground term, albedo × GHI × (1 − n_z) / 2, is gone
    // (roofs keep their light, walls lose 0.2 × 1566 / 2 ≈ 157 kWh/m²)
    let dark = relight(None, 0.0, "dark");
    let lost: Vec<f64> = same.iter().zip(&dark).map(|(a, b)| a - b).collect();
    assert!(lost.iter().all(|&l| l >= -skylit::sun::IRRADIATION_SCALE));
    let most = lost.iter().cloned().fold(0.0, f64::max);
    assert!((most - 0.2 * 1566.2 / 2.0).abs() < 2.0, "{most}");
}

#[test]
fn binned_sun_stays_close_to_every_hour_traced() {
    let Some(epw) = greensboro_epw() else {
        return;
    };
    let dir = temp_dir("sun-bins");
    let base = SunOptions {
        weather: Some(epw),
        period: Some(Period::parse("2026-05-01/2026-06-30").unwrap()),
        ..Default::default()
    };
    let (exact, s0) = district_irradiation(&dir, "exact", base.clone());
    let (binned, s1) = district_irradiation(
        &dir,
        "binned",
        SunOptions {
            sun_bin_deg: skylit::sun::DEFAULT_BAKE_SUN_BIN_DEG,
            ..base
        },
    );
    let (mut sum_off, mut sum, mut worst) = (0.0, 0.0, 0.0f64);
    for (e, b) in exact.iter().zip(&binned) {
        sum_off += (e - b).abs();
        sum += e;
        worst = worst.max((e - b).abs());
    }
    let mean_off = sum_off / sum;
    eprintln!(
        "1° sun cells vs every hour, May-June: mean |Δ| {:.3} % of the mean, worst texel {worst:.1} kWh/m²\n  {}\n  {}",
        100.0 * mean_off,
        s0.sun.unwrap_or_default(),
        s1.sun.unwrap_or_default()
    );
    assert!(mean_off < 0.01, "{mean_off}");
}
