//! Writes the generated textured city of the tests (skylit-testkit's
//! `textured::textured_city`) for benchmarks:
//! `cargo run --release -p skylit-facade --example textured_city -- DIR N [SEED]`.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: textured_city DIR BUILDINGS [SEED]");
        std::process::exit(2);
    }
    let n: usize = args[2].parse().expect("BUILDINGS is a number");
    let seed: u64 = args
        .get(3)
        .map_or(1, |s| s.parse().expect("SEED is a number"));
    let city = skylit_testkit::textured::textured_city(std::path::Path::new(&args[1]), n, seed);
    println!("{} ({} images)", city.path.display(), city.images);
}
