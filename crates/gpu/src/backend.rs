//! [`GpuDepthMaps`]: the depth-image backend on wgpu.
//!
//! One `accumulate` call runs these steps:
//!
//! 1. the rule: the job's [`DepthMapParams`] (the ones set, else automatic),
//!    exactly as the CPU depth-map backend uses them; coordinates stay in
//!    the local frame, as there;
//! 2. images: each direction's image covers the projection of the points'
//!    bounding box, cut into tiles of the CPU rule's grid no larger than
//!    the device's 2D texture limit; the tiles of all directions, in
//!    direction order, are the *views*;
//! 3. upload: triangle vertices (split where a buffer would exceed the
//!    device's limit) and the points in batches (storage binding size and
//!    dispatch size limits), each batch with its own sums;
//! 4. chunks of views: one depth layer per view is rendered (fixed-function
//!    rasteriser, depth test `less` on `(s_max - s) / range`), then one
//!    compute dispatch per batch tests each point against all views of the
//!    chunk and adds the free ones to its sums;
//! 5. read back every batch's sums once and add them to the caller's.
//!
//! `t_max` is not honoured, as in the CPU depth-map backend (an image keeps
//! only the surface nearest the sky, not its distance).

use glam::Vec3;
use skylit_visibility::depthmap::{extent_m, DepthMapParams};
use skylit_visibility::directional::{DirectionalBackend, DirectionalJob, DirectionalStats};
use skylit_visibility::directional::{PointSums, SUBSETS};
use wgpu::util::DeviceExt;

use crate::context::{describe, Context};
use crate::grid::{self, ViewUniform};
use crate::GpuError;

/// Views in one uniform array (`MAX_VIEWS` in the shaders). 128 × 112
/// bytes = 14 KiB stays under the smallest uniform binding limit (16 KiB).
const MAX_VIEWS: usize = 128;
/// Depth layers of one chunk may use this much device memory.
const LAYER_BUDGET_BYTES: u64 = 256 << 20;
/// Tiles are at most this many texels on a side (and at most the device's
/// 2D texture limit): 4096² depth texels are 64 MiB.
const TILE_EDGE_MAX: u32 = 4096;
/// Compute workgroup size (`@workgroup_size` in `shaders/test.wgsl`).
const WORKGROUP: u32 = 64;
/// Bytes per point in the largest per-point buffer (two `vec4<f32>` sums).
const POINT_BYTES: u64 = 32;
/// Bake texel size (m) of the automatic rule when no [`DepthMapParams`]
/// are set: the example city's default texel size is about this.
pub const DEFAULT_TEXEL_M: f32 = 0.5;

/// The depth-image visibility backend on a GPU (or a software Vulkan
/// driver): per direction an orthographic depth image of the triangles,
/// rendered by the rasteriser, then a compute shader that tests every sample
/// point against it. Same images and bias as the CPU depth-map backend;
/// deterministic (no atomics; each point's sums are added in direction
/// order by the one invocation that owns it).
pub struct GpuDepthMaps {
    ctx: Context,
    depth_pipeline: wgpu::RenderPipeline,
    test_pipeline: wgpu::ComputePipeline,
    depth_layout: wgpu::BindGroupLayout,
    test_layout: wgpu::BindGroupLayout,
    params: Option<DepthMapParams>,
}

impl std::fmt::Debug for GpuDepthMaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuDepthMaps")
            .field("adapter", &self.adapter_info())
            .field("params", &self.params)
            .finish()
    }
}

impl GpuDepthMaps {
    /// Opens a device (a high-performance adapter if there is one, else any,
    /// software Vulkan included) and compiles the two shaders.
    pub fn new() -> Result<GpuDepthMaps, GpuError> {
        let ctx = Context::open()?;
        let device = &ctx.device;
        let header = format!(
            "const MAX_VIEWS: u32 = {MAX_VIEWS}u;\n{}",
            include_str!("shaders/view.wgsl")
        );
        let depth_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("depth.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                format!("{header}{}", include_str!("shaders/depth.wgsl")).into(),
            ),
        });
        let test_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("test.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                format!("{header}{}", include_str!("shaders/test.wgsl")).into(),
            ),
        });

        // bindings: the views (both), the chunk, the depth layers and one
        // batch of points (compute)
        let views_entry = |visibility| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let depth_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("depth"),
            entries: &[views_entry(wgpu::ShaderStages::VERTEX)],
        });
        let test_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("test"),
            entries: &[
                views_entry(wgpu::ShaderStages::COMPUTE),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                storage(3, true),
                storage(4, true),
                storage(5, false),
                storage(6, false),
            ],
        });

        // depth only: no fragment stage, both faces, keep the nearest the sky
        let depth_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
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
        let test_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("test"),
            layout: Some(
                &device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("test"),
                    bind_group_layouts: &[Some(&test_layout)],
                    immediate_size: 0,
                }),
            ),
            module: &test_module,
            entry_point: Some("test"),
            compilation_options: Default::default(),
            cache: None,
        });
        Ok(GpuDepthMaps {
            ctx,
            depth_pipeline,
            test_pipeline,
            depth_layout,
            test_layout,
            params: None,
        })
    }

    /// The same backend with the CPU depth-map backend's rule `params`
    /// (give it the same [`DepthMapParams`] as
    /// [`DepthMaps`](skylit_visibility::depthmap::DepthMaps) to get the same
    /// images). Without it each job gets
    /// `DepthMapParams::auto(DEFAULT_TEXEL_M, extent of its triangles)`.
    pub fn with_params(mut self, params: DepthMapParams) -> GpuDepthMaps {
        self.params = Some(params);
        self
    }

    /// Sets the rule, as [`GpuDepthMaps::with_params`] does.
    pub fn set_params(&mut self, params: DepthMapParams) {
        self.params = Some(params);
    }

    /// The rule for `job`: the one set, else the automatic one.
    pub fn params_for(&self, job: &DirectionalJob<'_>) -> DepthMapParams {
        self.params
            .unwrap_or_else(|| DepthMapParams::auto(DEFAULT_TEXEL_M, extent_m(job.triangles)))
    }

    /// The adapter in use: name, backend, device type and driver, e.g.
    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu, driver llvmpipe Mesa
    /// 22.3.6)".
    pub fn adapter_info(&self) -> String {
        describe(&self.ctx.info)
    }

    /// Whether the adapter is a software rasteriser (lavapipe and the like).
    pub fn is_software(&self) -> bool {
        self.ctx.info.device_type == wgpu::DeviceType::Cpu
    }
}

/// One batch of points on the device.
struct Batch {
    points: usize,
    sums: wgpu::Buffer,
    counts: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl DirectionalBackend for GpuDepthMaps {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        let mut stats = DirectionalStats::default();
        if job.origins.is_empty() || job.dirs.is_empty() {
            return stats;
        }
        let device = &self.ctx.device;
        let limits = &self.ctx.limits;
        let params = self.params_for(job);

        // the boxes of the points and of everything (finite values only,
        // as the CPU backend skips the rest)
        let finite_box = |it: &mut dyn Iterator<Item = Vec3>| {
            it.filter(|p| p.is_finite()).fold(
                (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(p), hi.max(p)),
            )
        };
        let points_box = finite_box(&mut job.origins.iter().copied());
        let tris_box = finite_box(&mut job.triangles.iter().flatten().copied());
        let all_box = (points_box.0.min(tris_box.0), points_box.1.max(tris_box.1));

        // images, tiles and views, in direction order
        let edge = limits.max_texture_dimension_2d.min(TILE_EDGE_MAX);
        let mut views = Vec::new();
        let (mut tile_w, mut tile_h) = (1, 1);
        if points_box.0.x <= points_box.1.x {
            for (j, (&d, &w)) in job.dirs.iter().zip(job.weights).enumerate() {
                for (uniform, tile) in grid::views_of(&params, edge, j, d, w, points_box, all_box) {
                    tile_w = tile_w.max(tile.width);
                    tile_h = tile_h.max(tile.height);
                    views.push((uniform, tile));
                }
            }
        }
        let layer_bytes = u64::from(tile_w) * u64::from(tile_h) * 4;
        let layers = (LAYER_BUDGET_BYTES / layer_bytes)
            .clamp(1, MAX_VIEWS as u64)
            .min(u64::from(limits.max_texture_array_layers)) as u32;

        // upload the triangles, split at the buffer size limit
        let vertices: Vec<[f32; 3]> = job
            .triangles
            .iter()
            .filter(|t| t.iter().all(|c| c.is_finite()))
            .flatten()
            .map(|p| p.to_array())
            .collect();
        let per_buffer = ((limits.max_buffer_size / 36) * 3).max(3) as usize;
        let vertex_buffers: Vec<(wgpu::Buffer, u32)> = vertices
            .chunks(per_buffer)
            .map(|chunk| {
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vertices"),
                    contents: bytemuck::cast_slice(chunk),
                    usage: wgpu::BufferUsages::VERTEX,
                });
                (buffer, chunk.len() as u32)
            })
            .collect();

        // the depth layers, one per view of a chunk
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth layers"),
            size: wgpu::Extent3d {
                width: tile_w,
                height: tile_h,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let layer_views: Vec<wgpu::TextureView> = (0..layers)
            .map(|k| {
                depth.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("depth layer"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: k,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let array_view = depth.create_view(&wgpu::TextureViewDescriptor {
            label: Some("depth layers"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });

        // uniforms: the chunk's views and their count
        let views_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("views"),
            size: (MAX_VIEWS * std::mem::size_of::<ViewUniform>()) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let chunk_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let depth_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("depth"),
            layout: &self.depth_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: views_buffer.as_entire_binding(),
            }],
        });

        // upload the points in batches that fit a binding and a dispatch
        let batch_points = (limits.max_storage_buffer_binding_size / POINT_BYTES)
            .min(limits.max_buffer_size / POINT_BYTES)
            .min(limits.max_compute_workgroups_per_dimension as u64 * WORKGROUP as u64)
            .max(1) as usize;
        let batches: Vec<Batch> = (0..job.origins.len())
            .step_by(batch_points)
            .map(|start| {
                let end = job.origins.len().min(start + batch_points);
                self.upload_batch(job, start..end, &views_buffer, &chunk_buffer, &array_view)
            })
            .collect();

        // render and test chunk by chunk
        for chunk in views.chunks(layers as usize) {
            let uniforms: Vec<ViewUniform> = chunk.iter().map(|(u, _)| *u).collect();
            self.ctx
                .queue
                .write_buffer(&views_buffer, 0, bytemuck::cast_slice(&uniforms));
            self.ctx.queue.write_buffer(
                &chunk_buffer,
                0,
                bytemuck::cast_slice(&[chunk.len() as u32, 0, 0, 0]),
            );
            let mut encoder = device.create_command_encoder(&Default::default());
            for (k, (_, tile)) in chunk.iter().enumerate() {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("depth"),
                    color_attachments: &[],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &layer_views[k],
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Store,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_viewport(0.0, 0.0, tile.width as f32, tile.height as f32, 0.0, 1.0);
                pass.set_pipeline(&self.depth_pipeline);
                pass.set_bind_group(0, &depth_bind_group, &[]);
                let k = k as u32;
                for (buffer, count) in &vertex_buffers {
                    pass.set_vertex_buffer(0, buffer.slice(..));
                    pass.draw(0..*count, k..k + 1);
                }
            }
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.test_pipeline);
                for batch in &batches {
                    pass.set_bind_group(0, &batch.bind_group, &[]);
                    pass.dispatch_workgroups((batch.points as u32).div_ceil(WORKGROUP), 1, 1);
                }
            }
            self.ctx.queue.submit([encoder.finish()]);
        }

        // read back once per batch
        let mut start = 0;
        for batch in &batches {
            let (sums, counts) = self.read_batch(batch);
            for (i, sums_i) in out[start..start + batch.points].iter_mut().enumerate() {
                for k in 0..SUBSETS {
                    sums_i.num[k] += sums[i * SUBSETS + k];
                }
                sums_i.visible += counts[2 * i];
                stats.pairs += counts[2 * i + 1] as u64;
            }
            start += batch.points;
        }
        stats
    }
}

impl GpuDepthMaps {
    /// Uploads points `range` of `job` with zeroed sums.
    fn upload_batch(
        &self,
        job: &DirectionalJob<'_>,
        range: std::ops::Range<usize>,
        views: &wgpu::Buffer,
        chunk: &wgpu::Buffer,
        depth: &wgpu::TextureView,
    ) -> Batch {
        let device = &self.ctx.device;
        let points = range.len();
        let origins: Vec<[f32; 4]> = job.origins[range.clone()]
            .iter()
            .map(|p| p.extend(1.0).to_array())
            .collect();
        let normals: Vec<[f32; 4]> = job.normals[range]
            .iter()
            .map(|n| n.extend(0.0).to_array())
            .collect();
        let storage = |label, contents: &[u8], extra| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE | extra,
            })
        };
        let origins = storage(
            "origins",
            bytemuck::cast_slice(&origins),
            wgpu::BufferUsages::empty(),
        );
        let normals = storage(
            "normals",
            bytemuck::cast_slice(&normals),
            wgpu::BufferUsages::empty(),
        );
        let sums = storage(
            "sums",
            bytemuck::cast_slice(&vec![0.0f32; points * SUBSETS]),
            wgpu::BufferUsages::COPY_SRC,
        );
        let counts = storage(
            "counts",
            bytemuck::cast_slice(&vec![0u32; points * 2]),
            wgpu::BufferUsages::COPY_SRC,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("test"),
            layout: &self.test_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: views.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: chunk.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(depth),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: origins.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: normals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: sums.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: counts.as_entire_binding(),
                },
            ],
        });
        Batch {
            points,
            sums,
            counts,
            bind_group,
        }
    }

    /// Copies a batch's sums and counts back to the host.
    fn read_batch(&self, batch: &Batch) -> (Vec<f32>, Vec<u32>) {
        let device = &self.ctx.device;
        let staging = |size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let sums = staging(batch.sums.size());
        let counts = staging(batch.counts.size());
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(&batch.sums, 0, &sums, 0, None);
        encoder.copy_buffer_to_buffer(&batch.counts, 0, &counts, 0, None);
        self.ctx.queue.submit([encoder.finish()]);
        sums.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        counts.slice(..).map_async(wgpu::MapMode::Read, |_| {});
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("GPU work finishes");
        let sums_out =
            bytemuck::cast_slice::<u8, f32>(&sums.slice(..).get_mapped_range().expect("mapped"))
                .to_vec();
        let counts_out =
            bytemuck::cast_slice::<u8, u32>(&counts.slice(..).get_mapped_range().expect("mapped"))
                .to_vec();
        (sums_out, counts_out)
    }
}
