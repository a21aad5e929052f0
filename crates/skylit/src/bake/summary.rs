//! What a bake did ([`BakeSummary`]) and how the terminal shows it.

use std::collections::BTreeMap;

/// What a bake did: the summary the binary prints.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct BakeSummary {
    /// Input files.
    pub inputs: Vec<String>,
    /// City objects baked.
    pub objects: usize,
    /// Objects that only occlude (a tile's halo).
    pub occluder_objects: usize,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Triangles that got light.
    pub baked_triangles: usize,
    /// Charts in the atlas.
    pub charts: usize,
    /// Atlas pages.
    pub pages: usize,
    /// Page sizes in texels, `[width, height]`.
    pub page_sizes: Vec<[u32; 2]>,
    /// Fraction of page area covered by chart texels.
    pub utilisation: f64,
    /// Texel size in metres.
    pub texel_size_m: f32,
    /// Texels baked.
    pub texels: u64,
    /// Sample points estimated.
    pub samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// Rays per texel asked for.
    pub rays_per_texel: u32,
    /// Sky model.
    pub sky: String,
    /// How directions were chosen (per-point, or how many global sets).
    pub sampling: String,
    /// Seconds: reading, atlas, BVH, bake, writing, all.
    pub seconds: BTreeMap<String, f64>,
    /// Rays per second of the bake step.
    pub rays_per_second: f64,
    /// The visibility backend that answered them (`bvh`, `parallel`, …).
    pub visibility: String,
    /// Why that backend.
    pub visibility_reason: String,
    /// How the texel size was chosen and how to ask for finer texels
    /// (`None` for a texel size asked for, or per-vertex mode).
    pub texel_note: Option<String>,
    /// The sun maps' run (`--sun-hours`, `--weather`): place, steps,
    /// weather, scales.
    pub sun: Option<String>,
    /// Files written.
    pub outputs: Vec<String>,
    /// What writing the light back into the city model did, one line each
    /// (`--format citygml`).
    pub model_notes: Vec<String>,
    /// Warnings and diagnostics, one line each (counts per kind).
    pub warnings: Vec<String>,
    /// The facade atlas, when the model has textures and one was asked for.
    pub facade: Option<FacadeSummary>,
}

/// What the facade atlas did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FacadeSummary {
    /// Source images that decoded.
    pub images: usize,
    /// Source images that did not (named in the warnings).
    pub broken_images: usize,
    /// Texels of the source images.
    pub source_texels: u64,
    /// Polygons on the atlas pages.
    pub polygons: usize,
    /// Regions (crops) on the pages.
    pub regions: usize,
    /// Page sizes in texels, `[width, height]`.
    pub pages: Vec<[u32; 2]>,
    /// Share of the page texels covered by regions, gutters included.
    pub occupancy: f64,
    /// Regions averaged down (`--facade-texel`, or larger than a page).
    pub shrunk_regions: usize,
    /// Polygons whose texture repeats beyond the unroll limit.
    pub repeating_polygons: usize,
    /// Images kept whole for them, each its own material.
    pub repeating_images: usize,
    /// Seconds to lay out, paint and encode the pages.
    pub seconds: f64,
}

/// How `sampling` reads in the summary.
pub fn sampling_name(sampling: skylit_sky::Sampling) -> String {
    match sampling {
        skylit_sky::Sampling::PerPoint { .. } => "per-point directions".into(),
        skylit_sky::Sampling::Global { sets: 1, .. } => "one global set".into(),
        skylit_sky::Sampling::Global { sets, .. } => format!("{sets} interleaved global sets"),
    }
}

/// The summary as text for the terminal.
pub fn render_summary(s: &BakeSummary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let secs = |k: &str| s.seconds.get(k).copied().unwrap_or(0.0);
    let _ = writeln!(out, "skylit bake");
    let _ = writeln!(out, "  input        {}", s.inputs.join(", "));
    let _ = writeln!(
        out,
        "  scene        {} objects, {} triangles ({} baked)",
        s.objects, s.triangles, s.baked_triangles
    );
    if s.occluder_objects > 0 {
        let _ = writeln!(
            out,
            "  halo         {} objects that only occlude",
            s.occluder_objects
        );
    }
    if s.pages > 0 {
        let sizes: Vec<String> = s
            .page_sizes
            .iter()
            .map(|&[w, h]| {
                if w == h {
                    format!("{w}²")
                } else {
                    format!("{w}×{h}")
                }
            })
            .collect();
        let _ = writeln!(
            out,
            "  atlas        {} charts on {} pages ({}), {:.1}% used, texel {:.3} m",
            s.charts,
            s.pages,
            sizes.join(", "),
            s.utilisation * 100.0,
            s.texel_size_m
        );
    }
    if let Some(note) = &s.texel_note {
        let _ = writeln!(out, "               {note}");
    }
    // a texel at a surface's edge traces only its samples on the surface,
    // so the rays traced per texel average below the number asked for
    let per = if s.texels > 0 {
        format!(
            "{} per texel asked, {:.1} traced on average",
            s.rays_per_texel,
            s.rays as f64 / s.texels as f64
        )
    } else {
        format!("{} per vertex", s.rays_per_texel)
    };
    let _ = writeln!(
        out,
        "  bake         {} texels, {} samples, {} rays ({per}, {} sky, {})",
        s.texels, s.samples, s.rays, s.sky, s.sampling
    );
    let _ = writeln!(
        out,
        "  visibility   {} ({})",
        s.visibility, s.visibility_reason
    );
    let _ = writeln!(
        out,
        "  time         {:.2} s total: read {:.2}, atlas {:.2}, bvh {:.2}, bake {:.2} ({:.1} M rays/s), write {:.2}",
        secs("total"),
        secs("read"),
        secs("atlas"),
        secs("bvh"),
        secs("bake"),
        s.rays_per_second / 1e6,
        secs("write")
    );
    if let Some(f) = &s.facade {
        let sizes: Vec<String> = f.pages.iter().map(|[w, h]| format!("{w}×{h}")).collect();
        let _ = writeln!(
            out,
            "  facades      {} images, {} polygons in {} regions on {} pages ({}), {:.1} % occupied, \
             {} repeating images kept whole, {:.2} s",
            f.images,
            f.polygons,
            f.regions,
            f.pages.len(),
            sizes.join(", "),
            f.occupancy * 100.0,
            f.repeating_images,
            f.seconds
        );
    }
    if let Some(sun) = &s.sun {
        let _ = writeln!(out, "  sun          {sun} ({:.2} s)", secs("sun"));
    }
    for o in &s.outputs {
        let _ = writeln!(out, "  wrote        {o}");
    }
    for m in &s.model_notes {
        let _ = writeln!(out, "  model        {m}");
    }
    for w in &s.warnings {
        let _ = writeln!(out, "  note         {w}");
    }
    out
}
