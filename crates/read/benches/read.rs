//! Read throughput of the CityGML reader on one thread.
//!
//! `cargo bench -p skylit-read --bench read` reads London_LOD2.gml
//! (shared data) several times and prints MB/s.
//! `cargo bench -p skylit-read --bench read -- --big` writes a file of at
//! least 500 MB to the temp folder (London's city objects repeated with new
//! ids), reads it once and prints MB/s and the peak resident memory
//! (`VmHWM`), which shows that the reader streams.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use skylit_read::{
    read_path, CityObject, Header, LateAppearance, Material, ModelSink, ReadOptions, Texture,
};

/// Counts what it gets and keeps nothing.
#[derive(Default)]
struct Counter {
    objects: u64,
    polygons: u64,
    vertices: u64,
}

impl ModelSink for Counter {
    fn header(&mut self, _header: &Header) {}
    fn material(&mut self, _material: Material) -> u32 {
        0
    }
    fn texture(&mut self, _texture: Texture) -> u32 {
        0
    }
    fn object(&mut self, object: CityObject) {
        self.objects += 1;
        for s in &object.surfaces {
            for p in &s.polygons {
                self.polygons += 1;
                self.vertices += p.exterior.points.len() as u64;
                self.vertices += p
                    .interiors
                    .iter()
                    .map(|r| r.points.len() as u64)
                    .sum::<u64>();
            }
        }
    }
    fn late_appearance(&mut self, _appearance: LateAppearance) {}
}

/// Peak resident set size in kB, from /proc/self/status.
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// CPU time this thread has run, in seconds (/proc/thread-self/schedstat):
/// on a loaded machine it tells the reader's speed better than the clock.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns / 1e9)
}

/// One timed read: (MB per wall-clock second, MB per CPU second, bytes, counts).
fn timed_read(path: &Path) -> (f64, f64, u64, Counter) {
    let mut sink = Counter::default();
    let start = Instant::now();
    let cpu0 = cpu_seconds().unwrap_or(0.0);
    let report = read_path(path, &ReadOptions::default(), &mut sink).expect("read");
    let cpu = cpu_seconds().unwrap_or(0.0) - cpu0;
    let secs = start.elapsed().as_secs_f64();
    let mb = report.bytes as f64 / 1e6;
    (
        mb / secs,
        if cpu > 0.0 { mb / cpu } else { 0.0 },
        report.bytes,
        sink,
    )
}

/// Writes London's members again and again with fresh ids until the file
/// holds at least `min_bytes`.
fn write_big(src: &Path, dst: &Path, min_bytes: u64) -> std::io::Result<u64> {
    let text = std::fs::read_to_string(src)?;
    let first = text.find("<core:cityObjectMember>").expect("members");
    let end = text.rfind("</core:CityModel>").expect("end");
    let (head, members, tail) = (&text[..first], &text[first..end], &text[end..]);
    let mut out = std::io::BufWriter::new(std::fs::File::create(dst)?);
    out.write_all(head.as_bytes())?;
    let mut written = head.len() as u64;
    let mut copy = 0;
    while written < min_bytes {
        let renamed = members
            .replace("gml:id=\"", &format!("gml:id=\"c{copy}_"))
            .replace("href=\"#", &format!("href=\"#c{copy}_"));
        out.write_all(renamed.as_bytes())?;
        written += renamed.len() as u64;
        copy += 1;
    }
    out.write_all(tail.as_bytes())?;
    out.flush()?;
    Ok(written + tail.len() as u64)
}

/// Reads the big file in this (child) process and prints the numbers, so
/// the peak memory is the reader's alone.
fn read_big(path: &Path) {
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let (mbs, cpu_mbs, bytes, sink) = timed_read(path);
    let peak = peak_rss_kb().unwrap_or(0);
    println!(
        "big file {:.0} MB: {mbs:.0} MB/s wall clock, {cpu_mbs:.0} MB per CPU second, one thread; \
         {} objects, {} polygons, {} vertices; peak RSS {:.1} MB = {:.3} of the file size",
        size as f64 / 1e6,
        sink.objects,
        sink.polygons,
        sink.vertices,
        peak as f64 / 1e3,
        peak as f64 * 1e3 / bytes as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--read-big") {
        read_big(Path::new(&args[i + 1]));
        return;
    }
    let big = args.iter().any(|a| a == "--big");
    let Some(src) = skylit_testkit::data("london_lod2_citygml20/London_LOD2.gml") else {
        return;
    };
    if big {
        let dst = std::env::temp_dir().join("skylit_bench_big.gml");
        write_big(&src, &dst, 500_000_000).expect("write big file");
        let exe = std::env::current_exe().expect("own path");
        let status = std::process::Command::new(exe)
            .arg("--read-big")
            .arg(&dst)
            .status()
            .expect("run the reading child");
        assert!(status.success());
        let _ = std::fs::remove_file(&dst);
        return;
    }
    let runs = 5;
    let mut rates = Vec::new();
    let mut cpu_rates = Vec::new();
    for _ in 0..runs {
        let (mbs, cpu_mbs, bytes, sink) = timed_read(&src);
        rates.push(mbs);
        cpu_rates.push(cpu_mbs);
        println!(
            "London_LOD2.gml {:.1} MB: {mbs:.0} MB/s wall clock, {cpu_mbs:.0} MB per CPU second \
             ({} objects, {} polygons)",
            bytes as f64 / 1e6,
            sink.objects,
            sink.polygons
        );
    }
    rates.sort_by(f64::total_cmp);
    cpu_rates.sort_by(f64::total_cmp);
    println!(
        "median over {runs} runs, one thread: {:.0} MB/s wall clock, {:.0} MB per CPU second; peak RSS {:.1} MB",
        rates[runs / 2],
        cpu_rates[runs / 2],
        peak_rss_kb().unwrap_or(0) as f64 / 1e3
    );
}
