//! Frames of a sequence drawn over a cached picture of their static parts.
//!
//! What it does: the parts of a frame that depend only on the scene, the options and the
//! view ([`build_under`]: background, grid, table edge, desired path; [`build_over`]:
//! legend, scale bar) are drawn once, with the target's multisampling, into a
//! single-sampled texture. Each frame then restores the frame texture to that picture
//! where the previous frame drew (all of it after a change); draws its changing part on the table ([`build_moving`]: tint, trail, Slider, plumes,
//! bounds, marker) multisampled into a texture that holds only the part of the frame
//! those triangles touch (the bounding box of the 16 px tiles they reach, rounded up to
//! 64 px), over transparent black; resolves it; lays it over the frame
//! (`shaders/composite.wgsl`); and draws the HUD ([`build_hud`], whole pixels only, so
//! the same with or without multisampling) straight onto the frame. Without
//! multisampling the changing part and the HUD are drawn straight over the copied
//! picture.
//!
//! Why: on a software rasteriser (Mesa llvmpipe, lavapipe) resolving a whole 1280x720
//! 4x MSAA frame costs 8-12 ms, more than drawing it; the changing part of a replay frame
//! lies in a small part of the frame. (Resolving only some tiles in a shader would need a
//! multisampled texture bound for sampling, which wgpu's GL backend cannot create, and
//! every extra render pass costs about 0.25 ms on llvmpipe, so it is one box.)
//!
//! Inputs and outputs: an [`OffscreenTarget`](super::OffscreenTarget)'s textures, a
//! [`Renderer`] and the frame; the picture lands in the target's single-sampled texture.
//!
//! Limits: laying the resolved changing part over the resolved static picture is the same
//! as resolving both together except in pixels where an edge of each lies (both only
//! partly covered): there the static picture counts as uniform over the pixel. Such
//! pixels (the trail over the desired path, say) differ by up to about 60 levels, a few
//! hundred of them in a frame (mean difference 0.005-0.015 of 255 in
//! `tests/render/render_cache.rs`). The legend and scale bar, which lie
//! over everything, are drawn again over the changing part on frames where it or the HUD
//! reaches their tiles (the HUD is then multisampled with the rest, in the order of
//! [`super::scene::build_frame`]). A camera that follows the Slider changes the view every
//! frame, so it is drawn directly (the cache would be redrawn every frame).

use super::frame::{FrameDesc, RenderOptions, SceneStatic, View};
use super::gpu::{FramePart, RenderError, Renderer, to_wgpu_colour, upload};
use super::mesh::Mesh;
use super::scene::{build_hud, build_moving, build_over, build_under, clear_colour};

/// Source of the composite shader (validated by `tests/render/render_shaders.rs`).
pub const COMPOSITE_WGSL: &str = include_str!("../../../shaders/composite.wgsl");

/// Side of a composited tile (px).
pub const TILE_PX: u32 = 16;

/// Which tiles of a frame some triangles touch (conservatively: each triangle's bounding
/// box grown by one pixel).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TileMask {
    width_px: u32,
    height_px: u32,
    cols: u32,
    rows: u32,
    bits: Vec<bool>,
}

impl TileMask {
    /// An empty mask for a `width_px` x `height_px` frame.
    pub fn new(width_px: u32, height_px: u32) -> Self {
        let cols = width_px.div_ceil(TILE_PX);
        let rows = height_px.div_ceil(TILE_PX);
        Self {
            width_px,
            height_px,
            cols,
            rows,
            bits: vec![false; (cols * rows) as usize],
        }
    }

    /// Unmarks every tile.
    pub fn clear(&mut self) {
        self.bits.iter_mut().for_each(|b| *b = false);
    }

    /// Marked tiles.
    pub fn count(&self) -> usize {
        self.bits.iter().filter(|b| **b).count()
    }

    /// Whether the tile holding pixel `(x, y)` is marked.
    pub fn is_marked(&self, x_px: u32, y_px: u32) -> bool {
        x_px < self.width_px
            && y_px < self.height_px
            && self.bits[((y_px / TILE_PX) * self.cols + x_px / TILE_PX) as usize]
    }

    /// Marks the tiles under the box `min..max` (px) grown by one pixel. A box that is
    /// not finite marks nothing (such a triangle covers no pixel either).
    pub fn mark_box(&mut self, min: [f32; 2], max: [f32; 2]) {
        if !(min[0] <= max[0] && min[1] <= max[1]) {
            return;
        }
        let (w, h) = (self.width_px as f32, self.height_px as f32);
        if max[0] < -1.0 || max[1] < -1.0 || min[0] > w + 1.0 || min[1] > h + 1.0 {
            return;
        }
        let tile = |v: f32, limit: f32| ((v.clamp(0.0, limit - 1.0)) as u32) / TILE_PX;
        let (c0, c1) = (tile(min[0] - 1.0, w), tile(max[0] + 1.0, w));
        let (r0, r1) = (tile(min[1] - 1.0, h), tile(max[1] + 1.0, h));
        for r in r0..=r1 {
            let row = (r * self.cols) as usize;
            self.bits[row + c0 as usize..=row + c1 as usize]
                .iter_mut()
                .for_each(|b| *b = true);
        }
    }

    /// Marks the tiles every triangle of `mesh` (shapes and text) touches.
    pub fn mark_mesh(&mut self, mesh: &Mesh) {
        let mut mark = |tri: [[f32; 2]; 3]| {
            let min = [
                tri[0][0].min(tri[1][0]).min(tri[2][0]),
                tri[0][1].min(tri[1][1]).min(tri[2][1]),
            ];
            let max = [
                tri[0][0].max(tri[1][0]).max(tri[2][0]),
                tri[0][1].max(tri[1][1]).max(tri[2][1]),
            ];
            self.mark_box(min, max);
        };
        for t in mesh.vertices.chunks_exact(3) {
            mark([t[0].pos_px, t[1].pos_px, t[2].pos_px]);
        }
        for t in mesh.text.chunks_exact(3) {
            mark([t[0].pos_px, t[1].pos_px, t[2].pos_px]);
        }
    }

    /// The smallest pixel rectangle `[x0, y0, x1, y1]` (clipped to the frame) holding
    /// every marked tile; `None` when none is marked.
    pub fn bounds(&self) -> Option<[u32; 4]> {
        let mut b: Option<[u32; 4]> = None;
        for r in 0..self.rows {
            for c in 0..self.cols {
                if self.bits[(r * self.cols + c) as usize] {
                    let t = [c, r, c + 1, r + 1];
                    b = Some(match b {
                        None => t,
                        Some(b) => [
                            b[0].min(t[0]),
                            b[1].min(t[1]),
                            b[2].max(t[2]),
                            b[3].max(t[3]),
                        ],
                    });
                }
            }
        }
        b.map(|[c0, r0, c1, r1]| {
            [
                c0 * TILE_PX,
                r0 * TILE_PX,
                (c1 * TILE_PX).min(self.width_px),
                (r1 * TILE_PX).min(self.height_px),
            ]
        })
    }

    /// Whether a tile is marked in both masks (of one size).
    pub fn intersects(&self, other: &TileMask) -> bool {
        self.bits.iter().zip(&other.bits).any(|(a, b)| *a && *b)
    }

    /// Marks the tiles marked in `other` too.
    pub fn union_with(&mut self, other: &TileMask) {
        for (a, b) in self.bits.iter_mut().zip(&other.bits) {
            *a |= *b;
        }
    }

    /// The marked tiles as pixel rectangles `[x0, y0, x1, y1]` (runs along a row merged,
    /// clipped to the frame), appended to `out` (cleared first).
    pub fn rects(&self, out: &mut Vec<[u32; 4]>) {
        out.clear();
        for r in 0..self.rows {
            let row = &self.bits[(r * self.cols) as usize..((r + 1) * self.cols) as usize];
            let mut c = 0;
            while c < self.cols {
                if !row[c as usize] {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < self.cols && row[c as usize] {
                    c += 1;
                }
                out.push([
                    start * TILE_PX,
                    r * TILE_PX,
                    (c * TILE_PX).min(self.width_px),
                    ((r + 1) * TILE_PX).min(self.height_px),
                ]);
            }
        }
    }
}

/// What the cached picture was drawn for.
struct Key {
    scene: SceneStatic,
    opts: RenderOptions,
    view: View,
}

/// Sizes of the part textures are rounded up to this (px), so a few sizes serve a run.
const PART_STEP_PX: u32 = 64;

/// Part textures kept (one per size).
const PART_CACHE: usize = 6;

/// A multisampled texture for a part of the frame, the single-sampled texture it resolves
/// into, and the composite pass's bind group reading that one.
struct PartTarget {
    size_px: [u32; 2],
    msaa_view: wgpu::TextureView,
    layer_view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
}

/// The resolve-and-composite machinery (multisampled targets only).
struct Composite {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    vertices: wgpu::Buffer,
    parts: Vec<PartTarget>,
    /// A renderer without multisampling for the HUD.
    flat: Renderer,
    format: wgpu::TextureFormat,
    samples: u32,
}

/// The cached static picture of an off-screen target and what composites frames over it.
pub(crate) struct Layered {
    background: wgpu::Texture,
    background_view: wgpu::TextureView,
    key: Option<Key>,
    /// Legend and scale bar, drawn again over the changing part where it reaches them.
    over: Mesh,
    over_tiles: TileMask,
    tiles: TileMask,
    hud_tiles: TileMask,
    composite: Option<Composite>,
    /// The part of the frame drawn multisampled in the last frame (`None`: nothing).
    last_part: Option<FramePart>,
    /// Where the frame texture differs from the static picture (`[x0, y0, x1, y1]`
    /// rectangles); `None` when that is not known (every pixel is restored).
    frame_dirty: Option<Vec<[u32; 4]>>,
    /// Times the static picture was drawn (for tests).
    pub(crate) rebuilds: u64,
}

impl std::fmt::Debug for Layered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Layered")
            .field("cached", &self.key.is_some())
            .field("rebuilds", &self.rebuilds)
            .field("last_tiles", &self.tiles.count())
            .field("last_part", &self.last_part)
            .finish_non_exhaustive()
    }
}

impl Layered {
    /// For a target of `width` x `height` in `format` with `samples` (1 or 4) samples.
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Result<Self, RenderError> {
        let background = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("slider static layer"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let background_view = background.create_view(&Default::default());
        let composite = if samples > 1 {
            Some(Composite::new(device, queue, format, samples)?)
        } else {
            None
        };
        Ok(Self {
            background,
            background_view,
            key: None,
            over: Mesh::default(),
            over_tiles: TileMask::new(width, height),
            tiles: TileMask::new(width, height),
            hud_tiles: TileMask::new(width, height),
            composite,
            last_part: None,
            frame_dirty: None,
            rebuilds: 0,
        })
    }

    /// The frame texture was drawn into by other means: restore all of it next time.
    pub(crate) fn forget_frame(&mut self) {
        self.frame_dirty = None;
    }

    /// Tiles the changing part of the last frame touched.
    pub(crate) fn last_tiles(&self) -> &TileMask {
        &self.tiles
    }

    /// The part of the frame drawn multisampled last, `[x0, y0, width, height]` (px).
    pub(crate) fn last_part(&self) -> Option<[u32; 4]> {
        self.last_part
            .map(|p| [p.origin_px[0], p.origin_px[1], p.size_px[0], p.size_px[1]])
    }

    /// Records the frame into `encoder`: its picture ends in `resolved` (single-sampled,
    /// the target's size). Redraws the static picture first (in a submission of its own)
    /// when the scene, the options or the view changed; `msaa_view` is the target's
    /// whole-frame multisampled texture, used for that. Returns the triangles drawn and
    /// the view.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &mut Renderer,
        encoder: &mut wgpu::CommandEncoder,
        msaa_view: Option<&wgpu::TextureView>,
        resolved: &wgpu::Texture,
        resolved_view: &wgpu::TextureView,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
    ) -> Result<(u32, View), RenderError> {
        let target = msaa_view.map_or(resolved, |v| v.texture());
        let view = renderer.check(target, msaa_view.is_some(), scene, frame, opts)?;
        let fresh = self
            .key
            .as_ref()
            .is_some_and(|k| k.opts == *opts && k.view == view && k.scene == *scene);
        if !fresh {
            self.draw_static(device, queue, renderer, msaa_view, scene, opts, &view);
            self.key = Some(Key {
                scene: scene.clone(),
                opts: *opts,
                view,
            });
        }
        // Back to the static picture where the last frame drew.
        match self.frame_dirty.take() {
            None => encoder.copy_texture_to_texture(
                self.background.as_image_copy(),
                resolved.as_image_copy(),
                resolved.size(),
            ),
            Some(rects) => {
                for r in rects {
                    let at = |texture| wgpu::TexelCopyTextureInfo {
                        texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d {
                            x: r[0],
                            y: r[1],
                            z: 0,
                        },
                        aspect: wgpu::TextureAspect::All,
                    };
                    encoder.copy_texture_to_texture(
                        at(&self.background),
                        at(resolved),
                        wgpu::Extent3d {
                            width: r[2] - r[0],
                            height: r[3] - r[1],
                            depth_or_array_layers: 1,
                        },
                    );
                }
            }
        }
        let whole = FramePart::whole(&view);

        let mesh = renderer.mesh_mut();
        mesh.clear();
        build_moving(mesh, scene, frame, opts, &view);
        let Some(comp) = self.composite.as_mut() else {
            // No multisampling: the changing part and the HUD straight onto the frame.
            if opts.layers.hud {
                build_hud(mesh, scene, frame, opts);
            }
            self.tiles.clear();
            self.tiles.mark_mesh(mesh);
            if self.tiles.intersects(&self.over_tiles) {
                mesh.vertices.extend_from_slice(&self.over.vertices);
                mesh.text.extend_from_slice(&self.over.text);
                self.tiles.union_with(&self.over_tiles);
            }
            self.last_part = None;
            self.frame_dirty = Some(self.tiles.bounds().into_iter().collect());
            let triangles = renderer.encode_mesh(
                encoder,
                resolved_view,
                None,
                wgpu::LoadOp::Load,
                wgpu::StoreOp::Store,
                whole,
            );
            return Ok((triangles, view));
        };

        self.tiles.clear();
        self.tiles.mark_mesh(mesh);
        let hud = comp.flat.mesh_mut();
        hud.clear();
        if opts.layers.hud {
            build_hud(hud, scene, frame, opts);
        }
        self.hud_tiles.clear();
        self.hud_tiles.mark_mesh(hud);
        if self.tiles.intersects(&self.over_tiles) || self.hud_tiles.intersects(&self.over_tiles) {
            // Something reaches the legend or the scale bar: all of it multisampled, in
            // the order of build_frame.
            mesh.vertices.extend_from_slice(&hud.vertices);
            mesh.text.extend_from_slice(&hud.text);
            hud.clear();
            mesh.vertices.extend_from_slice(&self.over.vertices);
            mesh.text.extend_from_slice(&self.over.text);
            self.tiles.union_with(&self.hud_tiles);
            self.tiles.union_with(&self.over_tiles);
        }

        let mut triangles = 0;
        self.last_part = None;
        let dirty: Vec<[u32; 4]> = self
            .tiles
            .bounds()
            .into_iter()
            .chain(self.hud_tiles.bounds())
            .collect();
        self.frame_dirty = Some(dirty);
        if let Some(rect) = self.tiles.bounds() {
            let part = part_for(rect, [view.width_px, view.height_px]);
            let k = comp.part_target(device, part.size_px);
            triangles += renderer.encode_mesh(
                encoder,
                &comp.parts[k].msaa_view,
                Some(&comp.parts[k].layer_view),
                wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                wgpu::StoreOp::Discard,
                part,
            );
            triangles += comp.lay_over(device, queue, encoder, resolved_view, k, part, rect, whole);
            self.last_part = Some(part);
        }
        if !comp.flat.mesh_mut().is_empty() {
            triangles += comp.flat.encode_mesh(
                encoder,
                resolved_view,
                None,
                wgpu::LoadOp::Load,
                wgpu::StoreOp::Store,
                whole,
            );
        }
        Ok((triangles, view))
    }

    /// Draws the static picture (and keeps the over part and its tiles), submitted at once
    /// so the renderer's vertex buffers are free again for the frame.
    #[allow(clippy::too_many_arguments)]
    fn draw_static(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &mut Renderer,
        msaa_view: Option<&wgpu::TextureView>,
        scene: &SceneStatic,
        opts: &RenderOptions,
        view: &View,
    ) {
        self.over.clear();
        build_over(&mut self.over, scene, opts, view);
        self.over_tiles.clear();
        self.over_tiles.mark_mesh(&self.over);
        let mesh = renderer.mesh_mut();
        mesh.clear();
        build_under(mesh, scene, opts, view);
        mesh.vertices.extend_from_slice(&self.over.vertices);
        mesh.text.extend_from_slice(&self.over.text);
        let clear = to_wgpu_colour(clear_colour(opts), renderer.format().is_srgb());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("slider static layer"),
        });
        let whole = FramePart::whole(view);
        match msaa_view {
            Some(msaa) => renderer.encode_mesh(
                &mut encoder,
                msaa,
                Some(&self.background_view),
                wgpu::LoadOp::Clear(clear),
                wgpu::StoreOp::Discard,
                whole,
            ),
            None => renderer.encode_mesh(
                &mut encoder,
                &self.background_view,
                None,
                wgpu::LoadOp::Clear(clear),
                wgpu::StoreOp::Store,
                whole,
            ),
        };
        queue.submit([encoder.finish()]);
        self.rebuilds += 1;
        self.frame_dirty = None;
    }
}

/// The part of a `frame_px` frame drawn to hold `rect` (`[x0, y0, x1, y1]`): its size
/// rounded up to [`PART_STEP_PX`] (at most the frame), moved left and up as far as needed
/// to stay inside the frame.
fn part_for(rect: [u32; 4], frame_px: [u32; 2]) -> FramePart {
    let size =
        |lo: u32, hi: u32, max: u32| ((hi - lo).div_ceil(PART_STEP_PX) * PART_STEP_PX).min(max);
    let size_px = [
        size(rect[0], rect[2], frame_px[0]),
        size(rect[1], rect[3], frame_px[1]),
    ];
    FramePart {
        origin_px: [
            rect[0].min(frame_px[0] - size_px[0]),
            rect[1].min(frame_px[1] - size_px[1]),
        ],
        size_px,
    }
}

/// The composite shader's pipeline for targets of `format` (premultiplied-alpha blending
/// over what the target holds) and its one-texture bind group layout.
fn composite_pipeline(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("slider composite shader"),
        source: wgpu::ShaderSource::Wgsl(COMPOSITE_WGSL.into()),
    });
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("slider composite layout"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        }],
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("slider composite layout"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let attributes = wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2];
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("slider composite"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<[f32; 4]>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, layout)
}

/// The quad (two triangles of `[x_ndc, y_ndc, texel_x, texel_y]`) laying the frame pixels
/// `rect` (`[x0, y0, x1, y1]`) of a target of `whole_px` with the texels of a texture whose
/// texel (0, 0) lies at frame pixel `origin_px`.
fn quad(rect: [u32; 4], origin_px: [u32; 2], whole_px: [u32; 2]) -> [[f32; 4]; 6] {
    let (w, h) = (whole_px[0] as f32, whole_px[1] as f32);
    let corner = |x: u32, y: u32| {
        [
            x as f32 / w * 2.0 - 1.0,
            1.0 - y as f32 / h * 2.0,
            (x - origin_px[0]) as f32,
            (y - origin_px[1]) as f32,
        ]
    };
    let [x0, y0, x1, y1] = rect;
    let (a, b, c, d) = (
        corner(x0, y0),
        corner(x1, y0),
        corner(x1, y1),
        corner(x0, y1),
    );
    [a, b, c, a, c, d]
}

/// A render pass over what `target` holds (loaded, stored): the composite shader's, the
/// blit's and the panels' egui passes.
pub(crate) fn load_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    label: &'static str,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Lays a whole texture into a target of another format at a pixel origin, with the
/// composite shader (one texel per pixel, no filtering): a window surface in `Bgra8Unorm`
/// showing an `Rgba8Unorm` frame, where `copy_texture_to_texture` cannot go and a
/// general-purpose textured quad (egui's) costs several times more per pixel on a
/// software rasteriser. The texture must be opaque or premultiplied (it is blended over).
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    vertices: wgpu::Buffer,
}

impl std::fmt::Debug for Blit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Blit").finish_non_exhaustive()
    }
}

impl Blit {
    /// A blit into targets of `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let (pipeline, layout) = composite_pipeline(device, format);
        Self {
            pipeline,
            layout,
            vertices: Renderer::vertex_buffer(device, 6 * size_of::<[f32; 4]>() as u64),
        }
    }

    /// Records the pass laying `src` (`src_px`) into `target` (`target_px`) with its
    /// top-left texel at `origin_px`; the part outside the target is cut.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        src: &wgpu::TextureView,
        src_px: [u32; 2],
        target: &wgpu::TextureView,
        target_px: [u32; 2],
        origin_px: [u32; 2],
    ) {
        let x1 = (origin_px[0] + src_px[0]).min(target_px[0]);
        let y1 = (origin_px[1] + src_px[1]).min(target_px[1]);
        if x1 <= origin_px[0] || y1 <= origin_px[1] {
            return;
        }
        let quad = quad([origin_px[0], origin_px[1], x1, y1], origin_px, target_px);
        let bytes = upload(
            device,
            queue,
            &mut self.vertices,
            bytemuck::cast_slice(&quad),
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slider blit source"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(src),
            }],
        });
        let mut pass = load_pass(encoder, target, "slider blit");
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..bytes));
        pass.draw(0..6, 0..1);
    }
}

impl Composite {
    fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Result<Self, RenderError> {
        let (pipeline, layout) = composite_pipeline(device, format);
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slider composite quad"),
            size: 6 * size_of::<[f32; 4]>() as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            pipeline,
            layout,
            vertices,
            parts: Vec::new(),
            flat: Renderer::new(device, queue, format, 1)?,
            format,
            samples,
        })
    }

    /// Index of the part target of `size_px`, made if needed (the oldest one goes when
    /// [`PART_CACHE`] are kept).
    fn part_target(&mut self, device: &wgpu::Device, size_px: [u32; 2]) -> usize {
        if let Some(k) = self.parts.iter().position(|p| p.size_px == size_px) {
            return k;
        }
        if self.parts.len() >= PART_CACHE {
            self.parts.remove(0);
        }
        let make = |label, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size_px[0],
                        height: size_px[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format: self.format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let msaa_view = make(
            "slider part msaa",
            self.samples,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let layer_view = make(
            "slider part layer",
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slider part layer"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&layer_view),
            }],
        });
        self.parts.push(PartTarget {
            size_px,
            msaa_view,
            layer_view,
            bind_group,
        });
        self.parts.len() - 1
    }

    /// Records the pass laying `rect` (frame px) of part target `k`, which holds `part`,
    /// over `target` (the whole frame). Returns the triangles drawn.
    #[allow(clippy::too_many_arguments)]
    fn lay_over(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        k: usize,
        part: FramePart,
        rect: [u32; 4],
        whole: FramePart,
    ) -> u32 {
        let quad = quad(rect, part.origin_px, whole.size_px);
        let bytes = upload(
            device,
            queue,
            &mut self.vertices,
            bytemuck::cast_slice(&quad),
        );
        let mut pass = load_pass(encoder, target, "slider composite");
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.parts[k].bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..bytes));
        pass.draw(0..6, 0..1);
        2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_marks_its_tiles_grown_by_a_pixel() {
        let mut m = TileMask::new(100, 40);
        m.mark_box([17.5, 3.0], [20.0, 5.0]);
        // x 16.5..21 -> column 1; y 2..6 -> row 0.
        assert_eq!(m.count(), 1);
        assert!(m.is_marked(16, 0) && !m.is_marked(15, 0));
        m.mark_box([31.5, 15.5], [31.5, 15.5]);
        // a point at a tile corner grows into the four tiles around it
        assert!(m.is_marked(31, 15) && m.is_marked(32, 16) && m.is_marked(31, 16));
        let mut rects = Vec::new();
        m.rects(&mut rects);
        assert_eq!(rects, vec![[16, 0, 48, 16], [16, 16, 48, 32]]);
    }

    #[test]
    fn bounds_hold_every_marked_tile_and_parts_stay_inside_the_frame() {
        let mut m = TileMask::new(100, 40);
        assert_eq!(m.bounds(), None);
        m.mark_box([20.0, 20.0], [21.0, 21.0]);
        m.mark_box([90.0, 2.0], [99.0, 3.0]);
        assert_eq!(m.bounds(), Some([16, 0, 100, 32]));
        let p = part_for([16, 0, 100, 32], [100, 40]);
        assert_eq!((p.origin_px, p.size_px), ([0, 0], [100, 40]));
        let p = part_for([200, 100, 230, 180], [1280, 720]);
        assert_eq!((p.origin_px, p.size_px), ([200, 100], [64, 128]));
        let p = part_for([1250, 700, 1280, 720], [1280, 720]);
        assert_eq!((p.origin_px, p.size_px), ([1216, 656], [64, 64]));
    }

    #[test]
    fn boxes_outside_or_not_finite_mark_nothing_and_edges_clip() {
        let mut m = TileMask::new(50, 20);
        m.mark_box([-30.0, -30.0], [-2.0, -2.0]);
        m.mark_box([f32::NAN, 0.0], [1.0, 1.0]);
        m.mark_box([60.0, 0.0], [70.0, 1.0]);
        assert_eq!(m.count(), 0);
        m.mark_box([-1e30, -f32::INFINITY], [f32::INFINITY, 1e30]);
        assert_eq!(m.count(), 4 * 2);
        let mut rects = Vec::new();
        m.rects(&mut rects);
        assert_eq!(rects, vec![[0, 0, 50, 16], [0, 16, 50, 20]]);
    }
}
