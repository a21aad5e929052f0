//! The shaders and pipelines, compiled once per device: the fixed-function
//! depth pass (`depth.wgsl`), the compute rasteriser (`raster.wgsl`) and the
//! point test in two flavours, reading the depth layers as a depth texture
//! array (`test_texture.wgsl`) or as the compute rasteriser's storage
//! buffer (`test_buffer.wgsl`). All share `view.wgsl`.

/// Views in one uniform array (`MAX_VIEWS` in the shaders). 128 × 112
/// bytes = 14 KiB stays under the smallest uniform binding limit (16 KiB).
pub(crate) const MAX_VIEWS: usize = 128;

/// Everything compiled.
pub(crate) struct Pipelines {
    pub(crate) depth: wgpu::RenderPipeline,
    pub(crate) depth_layout: wgpu::BindGroupLayout,
    pub(crate) raster: wgpu::ComputePipeline,
    pub(crate) raster_layout: wgpu::BindGroupLayout,
    pub(crate) test_texture: wgpu::ComputePipeline,
    pub(crate) test_texture_layout: wgpu::BindGroupLayout,
    pub(crate) test_buffer: wgpu::ComputePipeline,
    pub(crate) test_buffer_layout: wgpu::BindGroupLayout,
}

fn uniform(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl Pipelines {
    pub(crate) fn new(device: &wgpu::Device) -> Pipelines {
        let header = format!(
            "const MAX_VIEWS: u32 = {MAX_VIEWS}u;\n{}",
            include_str!("shaders/view.wgsl")
        );
        let module = |label, parts: &[&str]| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(format!("{header}{}", parts.concat()).into()),
            })
        };
        let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
        };
        let compute =
            |label, module: &wgpu::ShaderModule, entry, layout: &wgpu::BindGroupLayout| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(
                        &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                            label: Some(label),
                            bind_group_layouts: &[Some(layout)],
                            immediate_size: 0,
                        }),
                    ),
                    module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
        let compute_stage = wgpu::ShaderStages::COMPUTE;

        // the point test: views, chunk, depth layers, one batch of points
        let points = [
            storage(3, true),
            storage(4, true),
            storage(5, false),
            storage(6, false),
        ];
        let test_texture_layout = layout(
            "test (texture)",
            &[
                &[
                    uniform(0, compute_stage),
                    uniform(1, compute_stage),
                    wgpu::BindGroupLayoutEntry {
                        binding: 2,
                        visibility: compute_stage,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Depth,
                            view_dimension: wgpu::TextureViewDimension::D2Array,
                            multisampled: false,
                        },
                        count: None,
                    },
                ][..],
                &points[..],
            ]
            .concat(),
        );
        let test_buffer_layout = layout(
            "test (buffer)",
            &[
                &[
                    uniform(0, compute_stage),
                    uniform(1, compute_stage),
                    storage(2, true),
                ][..],
                &points[..],
            ]
            .concat(),
        );
        let test_texture = compute(
            "test (texture)",
            &module(
                "test_texture.wgsl",
                &[
                    include_str!("shaders/test_texture.wgsl"),
                    include_str!("shaders/test.wgsl"),
                ],
            ),
            "test",
            &test_texture_layout,
        );
        let test_buffer = compute(
            "test (buffer)",
            &module(
                "test_buffer.wgsl",
                &[
                    include_str!("shaders/test_buffer.wgsl"),
                    include_str!("shaders/test.wgsl"),
                ],
            ),
            "test",
            &test_buffer_layout,
        );

        // the compute rasteriser: views, chunk, triangles, depth layers
        let raster_layout = layout(
            "raster",
            &[
                uniform(0, compute_stage),
                uniform(1, compute_stage),
                storage(2, true),
                storage(3, false),
            ],
        );
        let raster = compute(
            "raster",
            &module("raster.wgsl", &[include_str!("shaders/raster.wgsl")]),
            "raster",
            &raster_layout,
        );

        // the fixed-function depth pass: depth only (no fragment stage),
        // both faces, keep the surface nearest the sky
        let depth_layout = layout("depth", &[uniform(0, wgpu::ShaderStages::VERTEX)]);
        let depth_module = module("depth.wgsl", &[include_str!("shaders/depth.wgsl")]);
        let depth = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("depth"),
            layout: Some(
                &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("depth"),
                    bind_group_layouts: &[Some(&depth_layout)],
                    immediate_size: 0,
                }),
            ),
            vertex: wgpu::VertexState {
                module: &depth_module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 12,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &[wgpu::VertexAttribute {
                        format: wgpu::VertexFormat::Float32x3,
                        offset: 0,
                        shader_location: 0,
                    }],
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        Pipelines {
            depth,
            depth_layout,
            raster,
            raster_layout,
            test_texture,
            test_texture_layout,
            test_buffer,
            test_buffer_layout,
        }
    }
}
