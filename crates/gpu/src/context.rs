//! Getting a device: a high-performance adapter if there is one, else any
//! adapter (Mesa's software Vulkan driver, lavapipe, included), with the
//! adapter's own limits so that big scenes need fewer batches and tiles.

use crate::GpuError;

/// An open device and what it was opened on.
pub(crate) struct Context {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) info: wgpu::AdapterInfo,
    pub(crate) limits: wgpu::Limits,
}

impl Context {
    /// Opens a device on the best adapter found (Vulkan; `WGPU_BACKEND`
    /// and `WGPU_ADAPTER_NAME` are honoured as wgpu documents them).
    pub(crate) fn open() -> Result<Context, GpuError> {
        pollster::block_on(Self::open_async())
    }

    async fn open_async() -> Result<Context, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if desc.backends.is_empty() {
            desc.backends = wgpu::Backends::all();
        }
        let instance = wgpu::Instance::new(desc);

        // high performance first, then anything (software adapters included)
        let mut adapter = wgpu::util::initialize_adapter_from_env(&instance, None)
            .await
            .ok();
        if adapter.is_none() {
            adapter = instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    ..Default::default()
                })
                .await
                .ok();
        }
        if adapter.is_none() {
            let mut all = instance.enumerate_adapters(wgpu::Backends::all()).await;
            // prefer real hardware, then software, in a fixed order
            all.sort_by_key(|a| device_type_rank(a.get_info().device_type));
            adapter = all.into_iter().next();
        }
        let Some(adapter) = adapter else {
            return Err(GpuError::NoAdapter {
                backends: format!("{:?}", wgpu::Instance::enabled_backend_features()),
            });
        };
        let info = adapter.get_info();
        let limits = adapter.limits();

        // the adapter's own limits: larger buffers and textures than the
        // portable defaults mean fewer point batches and image tiles
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("skylit-gpu"),
                required_features: wgpu::Features::empty(),
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| GpuError::RequestDevice {
                adapter: describe(&info),
                message: e.to_string(),
            })?;
        Ok(Context {
            device,
            queue,
            info,
            limits,
        })
    }
}

/// Discrete GPUs first, software last.
fn device_type_rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// "NVIDIA H100 (Vulkan, DiscreteGpu, driver NVIDIA 550.54)".
pub(crate) fn describe(info: &wgpu::AdapterInfo) -> String {
    let mut driver = info.driver.clone();
    if !info.driver_info.is_empty() {
        if !driver.is_empty() {
            driver.push(' ');
        }
        driver.push_str(&info.driver_info);
    }
    if driver.is_empty() {
        driver = "unknown".into();
    }
    format!(
        "{} ({:?}, {:?}, driver {})",
        info.name, info.backend, info.device_type, driver
    )
}
