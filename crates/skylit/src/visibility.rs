//! Which visibility backend answers a bake's or a probe's rays
//! (`--visibility`), and the texel bake that runs the chosen one.
//!
//! - `bvh`: every ray traced through the BVH (per-point directions or the
//!   global set).
//! - `parallel`: the exact parallel projection
//!   ([`skylit_visibility::parallel`]); needs the global direction set.
//! - `depth-maps`: the paper's depth images
//!   ([`skylit_visibility::depthmap`]): fast, approximate; global set.
//! - `gpu`: the depth images on the GPU (`skylit-gpu`, cargo feature
//!   `gpu`); global set.
//! - `auto` (default): the fastest exact backend for the job: `bvh` for
//!   per-point directions (the per-direction backends need one global set)
//!   and for global sets over fewer than [`AUTO_PARALLEL_MIN_POINTS`]
//!   sample points; `parallel` for global sets over more.
//!
//! Asking for a per-direction backend switches per-point sampling to the
//! global set of the same size (`--rays` directions), as
//! `--global-directions` does. In a texel bake the set is split among a
//! texel's samples (sample k gets the directions `j ≡ k (mod samples)`,
//! [`skylit_bake::shares`]), so a texel costs `--rays` pairs on every
//! backend; a probe point sees the whole set.

use glam::Vec3;
use skylit_atlas::Atlas;
use skylit_bake::ao::{AoEngine, AoSettings, Estimate};
use skylit_bake::directional::{
    bake_lightmaps_directional, estimate_points, DirectionalBake, DEFAULT_BATCH_POINTS,
};
use skylit_bake::lightmap::{bake_lightmaps, LightMaps, OpenSky};
use skylit_scene::Scene;
use skylit_sky::{DirectionSet, Directions};
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::DirectionalBackend;
use skylit_visibility::parallel::ParallelProjection;

use crate::Error;

/// Sample points from which `auto` answers a global direction set with
/// the parallel projection instead of the BVH. Its fixed cost is per
/// direction and triangle (every triangle is projected for every
/// direction), so for a few scattered points, such as a small probe file
/// over a whole city, the BVH wins; 2,000 points is on the safe side of
/// the crossover (`docs/bench/visibility-auto.md`).
pub const AUTO_PARALLEL_MIN_POINTS: u64 = 2_000;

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
    /// The backend for a job with `sampling` over `sample_points` points.
    pub fn resolve(self, sampling: DirectionSet, sample_points: u64) -> Backend {
        match self {
            VisibilityChoice::Auto => match sampling {
                DirectionSet::Global(_) if sample_points >= AUTO_PARALLEL_MIN_POINTS => {
                    Backend::Parallel
                }
                _ => Backend::Bvh,
            },
            VisibilityChoice::Bvh => Backend::Bvh,
            VisibilityChoice::Parallel => Backend::Parallel,
            VisibilityChoice::DepthMaps => Backend::DepthMaps,
            VisibilityChoice::Gpu => Backend::Gpu,
        }
    }
}

/// `ao` as `backend` runs it: per-direction backends get the global set
/// of `ao.rays` directions where `ao` asked for per-point directions.
pub fn settings_for(backend: Backend, ao: AoSettings) -> AoSettings {
    match (backend.is_directional(), ao.sampling) {
        (true, DirectionSet::PerPoint) => AoSettings {
            sampling: DirectionSet::Global(ao.rays),
            ..ao
        },
        _ => ao,
    }
}

/// Depth-image pixel for probe points, which have no texel size, metres.
pub const PROBE_PIXEL_M: f32 = 0.25;

/// Bakes every covered texel of `atlas` with `backend`. `engine` holds the
/// BVH of every scene triangle and the per-sample settings (for a
/// per-direction backend, made with [`settings_for`]: a global set).
pub fn bake_lightmaps_with(
    backend: Backend,
    scene: &Scene,
    atlas: &Atlas,
    engine: &AoEngine,
    relative: Option<&OpenSky>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<LightMaps, Error> {
    if backend == Backend::Bvh {
        return Ok(bake_lightmaps(scene, atlas, engine, relative, progress));
    }
    with_directional(backend, engine, atlas.texel_size_m, |bake| {
        bake_lightmaps_directional(scene, atlas, bake, relative, progress)
    })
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
    with_directional(backend, engine, PROBE_PIXEL_M, |bake| {
        estimate_points(bake, points).0
    })
}

/// Sample points per GPU call: 16 M, about 1.2 GB of host memory for the
/// batch; the device splits it further to fit its limits.
const GPU_BATCH_POINTS: usize = 8 * DEFAULT_BATCH_POINTS;

/// Runs `f` with the per-direction bake of `backend`: `engine`'s
/// occluders (the BVH's triangles) and global set, depth images with
/// [`DepthMapParams::auto`] for texels of `texel_m`.
fn with_directional<R>(
    backend: Backend,
    engine: &AoEngine,
    texel_m: f32,
    f: impl FnOnce(&DirectionalBake<'_>) -> R,
) -> Result<R, Error> {
    let settings = engine.settings();
    if settings.max_distance.is_some() && matches!(backend, Backend::DepthMaps | Backend::Gpu) {
        return Err(Error::MaxDistanceUnsupported {
            backend: backend.name(),
        });
    }
    let n = match settings.sampling {
        DirectionSet::Global(n) => n,
        DirectionSet::PerPoint => settings.rays,
    };
    let directions = Directions::fibonacci(n, settings.sky)?;
    let occluders = engine.bvh().triangles();
    let params = DepthMapParams::auto(texel_m, extent_m(occluders));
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
        directions: &directions,
        max_distance: settings.max_distance,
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

    #[test]
    fn auto_takes_the_bvh_for_per_point_directions_and_small_jobs() {
        let auto = VisibilityChoice::Auto;
        assert_eq!(
            auto.resolve(DirectionSet::PerPoint, 10_000_000),
            Backend::Bvh
        );
        assert_eq!(auto.resolve(DirectionSet::Global(256), 1_000), Backend::Bvh);
        assert_eq!(
            auto.resolve(DirectionSet::Global(256), 10_000_000),
            Backend::Parallel
        );
        assert_eq!(
            VisibilityChoice::DepthMaps.resolve(DirectionSet::PerPoint, 1),
            Backend::DepthMaps
        );
    }

    #[test]
    fn depth_images_refuse_a_max_distance_they_cannot_honour() {
        let ground = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let settings = AoSettings {
            sampling: DirectionSet::Global(64),
            max_distance: Some(50.0),
            ..AoSettings::default()
        };
        let engine = AoEngine::new(skylit_visibility::Bvh::build(&ground), settings).unwrap();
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

    #[test]
    fn per_direction_backends_get_the_global_set() {
        let ao = AoSettings {
            rays: 64,
            ..AoSettings::default()
        };
        assert_eq!(
            settings_for(Backend::Parallel, ao).sampling,
            DirectionSet::Global(64)
        );
        assert_eq!(settings_for(Backend::Bvh, ao), ao);
    }
}
