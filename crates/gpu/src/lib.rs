//! The paper's depth images on a GPU (wgpu, Vulkan): a
//! [`DirectionalBackend`](skylit_visibility::directional::DirectionalBackend)
//! named `gpu`.
//!
//! In: a [`DirectionalJob`](skylit_visibility::directional::DirectionalJob)
//! (triangles, sample points, directions). Out: the points'
//! [`PointSums`](skylit_visibility::directional::PointSums), as the CPU
//! depth-map backend gives them: per direction an orthographic depth image
//! of the triangles is rendered by the rasteriser, and a compute shader
//! tests every point against it with the same bias rule.
//!
//! - [`GpuDepthMaps`]: the backend; [`GpuDepthMaps::new`] opens a device
//!   (a high-performance adapter, else any, Mesa's software lavapipe
//!   included) and says which in [`GpuDepthMaps::adapter_info`];
//! - [`Raster`]: who draws the depth images: the fixed-function rasteriser
//!   (default) or a compute shader with the CPU rule's coverage exactly
//!   (`atomicMax` on the depth bits; for GPUs whose fixed-function raster
//!   is weak, as data-centre parts are);
//! - `context`: adapter and device; `grid`: one direction's image, its
//!   tiles and the bias (the CPU backend's rule, in one place);
//!   `pipelines`: shaders and pipelines; `raster`: the compute
//!   rasteriser's triangle split; `backend`: batching, the passes,
//!   read-back; `shaders/`: WGSL.
//!
//! Limits are the adapter's: points go in batches that fit a storage
//! binding and one dispatch, images are cut into tiles no larger than the
//! 2D texture limit (and 4096 texels), triangles into vertex buffers no
//! larger than the buffer limit. The sums stay on the device across all
//! directions and are read back once.
//!
//! Deterministic: no float atomics. One invocation owns one point and adds
//! its directions in order, so the same job gives the same sums, bit for
//! bit, on the same adapter and driver (the compute rasteriser's
//! `atomicMax` on depth bits does not depend on the order either).

mod backend;
mod context;
mod grid;
mod pipelines;
mod raster;

pub use backend::{GpuDepthMaps, DEFAULT_TEXEL_M};
pub use raster::Raster;

/// What can go wrong opening or using the GPU.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all: no GPU driver and no software driver (install
    /// Mesa's `mesa-vulkan-drivers` for lavapipe).
    #[error(
        "no GPU adapter found (wgpu backends {backends}); install a Vulkan driver, \
         e.g. Mesa's software driver lavapipe (Debian package mesa-vulkan-drivers)"
    )]
    NoAdapter {
        /// The backends wgpu was built with.
        backends: String,
    },
    /// The adapter refused a device.
    #[error("GPU adapter {adapter}: no device: {message}")]
    RequestDevice {
        /// The adapter (name, backend, type, driver).
        adapter: String,
        /// What the driver said.
        message: String,
    },
    /// The device failed while working (lost, out of memory, validation).
    #[error("GPU adapter {adapter}: {message}")]
    Device {
        /// The adapter (name, backend, type, driver).
        adapter: String,
        /// What went wrong.
        message: String,
    },
}
