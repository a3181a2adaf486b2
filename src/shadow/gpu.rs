//! The GPU scorer: `shaders/visible_shadow.wgsl` scores thousands of directions per dispatch,
//! one workgroup per direction, with the CPU reference's geometry in f32. It returns the same
//! counts except for pixel centers within a hair of a shadow edge (tests/gpu.rs bounds them).

use std::sync::Mutex;

use glam::DVec3;
use wgpu::util::DeviceExt;

use super::cpu::{CpuScorer, Silhouette};
use super::{Counts, Scorer};
use crate::scene::camera::Camera;
use crate::scene::mesh::Mesh;

/// Directions per dispatch: a 2D grid of workgroups, at most 65,535 along x.
const DISPATCH: usize = 65_535 * 4;

/// Limits of the shader's shared tables (see the WGSL constants).
const MAX_POINTS: usize = 640;
const MAX_TRIANGLES: usize = 160;
const MAX_UNION_WIDTH: u32 = 2048;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    h0: [f32; 4],
    h1: [f32; 4],
    h2: [f32; 4],
    width: u32,
    height: u32,
    mode: u32,
    count: u32,
    cull: u32,
    words_per_row: u32,
    directions: u32,
    _pad: u32,
}

/// Why the GPU scorer cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    #[error("the adapter is a software rasterizer ({0}), not a hardware GPU")]
    Software(String),
    #[error("cannot open the GPU device: {0}")]
    Device(String),
    #[error("this object is too large for the GPU scorer ({0}); use the CPU scorer")]
    TooLarge(String),
    #[error("GPU failure: {0}")]
    Failed(String),
}

/// What the shader writes per direction (`counts: array<vec2<u32>>` in visible_shadow.wgsl).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ShaderCounts {
    /// Visible-shadow pixels inside M (TP).
    shadow_in_mask: u32,
    /// Visible-shadow pixels in all (TP + FP).
    visible_shadow: u32,
}

struct Buffers {
    lights: wgpu::Buffer,
    counts: wgpu::Buffer,
    readback: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    capacity: usize,
}

pub struct GpuScorer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: Params,
    static_buffers: Vec<wgpu::Buffer>, // params, points, normals, prefix × 2, bits × 2
    buffers: Mutex<Option<Buffers>>,
    mask_pixels: u32,
    adapter_name: String,
}

impl GpuScorer {
    /// Opens a GPU and uploads what does not change with the light. With `hardware_only`,
    /// a software adapter (lavapipe, WARP) is refused, as `--scorer auto` wants.
    pub fn new(camera: &Camera, mesh: &Mesh, mask: &[bool], hardware_only: bool) -> Result<GpuScorer, GpuError> {
        // The CPU scorer's tables are the GPU's too: built once, in f64, uploaded as they are.
        let tables = CpuScorer::new(camera, mesh, mask);
        let (mode, points, normals, count, cull) = match &tables.silhouette {
            Silhouette::ConvexHull { vertices } => {
                if vertices.len() > MAX_POINTS {
                    return Err(GpuError::TooLarge(format!("{} vertices, at most {MAX_POINTS}", vertices.len())));
                }
                let pts: Vec<[f32; 4]> = vertices.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32, 1.0]).collect();
                (0u32, pts, vec![[0.0f32; 4]], vertices.len(), 0u32)
            }
            Silhouette::TriangleUnion { triangles, normals } => {
                if triangles.len() > MAX_TRIANGLES {
                    return Err(GpuError::TooLarge(format!("{} triangles, at most {MAX_TRIANGLES}", triangles.len())));
                }
                if camera.width > MAX_UNION_WIDTH {
                    return Err(GpuError::TooLarge(format!("masks wider than {MAX_UNION_WIDTH} pixels")));
                }
                let pts: Vec<[f32; 4]> = triangles
                    .iter()
                    .flat_map(|t| t.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32, 1.0]))
                    .collect();
                let (norms, cull) = match normals {
                    Some(n) => (n.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32, 0.0]).collect(), 1),
                    None => (vec![[0.0f32; 4]; triangles.len()], 0),
                };
                (1u32, pts, norms, triangles.len(), cull)
            }
        };
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            // Vulkan, Metal, DX12: compute-capable; probing GL only prints display warnings.
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        if hardware_only && info.device_type == wgpu::DeviceType::Cpu {
            return Err(GpuError::Software(info.name));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("umbra scorer"),
            required_limits: wgpu::Limits::default(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;

        let h = tables.homography.to_cols_array();
        let params = Params {
            h0: [h[0] as f32, h[1] as f32, h[2] as f32, 0.0],
            h1: [h[3] as f32, h[4] as f32, h[5] as f32, 0.0],
            h2: [h[6] as f32, h[7] as f32, h[8] as f32, 0.0],
            width: camera.width,
            height: camera.height,
            mode,
            count: count as u32,
            cull,
            // The CPU's 64-bit words read as pairs of 32-bit words (little-endian).
            words_per_row: 2 * camera.width.div_ceil(64),
            directions: 0,
            _pad: 0,
        };
        let storage = |label: &str, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: if bytes.is_empty() { &[0u8; 16] } else { bytes },
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let static_buffers = vec![
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            storage("points", bytemuck::cast_slice(&points)),
            storage("normals", bytemuck::cast_slice(&normals)),
            storage("prefix_hit", bytemuck::cast_slice(&tables.prefix_hit)),
            storage("prefix_visible", bytemuck::cast_slice(&tables.prefix_visible)),
            storage("hit_bits", bytemuck::cast_slice(&tables.hit_bits)),
            storage("visible_bits", bytemuck::cast_slice(&tables.visible_bits)),
        ];
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("visible_shadow.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/visible_shadow.wgsl").into()),
        });
        let entry = |binding: u32, ty: wgpu::BufferBindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let read = wgpu::BufferBindingType::Storage { read_only: true };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scorer"),
            entries: &[
                entry(0, wgpu::BufferBindingType::Uniform),
                entry(1, read),
                entry(2, read),
                entry(3, read),
                entry(4, read),
                entry(5, read),
                entry(6, read),
                entry(7, read),
                entry(8, wgpu::BufferBindingType::Storage { read_only: false }),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scorer"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("visible shadow"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Ok(GpuScorer {
            device,
            queue,
            pipeline,
            layout,
            params,
            static_buffers,
            buffers: Mutex::new(None),
            mask_pixels: tables.mask_pixels,
            adapter_name: format!("{} ({:?}, {:?})", info.name, info.device_type, info.backend),
        })
    }

    /// The adapter, for reports.
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    fn buffers_for(&self, n: usize) -> Buffers {
        let lights = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lights"),
            size: (n * 16) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let counts = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("counts"),
            size: (n * 8) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (n * 8) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let s = &self.static_buffers;
        let entries: Vec<wgpu::BindGroupEntry> = (0..7)
            .map(|i| wgpu::BindGroupEntry { binding: i as u32, resource: s[i].as_entire_binding() })
            .chain([
                wgpu::BindGroupEntry { binding: 7, resource: lights.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 8, resource: counts.as_entire_binding() },
            ])
            .collect();
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scorer"),
            layout: &self.layout,
            entries: &entries,
        });
        Buffers { lights, counts, readback, bind_group, capacity: n }
    }

    /// Scores one dispatch's worth of directions.
    fn score_chunk(&self, directions: &[DVec3]) -> Result<Vec<Counts>, GpuError> {
        let n = directions.len();
        let mut guard = self.buffers.lock().map_err(|_| GpuError::Failed("scorer lock poisoned".into()))?;
        if guard.as_ref().is_none_or(|b| b.capacity < n) {
            *guard = Some(self.buffers_for(n.max(4096)));
        }
        let Some(b) = guard.as_ref() else { return Err(GpuError::Failed("no buffers".into())) };
        let lights: Vec<[f32; 4]> = directions.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32, 0.0]).collect();
        self.queue.write_buffer(&b.lights, 0, bytemuck::cast_slice(&lights));
        let params = Params { directions: n as u32, ..self.params };
        self.queue.write_buffer(&self.static_buffers[0], 0, bytemuck::bytes_of(&params));
        let mut encoder = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("score") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("score"), timestamp_writes: None });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &b.bind_group, &[]);
            let x = n.min(65_535) as u32;
            let y = n.div_ceil(65_535) as u32;
            pass.dispatch_workgroups(x, y, 1);
        }
        encoder.copy_buffer_to_buffer(&b.counts, 0, &b.readback, 0, (n * 8) as u64);
        self.queue.submit([encoder.finish()]);
        let slice = b.readback.slice(..(n * 8) as u64);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Failed(e.to_string()))?;
        rx.recv().map_err(|e| GpuError::Failed(e.to_string()))?.map_err(|e| GpuError::Failed(e.to_string()))?;
        let out = {
            let view = slice.get_mapped_range().map_err(|e| GpuError::Failed(e.to_string()))?;
            let raw: &[ShaderCounts] = bytemuck::cast_slice(&view);
            raw.iter()
                .map(|c| Counts {
                    tp: c.shadow_in_mask,
                    fp: c.visible_shadow.saturating_sub(c.shadow_in_mask),
                    fn_: self.mask_pixels.saturating_sub(c.shadow_in_mask),
                })
                .collect()
        };
        b.readback.unmap();
        Ok(out)
    }

    /// Scores directions, reporting GPU failures instead of hiding them.
    pub fn try_score_batch(&self, directions: &[DVec3]) -> Result<Vec<Counts>, GpuError> {
        let mut out = Vec::with_capacity(directions.len());
        for chunk in directions.chunks(DISPATCH) {
            out.extend(self.score_chunk(chunk)?);
        }
        Ok(out)
    }
}

impl Scorer for GpuScorer {
    fn name(&self) -> &'static str {
        "gpu"
    }

    /// A GPU that fails mid-search (device lost, a timeout) is an error, never a batch of
    /// empty shadows that would silently yield a wrong light.
    fn score_batch(&self, directions: &[DVec3]) -> crate::Result<Vec<Counts>> {
        self.try_score_batch(directions).map_err(|e| crate::Error::Scorer { scorer: "gpu", message: e.to_string() })
    }
}
