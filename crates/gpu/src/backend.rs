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
//! 3. upload: the triangles (vertex buffers split at the buffer size limit,
//!    or split triangles in one storage buffer for the compute rasteriser)
//!    and the points in batches (storage binding size and dispatch size
//!    limits), each batch with its own sums;
//! 4. chunks of views: one depth layer per view is drawn ([`Raster`]: the
//!    fixed-function rasteriser with depth test `less` on `(s_max - s) /
//!    range`, or the compute rasteriser's `atomicMax`), then one compute
//!    dispatch per batch tests each point against all views of the chunk
//!    and adds the free ones to its sums;
//! 5. read back every batch's sums once and add them to the caller's.
//!
//! `t_max` is not honoured, as in the CPU depth-map backend (an image keeps
//! only the surface nearest the sky, not its distance).

use glam::Vec3;
use skylit_visibility::depthmap::{extent_m, DepthMapParams, DepthMaps};
use skylit_visibility::directional::{DirectionalBackend, DirectionalJob, DirectionalStats};
use skylit_visibility::directional::{PointSums, SUBSETS};
use wgpu::util::DeviceExt;

use crate::context::{describe, Context};
use crate::grid::{self, ViewUniform};
use crate::pipelines::{Pipelines, MAX_VIEWS};
use crate::raster::{split_triangles, Raster, MAX_EDGE_PX};
use crate::GpuError;

/// Depth layers of one chunk may use this much device memory (more layers:
/// fewer passes over the points' sums).
const LAYER_BUDGET_BYTES: u64 = 512 << 20;
/// Tiles are at most this many texels on a side (and at most the device's
/// 2D texture limit): 4096² depth texels are 64 MiB.
const TILE_EDGE_MAX: u32 = 4096;
/// Compute workgroup size (`@workgroup_size` in the shaders).
const WORKGROUP: u32 = 64;
/// Bytes per point in the largest per-point buffer (the sums, 8 × f32).
const POINT_BYTES: u64 = 32;
/// Bake texel size (m) of the automatic rule when no [`DepthMapParams`]
/// are set: the example city's default texel size is about this.
pub const DEFAULT_TEXEL_M: f32 = 0.5;

/// The depth-image visibility backend on a GPU (or a software Vulkan
/// driver): per direction an orthographic depth image of the triangles,
/// then a compute shader that tests every sample point against it. Same
/// images and bias as the CPU depth-map backend; deterministic (no float
/// atomics; each point's sums are added in direction order by the one
/// invocation that owns it).
pub struct GpuDepthMaps {
    ctx: Context,
    pipelines: Pipelines,
    params: Option<DepthMapParams>,
    raster: Raster,
}

impl std::fmt::Debug for GpuDepthMaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuDepthMaps")
            .field("adapter", &self.adapter_info())
            .field("params", &self.params)
            .field("raster", &self.raster)
            .finish()
    }
}

impl GpuDepthMaps {
    /// Opens a device (a high-performance adapter if there is one, else any,
    /// software Vulkan included) and compiles the shaders. The rasteriser
    /// is the fixed-function one unless `SKYLIT_GPU_RASTER=compute`.
    pub fn new() -> Result<GpuDepthMaps, GpuError> {
        let ctx = Context::open()?;
        let pipelines = Pipelines::new(&ctx.device);
        let raster = match std::env::var("SKYLIT_GPU_RASTER").as_deref() {
            Ok("compute") => Raster::Compute,
            _ => Raster::FixedFunction,
        };
        Ok(GpuDepthMaps {
            ctx,
            pipelines,
            params: None,
            raster,
        })
    }

    /// The same backend with the CPU depth-map backend's rule `params`
    /// (give it the same [`DepthMapParams`] as
    /// [`DepthMaps`] to get the same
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

    /// The same backend drawing with `raster`.
    pub fn with_raster(mut self, raster: Raster) -> GpuDepthMaps {
        self.raster = raster;
        self
    }

    /// The rasteriser in use.
    pub fn raster(&self) -> Raster {
        self.raster
    }

    /// The rule for `job`: the one set, else the automatic one.
    pub fn params_for(&self, job: &DirectionalJob<'_>) -> DepthMapParams {
        self.params
            .unwrap_or_else(|| DepthMapParams::auto(DEFAULT_TEXEL_M, extent_m(job.triangles())))
    }

    /// The adapter in use: name, backend, device type and driver, e.g.
    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu, driver llvmpipe Mesa
    /// 22.3.6 (LLVM 15.0.6))".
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

/// The depth layers of one chunk and what draws them.
enum Layers {
    /// Fixed-function: a depth texture array, one view per layer, and the
    /// vertex buffers.
    Texture {
        layers: Vec<wgpu::TextureView>,
        array: wgpu::TextureView,
        vertices: Vec<(wgpu::Buffer, u32)>,
        bind_group: wgpu::BindGroup,
    },
    /// Compute: one storage buffer of 32-bit words and the split triangles.
    Buffer {
        image: wgpu::Buffer,
        triangles: u32,
        bind_group: wgpu::BindGroup,
    },
}

impl DirectionalBackend for GpuDepthMaps {
    fn name(&self) -> &'static str {
        "gpu"
    }

    /// Runs [`GpuDepthMaps::try_accumulate`]; should the device fail (lost,
    /// out of memory), says so on stderr and answers with the CPU depth maps
    /// of the same rule instead (`out` is only written after a complete
    /// read-back, so nothing is counted twice).
    fn accumulate(&self, job: &DirectionalJob<'_>, out: &mut [PointSums]) -> DirectionalStats {
        match self.try_accumulate(job, out) {
            Ok(stats) => stats,
            Err(e) => {
                eprintln!("warning: {e}; using the CPU depth maps instead");
                DepthMaps {
                    params: self.params_for(job),
                }
                .accumulate(job, out)
            }
        }
    }
}

impl GpuDepthMaps {
    /// What [`DirectionalBackend::accumulate`] does, with the device's
    /// errors (validation, out of memory, device lost) as a [`GpuError`];
    /// `out` is untouched on error.
    pub fn try_accumulate(
        &self,
        job: &DirectionalJob<'_>,
        out: &mut [PointSums],
    ) -> Result<DirectionalStats, GpuError> {
        let mut stats = DirectionalStats::default();
        if job.origins().is_empty() || job.dirs().is_empty() {
            return Ok(stats);
        }
        let device = &self.ctx.device;
        let out_of_memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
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
        let points_box = finite_box(&mut job.origins().iter().copied());
        let tris_box = finite_box(&mut job.triangles().iter().flatten().copied());
        let all_box = (points_box.0.min(tris_box.0), points_box.1.max(tris_box.1));

        // images, tiles and views, in direction order
        let edge = limits.max_texture_dimension_2d.min(TILE_EDGE_MAX);
        let mut views = Vec::new();
        let (mut tile_w, mut tile_h) = (1, 1);
        if points_box.0.x <= points_box.1.x {
            for (j, (&d, &w)) in job.dirs().iter().zip(job.weights()).enumerate() {
                for (uniform, tile) in grid::views_of(&params, edge, j, d, w, points_box, all_box) {
                    tile_w = tile_w.max(tile.width);
                    tile_h = tile_h.max(tile.height);
                    views.push((uniform, tile));
                }
            }
        }
        let layer_bytes = u64::from(tile_w) * u64::from(tile_h) * 4;
        let mut layers = (LAYER_BUDGET_BYTES / layer_bytes)
            .clamp(1, MAX_VIEWS as u64)
            .min(u64::from(limits.max_texture_array_layers));
        if self.raster == Raster::Compute {
            layers = layers.min((limits.max_storage_buffer_binding_size / layer_bytes).max(1));
        }
        let layers = layers as u32;

        // uniforms: the chunk's views; their count and the layer layout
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

        // the depth layers and the triangles
        let store = self.layers(
            job,
            &params,
            (tile_w, tile_h, layers),
            &views_buffer,
            &chunk_buffer,
        );

        // upload the points in batches that fit a binding and a dispatch
        let batch_points = (limits.max_storage_buffer_binding_size / POINT_BYTES)
            .min(limits.max_buffer_size / POINT_BYTES)
            .min(u64::from(limits.max_compute_workgroups_per_dimension) * u64::from(WORKGROUP))
            .max(1) as usize;
        let depth_resource = match &store {
            Layers::Texture { array, .. } => wgpu::BindingResource::TextureView(array),
            Layers::Buffer { image, .. } => image.as_entire_binding(),
        };
        let batches: Vec<Batch> = (0..job.origins().len())
            .step_by(batch_points)
            .map(|start| {
                let end = job.origins().len().min(start + batch_points);
                self.upload_batch(
                    job,
                    start..end,
                    [
                        views_buffer.as_entire_binding(),
                        chunk_buffer.as_entire_binding(),
                        depth_resource.clone(),
                    ],
                )
            })
            .collect();

        // draw and test chunk by chunk
        for chunk in views.chunks(layers as usize) {
            let uniforms: Vec<ViewUniform> = chunk.iter().map(|(u, _)| *u).collect();
            let queue = &self.ctx.queue;
            queue.write_buffer(&views_buffer, 0, bytemuck::cast_slice(&uniforms));
            let triangles = match &store {
                Layers::Buffer { triangles, .. } => *triangles,
                Layers::Texture { .. } => 0,
            };
            queue.write_buffer(
                &chunk_buffer,
                0,
                bytemuck::cast_slice(&[chunk.len() as u32, triangles, tile_w * tile_h, tile_w]),
            );
            let mut encoder = device.create_command_encoder(&Default::default());
            self.draw(&mut encoder, &store, chunk);
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(match &store {
                    Layers::Texture { .. } => &self.pipelines.test_texture,
                    Layers::Buffer { .. } => &self.pipelines.test_buffer,
                });
                for batch in &batches {
                    pass.set_bind_group(0, &batch.bind_group, &[]);
                    pass.dispatch_workgroups((batch.points as u32).div_ceil(WORKGROUP), 1, 1);
                }
            }
            queue.submit([encoder.finish()]);
        }

        // read back once per batch, then add up (only when all went well)
        let mut read = Vec::with_capacity(batches.len());
        for batch in &batches {
            read.push(self.read_batch(batch));
        }
        for scope in [validation, out_of_memory] {
            if let Some(e) = pollster::block_on(scope.pop()) {
                return Err(self.error(e.to_string()));
            }
        }
        let mut start = 0;
        for (batch, read) in batches.iter().zip(read) {
            let (sums, counts) = read?;
            for (i, sums_i) in out[start..start + batch.points].iter_mut().enumerate() {
                for k in 0..SUBSETS {
                    sums_i.num[k] += sums[i * SUBSETS + k];
                }
                sums_i.visible += counts[2 * i];
                stats.pairs += u64::from(counts[2 * i + 1]);
            }
            start += batch.points;
        }
        Ok(stats)
    }

    /// A [`GpuError::Device`] on this adapter.
    fn error(&self, message: String) -> GpuError {
        GpuError::Device {
            adapter: self.adapter_info(),
            message,
        }
    }

    /// The depth layers (`(width, height, layers)`) and the triangles in
    /// the form the rasteriser in use wants.
    fn layers(
        &self,
        job: &DirectionalJob<'_>,
        params: &DepthMapParams,
        (tile_w, tile_h, layers): (u32, u32, u32),
        views: &wgpu::Buffer,
        chunk: &wgpu::Buffer,
    ) -> Layers {
        let device = &self.ctx.device;
        let limits = &self.ctx.limits;
        match self.raster {
            Raster::FixedFunction => {
                // vertex buffers, split at the buffer size limit
                let vertices: Vec<[f32; 3]> = job
                    .triangles()
                    .iter()
                    .filter(|t| t.iter().all(|c| c.is_finite()))
                    .flatten()
                    .map(|p| p.to_array())
                    .collect();
                let per_buffer = ((limits.max_buffer_size / 36) * 3).max(3) as usize;
                let vertices = vertices
                    .chunks(per_buffer)
                    .map(|part| {
                        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("vertices"),
                            contents: bytemuck::cast_slice(part),
                            usage: wgpu::BufferUsages::VERTEX,
                        });
                        (buffer, part.len() as u32)
                    })
                    .collect();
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
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                });
                let layer_views = (0..layers)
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
                let array = depth.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("depth layers"),
                    dimension: Some(wgpu::TextureViewDimension::D2Array),
                    ..Default::default()
                });
                let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("depth"),
                    layout: &self.pipelines.depth_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: views.as_entire_binding(),
                    }],
                });
                Layers::Texture {
                    layers: layer_views,
                    array,
                    vertices,
                    bind_group,
                }
            }
            Raster::Compute => {
                let split = split_triangles(job.triangles(), MAX_EDGE_PX * params.pixel_m);
                // a storage buffer may not be empty: one degenerate triangle
                let contents: Vec<[f32; 9]> = if split.is_empty() {
                    vec![[0.0; 9]]
                } else {
                    split
                };
                let triangles = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("triangles"),
                    contents: bytemuck::cast_slice(&contents),
                    usage: wgpu::BufferUsages::STORAGE,
                });
                let image = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("depth layers"),
                    size: u64::from(tile_w) * u64::from(tile_h) * u64::from(layers) * 4,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("raster"),
                    layout: &self.pipelines.raster_layout,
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
                            resource: triangles.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: image.as_entire_binding(),
                        },
                    ],
                });
                Layers::Buffer {
                    image,
                    triangles: contents.len() as u32,
                    bind_group,
                }
            }
        }
    }

    /// Draws the depth layers of `chunk`'s views.
    fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        store: &Layers,
        chunk: &[(ViewUniform, skylit_visibility::depthmap::Tile)],
    ) {
        match store {
            Layers::Texture {
                layers,
                vertices,
                bind_group,
                ..
            } => {
                for (k, (_, tile)) in chunk.iter().enumerate() {
                    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("depth"),
                        color_attachments: &[],
                        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                            view: &layers[k],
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
                    pass.set_pipeline(&self.pipelines.depth);
                    pass.set_bind_group(0, bind_group, &[]);
                    let k = k as u32;
                    for (buffer, count) in vertices {
                        pass.set_vertex_buffer(0, buffer.slice(..));
                        pass.draw(0..*count, k..k + 1);
                    }
                }
            }
            Layers::Buffer {
                image,
                triangles,
                bind_group,
            } => {
                encoder.clear_buffer(image, 0, None);
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.pipelines.raster);
                pass.set_bind_group(0, bind_group, &[]);
                let groups = triangles
                    .div_ceil(WORKGROUP)
                    .min(self.ctx.limits.max_compute_workgroups_per_dimension);
                pass.dispatch_workgroups(groups, chunk.len() as u32, 1);
            }
        }
    }

    /// Uploads points `range` of `job` with zeroed sums; `shared` are the
    /// test's bindings 0 to 2 (views, chunk, depth layers).
    fn upload_batch(
        &self,
        job: &DirectionalJob<'_>,
        range: std::ops::Range<usize>,
        shared: [wgpu::BindingResource<'_>; 3],
    ) -> Batch {
        let device = &self.ctx.device;
        let points = range.len();
        // packed xyz, 12 bytes a point (`array<f32>` in the shader)
        let packed = |v: &[Vec3]| v.iter().map(|p| p.to_array()).collect::<Vec<[f32; 3]>>();
        let input = |label, v: &[Vec3]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(&packed(v)),
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let origins = input("origins", &job.origins()[range.clone()]);
        let normals = input("normals", &job.normals()[range]);
        // outputs: wgpu zero-initialises new buffers
        let output = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let sums = output("sums", (points * SUBSETS * 4) as u64);
        let counts = output("counts", (points * 2 * 4) as u64);
        let layout = match self.raster {
            Raster::FixedFunction => &self.pipelines.test_texture_layout,
            Raster::Compute => &self.pipelines.test_buffer_layout,
        };
        let mut entries: Vec<wgpu::BindGroupEntry<'_>> = shared
            .into_iter()
            .enumerate()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: binding as u32,
                resource,
            })
            .collect();
        for (binding, buffer) in [(3, &origins), (4, &normals), (5, &sums), (6, &counts)] {
            entries.push(wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            });
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("test"),
            layout,
            entries: &entries,
        });
        Batch {
            points,
            sums,
            counts,
            bind_group,
        }
    }

    /// Copies a batch's sums and counts back to the host.
    fn read_batch(&self, batch: &Batch) -> Result<(Vec<f32>, Vec<u32>), GpuError> {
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
            .map_err(|e| self.error(e.to_string()))?;
        // 4-byte words, whatever the mapping's alignment
        let words = |b: &wgpu::Buffer| {
            b.slice(..)
                .get_mapped_range()
                .map(|v| {
                    v.chunks_exact(4)
                        .map(|w| [w[0], w[1], w[2], w[3]])
                        .collect::<Vec<[u8; 4]>>()
                })
                .map_err(|e| self.error(e.to_string()))
        };
        let sums = words(&sums)?.into_iter().map(f32::from_ne_bytes).collect();
        let counts = words(&counts)?
            .into_iter()
            .map(u32::from_ne_bytes)
            .collect();
        Ok((sums, counts))
    }
}
