//! Times the triangulation of large star-shaped rings (fixed seed):
//! `cargo run --profile test -p skylit-geom --example triangulate_large`.

use glam::DVec3;

fn main() {
    for n in [1_000usize, 10_000, 50_000] {
        let mut s = 12_345u64;
        let mut f = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let ring: Vec<DVec3> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * (k as f64 + 0.5 * f()) / n as f64;
                let r = 900.0 + 100.0 * f();
                DVec3::new(390_000.0 + r * a.cos(), 5_819_000.0 + r * a.sin(), 35.0)
            })
            .collect();
        let t0 = std::time::Instant::now();
        match skylit_geom::triangulate(&ring, &[]) {
            Ok(t) => println!(
                "{n} vertices: {} triangles in {:.3} s, repairs {:?}",
                t.triangles.len(),
                t0.elapsed().as_secs_f64(),
                t.repairs
            ),
            Err(e) => println!("{n} vertices: {e}"),
        }
    }
}
