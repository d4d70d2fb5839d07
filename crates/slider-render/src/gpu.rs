//! The wgpu part: draws the frame's triangles into any texture view.
//!
//! [`Renderer`] owns the pipelines, a small uniform buffer, the glyph atlas texture and
//! two vertex buffers (shapes, text) that grow as needed and are reused from frame to
//! frame. [`Renderer::draw`] validates the input, lays the frame out on the CPU
//! ([`super::scene::build_frame`]), uploads the vertices with `Queue::write_buffer` and
//! records one render pass into the caller's encoder: the shapes in mesh order with
//! `shaders/scene.wgsl` (runs of opaque triangles without blending, translucent ones with
//! alpha blending: the same picture, faster on software rasterisers), then the text with
//! `shaders/text.wgsl`. It knows nothing of windows or of the physics: the off-screen
//! target and a window viewer both hand it a view.
//!
//! Limitation: the upload happens at the next `Queue::submit`, so submit the encoder
//! before the next `draw` with the same renderer (two draws in one submission would both
//! show the second frame).

use super::frame::{FrameDesc, InputError, Overlay, RenderOptions, Rgba8, SceneStatic, View};
use super::mesh::{Mesh, Run, TextVertex, Vertex};
use super::scene::{build_frame, build_overlay, clear_colour};
use super::text::{ATLAS_PX, GlyphAtlas};
use bytemuck::{Pod, Zeroable};
use thiserror::Error;

/// Source of the shape shader (validated by `tests/render/render_shaders.rs`).
pub const SCENE_WGSL: &str = include_str!("../../../shaders/scene.wgsl");
/// Source of the text shader (validated by `tests/render/render_shaders.rs`).
pub const TEXT_WGSL: &str = include_str!("../../../shaders/text.wgsl");

/// Why a frame could not be drawn.
#[derive(Debug, Error)]
pub enum RenderError {
    /// A number of the scene, the frame or the options cannot be drawn.
    #[error("invalid render input: {0}")]
    Input(#[from] InputError),
    /// The MSAA sample count is neither 1 nor 4; its value.
    #[error("MSAA sample count {0} is not supported: use 1 or 4")]
    SampleCount(u32),
    /// The target's sample count differs from the renderer's.
    #[error("the target has {target} samples per pixel but the renderer was made for {renderer}")]
    TargetSamples {
        /// The target's samples per pixel.
        target: u32,
        /// The renderer's samples per pixel.
        renderer: u32,
    },
    /// A multisampled renderer was given no resolve target; its sample count.
    #[error("a multisampled target needs a resolve target (renderer has {0} samples)")]
    MissingResolve(u32),
    /// The target's format differs from the renderer's.
    #[error("the target is {target:?} but the renderer was made for {renderer:?}")]
    TargetFormat {
        /// The target's format.
        target: wgpu::TextureFormat,
        /// The format the renderer was made for.
        renderer: wgpu::TextureFormat,
    },
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Globals {
    viewport_px: [f32; 2],
    srgb_target: u32,
    _pad: u32,
    origin_px: [f32; 2],
    _pad2: [f32; 2],
}

/// What one [`Renderer::draw`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawStats {
    /// Triangles drawn.
    pub triangles: u32,
    /// The view the frame was laid out with (size of the target, camera).
    pub view: View,
}

/// Which part of the frame a target holds: `size_px` pixels from frame pixel `origin_px`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FramePart {
    pub origin_px: [u32; 2],
    pub size_px: [u32; 2],
}

impl FramePart {
    /// The whole frame of `view`.
    pub fn whole(view: &View) -> Self {
        Self {
            origin_px: [0, 0],
            size_px: [view.width_px, view.height_px],
        }
    }
}

/// Draws frames of the Slider scene into texture views of one format and sample count.
pub struct Renderer {
    queue: wgpu::Queue,
    device: wgpu::Device,
    format: wgpu::TextureFormat,
    sample_count: u32,
    pipeline: wgpu::RenderPipeline,
    opaque: wgpu::RenderPipeline,
    text_pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    atlas_bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    text_vertices: wgpu::Buffer,
    mesh: Mesh,
    runs: Vec<Run>,
}

const MIN_VERTEX_BYTES: u64 = 1 << 16;

fn srgb_to_linear(c: u8) -> f64 {
    let c = f64::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Renderer {
    /// Builds the pipeline for targets of `format` with `sample_count` (1 or 4) samples.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Result<Self, RenderError> {
        if sample_count != 1 && sample_count != 4 {
            return Err(RenderError::SampleCount(sample_count));
        }
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("slider scene shader"),
            source: wgpu::ShaderSource::Wgsl(SCENE_WGSL.into()),
        });
        let text_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("slider text shader"),
            source: wgpu::ShaderSource::Wgsl(TEXT_WGSL.into()),
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("slider globals layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<Globals>() as u64),
                },
                count: None,
            }],
        });
        let atlas_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("slider atlas layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("slider scene layout"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let text_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("slider text layout"),
            bind_group_layouts: &[Some(&bgl), Some(&atlas_bgl)],
            immediate_size: 0,
        });
        let shape_attributes = wgpu::vertex_attr_array![0 => Float32x2, 1 => Unorm8x4];
        let text_attributes =
            wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Unorm8x4];
        let make_pipeline = |label,
                             layout: &wgpu::PipelineLayout,
                             module: &wgpu::ShaderModule,
                             vertex: wgpu::VertexBufferLayout<'_>,
                             blend| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex)],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: wgpu::MultisampleState {
                    count: sample_count,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let shape_vertex = wgpu::VertexBufferLayout {
            array_stride: size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &shape_attributes,
        };
        let blend = Some(wgpu::BlendState::ALPHA_BLENDING);
        let opaque = make_pipeline(
            "slider opaque",
            &layout,
            &shader,
            shape_vertex.clone(),
            None,
        );
        let pipeline = make_pipeline("slider blended", &layout, &shader, shape_vertex, blend);
        let text_pipeline = make_pipeline(
            "slider text",
            &text_layout,
            &text_shader,
            wgpu::VertexBufferLayout {
                array_stride: size_of::<TextVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &text_attributes,
            },
            blend,
        );

        let atlas = GlyphAtlas::get();
        let atlas_size = wgpu::Extent3d {
            width: ATLAS_PX,
            height: ATLAS_PX,
            depth_or_array_layers: 1,
        };
        let atlas_texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("slider glyph atlas"),
            size: atlas_size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        queue.write_texture(
            atlas_texture.as_image_copy(),
            &atlas.texels,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(ATLAS_PX),
                rows_per_image: Some(ATLAS_PX),
            },
            atlas_size,
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("slider glyph sampler"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let atlas_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slider glyph atlas"),
            layout: &atlas_bgl,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(
                        &atlas_texture.create_view(&Default::default()),
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slider globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slider globals"),
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let vertices = Self::vertex_buffer(device, MIN_VERTEX_BYTES);
        let text_vertices = Self::vertex_buffer(device, MIN_VERTEX_BYTES);
        Ok(Self {
            queue: queue.clone(),
            device: device.clone(),
            format,
            sample_count,
            pipeline,
            opaque,
            text_pipeline,
            globals,
            bind_group,
            atlas_bind_group,
            vertices,
            text_vertices,
            mesh: Mesh::default(),
            runs: Vec::new(),
        })
    }

    pub(crate) fn vertex_buffer(device: &wgpu::Device, size: u64) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slider vertices"),
            size,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// The target format the pipeline was built for.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// MSAA samples the pipeline was built for.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Records one frame into `encoder`, clearing `target_view` first. With MSAA,
    /// `target_view` is the multisampled texture and `resolve_target` the single-sampled
    /// one that receives the picture. The frame takes the size of the target (not
    /// `opts.width`/`opts.height`) and `opts.samples` is not used here (the renderer's own
    /// sample count applies).
    pub fn draw(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target_view: &wgpu::TextureView,
        resolve_target: Option<&wgpu::TextureView>,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
    ) -> Result<DrawStats, RenderError> {
        let none = Overlay::default();
        self.draw_overlaid(
            encoder,
            target_view,
            resolve_target,
            scene,
            frame,
            opts,
            &none,
        )
    }

    /// [`Self::draw`] with an [`Overlay`] drawn on top of the frame (a window viewer's
    /// timeline, help and status); an empty overlay gives exactly the frame of `draw`.
    #[allow(clippy::too_many_arguments)]
    pub fn draw_overlaid(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target_view: &wgpu::TextureView,
        resolve_target: Option<&wgpu::TextureView>,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        overlay: &Overlay,
    ) -> Result<DrawStats, RenderError> {
        overlay.validate()?;
        let view = self.check(
            target_view.texture(),
            resolve_target.is_some(),
            scene,
            frame,
            opts,
        )?;
        build_frame(&mut self.mesh, scene, frame, opts, &view);
        build_overlay(&mut self.mesh, overlay);
        let clear = to_wgpu_colour(clear_colour(opts), self.format.is_srgb());
        // The multisampled texture is only needed until it is resolved.
        let store = if resolve_target.is_some() {
            wgpu::StoreOp::Discard
        } else {
            wgpu::StoreOp::Store
        };
        let triangles = self.encode_mesh(
            encoder,
            target_view,
            resolve_target,
            wgpu::LoadOp::Clear(clear),
            store,
            FramePart::whole(&view),
        );
        Ok(DrawStats { triangles, view })
    }

    /// Validates the input and that `target` (with a resolve target or not) suits this
    /// renderer; returns the view of a frame of the target's size.
    pub(crate) fn check(
        &self,
        target: &wgpu::Texture,
        has_resolve: bool,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
    ) -> Result<View, RenderError> {
        scene.validate()?;
        frame.validate(scene)?;
        opts.validate()?;
        if target.sample_count() != self.sample_count {
            return Err(RenderError::TargetSamples {
                target: target.sample_count(),
                renderer: self.sample_count,
            });
        }
        if self.sample_count > 1 && !has_resolve {
            return Err(RenderError::MissingResolve(self.sample_count));
        }
        // A view may reinterpret a texture with or without the sRGB suffix.
        if target.format().remove_srgb_suffix() != self.format.remove_srgb_suffix() {
            return Err(RenderError::TargetFormat {
                target: target.format(),
                renderer: self.format,
            });
        }
        let pos = [frame.pose_in_world[0], frame.pose_in_world[1]];
        Ok(View::new(
            &opts.camera,
            scene,
            pos,
            target.width(),
            target.height(),
        ))
    }

    /// The mesh [`Self::encode_mesh`] draws (laid out by the caller).
    pub(crate) fn mesh_mut(&mut self) -> &mut Mesh {
        &mut self.mesh
    }

    /// Uploads the current mesh and records one render pass drawing it into
    /// `target_view` (loaded or cleared as `load` says, resolved into `resolve_target`
    /// if given), which holds `part` of the frame: the shapes in mesh order, then the
    /// text. Returns the triangle count. The upload happens at the next submit (see the
    /// module doc), so one mesh per submission.
    pub(crate) fn encode_mesh(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target_view: &wgpu::TextureView,
        resolve_target: Option<&wgpu::TextureView>,
        load: wgpu::LoadOp<wgpu::Color>,
        store: wgpu::StoreOp,
        part: FramePart,
    ) -> u32 {
        let globals = Globals {
            viewport_px: [part.size_px[0] as f32, part.size_px[1] as f32],
            srgb_target: u32::from(self.format.is_srgb()),
            _pad: 0,
            origin_px: [part.origin_px[0] as f32, part.origin_px[1] as f32],
            _pad2: [0.0; 2],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let shape_bytes = upload(
            &self.device,
            &self.queue,
            &mut self.vertices,
            bytemuck::cast_slice(&self.mesh.vertices),
        );
        let text_bytes = upload(
            &self.device,
            &self.queue,
            &mut self.text_vertices,
            bytemuck::cast_slice(&self.mesh.text),
        );

        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("slider frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target_view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations { load, store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let count = self.mesh.vertices.len() as u32;
        let text_count = self.mesh.text.len() as u32;
        self.mesh.runs(&mut self.runs);
        pass.set_bind_group(0, &self.bind_group, &[]);
        if count > 0 {
            pass.set_vertex_buffer(0, self.vertices.slice(..shape_bytes));
            for run in &self.runs {
                pass.set_pipeline(if run.opaque {
                    &self.opaque
                } else {
                    &self.pipeline
                });
                pass.draw(run.start..run.end, 0..1);
            }
        }
        if text_count > 0 {
            pass.set_pipeline(&self.text_pipeline);
            pass.set_bind_group(1, &self.atlas_bind_group, &[]);
            pass.set_vertex_buffer(0, self.text_vertices.slice(..text_bytes));
            pass.draw(0..text_count, 0..1);
        }
        (count + text_count) / 3
    }
}

/// Writes `bytes` to `buffer`, first growing it (to a power of two) when too small;
/// returns the byte count.
pub(crate) fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &mut wgpu::Buffer,
    bytes: &[u8],
) -> u64 {
    let len = bytes.len() as u64;
    if len > buffer.size() {
        *buffer = Renderer::vertex_buffer(device, len.next_power_of_two());
    }
    if len > 0 {
        queue.write_buffer(buffer, 0, bytes);
    }
    len
}

pub(crate) fn to_wgpu_colour(c: Rgba8, srgb_target: bool) -> wgpu::Color {
    let ch = |x: u8| {
        if srgb_target {
            srgb_to_linear(x)
        } else {
            f64::from(x) / 255.0
        }
    };
    wgpu::Color {
        r: ch(c[0]),
        g: ch(c[1]),
        b: ch(c[2]),
        a: f64::from(c[3]) / 255.0,
    }
}
