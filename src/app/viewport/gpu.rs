//! The viewport's wgpu side: an egui paint callback that draws the frame, the cast shadow, the
//! mask layers and the object (shaders/viewport.wgsl). Before the egui pass it renders the
//! object's shadow on the plane into a frame-sized mask texture, so overlapping shadow
//! triangles darken the frame once, not once per triangle.
//!
//! Textures are uploaded only when their content changes (each carries an id), so a frame
//! where only the light moved uploads nothing but a few hundred vertices.

use std::sync::Arc;

use eframe::egui_wgpu::{self, wgpu, CallbackResources, CallbackTrait, ScreenDescriptor};

/// An RGBA8 image and the id of its content.
#[derive(Debug)]
pub struct Texture {
    pub id: u64,
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// A vertex of the object or its shadow: homogeneous image coordinates and a color.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GeometryVertex {
    pub image_h: [f32; 3],
    pub color: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct QuadVertex {
    image: [f32; 2],
    uv: [f32; 2],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniform {
    to_viewport: [f32; 4],
    to_image: [f32; 4],
    style: [f32; 4],
}

/// Everything one frame of the viewport draws; built by the UI, consumed by the callback.
#[derive(Debug, Clone)]
pub struct ViewportPaint {
    /// Image pixel → viewport clip space: x = u·a + b, y = v·c + d.
    pub to_viewport: [f32; 4],
    /// The frame (frame-sized).
    pub frame: Arc<Texture>,
    /// The mask layers and where they lie in the frame ([x, y, w, h], frame pixels).
    pub overlay: Option<(Arc<Texture>, [f32; 4])>,
    pub overlay_opacity: f32,
    /// The object's shaded triangles, back to front.
    pub object: Vec<GeometryVertex>,
    /// The object's shadow on the plane (every triangle projected along the light).
    pub shadow: Vec<GeometryVertex>,
    pub shadow_darkness: f32,
}

/// GPU resources of the viewport, kept in egui-wgpu's callback resources.
pub struct ViewportRenderer {
    object_pipeline: wgpu::RenderPipeline,
    shadow_pipeline: wgpu::RenderPipeline,
    frame_pipeline: wgpu::RenderPipeline,
    overlay_pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
    uniform_group: wgpu::BindGroup,
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    frame: Option<(u64, wgpu::Texture)>,
    overlay: Option<(u64, wgpu::Texture)>,
    shadow_target: Option<((u32, u32), wgpu::Texture)>,
    texture_group: Option<wgpu::BindGroup>,
    empty: wgpu::Texture,
    object_vertices: Buffer,
    shadow_vertices: Buffer,
    quad_vertices: Buffer,
    counts: (u32, u32, bool),
}

/// A vertex buffer that grows as needed.
struct Buffer {
    buffer: Option<wgpu::Buffer>,
    label: &'static str,
}

impl Buffer {
    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        if self.buffer.as_ref().is_none_or(|b| b.size() < bytes.len() as u64) {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: (bytes.len() as u64).next_power_of_two().max(256),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(b) = &self.buffer {
            queue.write_buffer(b, 0, bytes);
        }
    }
}

const SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

impl ViewportRenderer {
    /// Builds the pipelines for egui's target format and registers them with egui-wgpu.
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let renderer = ViewportRenderer::new(&render_state.device, render_state.target_format);
        render_state.renderer.write().callback_resources.insert(renderer);
    }

    fn new(device: &wgpu::Device, target: wgpu::TextureFormat) -> ViewportRenderer {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../../shaders/viewport.wgsl").into()),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let texture_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport textures"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                texture_entry(1),
                texture_entry(2),
                texture_entry(3),
            ],
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport view"),
            size: std::mem::size_of::<ViewUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport view"),
            layout: &uniform_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() }],
        });
        // Nearest texels: zoomed in, a researcher sees the mask's and the frame's real pixels.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewport texels"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let geometry_only = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport geometry"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let textured = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport textured"),
            bind_group_layouts: &[Some(&uniform_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let geometry_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GeometryVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4],
        };
        let quad_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<QuadVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2],
        };
        let pipeline = |label: &str,
                        layout: &wgpu::PipelineLayout,
                        vs: &str,
                        fs: &str,
                        buffer: &wgpu::VertexBufferLayout,
                        format: wgpu::TextureFormat,
                        blend: Option<wgpu::BlendState>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(buffer.clone())],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState { format, blend, write_mask: wgpu::ColorWrites::ALL })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let alpha = Some(wgpu::BlendState::ALPHA_BLENDING);
        let object_pipeline =
            pipeline("viewport object", &geometry_only, "object_vs", "geometry_fs", &geometry_layout, target, alpha);
        let shadow_pipeline = pipeline(
            "viewport shadow",
            &geometry_only,
            "shadow_vs",
            "geometry_fs",
            &geometry_layout,
            SHADOW_FORMAT,
            None,
        );
        let frame_pipeline = pipeline("viewport frame", &textured, "quad_vs", "frame_fs", &quad_layout, target, None);
        let overlay_pipeline =
            pipeline("viewport overlay", &textured, "quad_vs", "overlay_fs", &quad_layout, target, alpha);
        let empty = texture(device, "empty", (1, 1), wgpu::TextureFormat::Rgba8Unorm, false);
        ViewportRenderer {
            object_pipeline,
            shadow_pipeline,
            frame_pipeline,
            overlay_pipeline,
            uniform,
            uniform_group,
            texture_layout,
            sampler,
            frame: None,
            overlay: None,
            shadow_target: None,
            texture_group: None,
            empty,
            object_vertices: Buffer { buffer: None, label: "viewport object" },
            shadow_vertices: Buffer { buffer: None, label: "viewport shadow" },
            quad_vertices: Buffer { buffer: None, label: "viewport quads" },
            counts: (0, 0, false),
        }
    }

    /// Uploads what changed; returns true when the texture bind group must be rebuilt.
    fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, paint: &ViewportPaint) {
        let mut rebuild = self.texture_group.is_none();
        if self.frame.as_ref().is_none_or(|(id, _)| *id != paint.frame.id) {
            self.frame = Some((paint.frame.id, upload_rgba(device, queue, &paint.frame)));
            rebuild = true;
        }
        let size = (paint.frame.width.max(1), paint.frame.height.max(1));
        if self.shadow_target.as_ref().is_none_or(|(s, _)| *s != size) {
            self.shadow_target = Some((size, texture(device, "viewport shadow", size, SHADOW_FORMAT, true)));
            rebuild = true;
        }
        match &paint.overlay {
            Some((tex, _)) if self.overlay.as_ref().is_none_or(|(id, _)| *id != tex.id) => {
                self.overlay = Some((tex.id, upload_rgba(device, queue, tex)));
                rebuild = true;
            }
            _ => {}
        }
        if rebuild {
            let view = |t: &wgpu::Texture| t.create_view(&wgpu::TextureViewDescriptor::default());
            let frame = view(self.frame.as_ref().map(|(_, t)| t).unwrap_or(&self.empty));
            let shadow = view(self.shadow_target.as_ref().map(|(_, t)| t).unwrap_or(&self.empty));
            let overlay = view(self.overlay.as_ref().map(|(_, t)| t).unwrap_or(&self.empty));
            self.texture_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("viewport textures"),
                layout: &self.texture_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&frame) },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&shadow) },
                    wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&overlay) },
                ],
            }));
        }
        let (w, h) = (paint.frame.width as f32, paint.frame.height as f32);
        let uniform = ViewUniform {
            to_viewport: paint.to_viewport,
            to_image: [2.0 / w, -1.0, -2.0 / h, 1.0],
            style: [paint.shadow_darkness, paint.overlay_opacity, 0.0, 0.0],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        let mut quads = quad([0.0, 0.0, w, h]).to_vec();
        if let Some((_, rect)) = &paint.overlay {
            quads.extend(quad(*rect));
        }
        self.quad_vertices.write(device, queue, bytemuck::cast_slice(&quads));
        self.object_vertices.write(device, queue, bytemuck::cast_slice(&paint.object));
        self.shadow_vertices.write(device, queue, bytemuck::cast_slice(&paint.shadow));
        self.counts = (paint.object.len() as u32, paint.shadow.len() as u32, paint.overlay.is_some());
    }
}

fn quad([x, y, w, h]: [f32; 4]) -> [QuadVertex; 6] {
    let v = |u: f32, t: f32| QuadVertex { image: [x + u * w, y + t * h], uv: [u, t] };
    [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]
}

fn texture(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    render_target: bool,
) -> wgpu::Texture {
    let mut usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
    if render_target {
        usage |= wgpu::TextureUsages::RENDER_ATTACHMENT;
    }
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn upload_rgba(device: &wgpu::Device, queue: &wgpu::Queue, image: &Texture) -> wgpu::Texture {
    let size = (image.width.max(1), image.height.max(1));
    let tex = texture(device, "viewport image", size, wgpu::TextureFormat::Rgba8Unorm, false);
    if image.rgba.len() as u64 == 4 * image.width as u64 * image.height as u64 && !image.rgba.is_empty() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &image.rgba,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * image.width), rows_per_image: None },
            wgpu::Extent3d { width: image.width, height: image.height, depth_or_array_layers: 1 },
        );
    }
    tex
}

impl CallbackTrait for ViewportPaint {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(renderer) = resources.get_mut::<ViewportRenderer>() else {
            return Vec::new();
        };
        renderer.upload(device, queue, self);
        let Some((_, target)) = &renderer.shadow_target else {
            return Vec::new();
        };
        let target = target.create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("shadow") });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewport shadow"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let (Some(buffer), n) = (&renderer.shadow_vertices.buffer, renderer.counts.1) {
                if n > 0 {
                    pass.set_pipeline(&renderer.shadow_pipeline);
                    pass.set_bind_group(0, &renderer.uniform_group, &[]);
                    pass.set_vertex_buffer(0, buffer.slice(..));
                    pass.draw(0..n, 0..1);
                }
            }
        }
        vec![encoder.finish()]
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(renderer) = resources.get::<ViewportRenderer>() else {
            return;
        };
        let (Some(textures), Some(quads)) = (&renderer.texture_group, &renderer.quad_vertices.buffer) else {
            return;
        };
        pass.set_bind_group(0, &renderer.uniform_group, &[]);
        pass.set_bind_group(1, textures, &[]);
        pass.set_vertex_buffer(0, quads.slice(..));
        pass.set_pipeline(&renderer.frame_pipeline);
        pass.draw(0..6, 0..1);
        if renderer.counts.2 {
            pass.set_pipeline(&renderer.overlay_pipeline);
            pass.draw(6..12, 0..1);
        }
        if let (Some(buffer), n) = (&renderer.object_vertices.buffer, renderer.counts.0) {
            if n > 0 {
                pass.set_pipeline(&renderer.object_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..n, 0..1);
            }
        }
    }
}
