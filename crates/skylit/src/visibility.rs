//! Which visibility backend answers a bake's or a probe's rays
//! (`--visibility`), and the texel bake that runs the chosen one.
//!
//! - `bvh`: every ray traced through the BVH (per-point directions or the
//!   global sets).
//! - `parallel`: the exact parallel projection
//!   ([`skylit_visibility::parallel`]); needs global sets.
//! - `depth-maps`: the paper's depth images
//!   ([`skylit_visibility::depthmap`]): fast, approximate; global sets.
//! - `gpu`: the depth images on the GPU (`skylit-gpu`, cargo feature
//!   `gpu`); global sets.
//! - `auto` (default): chosen by the job ([`VisibilityChoice::for_texels`],
//!   [`VisibilityChoice::for_points`]), and the summary says which and why:
//!   `bvh` for per-point directions and for jobs under
//!   [`AUTO_PARALLEL_MIN_POINTS`] sample points; for larger texel bakes
//!   the depth images (at pixels of at most [`AUTO_DEPTH_MAP_MAX_PIXEL_M`],
//!   where their error was measured below the bake's own noise, ADR 0006),
//!   or `parallel` where `--max-distance` needs an exact backend; for
//!   larger probe jobs `parallel`.
//!
//! The per-direction backends answer global sets only: per-point sampling
//! with one of them is refused ([`Error::PerPointNeedsRays`]). In a texel
//! bake a texel sees one of the interleaved sets, split among its samples
//! (sample k gets the directions `j ≡ k (mod samples)` of it,
//! [`skylit_bake::shares`]), so a texel costs `--rays` pairs on every
//! backend; a probe point sees the whole set its position hashes to.

use std::sync::Arc;

use glam::Vec3;
use skylit_atlas::Atlas;
use skylit_bake::ao::{AoEngine, AoSettings, Estimate};
use skylit_bake::directional::{
    bake_lightmaps_directional, estimate_points, DirectionalBake, DEFAULT_BATCH_POINTS,
};
use skylit_bake::lightmap::{bake_lightmaps, LightMaps, OpenSky};
use skylit_scene::Scene;
use skylit_sky::{DirectionSets, Sampling};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::DirectionalBackend;
use skylit_visibility::parallel::ParallelProjection;
use skylit_visibility::Bvh;

use crate::Error;

/// Sample points from which `auto` answers global sets with a
/// per-direction backend instead of the BVH. Its fixed cost is per
/// direction and triangle (every triangle is projected for every
/// direction), so for a few scattered points, such as a small probe file
/// over a whole city, the BVH wins; 2,000 points is on the safe side of
/// the crossover (`docs/bench/visibility-auto.md`).
pub const AUTO_PARALLEL_MIN_POINTS: u64 = 2_000;

/// Largest depth-image pixel of a texel bake, metres: texels coarser than
/// this get finer pixels. On the bench city with three interleaved sets of
/// 256 directions the depth images added 0.00005 (0.56 m texels, 0.5 m
/// pixels) and 0.00012 (1 m texels and pixels) to the mean per-texel error
/// against the dense reference, whose own part is 0.0036–0.0038 (per-point
/// sampling at the same rays: 0.0057–0.0059); `docs/bench/`.
pub const AUTO_DEPTH_MAP_MAX_PIXEL_M: f32 = 1.0;

/// The `--visibility` choice, typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VisibilityChoice {
    /// The fastest exact backend for the job (see the module doc).
    #[default]
    Auto,
    /// Ray by ray through the BVH.
    Bvh,
    /// The exact parallel projection.
    Parallel,
    /// The paper's depth images, on the CPU.
    DepthMaps,
    /// The depth images on the GPU (cargo feature `gpu`).
    Gpu,
}

/// The backend that runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Ray by ray through the BVH.
    Bvh,
    /// The exact parallel projection.
    Parallel,
    /// The paper's depth images, on the CPU.
    DepthMaps,
    /// The depth images on the GPU.
    Gpu,
}

impl Backend {
    /// The name the summary prints (`bvh`, `parallel`, `depth-maps`, `gpu`).
    pub fn name(self) -> &'static str {
        match self {
            Backend::Bvh => "bvh",
            Backend::Parallel => "parallel",
            Backend::DepthMaps => "depth-maps",
            Backend::Gpu => "gpu",
        }
    }

    /// Whether it answers whole direction sets (and so needs the global set).
    pub fn is_directional(self) -> bool {
        self != Backend::Bvh
    }
}

impl VisibilityChoice {
    /// The backend for a texel bake with `ao` over `sample_points` sample
    /// points, and why it was chosen (for the summary).
    pub fn for_texels(
        self,
        ao: &AoSettings,
        sample_points: u64,
    ) -> Result<(Backend, &'static str), Error> {
        self.resolve(ao, sample_points, true)
    }

    /// The backend for `points` probe points with `ao`, and why.
    pub fn for_points(
        self,
        ao: &AoSettings,
        points: u64,
    ) -> Result<(Backend, &'static str), Error> {
        self.resolve(ao, points, false)
    }

    fn resolve(
        self,
        ao: &AoSettings,
        points: u64,
        texels: bool,
    ) -> Result<(Backend, &'static str), Error> {
        let global = ao.sampling.is_global();
        let chosen = match self {
            VisibilityChoice::Auto if !global => (
                Backend::Bvh,
                "auto: per-point directions are traced ray by ray",
            ),
            VisibilityChoice::Auto if points < AUTO_PARALLEL_MIN_POINTS => (
                Backend::Bvh,
                "auto: a small job, where a per-direction backend's set-up costs more than it saves",
            ),
            VisibilityChoice::Auto if ao.max_distance.is_some() => (
                Backend::Parallel,
                "auto: --max-distance needs an exact backend",
            ),
            VisibilityChoice::Auto if texels => (
                Backend::DepthMaps,
                "auto: a texel bake with global sets; the depth images' error is below the bake's own noise (ADR 0006)",
            ),
            VisibilityChoice::Auto => (
                Backend::Parallel,
                "auto: global sets for many points, answered exactly",
            ),
            VisibilityChoice::Bvh => (Backend::Bvh, "asked for"),
            VisibilityChoice::Parallel => (Backend::Parallel, "asked for"),
            VisibilityChoice::DepthMaps => (Backend::DepthMaps, "asked for"),
            VisibilityChoice::Gpu => (Backend::Gpu, "asked for"),
        };
        let backend = chosen.0;
        if backend.is_directional() && !global {
            return Err(Error::PerPointNeedsRays {
                backend: backend.name(),
            });
        }
        if ao.max_distance.is_some() && matches!(backend, Backend::DepthMaps | Backend::Gpu) {
            return Err(Error::MaxDistanceUnsupported {
                backend: backend.name(),
            });
        }
        Ok(chosen)
    }
}

/// Depth-image pixel for probe points, which have no texel size, metres.
pub const PROBE_PIXEL_M: f32 = 0.25;

/// Bakes every covered texel of `atlas` with `backend`, tracing through
/// `bvh` (of every scene triangle) with `ao` (rays per texel; global sets
/// for a per-direction backend, see [`VisibilityChoice::for_texels`]).
pub fn bake_lightmaps_with(
    backend: Backend,
    scene: &Scene,
    atlas: &Atlas,
    bvh: &Arc<Bvh>,
    ao: &AoSettings,
    relative: Option<&OpenSky>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<LightMaps, Error> {
    if backend == Backend::Bvh {
        return Ok(bake_lightmaps(scene, atlas, bvh, *ao, relative, progress)?);
    }
    let pixel_m = atlas.texel_size_m.min(AUTO_DEPTH_MAP_MAX_PIXEL_M);
    Ok(with_directional(backend, bvh, ao, pixel_m, |bake| {
        bake_lightmaps_directional(scene, atlas, bake, relative, progress)
    })??)
}

/// AO of `points` (`(p, n)` in the local frame) with `backend`: the
/// probe's counterpart of [`bake_lightmaps_with`], same estimates as
/// [`AoEngine::estimate_many`] for exact backends.
pub fn estimate_many_with(
    backend: Backend,
    engine: &AoEngine,
    points: &[(Vec3, Vec3)],
) -> Result<Vec<Estimate>, Error> {
    if backend == Backend::Bvh {
        return Ok(engine.estimate_many(points));
    }
    let (estimates, _) = with_directional(
        backend,
        engine.bvh(),
        engine.settings(),
        PROBE_PIXEL_M,
        |bake| estimate_points(bake, points),
    )??;
    Ok(estimates)
}

/// Sample points per GPU call: 16 M, about 1.2 GB of host memory for the
/// batch; the device splits it further to fit its limits.
const GPU_BATCH_POINTS: usize = 8 * DEFAULT_BATCH_POINTS;

/// Runs `f` with the per-direction bake of `backend`: `bvh`'s triangles as
/// occluders, `ao`'s global sets, depth images with
/// [`DepthMapParams::auto`] for pixels of about `pixel_m`.
fn with_directional<R>(
    backend: Backend,
    bvh: &Bvh,
    ao: &AoSettings,
    pixel_m: f32,
    f: impl FnOnce(&DirectionalBake<'_>) -> R,
) -> Result<R, Error> {
    if ao.max_distance.is_some() && matches!(backend, Backend::DepthMaps | Backend::Gpu) {
        return Err(Error::MaxDistanceUnsupported {
            backend: backend.name(),
        });
    }
    let Sampling::Global { directions, sets } = ao.sampling else {
        return Err(Error::PerPointNeedsRays {
            backend: backend.name(),
        });
    };
    let sets = DirectionSets::interleaved(directions, ao.sky, sets)?;
    let occluders = bvh.triangles();
    let params = DepthMapParams::auto(pixel_m, extent_m(occluders));
    let depth = DepthMaps { params };
    let gpu;
    let b: &dyn DirectionalBackend = match backend {
        Backend::Bvh | Backend::Parallel => &ParallelProjection,
        Backend::DepthMaps => &depth,
        Backend::Gpu => {
            gpu = gpu_backend(params)?;
            &gpu
        }
    };
    let bake = DirectionalBake {
        backend: b,
        occluders,
        sets: &sets,
        max_distance: ao.max_distance,
        // a GPU call renders every view once for its points: fewer, larger
        // batches (76 bytes a point on the host)
        batch_points: if backend == Backend::Gpu {
            GPU_BATCH_POINTS
        } else {
            DEFAULT_BATCH_POINTS
        },
    };
    Ok(f(&bake))
}

/// The GPU depth-map backend with the CPU backend's rule.
#[cfg(feature = "gpu")]
fn gpu_backend(params: DepthMapParams) -> Result<skylit_gpu::GpuDepthMaps, Error> {
    // HOOK (feature `gpu`): the skylit-gpu crate's DirectionalBackend
    skylit_gpu::GpuDepthMaps::new()
        .map(|g| g.with_params(params))
        .map_err(|e| Error::GpuUnavailable {
            reason: e.to_string(),
        })
}

/// Without the `gpu` feature there is no GPU backend.
#[cfg(not(feature = "gpu"))]
fn gpu_backend(_params: DepthMapParams) -> Result<ParallelProjection, Error> {
    Err(Error::GpuUnavailable {
        reason: "built without the gpu feature (cargo build --features gpu)".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn global(directions: u32) -> AoSettings {
        AoSettings {
            sampling: Sampling::Global {
                directions,
                sets: 3,
            },
            ..AoSettings::default()
        }
    }

    #[test]
    fn auto_chooses_by_the_job_and_says_why() {
        let auto = VisibilityChoice::Auto;
        let (b, why) = auto.for_texels(&AoSettings::default(), 10_000_000).unwrap();
        assert_eq!(b, Backend::Bvh);
        assert!(why.contains("per-point"), "{why}");
        assert_eq!(
            auto.for_texels(&global(256), 1_000).unwrap().0,
            Backend::Bvh
        );
        assert_eq!(
            auto.for_texels(&global(256), 10_000_000).unwrap().0,
            Backend::DepthMaps
        );
        assert_eq!(
            auto.for_points(&global(256), 10_000_000).unwrap().0,
            Backend::Parallel
        );
        let far = AoSettings {
            max_distance: Some(30.0),
            ..global(256)
        };
        assert_eq!(
            auto.for_texels(&far, 10_000_000).unwrap().0,
            Backend::Parallel
        );
    }

    #[test]
    fn per_direction_backends_refuse_per_point_directions() {
        let e = VisibilityChoice::Parallel
            .for_texels(&AoSettings::default(), 1)
            .unwrap_err();
        assert!(
            matches!(
                e,
                Error::PerPointNeedsRays {
                    backend: "parallel"
                }
            ),
            "{e}"
        );
        assert_eq!(
            VisibilityChoice::Bvh.for_texels(&global(64), 1).unwrap().0,
            Backend::Bvh
        );
    }

    #[test]
    fn depth_images_refuse_a_max_distance_they_cannot_honour() {
        let ground = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let settings = AoSettings {
            max_distance: Some(50.0),
            ..global(64)
        };
        for choice in [VisibilityChoice::DepthMaps, VisibilityChoice::Gpu] {
            let e = choice.for_points(&settings, 1).unwrap_err();
            assert!(matches!(e, Error::MaxDistanceUnsupported { .. }), "{e}");
        }
        let engine = AoEngine::new(Bvh::build(&ground), settings).unwrap();
        let points = [(Vec3::new(0.2, 0.2, 0.0), Vec3::Z)];
        for backend in [Backend::DepthMaps, Backend::Gpu] {
            let e = estimate_many_with(backend, &engine, &points).unwrap_err();
            assert!(
                matches!(e, Error::MaxDistanceUnsupported { backend: b } if b == backend.name()),
                "{e}"
            );
        }
        // the exact ones honour it
        let e = estimate_many_with(Backend::Parallel, &engine, &points).unwrap();
        assert!((e[0].value - 1.0).abs() < 1e-4, "{}", e[0].value);
    }
}
