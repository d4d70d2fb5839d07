//! The `scene+scopes` layout: the scene panel beside the scope panels, composed on the
//! GPU with no window: the scene is drawn by [`Renderer`] into an [`OffscreenTarget`]'s
//! texture (its static cache and MSAA as ever), egui lays out the scopes
//! ([`super::scopes`]) and the header text in DejaVu Sans ([`super::fonts`]), shows the
//! scene texture pixel for pixel in its panel, and egui-wgpu draws it all into one
//! `Rgba8Unorm` texture that [`super::device::Readback`] reads back.
//!
//! Inputs: one or more [`Replay`]s (run 0 is the scene's Slider; the others are ghosts
//! in the scene and overlays in the scopes), a time, a frame size. Outputs: RGBA8 frames
//! (top row first), the same bytes for the same logs, times and adapter (egui's input is
//! fixed: no clock, no pointer). Limits: frames at least [`MIN_SIZE_PX`]; the scene
//! panel is a square of the frame's height (at most 56 % of its width), the scopes
//! take the rest; at most [`super::scopes::RUN_COLOURS`] distinct run colours (more runs
//! reuse them).

use egui::{Color32, Pos2, Rect, Shape, Stroke, pos2, vec2};

use crate::device::{Gpu, PendingReadback, Readback};
use crate::frame::{Camera, Layers, RenderOptions, View, body_to_world};
use crate::gpu::Renderer;
use crate::offscreen::{OffscreenError, OffscreenTarget};
use crate::replay::{RenderJobError, Replay};
use crate::scopes::{PANEL_BG, Part, Scopes, ScopesLayout, paint_scopes};
use crate::video::{BackgroundSink, FrameSink, VideoFormat, open_sink, write_png};

/// Smallest frame of this layout (px).
pub const MIN_SIZE_PX: [u32; 2] = [480, 320];

/// What a frame shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// The table scene alone, as before the scopes.
    Scene,
    /// The scene beside the scope panels (the default: what the experiment is about,
    /// errors in their bounds, valves and gains, is in the scopes).
    #[default]
    SceneScopes,
}

impl Layout {
    /// The name the command line takes: `scene` or `scene+scopes`.
    pub fn as_str(self) -> &'static str {
        match self {
            Layout::Scene => "scene",
            Layout::SceneScopes => "scene+scopes",
        }
    }
}

/// A layout name that is not one.
#[derive(Debug, thiserror::Error)]
#[error("unknown layout `{0}` (expected `scene` or `scene+scopes`)")]
pub struct LayoutParseError(pub String);

impl std::str::FromStr for Layout {
    type Err = LayoutParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "scene" => Ok(Layout::Scene),
            "scene+scopes" | "scopes" => Ok(Layout::SceneScopes),
            _ => Err(LayoutParseError(s.to_string())),
        }
    }
}

/// Why a panel frame cannot be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PanelsError {
    /// The frame is smaller than [`MIN_SIZE_PX`].
    #[error("a scene+scopes frame must be at least {min:?} px, not {got:?}")]
    TooSmall {
        /// Smallest frame `[width, height]` (px).
        min: [u32; 2],
        /// The frame asked (px).
        got: [u32; 2],
    },
    /// No run has a log row.
    #[error("nothing to draw: no run has log rows")]
    NoRows,
    /// No GPU, or drawing or reading back failed.
    #[error(transparent)]
    Offscreen(#[from] OffscreenError),
}

/// Where the scene and the scopes go in a frame (px, whole pixels).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLayout {
    /// Frame width (px).
    pub width_px: u32,
    /// Frame height (px).
    pub height_px: u32,
    /// The scene panel: a square, left.
    pub scene: Rect,
    /// The scope panels, right of the scene.
    pub scopes: ScopesLayout,
}

impl FrameLayout {
    /// The layout of a `width_px` x `height_px` frame.
    pub fn new(width_px: u32, height_px: u32) -> Result<Self, PanelsError> {
        if width_px < MIN_SIZE_PX[0] || height_px < MIN_SIZE_PX[1] {
            return Err(PanelsError::TooSmall {
                min: MIN_SIZE_PX,
                got: [width_px, height_px],
            });
        }
        let (w, h) = (width_px as f32, height_px as f32);
        let side = h.min((0.5625 * w).floor());
        let scene = Rect::from_min_size(Pos2::ZERO, vec2(side, side));
        let scopes = ScopesLayout::new(Rect::from_min_max(pos2(side, 0.0), pos2(w, h)));
        Ok(Self {
            width_px,
            height_px,
            scene,
            scopes,
        })
    }

    /// The scene panel's render options: the table fills it, no HUD or legend (the
    /// header of the scopes says what they said, in real text).
    pub fn scene_options(&self, base: &RenderOptions) -> RenderOptions {
        let side = self.scene.width() as u32;
        RenderOptions {
            width: side,
            height: side,
            layers: Layers {
                hud: false,
                ..base.layers
            },
            camera: match base.camera {
                Camera::FitTable { .. } => Camera::FitTable {
                    margin_px: 6.0,
                    left_panel_px: 0.0,
                },
                c => c,
            },
            ..*base
        }
    }
}

/// egui input of a frame: the frame's size, one pixel per point, no clock, no events.
fn raw_input(width_px: u32, height_px: u32, max_texture_side: usize) -> egui::RawInput {
    egui::RawInput {
        screen_rect: Some(Rect::from_min_size(
            Pos2::ZERO,
            vec2(width_px as f32, height_px as f32),
        )),
        max_texture_side: Some(max_texture_side),
        time: Some(0.0),
        ..Default::default()
    }
}

/// The egui-wgpu options of every panel picture: no multisampling (egui antialiases by
/// feathering), no dithering (it would add noise to the bytes), the hardware's texture
/// filtering (the scene is copied, not sampled, and text is drawn at whole pixels).
pub fn egui_renderer_options() -> egui_wgpu::RendererOptions {
    egui_wgpu::RendererOptions {
        msaa_samples: 1,
        depth_stencil_format: None,
        dithering: false,
        predictable_texture_filtering: false,
    }
}

/// Widest texture egui may make (its font atlas grows in width up to this, not to the
/// device's 16384).
pub const MAX_EGUI_TEXTURE_PX: usize = 2048;

/// A render pass that only clears `view` to [`PANEL_BG`].
fn clear_pass(encoder: &mut wgpu::CommandEncoder, view: &wgpu::TextureView) {
    let bg = PANEL_BG.to_normalized_gamma_f32();
    drop(encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("slider panels clear"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: f64::from(bg[0]),
                    g: f64::from(bg[1]),
                    b: f64::from(bg[2]),
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    }));
}

/// One egui pass with no input: `paint` on the whole `size_px` frame, its texture
/// updates applied, drawn over what `view` holds.
fn egui_pass(
    ctx: &egui::Context,
    renderer: &mut egui_wgpu::Renderer,
    gpu: &Gpu,
    encoder: &mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    size_px: [u32; 2],
    mut paint: impl FnMut(&egui::Painter),
) {
    let input = raw_input(
        size_px[0],
        size_px[1],
        (gpu.device.limits().max_texture_dimension_2d as usize).min(MAX_EGUI_TEXTURE_PX),
    );
    let mut full = ctx.run_ui(input, |ui| paint(ui.painter()));
    let mut textures_delta = std::mem::take(&mut full.textures_delta);
    for (id, deltas) in &textures_delta.set {
        for delta in deltas.iter() {
            renderer.update_texture(&gpu.device, &gpu.queue, *id, delta);
        }
    }
    let prims = ctx.tessellate(full.shapes, full.pixels_per_point);
    let screen = egui_wgpu::ScreenDescriptor {
        size_in_pixels: size_px,
        pixels_per_point: 1.0,
    };
    let _callbacks = renderer.update_buffers(&gpu.device, &gpu.queue, encoder, &prims, &screen);
    {
        let mut pass =
            super::layered::load_pass(encoder, view, "slider panels egui").forget_lifetime();
        renderer.render(&mut pass, &prims, &screen);
    }
    for id in &textures_delta.free {
        renderer.free_texture(id);
    }
    // Applied above; clearing says so (a dropped delta with entries panics).
    textures_delta.clear();
}

/// An egui context with DejaVu Sans as its only font.
pub fn new_egui_context() -> egui::Context {
    let ctx = egui::Context::default();
    ctx.set_fonts(crate::fonts::font_definitions());
    ctx.set_visuals(egui::Visuals::light());
    ctx
}

/// Draws the ghosts of runs 1.. (their trail and footprint at `t_s`, in their colours)
/// over the scene panel, with the scene's view.
pub fn paint_ghosts(
    painter: &egui::Painter,
    layout: &FrameLayout,
    scene_opts: &RenderOptions,
    replays: &[&Replay],
    scopes: &Scopes,
    t_s: f64,
) {
    let Some(first) = replays.first() else { return };
    let origin = layout.scene.min;
    for (j, r) in replays.iter().enumerate().skip(1) {
        let Some(frame) = r.frame_at(t_s) else {
            continue;
        };
        let view = View::new(
            &scene_opts.camera,
            &first.scene,
            [frame.pose_in_world[0], frame.pose_in_world[1]],
            scene_opts.width,
            scene_opts.height,
        );
        let px = |p: [f64; 2]| {
            let q = view.world_to_px(p);
            pos2(origin.x + q[0] as f32, origin.y + q[1] as f32)
        };
        let colour = scopes.runs.get(j).map_or(Color32::GRAY, |t| t.colour);
        let trail: Vec<Pos2> = frame
            .trail
            .iter()
            .map(|p| px(p.pos_in_world_m))
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .collect();
        if trail.len() > 1 {
            painter.add(Shape::line(
                trail,
                Stroke::new(1.0, colour.gamma_multiply(0.7)),
            ));
        }
        let [hx, hy] = [
            first.scene.footprint_m[0] * 0.5,
            first.scene.footprint_m[1] * 0.5,
        ];
        let corners: Vec<Pos2> = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]
            .into_iter()
            .map(|c| px(body_to_world(frame.pose_in_world, c)))
            .collect();
        if corners.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
            let nose = px(body_to_world(frame.pose_in_world, [hx, 0.0]));
            let centre = px([frame.pose_in_world[0], frame.pose_in_world[1]]);
            painter.add(Shape::convex_polygon(
                corners,
                colour.gamma_multiply(0.25),
                Stroke::new(1.5, colour),
            ));
            painter.line_segment([centre, nose], Stroke::new(1.5, colour));
        }
    }
}

/// Everything the `scene+scopes` frames of one set of runs need on the GPU.
pub struct PanelRenderer {
    /// Where the scene and the scopes go.
    pub layout: FrameLayout,
    scene_opts: RenderOptions,
    scene_renderer: Renderer,
    scene_target: OffscreenTarget,
    ctx: egui::Context,
    egui: egui_wgpu::Renderer,
    out: wgpu::Texture,
    out_view: wgpu::TextureView,
    /// The static scopes ([`Part::Static`]) over the background, drawn once.
    cache: wgpu::Texture,
    cache_view: wgpu::TextureView,
    cache_valid: bool,
    readbacks: [Readback; 2],
    in_flight: Option<(usize, PendingReadback)>,
    next: usize,
    /// The runs' scopes, with their fixed ranges.
    pub scopes: Scopes,
}

impl std::fmt::Debug for PanelRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PanelRenderer")
            .field("layout", &self.layout)
            .finish_non_exhaustive()
    }
}

impl PanelRenderer {
    /// A renderer of `opts.width` x `opts.height` frames of `replays` (the scene drawn
    /// with `opts`' samples, layers and camera), in [`OffscreenTarget::FORMAT`].
    pub fn new(gpu: &Gpu, opts: &RenderOptions, replays: &[&Replay]) -> Result<Self, PanelsError> {
        Self::with_format(gpu, opts, replays, OffscreenTarget::FORMAT)
    }

    /// The same with every texture in `format`: `Rgba8Unorm`, or `Bgra8Unorm` for a
    /// window whose surface has that format, which then copies the frame into the
    /// surface ([`PanelRenderer::output_texture`]) instead of drawing it once more. The
    /// pixels are the same; frames read back are in the format's channel order.
    pub fn with_format(
        gpu: &Gpu,
        opts: &RenderOptions,
        replays: &[&Replay],
        format: wgpu::TextureFormat,
    ) -> Result<Self, PanelsError> {
        if !matches!(
            format,
            wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Bgra8Unorm
        ) {
            return Err(OffscreenError::Format(format).into());
        }
        opts.validate().map_err(OffscreenError::from)?;
        if replays.iter().all(|r| r.records.is_empty()) {
            return Err(PanelsError::NoRows);
        }
        let layout = FrameLayout::new(opts.width, opts.height)?;
        let scene_opts = layout.scene_options(opts);
        let scene_renderer = Renderer::new(&gpu.device, &gpu.queue, format, scene_opts.samples)
            .map_err(OffscreenError::from)?;
        let scene_target = OffscreenTarget::with_format(
            gpu,
            scene_opts.width,
            scene_opts.height,
            scene_opts.samples,
            format,
        )?;
        let egui = egui_wgpu::Renderer::new(&gpu.device, format, egui_renderer_options());
        let out = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("slider panels"),
            size: wgpu::Extent3d {
                width: opts.width,
                height: opts.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let out_view = out.create_view(&Default::default());
        let cache = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("slider panels static scopes"),
            size: wgpu::Extent3d {
                width: opts.width,
                height: opts.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let cache_view = cache.create_view(&Default::default());
        let readbacks = [
            Readback::new(
                &gpu.device,
                opts.width,
                opts.height,
                "slider panels readback",
            ),
            Readback::new(
                &gpu.device,
                opts.width,
                opts.height,
                "slider panels readback 2",
            ),
        ];
        Ok(Self {
            layout,
            scene_opts,
            scene_renderer,
            scene_target,
            ctx: new_egui_context(),
            egui,
            out,
            out_view,
            cache,
            cache_view,
            cache_valid: false,
            readbacks,
            in_flight: None,
            next: 0,
            scopes: Scopes::new(replays),
        })
    }

    /// The scene panel's options (size, camera).
    pub fn scene_options(&self) -> &RenderOptions {
        &self.scene_opts
    }

    /// The texture each frame ends in (`width x height`, in the renderer's format), for
    /// a window that shows it.
    pub fn output_view(&self) -> &wgpu::TextureView {
        &self.out_view
    }

    /// The same texture, for a window that copies it into its surface (it has
    /// `COPY_SRC`).
    pub fn output_texture(&self) -> &wgpu::Texture {
        &self.out
    }

    /// The format of every texture of this renderer.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.out.format()
    }

    /// Recomputes the scopes of `replays` (a live run's rows grow), over `span_s` when
    /// given (a live run's whole duration, so the time axis stays put).
    pub fn refresh_scopes(&mut self, replays: &[&Replay], span_s: Option<(f64, f64)>) {
        self.scopes = Scopes::new(replays);
        self.cache_valid = false;
        if let Some((a, b)) = span_s.filter(|(a, b)| a.is_finite() && b.is_finite() && b > a) {
            self.scopes.t0_s = a;
            self.scopes.t1_s = b;
        }
    }

    /// Records the frame at `t_s` into [`PanelRenderer::output_view`]'s texture, for the
    /// caller to submit (a window viewer); [`PanelRenderer::render_rgba`] reads it back.
    pub fn encode_frame(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        replays: &[&Replay],
        t_s: f64,
    ) -> Result<(), PanelsError> {
        self.encode(gpu, encoder, replays, t_s)
    }

    /// Records the frame at `t_s` into the output texture: the static scopes drawn once
    /// into a cache (again after [`PanelRenderer::refresh_scopes`]) and copied, the
    /// scene drawn and copied into its panel, then egui draws only what changes with the
    /// time (header, values, cursors, ghosts) over them.
    fn encode(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        replays: &[&Replay],
        t_s: f64,
    ) -> Result<(), PanelsError> {
        let first = replays.first().ok_or(PanelsError::NoRows)?;
        let frame = first.frame_at(t_s).ok_or(PanelsError::NoRows)?;
        self.scene_target.encode_frame(
            gpu,
            &mut self.scene_renderer,
            encoder,
            &first.scene,
            &frame,
            &self.scene_opts,
        )?;
        let hud = first.hud_at(t_s);
        let (w, h) = (self.layout.width_px, self.layout.height_px);
        if !self.cache_valid {
            // Its own submission: egui-wgpu writes its vertex buffers through the queue,
            // so two of its passes in one submission would both draw the second's.
            let mut own = gpu
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("slider panels static scopes"),
                });
            let (layout, scopes) = (&self.layout, &self.scopes);
            clear_pass(&mut own, &self.cache_view);
            egui_pass(
                &self.ctx,
                &mut self.egui,
                gpu,
                &mut own,
                &self.cache_view,
                [w, h],
                |painter| paint_scopes(painter, &layout.scopes, scopes, &hud, t_s, Part::Static),
            );
            gpu.queue.submit([own.finish()]);
            self.cache_valid = true;
        }
        let full = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        encoder.copy_texture_to_texture(self.cache.as_image_copy(), self.out.as_image_copy(), full);
        encoder.copy_texture_to_texture(
            self.scene_target.resolved_texture().as_image_copy(),
            wgpu::TexelCopyTextureInfo {
                texture: &self.out,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: self.layout.scene.min.x as u32,
                    y: self.layout.scene.min.y as u32,
                    z: 0,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d {
                width: self.scene_opts.width,
                height: self.scene_opts.height,
                depth_or_array_layers: 1,
            },
        );
        let (layout, scopes, scene_opts) = (&self.layout, &self.scopes, &self.scene_opts);
        egui_pass(
            &self.ctx,
            &mut self.egui,
            gpu,
            encoder,
            &self.out_view,
            [w, h],
            |painter| {
                paint_ghosts(painter, layout, scene_opts, replays, scopes, t_s);
                paint_scopes(painter, &layout.scopes, scopes, &hud, t_s, Part::Dynamic);
            },
        );
        Ok(())
    }

    /// Submits the frame at `t_s` and starts reading it back into buffer `slot`.
    fn submit(
        &mut self,
        gpu: &Gpu,
        replays: &[&Replay],
        t_s: f64,
        slot: usize,
    ) -> Result<PendingReadback, PanelsError> {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider panels frame"),
            });
        self.encode(gpu, &mut encoder, replays, t_s)?;
        self.readbacks[slot]
            .encode_copy(&mut encoder, &self.out)
            .map_err(OffscreenError::from)?;
        Ok(self.readbacks[slot].start(gpu.queue.submit([encoder.finish()])))
    }

    /// Draws the frame at `t_s` and reads it into `out` (RGBA8, tightly packed, top row
    /// first).
    pub fn render_rgba(
        &mut self,
        gpu: &Gpu,
        replays: &[&Replay],
        t_s: f64,
        out: &mut Vec<u8>,
    ) -> Result<(), PanelsError> {
        self.finish_pipeline(gpu, &mut Vec::new())?;
        let pending = self.submit(gpu, replays, t_s, 0)?;
        self.readbacks[0]
            .finish(&gpu.device, pending, out)
            .map_err(OffscreenError::from)?;
        Ok(())
    }

    /// Pipelined: submits the frame at `t_s` and reads the one submitted before into
    /// `out`; returns whether `out` holds a frame (not after the first call). Same bytes
    /// as [`PanelRenderer::render_rgba`], one call late.
    pub fn render_rgba_pipelined(
        &mut self,
        gpu: &Gpu,
        replays: &[&Replay],
        t_s: f64,
        out: &mut Vec<u8>,
    ) -> Result<bool, PanelsError> {
        let slot = self.next;
        self.next = 1 - self.next;
        let pending = self.submit(gpu, replays, t_s, slot)?;
        match self.in_flight.replace((slot, pending)) {
            Some((s, p)) => {
                self.readbacks[s]
                    .finish(&gpu.device, p, out)
                    .map_err(OffscreenError::from)?;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// The last frame of a pipelined sequence, if one is in flight.
    pub fn finish_pipeline(&mut self, gpu: &Gpu, out: &mut Vec<u8>) -> Result<bool, PanelsError> {
        match self.in_flight.take() {
            Some((s, p)) => {
                self.readbacks[s]
                    .finish(&gpu.device, p, out)
                    .map_err(OffscreenError::from)?;
                Ok(true)
            }
            None => Ok(false),
        }
    }
}

impl From<PanelsError> for RenderJobError {
    fn from(e: PanelsError) -> Self {
        match e {
            PanelsError::Offscreen(o) => RenderJobError::Offscreen(o),
            other => RenderJobError::Empty(other.to_string()),
        }
    }
}

/// [`crate::replay::render_frames`] in the `scene+scopes` layout: frames of `replays`
/// (run 0 the scene's) at `times` into a sink; `progress(done, total)` after each.
#[allow(clippy::too_many_arguments)]
pub fn render_panel_frames(
    replays: &[&Replay],
    gpu: &Gpu,
    opts: &RenderOptions,
    format: VideoFormat,
    path: &std::path::Path,
    fps: f64,
    times: &[f64],
    mut progress: impl FnMut(usize, usize),
) -> Result<u32, RenderJobError> {
    if times.is_empty() {
        return Err(RenderJobError::Empty(format!(
            "no frame times in the log for {}",
            path.display()
        )));
    }
    let mut panels = PanelRenderer::new(gpu, opts, replays)?;
    let sink = open_sink(
        format,
        path,
        opts.width,
        opts.height,
        fps,
        times.len() as u32,
    )?;
    let mut sink: Box<dyn FrameSink> = Box::new(BackgroundSink::new(sink, 3));
    let mut buf = Vec::new();
    for (i, t) in times.iter().enumerate() {
        if panels.render_rgba_pipelined(gpu, replays, *t, &mut buf)? {
            buf = sink.write_frame_owned(std::mem::take(&mut buf))?;
        }
        progress(i + 1, times.len());
    }
    if panels.finish_pipeline(gpu, &mut buf)? {
        sink.write_frame_owned(buf)?;
    }
    Ok(sink.finish()?)
}

/// One PNG of the `scene+scopes` layout at `t_s`.
pub fn render_panel_still(
    replays: &[&Replay],
    gpu: &Gpu,
    opts: &RenderOptions,
    t_s: f64,
    path: &std::path::Path,
) -> Result<(), RenderJobError> {
    let mut panels = PanelRenderer::new(gpu, opts, replays)?;
    let mut buf = Vec::new();
    panels.render_rgba(gpu, replays, t_s, &mut buf)?;
    write_png(path, opts.width, opts.height, &buf)?;
    Ok(())
}
