//! Times the triangulation of large non-convex rings (fixed seeds): the
//! whole `triangulate` (cleaning, projection, the chosen triangulator, the
//! area check) and, on the same 2D ring, ear clipping (under its step
//! budget) and the sweep alone.
//!
//!     cargo run --profile test -p skylit-geom --example triangulate_large [MAX_N]
//!
//! Rings: `noisy` (angle jittered by half a step, radius 900–1000 m),
//! `star` (radii alternating 1000 m and 500 m), `comb` (`n/4` teeth 100 m
//! long on a bar), all around a UTM-sized centre.

use std::time::Instant;

use glam::{DVec2, DVec3};
use skylit_geom::{earcut::earcut, monotone::triangulate_monotone, triangulate};

fn ring(shape: &str, n: usize) -> Vec<DVec3> {
    let mut s = 12_345u64;
    let mut f = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let c = DVec3::new(390_000.0, 5_819_000.0, 35.0);
    match shape {
        "noisy" => (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * (k as f64 + 0.5 * f()) / n as f64;
                let r = 900.0 + 100.0 * f();
                c + DVec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect(),
        "star" => (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                let r = if k % 2 == 0 { 1000.0 } else { 500.0 };
                c + DVec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect(),
        _ => {
            // teeth pointing up from a bar 1 m high, then back along the bottom
            let teeth = n / 4;
            let mut pts = Vec::with_capacity(4 * teeth + 2);
            for t in 0..teeth {
                let x = t as f64 * 2.0;
                pts.extend([
                    DVec3::new(x, 1.0, 0.0),
                    DVec3::new(x + 0.5, 100.0, 0.0),
                    DVec3::new(x + 1.0, 100.0, 0.0),
                    DVec3::new(x + 1.5, 1.0, 0.0),
                ]);
            }
            pts.push(DVec3::new(teeth as f64 * 2.0, 0.0, 0.0));
            pts.push(DVec3::new(-1.0, 0.0, 0.0));
            pts.iter().map(|&p| c + p).collect()
        }
    }
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn main() {
    let max: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    println!("| ring | n | triangulate (s) | triangles | repairs | ear clipping (s) | sweep (s) |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for shape in ["noisy", "star", "comb"] {
        for n in [10_000usize, 100_000, 1_000_000] {
            if n > max {
                continue;
            }
            let r = ring(shape, n);
            let t = Instant::now();
            let whole = triangulate(&r, &[]);
            let whole_s = secs(t);
            let (tris, repairs) = match &whole {
                Ok(t) => (t.triangles.len().to_string(), format!("{:?}", t.repairs)),
                Err(e) => (e.to_string(), String::new()),
            };
            // the same ring in its plane (z is constant)
            let flat: Vec<(u32, DVec2)> = r
                .iter()
                .enumerate()
                .map(|(i, p)| (i as u32, DVec2::new(p.x - 390_000.0, p.y - 5_819_000.0)))
                .collect();
            let rings = [flat];
            let t = Instant::now();
            let ears = earcut(&rings);
            let ears_s = secs(t);
            let t = Instant::now();
            let sweep = triangulate_monotone(&rings);
            let sweep_s = secs(t);
            let said = |o: &Option<Vec<[u32; 3]>>| match o {
                Some(t) => format!("{} tris", t.len()),
                None => "gave up".into(),
            };
            println!(
                "| {shape} | {n} | {whole_s:.3} | {tris} | {repairs} | {ears_s:.3} ({}) | {sweep_s:.3} ({}) |",
                said(&ears),
                said(&sweep)
            );
        }
    }
}
