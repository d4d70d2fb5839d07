//! The winit part: the window, its wgpu surface, input events and the frame loop. The
//! picture is drawn by the same [`Renderer`] as the off-screen path, into the surface
//! texture (with MSAA, into a multisampled texture resolved into the surface texture).
//! The adapter (one that can present to the window's surface), the device and the
//! screenshot readback come from [`slider_render::device`], as for off-screen rendering.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use winit::application::ApplicationHandler;
use winit::dpi::{LogicalSize, PhysicalSize};
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key as WKey, ModifiersState, NamedKey};
use winit::window::{Window, WindowId};

use super::camera::{Layout, ViewCamera, px_to_world};
use super::chrome::{self, ChromeInput, Timeline};
use super::input::{Command, Key, KeyPress, command_for};
use super::playback::{Playback, push_impulse};
use super::scopes_ui::{self, UiAction, UiState, WindowLayout};
use super::script::{Action, Button, Script, When};
use super::{FpsReport, Msaa, ViewConfig, ViewReport, ViewerError};
use slider_render::device::{
    AdapterSummary, Gpu, GpuError, GpuRequest, create_instance, read_texture, request_gpu,
};
use slider_render::egui;
use slider_render::egui_wgpu;
use slider_render::frame::{
    Colours, FrameDesc, Layers, Overlay, PayloadShape, RenderOptions, SceneStatic, body_to_world,
};
use slider_render::gpu::Renderer;
use slider_render::layered::Blit;
use slider_render::panels::{self, PanelRenderer, PanelsError};
use slider_render::replay::Replay;
use slider_render::video::write_png;

/// Compute a frame may spend on live ticks before it draws what it has (the view then
/// waits for the simulation; nothing is skipped).
const TICK_BUDGET: Duration = Duration::from_millis(10);
/// How long a message stays on screen.
const MESSAGE_FOR: Duration = Duration::from_secs(4);
/// Zoom of `--follow` (m per px): about 2.5 m across a 1280 px window.
const FOLLOW_M_PER_PX: f64 = 0.002;
/// The push button of the scene+scopes window: this impulse (N s, world frame) at the
/// body origin, half the largest push a drag gives.
const PANEL_PUSH_N_S: [f64; 2] = [0.125, 0.0];
/// Grace around the footprint for starting a push (m).
const PUSH_GRACE_M: f64 = 0.02;

struct Gfx {
    // Drop order: surface before the window it draws into.
    surface: wgpu::Surface<'static>,
    window: Arc<Window>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    samples: u32,
    msaa: Option<wgpu::TextureView>,
    /// The adapter renders the surface format with 4x MSAA.
    msaa4: bool,
    /// A 4x renderer for screenshots when the window draws with 1x.
    shot_renderer: Option<Renderer>,
    adapter: AdapterSummary,
    /// The device as the renderer's panels take it.
    gpu: Gpu,
    /// The egui window of the scene+scopes layout (`None`: the scene layout).
    ui: Option<UiGfx>,
}

/// The scene+scopes window: its egui context and renderer (for the surface's format),
/// the panel frame drawn off-screen at the central area's size and the blit that lays it
/// into the surface, pointer events not yet given to egui, and the last window drawn
/// (for `s`).
struct UiGfx {
    ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
    panels: Option<PanelRenderer>,
    /// Lays the panel frame into a target whose format it does not share.
    blit: Blit,
    /// The surface takes copies and has the panels' format (`Bgra8Unorm` or
    /// `Rgba8Unorm`), so the panel frame is made in it and copied in, not blitted.
    copy_frame: bool,
    /// Samples of the panel frame's scene (`--msaa`; `auto`: 4 on a GPU, 1 on a software
    /// adapter).
    panel_samples: u32,
    events: Vec<egui::Event>,
    inspector: bool,
    rows_seen: usize,
    win: Option<WindowLayout>,
    last: Option<(Vec<egui::ClippedPrimitive>, egui_wgpu::ScreenDescriptor)>,
}

/// The scene+scopes window into `target` (the surface, or a screenshot texture of its
/// size and format): cleared to the panels' background, the panel frame laid into
/// `win.frame` (copied when it is in the target's format, which costs a software
/// rasteriser nothing per pixel; otherwise drawn one texel a pixel by the blit, not as an
/// egui image, whose shader costs several times more), then egui's pass of `prims` (bar,
/// inspector, help) over it.
#[allow(clippy::too_many_arguments)]
fn compose_window(
    ui: &mut UiGfx,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    target: &wgpu::Texture,
    win: &WindowLayout,
    prims: &[egui::ClippedPrimitive],
    screen: &egui_wgpu::ScreenDescriptor,
) {
    let view = &target.create_view(&Default::default());
    let _callbacks = ui
        .renderer
        .update_buffers(device, queue, encoder, prims, screen);
    let bg = slider_render::scopes::PANEL_BG.to_normalized_gamma_f32();
    let pass = |encoder: &mut wgpu::CommandEncoder, load| {
        encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("slider viewer egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load,
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime()
    };
    drop(pass(
        encoder,
        wgpu::LoadOp::Clear(wgpu::Color {
            r: f64::from(bg[0]),
            g: f64::from(bg[1]),
            b: f64::from(bg[2]),
            a: 1.0,
        }),
    ));
    if let Some(p) = ui.panels.as_ref().filter(|p| p.format() == target.format()) {
        let origin = [
            win.frame.min.x.max(0.0) as u32,
            win.frame.min.y.max(0.0) as u32,
        ];
        let size = target.size();
        let width = p.layout.width_px.min(size.width.saturating_sub(origin[0]));
        let height = p
            .layout
            .height_px
            .min(size.height.saturating_sub(origin[1]));
        if width > 0 && height > 0 {
            encoder.copy_texture_to_texture(
                p.output_texture().as_image_copy(),
                wgpu::TexelCopyTextureInfo {
                    texture: target,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: origin[0],
                        y: origin[1],
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        }
    } else if let Some(p) = &ui.panels {
        let (fw, fh) = (p.layout.width_px, p.layout.height_px);
        ui.blit.encode(
            device,
            queue,
            encoder,
            p.output_view(),
            [fw, fh],
            view,
            screen.size_in_pixels,
            [
                win.frame.min.x.max(0.0) as u32,
                win.frame.min.y.max(0.0) as u32,
            ],
        );
    }
    let mut egui_pass = pass(encoder, wgpu::LoadOp::Load);
    ui.renderer.render(&mut egui_pass, prims, screen);
}

enum Drag {
    Pan {
        last_px: [f64; 2],
    },
    Scrub {
        was_playing: bool,
    },
    /// Seeking along a scope or the timeline of the scene+scopes window.
    Seek {
        was_playing: bool,
    },
    Push {
        from_px: [f64; 2],
        point_in_body_m: [f64; 2],
    },
    /// A push on free payload `k`, from a point of it (m, its own frame).
    PushFree {
        from_px: [f64; 2],
        k: usize,
        point_in_payload_m: [f64; 2],
    },
}

struct App<'a> {
    cfg: &'a ViewConfig,
    playback: Playback,
    /// Runs overlaid on the main one (`--runs`).
    others: Vec<Replay>,
    script: Vec<super::script::Event>,
    next_event: usize,
    end_events: Vec<super::script::Event>,
    end_fired: bool,
    gfx: Option<Gfx>,
    camera: ViewCamera,
    layers: Layers,
    help: bool,
    cursor_px: [f64; 2],
    modifiers: ModifiersState,
    drag: Option<Drag>,
    message: Option<(String, bool, Instant)>,
    pending_shots: Vec<bool>,
    quit: bool,
    fatal: Option<ViewerError>,
    first_frame: Option<Instant>,
    last_frame: Option<Instant>,
    /// The last frame was drawn while playing (so the next one continues its clock).
    last_playing: bool,
    /// One refresh of the display (60 Hz when it does not say).
    frame_period: Duration,
    /// When the next paced frame is due (a fixed schedule, so the mean rate holds).
    next_due: Option<Instant>,
    intervals_s: Vec<f64>,
    frames: u64,
    screenshots: Vec<PathBuf>,
}

/// Opens the window and runs until quit; the live run is saved and the report made.
pub(super) fn run(
    cfg: &ViewConfig,
    playback: Playback,
    script: Script,
    others: Vec<Replay>,
) -> Result<ViewReport, ViewerError> {
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let (end_events, script): (Vec<_>, Vec<_>) =
        script.events.into_iter().partition(|e| e.when == When::End);
    let mut app = App {
        cfg,
        playback,
        others,
        script,
        next_event: 0,
        end_events,
        end_fired: false,
        gfx: None,
        camera: if cfg.follow {
            ViewCamera {
                mode: super::camera::Mode::Follow {
                    metres_per_px: FOLLOW_M_PER_PX,
                },
            }
        } else {
            ViewCamera::default()
        },
        layers: Layers::default(),
        help: false,
        cursor_px: [0.0, 0.0],
        modifiers: ModifiersState::empty(),
        drag: None,
        message: None,
        pending_shots: Vec::new(),
        quit: false,
        fatal: None,
        first_frame: None,
        last_frame: None,
        last_playing: false,
        frame_period: Duration::from_secs_f64(1.0 / 60.0),
        next_due: None,
        intervals_s: Vec::new(),
        frames: 0,
        screenshots: Vec::new(),
    };
    app.playback.set_speed(cfg.speed);
    app.playback.set_playing(!cfg.paused);
    let run = event_loop.run_app(&mut app);
    // Save the live run whatever happened to the window later, once it was shown.
    let saved = if app.first_frame.is_some() {
        app.playback.save_live()
    } else {
        Ok(None)
    };
    for n in app.playback.take_notices() {
        eprintln!("{n}");
    }
    match saved {
        Ok(Some(msg)) => eprintln!("{msg}"),
        Ok(None) => {}
        Err(e) => {
            if app.fatal.is_none() {
                app.fatal = Some(ViewerError::Session(e));
            }
        }
    }
    if let Some(e) = app.fatal.take() {
        return Err(e);
    }
    run.map_err(ViewerError::EventLoop)?;
    let gfx = app.gfx.as_ref();
    Ok(ViewReport {
        fps: FpsReport::from_intervals(&app.intervals_s, app.frames),
        adapter: gfx.map(|g| g.adapter.to_string()).unwrap_or_default(),
        size_px: gfx
            .map(|g| (g.config.width, g.config.height))
            .unwrap_or((0, 0)),
        samples: gfx.map_or(0, |g| g.samples),
        present_mode: gfx
            .map(|g| format!("{:?}", g.config.present_mode))
            .unwrap_or_default(),
        screenshots: app.screenshots,
        live_dir: app.playback.live_out_dir().map(Path::to_path_buf),
    })
}

impl Gfx {
    fn new(
        event_loop: &ActiveEventLoop,
        window: Arc<Window>,
        cfg: &ViewConfig,
    ) -> Result<Self, ViewerError> {
        let req = GpuRequest::from_env()?;
        let backends = req.resolved_backends()?;
        let instance = create_instance(backends, Some(Box::new(event_loop.owned_display_handle())));
        let surface = instance
            .create_surface(window.clone())
            .map_err(ViewerError::Surface)?;
        let chosen = request_gpu(&instance, &req, Some(&surface))?;
        let caps = surface.get_capabilities(&chosen.wgpu_adapter);
        // A non-sRGB 8-bit format first: blending then happens on sRGB values exactly as
        // in the off-screen Rgba8Unorm target, so the window shows the same pixels.
        let format = [
            wgpu::TextureFormat::Bgra8Unorm,
            wgpu::TextureFormat::Rgba8Unorm,
        ]
        .into_iter()
        .find(|f| caps.formats.contains(f))
        .or_else(|| caps.formats.first().copied())
        .ok_or_else(|| ViewerError::NoSurfaceFormat(chosen.adapter.to_string()))?;
        let msaa4 = chosen.supports_msaa4(format);
        let gpu = chosen.clone();
        let Gpu {
            device,
            queue,
            adapter: info,
            ..
        } = chosen;
        let present_mode = if cfg.vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        };
        let alpha_mode = if caps.alpha_modes.contains(&wgpu::CompositeAlphaMode::Opaque) {
            wgpu::CompositeAlphaMode::Opaque
        } else {
            wgpu::CompositeAlphaMode::Auto
        };
        let size = window.inner_size();
        // The scene+scopes window copies its panel frame into the surface when the
        // surface takes copies in a format the panels can be made in.
        let copy_frame = caps.usages.contains(wgpu::TextureUsages::COPY_DST)
            && matches!(
                format,
                wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
            );
        let config = wgpu::SurfaceConfiguration {
            usage: if copy_frame {
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_DST
            } else {
                wgpu::TextureUsages::RENDER_ATTACHMENT
            },
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
        };
        surface.configure(&device, &config);
        let software = info.device_type == wgpu::DeviceType::Cpu;
        let samples = match cfg.msaa {
            Msaa::Auto if msaa4 && !software => 4,
            Msaa::Samples(4) if msaa4 => 4,
            _ => 1,
        };
        let renderer = Renderer::new(&device, &queue, format, samples)?;
        let ui = (cfg.layout == panels::Layout::SceneScopes).then(|| UiGfx {
            ctx: panels::new_egui_context(),
            renderer: egui_wgpu::Renderer::new(&device, format, panels::egui_renderer_options()),
            panels: None,
            blit: Blit::new(&device, format),
            copy_frame,
            // `--msaa`'s rule for the window, applied to the panel frame's scene: `auto` is
            // 4 on a GPU and 1 on a software adapter, where the multisampled changing part
            // (the whole trail late in a run) costs a fifth of the frame rate.
            panel_samples: match cfg.msaa {
                Msaa::Samples(1) => 1,
                Msaa::Auto if software => 1,
                _ if gpu.msaa4 => 4,
                _ => 1,
            },
            events: Vec::new(),
            inspector: false,
            rows_seen: 0,
            win: None,
            last: None,
        });
        let mut g = Self {
            surface,
            window,
            device,
            queue,
            config,
            renderer,
            samples,
            msaa: None,
            msaa4,
            shot_renderer: None,
            adapter: info,
            gpu,
            ui,
        };
        g.make_msaa();
        Ok(g)
    }

    /// The scene+scopes window: the panel frame off-screen at the central area's size
    /// (remade when that changes; its scopes refreshed as a live run grows), then the
    /// egui window over it into the surface. Returns whether a frame was presented and
    /// what the clicks asked for.
    fn draw_panels(
        &mut self,
        replay: &Replay,
        others: &[Replay],
        span_s: (f64, f64),
        st: &mut UiState,
        help: &[(&str, &str)],
    ) -> Result<(bool, Vec<UiAction>), ViewerError> {
        use wgpu::CurrentSurfaceTexture as C;
        let (w, h) = (self.config.width, self.config.height);
        let ui = self.ui.as_mut().expect("the scene+scopes layout");
        let all: Vec<&Replay> = std::iter::once(replay).chain(others).collect();
        let win = WindowLayout::new(w, h, ui.inspector, st.live, st.live_payloads.len());
        let (fw, fh) = win.frame_size_px();
        let same = ui
            .panels
            .as_ref()
            .is_some_and(|p| (p.layout.width_px, p.layout.height_px) == (fw, fh));
        if !same {
            let opts = RenderOptions {
                width: fw,
                height: fh,
                samples: ui.panel_samples,
                ..RenderOptions::default()
            };
            let format = if ui.copy_frame {
                self.config.format
            } else {
                slider_render::offscreen::OffscreenTarget::FORMAT
            };
            ui.panels = match PanelRenderer::with_format(&self.gpu, &opts, &all, format) {
                Ok(p) => Some(p),
                Err(PanelsError::TooSmall { .. } | PanelsError::NoRows) => None,
                Err(e) => return Err(e.into()),
            };
            ui.rows_seen = replay.records.len();
        }
        if let Some(p) = ui.panels.as_mut() {
            if replay.records.len() != ui.rows_seen {
                p.refresh_scopes(&all, Some(span_s));
                ui.rows_seen = replay.records.len();
            }
            st.events = p
                .scopes
                .runs
                .first()
                .map(|r| {
                    r.events
                        .iter()
                        .map(|e| (e.t_s, e.phase, e.attached))
                        .collect()
                })
                .unwrap_or_default();
        }
        let (texture, suboptimal) = match self.surface.get_current_texture() {
            C::Success(t) => (t, false),
            C::Suboptimal(t) => (t, true),
            C::Timeout | C::Occluded => return Ok((false, Vec::new())),
            C::Outdated | C::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok((false, Vec::new()));
            }
            C::Validation => return Err(ViewerError::SurfaceValidation),
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider viewer panels"),
            });
        if let Some(p) = ui.panels.as_mut() {
            p.encode_frame(&self.gpu, &mut encoder, &all, st.t_s)?;
        }
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(w as f32, h as f32),
            )),
            max_texture_side: Some(self.device.limits().max_texture_dimension_2d as usize),
            events: std::mem::take(&mut ui.events),
            ..Default::default()
        };
        let mut actions = Vec::new();
        let mut full = ui.ctx.run_ui(input, |eui| {
            actions = scopes_ui::window_ui(eui, &win, st, help);
        });
        let mut textures_delta = std::mem::take(&mut full.textures_delta);
        for (id, deltas) in &textures_delta.set {
            for d in deltas.iter() {
                ui.renderer
                    .update_texture(&self.device, &self.queue, *id, d);
            }
        }
        let prims = ui.ctx.tessellate(full.shapes, full.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: 1.0,
        };
        compose_window(
            ui,
            &self.device,
            &self.queue,
            &mut encoder,
            &texture.texture,
            &win,
            &prims,
            &screen,
        );
        for id in &textures_delta.free {
            ui.renderer.free_texture(id);
        }
        // Applied above; clearing says so (a dropped delta with entries panics).
        textures_delta.clear();
        self.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        self.queue.present(texture);
        if suboptimal {
            self.surface.configure(&self.device, &self.config);
        }
        ui.last = Some((prims, screen));
        ui.win = Some(win);
        Ok((true, actions))
    }

    /// A screenshot of the scene+scopes window: `clean`, the panel frame alone (read
    /// back from its off-screen texture, the bytes `slider-twin render` makes at that
    /// size); otherwise the last window drawn again into a texture of the surface's
    /// format and read back.
    fn capture_panels(
        &mut self,
        replay: &Replay,
        others: &[Replay],
        t_s: f64,
        clean: bool,
    ) -> Result<(u32, u32, Vec<u8>), ScreenshotError> {
        // Screenshots are 4x, like the off-screen renderer's pictures: a window that draws
        // its panel frame with 1x (`auto` on a software adapter) takes them with a 4x panel
        // renderer of the same size, format and time axis, made for the shot.
        let ui = self.ui.as_mut().expect("the scene+scopes layout");
        let window_panels = if ui.panel_samples == 1 && self.gpu.msaa4 {
            let p = ui.panels.as_ref().ok_or(ScreenshotError::NoFrame)?;
            let all: Vec<&Replay> = std::iter::once(replay).chain(others).collect();
            let opts = RenderOptions {
                width: p.layout.width_px,
                height: p.layout.height_px,
                samples: 4,
                ..RenderOptions::default()
            };
            let mut shot = PanelRenderer::with_format(&self.gpu, &opts, &all, p.format())?;
            (shot.scopes.t0_s, shot.scopes.t1_s) = (p.scopes.t0_s, p.scopes.t1_s);
            ui.panels.replace(shot)
        } else {
            None
        };
        let r = self.capture_panels_as_drawn(replay, others, t_s, clean);
        if let Some(p) = window_panels {
            self.ui.as_mut().expect("the scene+scopes layout").panels = Some(p);
        }
        r
    }

    /// [`Self::capture_panels`] with the panel renderer the window has now.
    fn capture_panels_as_drawn(
        &mut self,
        replay: &Replay,
        others: &[Replay],
        t_s: f64,
        clean: bool,
    ) -> Result<(u32, u32, Vec<u8>), ScreenshotError> {
        let ui = self.ui.as_mut().expect("the scene+scopes layout");
        if clean {
            let p = ui.panels.as_mut().ok_or(ScreenshotError::NoFrame)?;
            let mut buf = Vec::new();
            let all: Vec<&Replay> = std::iter::once(replay).chain(others).collect();
            p.render_rgba(&self.gpu, &all, t_s, &mut buf)?;
            if p.format() == wgpu::TextureFormat::Bgra8Unorm {
                for px in buf.chunks_exact_mut(4) {
                    px.swap(0, 2);
                }
            }
            return Ok((p.layout.width_px, p.layout.height_px, buf));
        }
        let (prims, screen) = ui.last.as_ref().ok_or(ScreenshotError::NoFrame)?;
        let [w, h] = screen.size_in_pixels;
        let format = self.config.format;
        use wgpu::TextureFormat as F;
        if !matches!(
            format,
            F::Bgra8Unorm | F::Bgra8UnormSrgb | F::Rgba8Unorm | F::Rgba8UnormSrgb
        ) {
            return Err(ScreenshotError::Format(format));
        }
        let tex = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("slider viewer window screenshot"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider viewer window screenshot"),
            });
        let (prims, screen) = (prims.clone(), *screen);
        let win = ui.win.clone().ok_or(ScreenshotError::NoFrame)?;
        if let Some(p) = ui.panels.as_mut() {
            let all: Vec<&Replay> = std::iter::once(replay).chain(others).collect();
            p.encode_frame(&self.gpu, &mut encoder, &all, t_s)?;
        }
        compose_window(
            ui,
            &self.device,
            &self.queue,
            &mut encoder,
            &tex,
            &win,
            &prims,
            &screen,
        );
        self.queue.submit([encoder.finish()]);
        let mut out = read_texture(&self.device, &self.queue, &tex)?;
        let bgra = matches!(format.remove_srgb_suffix(), wgpu::TextureFormat::Bgra8Unorm);
        for px in out.chunks_exact_mut(4) {
            if bgra {
                px.swap(0, 2);
            }
            px[3] = 255;
        }
        Ok((w, h, out))
    }

    fn make_msaa(&mut self) {
        self.msaa = (self.samples > 1).then(|| {
            self.device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("slider viewer msaa"),
                    size: wgpu::Extent3d {
                        width: self.config.width,
                        height: self.config.height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: self.samples,
                    dimension: wgpu::TextureDimension::D2,
                    format: self.config.format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        });
    }

    fn resize(&mut self, size: PhysicalSize<u32>) {
        if size.width == 0 || size.height == 0 {
            return;
        }
        if (size.width, size.height) != (self.config.width, self.config.height) {
            self.config.width = size.width;
            self.config.height = size.height;
            self.surface.configure(&self.device, &self.config);
            self.make_msaa();
        }
    }

    /// Draws into the window and presents; false when no frame could be had this time.
    fn draw(
        &mut self,
        scene: &slider_render::frame::SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        overlay: &Overlay,
    ) -> Result<bool, ViewerError> {
        use wgpu::CurrentSurfaceTexture as C;
        let (texture, suboptimal) = match self.surface.get_current_texture() {
            C::Success(t) => (t, false),
            C::Suboptimal(t) => (t, true),
            C::Timeout | C::Occluded => return Ok(false),
            C::Outdated | C::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok(false);
            }
            C::Validation => {
                return Err(ViewerError::SurfaceValidation);
            }
        };
        let view = texture.texture.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider viewer frame"),
            });
        let res = match &self.msaa {
            Some(msaa) => self.renderer.draw_overlaid(
                &mut encoder,
                msaa,
                Some(&view),
                scene,
                frame,
                opts,
                overlay,
            ),
            None => {
                self.renderer
                    .draw_overlaid(&mut encoder, &view, None, scene, frame, opts, overlay)
            }
        };
        res?;
        self.queue.submit([encoder.finish()]);
        self.window.pre_present_notify();
        self.queue.present(texture);
        if suboptimal {
            self.surface.configure(&self.device, &self.config);
        }
        Ok(true)
    }

    /// Draws the frame once more into a texture of the window's size and format and
    /// reads it back as RGBA8 (what the window shows, or the bare frame with an empty
    /// overlay).
    fn capture(
        &mut self,
        scene: &slider_render::frame::SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        overlay: &Overlay,
    ) -> Result<(u32, u32, Vec<u8>), ScreenshotError> {
        let (w, h) = (self.config.width, self.config.height);
        let format = self.config.format;
        use wgpu::TextureFormat as F;
        if !matches!(
            format,
            F::Bgra8Unorm | F::Bgra8UnormSrgb | F::Rgba8Unorm | F::Rgba8UnormSrgb
        ) {
            return Err(ScreenshotError::Format(format));
        }
        let tex_desc = wgpu::TextureDescriptor {
            label: Some("slider viewer screenshot"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        };
        let tex = self.device.create_texture(&tex_desc);
        let view = tex.create_view(&Default::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider viewer screenshot"),
            });
        if self.samples == 1 && self.msaa4 {
            // Screenshots are 4x, like the off-screen renderer's pictures.
            if self.shot_renderer.is_none() {
                let r = Renderer::new(&self.device, &self.queue, format, 4)?;
                self.shot_renderer = Some(r);
            }
            let msaa = self
                .device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("slider viewer screenshot msaa"),
                    sample_count: 4,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    ..tex_desc
                })
                .create_view(&Default::default());
            let opts = RenderOptions {
                samples: 4,
                ..*opts
            };
            let r = self.shot_renderer.as_mut().expect("made above");
            r.draw_overlaid(
                &mut encoder,
                &msaa,
                Some(&view),
                scene,
                frame,
                &opts,
                overlay,
            )
        } else {
            match &self.msaa {
                Some(msaa) => self.renderer.draw_overlaid(
                    &mut encoder,
                    msaa,
                    Some(&view),
                    scene,
                    frame,
                    opts,
                    overlay,
                ),
                None => self.renderer.draw_overlaid(
                    &mut encoder,
                    &view,
                    None,
                    scene,
                    frame,
                    opts,
                    overlay,
                ),
            }
        }?;
        self.queue.submit([encoder.finish()]);
        let mut out = read_texture(&self.device, &self.queue, &tex)?;
        let bgra = matches!(format.remove_srgb_suffix(), wgpu::TextureFormat::Bgra8Unorm);
        for px in out.chunks_exact_mut(4) {
            if bgra {
                px.swap(0, 2);
            }
            // The window is opaque.
            px[3] = 255;
        }
        Ok((w, h, out))
    }
}

/// Why a screenshot could not be taken or saved.
#[derive(Debug, thiserror::Error)]
enum ScreenshotError {
    #[error("screenshots need an 8-bit RGBA or BGRA window, this one is {0:?}")]
    Format(wgpu::TextureFormat),
    #[error(transparent)]
    Render(#[from] slider_render::RenderError),
    #[error(transparent)]
    Readback(#[from] GpuError),
    #[error("cannot create {}: {source}", dir.display())]
    CreateDir {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Png(#[from] slider_render::VideoError),
    #[error(transparent)]
    Panels(#[from] PanelsError),
    #[error("no frame drawn yet")]
    NoFrame,
}

/// The free payload drawn under the world point `p` (m) in `frame`, with `p` in its own
/// frame (m); within [`PUSH_GRACE_M`] of its outline counts.
fn free_payload_at(
    scene: &SceneStatic,
    frame: &FrameDesc,
    p: [f64; 2],
) -> Option<(usize, [f64; 2])> {
    frame.contact.free_payloads.iter().find_map(|d| {
        let [x, y, th] = d.pose_in_world;
        let (s, c) = th.sin_cos();
        let v = [p[0] - x, p[1] - y];
        let local = [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
        let inside = match scene.contact.free_payloads[d.index].shape {
            PayloadShape::Box { size_m } => {
                local[0].abs() <= 0.5 * size_m[0] + PUSH_GRACE_M
                    && local[1].abs() <= 0.5 * size_m[1] + PUSH_GRACE_M
            }
            PayloadShape::Disk { radius_m } => local[0].hypot(local[1]) <= radius_m + PUSH_GRACE_M,
        };
        inside.then_some((d.index, local))
    })
}

fn key_of(key: &WKey) -> Option<Key> {
    Some(match key {
        WKey::Named(n) => match n {
            NamedKey::Space => Key::Space,
            NamedKey::ArrowLeft => Key::Left,
            NamedKey::ArrowRight => Key::Right,
            NamedKey::ArrowUp => Key::Up,
            NamedKey::ArrowDown => Key::Down,
            NamedKey::Home => Key::Home,
            NamedKey::End => Key::End,
            NamedKey::Escape => Key::Escape,
            NamedKey::PageUp => Key::PageUp,
            NamedKey::PageDown => Key::PageDown,
            _ => return None,
        },
        WKey::Character(s) => {
            let mut cs = s.chars();
            match (cs.next(), cs.next()) {
                (Some(' '), None) => Key::Space,
                (Some(c), None) => Key::Char(c),
                _ => return None,
            }
        }
        _ => return None,
    })
}

/// A file name part from free text.
fn file_part(s: &str) -> String {
    let t: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if t.is_empty() { "run".into() } else { t }
}

impl App<'_> {
    fn layout(&self) -> Layout {
        match &self.gfx {
            Some(g) => Layout::new(g.config.width, g.config.height, g.window.scale_factor()),
            None => Layout::new(self.cfg.size.0, self.cfg.size.1, 1.0),
        }
    }

    /// A message on stderr and on screen.
    fn say(&mut self, msg: impl Into<String>, warn: bool) {
        let msg = msg.into();
        self.say_short(msg.clone(), msg, warn);
    }

    /// `full` on stderr, `short` on screen.
    fn say_short(&mut self, full: String, short: String, warn: bool) {
        eprintln!("{full}");
        self.message = Some((short, warn, Instant::now()));
        self.redraw();
    }

    fn redraw(&self) {
        if let Some(g) = &self.gfx {
            g.window.request_redraw();
        }
    }

    fn slider_pos(&self) -> [f64; 2] {
        self.playback
            .frame()
            .map(|f| [f.pose_in_world[0], f.pose_in_world[1]])
            .unwrap_or([0.0, 0.0])
    }

    fn command(&mut self, c: Command, event_loop: &ActiveEventLoop) {
        let budget = TICK_BUDGET * 10;
        let layout = self.layout();
        let pos = self.slider_pos();
        match c {
            Command::TogglePlay => self.playback.toggle_play(),
            Command::StepForward => self.playback.step(true),
            Command::StepBack => self.playback.step(false),
            Command::JumpForward => self.playback.jump(1.0, budget),
            Command::JumpBack => self.playback.jump(-1.0, budget),
            Command::ToStart => self.playback.to_start(),
            Command::ToEnd => self.playback.to_end(),
            Command::Faster => self.playback.faster(),
            Command::Slower => self.playback.slower(),
            Command::RealTime => self.playback.set_speed(1.0),
            Command::Restart => {
                if let Err(e) = self.playback.restart() {
                    self.say(format!("restart failed: {e}"), true);
                } else {
                    self.end_fired = false;
                    let what = if self.playback.is_live() {
                        "live run restarted"
                    } else {
                        "back to the start"
                    };
                    self.say(what, false);
                }
            }
            Command::ToggleTrail => self.layers.trail = !self.layers.trail,
            Command::ToggleBounds => self.layers.bounds = !self.layers.bounds,
            Command::TogglePlumes => self.layers.plumes = !self.layers.plumes,
            Command::ToggleGrid => self.layers.grid = !self.layers.grid,
            Command::ToggleHud => self.layers.hud = !self.layers.hud,
            Command::ToggleHelp => self.help = !self.help,
            Command::ToggleFollow => {
                let scene = self.playback.scene().clone();
                self.camera.toggle_follow(&scene, &layout, pos);
            }
            Command::FitCamera => self.camera = ViewCamera::default(),
            Command::ZoomIn | Command::ZoomOut => {
                let scene = self.playback.scene().clone();
                let lines = if c == Command::ZoomIn { 2.0 } else { -2.0 };
                let centre = [
                    0.5 * f64::from(layout.width_px),
                    0.5 * (f64::from(layout.height_px) - layout.bar_height_px()),
                ];
                self.camera.zoom(&scene, &layout, pos, lines, centre);
            }
            Command::Screenshot { clean } => self.pending_shots.push(clean),
            Command::TogglePayload(i) => match self.playback.toggle_payload(i) {
                Ok(m) => self.say(m, false),
                Err(e) => self.say(e.to_string(), true),
            },
            Command::ReleaseLatch => match self.playback.release_latch() {
                Ok(m) => self.say(m, false),
                Err(e) => self.say(e.to_string(), true),
            },
            Command::Quit => {
                self.quit = true;
                if self.pending_shots.is_empty() {
                    event_loop.exit();
                }
            }
        }
        self.redraw();
    }

    fn key(&mut self, k: KeyPress, event_loop: &ActiveEventLoop) {
        if let Some(c) = command_for(k) {
            self.command(c, event_loop);
        }
    }

    fn cursor_moved(&mut self, p: [f64; 2]) {
        self.cursor_px = p;
        if let Some(ui) = self.gfx.as_mut().and_then(|g| g.ui.as_mut()) {
            ui.events.push(egui::Event::PointerMoved(egui::pos2(
                p[0] as f32,
                p[1] as f32,
            )));
            if matches!(self.drag, Some(Drag::Seek { .. }))
                && let Some(t) = self.panels_seek_target(p)
            {
                self.playback.seek(t);
            }
            self.redraw();
            return;
        }
        let layout = self.layout();
        match &mut self.drag {
            Some(Drag::Pan { last_px }) => {
                let d = [p[0] - last_px[0], p[1] - last_px[1]];
                *last_px = p;
                let scene = self.playback.scene().clone();
                let pos = self.slider_pos();
                self.camera.pan(&scene, &layout, pos, d);
            }
            Some(Drag::Scrub { .. }) => {
                let tl = Timeline::new(&layout);
                let span = self.playback.span();
                self.playback.seek(tl.time_at(p[0], span));
            }
            Some(Drag::Push { .. } | Drag::PushFree { .. } | Drag::Seek { .. }) => {}
            None => return,
        }
        self.redraw();
    }

    /// The time a click at `p` seeks to in the scene+scopes window (on a scope or the
    /// timeline), if any.
    fn panels_seek_target(&self, p: [f64; 2]) -> Option<f64> {
        let ui = self.gfx.as_ref()?.ui.as_ref()?;
        let win = ui.win.as_ref()?;
        let panels = ui.panels.as_ref()?;
        scopes_ui::seek_target(
            win,
            &panels.layout,
            (panels.scopes.t0_s, panels.scopes.t1_s),
            self.playback.span(),
            p,
        )
    }

    /// A button in the scene+scopes window: to egui (its buttons), and a left press on a
    /// scope or the timeline seeks (and drags seek on).
    fn button_panels(&mut self, b: Button, pressed: bool) {
        let p = self.cursor_px;
        if let Some(ui) = self.gfx.as_mut().and_then(|g| g.ui.as_mut()) {
            ui.events.push(egui::Event::PointerButton {
                pos: egui::pos2(p[0] as f32, p[1] as f32),
                button: match b {
                    Button::Left => egui::PointerButton::Primary,
                    Button::Right => egui::PointerButton::Secondary,
                },
                pressed,
                modifiers: egui::Modifiers::default(),
            });
        }
        match (b, pressed) {
            (Button::Left, true) => {
                if let Some(t) = self.panels_seek_target(p) {
                    let was_playing = self.playback.playing();
                    self.playback.set_playing(false);
                    self.playback.seek(t);
                    self.drag = Some(Drag::Seek { was_playing });
                }
            }
            (Button::Left, false) => {
                if let Some(Drag::Seek { was_playing }) = self.drag.take() {
                    self.playback.set_playing(was_playing);
                }
            }
            _ => {}
        }
        self.redraw();
    }

    fn button(&mut self, b: Button, pressed: bool) {
        if self.gfx.as_ref().is_some_and(|g| g.ui.is_some()) {
            self.button_panels(b, pressed);
            return;
        }
        let layout = self.layout();
        let tl = Timeline::new(&layout);
        match (b, pressed) {
            (Button::Left, true) => {
                if tl.contains(self.cursor_px) {
                    let was_playing = self.playback.playing();
                    self.playback.set_playing(false);
                    let span = self.playback.span();
                    self.playback.seek(tl.time_at(self.cursor_px[0], span));
                    self.drag = Some(Drag::Scrub { was_playing });
                } else {
                    self.drag = Some(Drag::Pan {
                        last_px: self.cursor_px,
                    });
                }
            }
            (Button::Left, false) => {
                if let Some(Drag::Scrub { was_playing }) = self.drag {
                    self.playback.set_playing(was_playing);
                }
                if matches!(self.drag, Some(Drag::Scrub { .. } | Drag::Pan { .. })) {
                    self.drag = None;
                }
            }
            (Button::Right, true) => {
                if !self.playback.is_live() {
                    self.say("pushes act on live runs only (this is a replay)", true);
                    return;
                }
                let Some(frame) = self.playback.frame() else {
                    return;
                };
                let scene = self.playback.scene().clone();
                let pose = frame.pose_in_world;
                let view = self.camera.view(&scene, &layout, [pose[0], pose[1]]);
                let p = px_to_world(&view, self.cursor_px);
                let (s, c) = pose[2].sin_cos();
                let d = [p[0] - pose[0], p[1] - pose[1]];
                let body = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
                let [hx, hy] = [0.5 * scene.footprint_m[0], 0.5 * scene.footprint_m[1]];
                // A free payload under the cursor is pushed rather than the Slider.
                if let Some((k, local)) = free_payload_at(&scene, &frame, p) {
                    self.drag = Some(Drag::PushFree {
                        from_px: self.cursor_px,
                        k,
                        point_in_payload_m: local,
                    });
                } else if body[0].abs() <= hx + PUSH_GRACE_M && body[1].abs() <= hy + PUSH_GRACE_M {
                    self.drag = Some(Drag::Push {
                        from_px: self.cursor_px,
                        point_in_body_m: body,
                    });
                } else {
                    self.say("right-drag from a point of the Slider to push it", true);
                }
            }
            (Button::Right, false) => match self.drag.take() {
                Some(Drag::Push {
                    from_px,
                    point_in_body_m,
                }) => {
                    let impulse = push_impulse(self.drag_in_world(from_px));
                    match self.playback.push(impulse, point_in_body_m) {
                        Ok(m) => self.say(m, false),
                        Err(e) => self.say(e.to_string(), true),
                    }
                }
                Some(Drag::PushFree {
                    from_px,
                    k,
                    point_in_payload_m,
                }) => {
                    let impulse = push_impulse(self.drag_in_world(from_px));
                    let Some(pose) = self.playback.free_payload_now(k) else {
                        return;
                    };
                    let at = body_to_world(pose, point_in_payload_m);
                    match self.playback.push_free_payload(k, impulse, at) {
                        Ok(m) => self.say(m, false),
                        Err(e) => self.say(e.to_string(), true),
                    }
                }
                other => self.drag = other,
            },
        }
        self.redraw();
    }

    /// The drag from `from_px` to the cursor in world metres.
    fn drag_in_world(&self, from_px: [f64; 2]) -> [f64; 2] {
        let layout = self.layout();
        let scene = self.playback.scene();
        let mpp = self
            .camera
            .view(scene, &layout, self.slider_pos())
            .metres_per_px;
        [
            (self.cursor_px[0] - from_px[0]) * mpp,
            -(self.cursor_px[1] - from_px[1]) * mpp,
        ]
    }

    fn wheel(&mut self, lines: f64) {
        if self.gfx.as_ref().is_some_and(|g| g.ui.is_some()) {
            // The panel frame's scene keeps the table fitted.
            return;
        }
        let layout = self.layout();
        let scene = self.playback.scene().clone();
        let pos = self.slider_pos();
        self.camera
            .zoom(&scene, &layout, pos, lines, self.cursor_px);
        self.redraw();
    }

    fn scripted(&mut self, a: &Action, event_loop: &ActiveEventLoop) {
        match *a {
            Action::Key(k) => self.key(k, event_loop),
            Action::Click(p) => {
                self.cursor_moved(p);
                self.button(Button::Left, true);
                self.button(Button::Left, false);
            }
            Action::Drag(b, p0, p1) => {
                self.cursor_moved(p0);
                self.button(b, true);
                self.cursor_moved(p1);
                self.button(b, false);
            }
            Action::Wheel(lines, at) => {
                if let Some(p) = at {
                    self.cursor_moved(p);
                }
                self.wheel(lines);
            }
            Action::Move(p) => self.cursor_moved(p),
            Action::Resize(w, h) => {
                if let Some(g) = &self.gfx {
                    if let Some(size) = g.window.request_inner_size(PhysicalSize::new(w, h)) {
                        let g = self.gfx.as_mut().expect("checked");
                        g.resize(size);
                    }
                    self.redraw();
                }
            }
            Action::Quit => self.command(Command::Quit, event_loop),
        }
    }

    /// Runs the scripted events that are due.
    fn run_script(&mut self, event_loop: &ActiveEventLoop) {
        let Some(t0) = self.first_frame else {
            return;
        };
        let elapsed = t0.elapsed().as_secs_f64();
        while let Some(ev) = self.script.get(self.next_event) {
            match ev.when {
                When::AtS(t) if t <= elapsed => {
                    let a = ev.action.clone();
                    self.next_event += 1;
                    self.scripted(&a, event_loop);
                }
                _ => break,
            }
        }
        if !self.end_fired && self.playback.at_end() {
            self.end_fired = true;
            for a in self
                .end_events
                .iter()
                .map(|e| e.action.clone())
                .collect::<Vec<_>>()
            {
                self.scripted(&a, event_loop);
            }
        }
    }

    fn screenshot_path(&self, clean: bool) -> PathBuf {
        let scene = self.playback.scene();
        let dir = self
            .cfg
            .captures_dir
            .join(file_part(&scene.scenario_name))
            .join("screenshots");
        let stem = format!(
            "{}{}_t{:09.3}s{}",
            file_part(&scene.controller_name.to_lowercase()),
            if self.playback.is_live() { "-live" } else { "" },
            self.playback.t_s(),
            if clean { "_frame" } else { "" }
        );
        let mut path = dir.join(format!("{stem}.png"));
        let mut k = 2;
        while path.exists() {
            path = dir.join(format!("{stem}_{k}.png"));
            k += 1;
        }
        path
    }

    /// [`App::frame_loop`] of the scene+scopes window.
    fn frame_loop_panels(&mut self, event_loop: &ActiveEventLoop, now: Instant, continuous: bool) {
        let status = self.playback.status();
        let live = self.playback.is_live();
        let inspector = self
            .gfx
            .as_ref()
            .and_then(|g| g.ui.as_ref())
            .is_some_and(|u| u.inspector);
        let replay = self.playback.rows();
        let mut st = UiState {
            t_s: status.t_s,
            span_s: status.span_s,
            playing: status.playing,
            speed_label: chrome::speed_label(status.speed),
            live_payloads: if live {
                replay.payload_names()[..replay.scene.payloads.len()].to_vec()
            } else {
                Vec::new()
            },
            live,
            live_docking: live && replay.scene.contact.docking.is_some(),
            help: self.help,
            message: self.message.as_ref().map(|(m, w, _)| (m.clone(), *w)),
            inspector: if inspector {
                scopes_ui::inspector_text(replay, status.t_s)
            } else {
                Vec::new()
            },
            events: Vec::new(),
        };
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        let actions = match gfx.draw_panels(
            self.playback.rows(),
            &self.others,
            status.span_s,
            &mut st,
            super::input::HELP,
        ) {
            Ok((drawn, actions)) => {
                if drawn {
                    self.frames += 1;
                    if let Some(t) = self.last_frame.filter(|_| continuous) {
                        self.intervals_s.push(now.duration_since(t).as_secs_f64());
                    }
                    if self.first_frame.is_none() {
                        self.first_frame = Some(Instant::now());
                    }
                }
                actions
            }
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
                return;
            }
        };
        self.last_frame = Some(now);
        self.last_playing = self.playback.playing();
        let p = self.frame_period.mul_f64(0.98);
        self.next_due = Some(match self.next_due {
            Some(d) if now < d + 4 * p => d + p,
            _ => now + p,
        });
        for a in actions {
            match a {
                UiAction::TogglePlay => self.command(Command::TogglePlay, event_loop),
                UiAction::Faster => self.command(Command::Faster, event_loop),
                UiAction::Slower => self.command(Command::Slower, event_loop),
                UiAction::TogglePayload(i) => self.command(Command::TogglePayload(i), event_loop),
                UiAction::Release => self.command(Command::ReleaseLatch, event_loop),
                UiAction::Push => match self.playback.push(PANEL_PUSH_N_S, [0.0, 0.0]) {
                    Ok(m) => self.say(m, false),
                    Err(e) => self.say(e.to_string(), true),
                },
                UiAction::ToggleInspector => {
                    if let Some(u) = self.gfx.as_mut().and_then(|g| g.ui.as_mut()) {
                        u.inspector = !u.inspector;
                    }
                    self.redraw();
                }
                UiAction::ToggleHelp => self.command(Command::ToggleHelp, event_loop),
            }
        }
        let t = self.playback.t_s();
        for clean in std::mem::take(&mut self.pending_shots) {
            let path = self.screenshot_path(clean);
            let Some(gfx) = self.gfx.as_mut() else {
                break;
            };
            let res = gfx
                .capture_panels(self.playback.rows(), &self.others, t, clean)
                .and_then(|(w, h, rgba)| write_capture(&path, w, h, &rgba));
            match res {
                Ok(()) => {
                    let name = path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    self.say_short(
                        format!("screenshot t = {t:.3} s: {}", path.display()),
                        format!("screenshot {name}"),
                        false,
                    );
                    self.screenshots.push(path);
                }
                Err(e) => self.say(format!("screenshot failed: {e}"), true),
            }
        }
        if self.quit {
            event_loop.exit();
        }
    }

    fn frame_loop(&mut self, event_loop: &ActiveEventLoop) {
        let now = Instant::now();
        // Time runs from the last frame drawn while playing (not from an idle pause).
        let continuous = self.last_playing && self.playback.playing();
        let dt = match self.last_frame {
            Some(t) if continuous => now.duration_since(t).as_secs_f64(),
            _ => 0.0,
        };
        self.playback.advance(dt, TICK_BUDGET);
        for n in self.playback.take_notices() {
            let warn = n.starts_with("error") || n.starts_with("simulation stopped");
            self.say(n, warn);
        }
        if self
            .message
            .as_ref()
            .is_some_and(|m| m.2.elapsed() > MESSAGE_FOR)
        {
            self.message = None;
        }
        let Some(frame) = self.playback.frame() else {
            return;
        };
        if self.gfx.as_ref().is_some_and(|g| g.ui.is_some()) {
            self.frame_loop_panels(event_loop, now, continuous);
            return;
        }
        let layout = self.layout();
        let scene = self.playback.scene().clone();
        let opts = RenderOptions {
            width: layout.width_px,
            height: layout.height_px,
            samples: self.gfx.as_ref().map_or(1, |g| g.samples),
            layers: self.layers,
            camera: self.camera.camera(
                &scene,
                &layout,
                [frame.pose_in_world[0], frame.pose_in_world[1]],
            ),
            colours: Colours::default(),
            text_scale: layout.text_scale(),
        };
        let status = self.playback.status();
        let push = match self.drag {
            Some(Drag::Push { from_px, .. } | Drag::PushFree { from_px, .. }) => {
                let i = push_impulse(self.drag_in_world(from_px));
                Some((from_px, self.cursor_px, i[0].hypot(i[1])))
            }
            _ => None,
        };
        let overlay = chrome::overlay(&ChromeInput {
            layout,
            status: &status,
            following: self.camera.following(),
            help: self.help,
            message: self.message.as_ref().map(|(m, w, _)| (m.as_str(), *w)),
            push,
        });
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        match gfx.draw(&scene, &frame, &opts, &overlay) {
            Ok(true) => {
                self.frames += 1;
                // Frame intervals of continuous drawing only (not across idle pauses).
                if let Some(t) = self.last_frame.filter(|_| continuous) {
                    self.intervals_s.push(now.duration_since(t).as_secs_f64());
                }
                if self.first_frame.is_none() {
                    self.first_frame = Some(Instant::now());
                }
            }
            Ok(false) => {}
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
                return;
            }
        }
        self.last_frame = Some(now);
        self.last_playing = self.playback.playing();
        // The next frame one refresh after this one's slot (2 % early, so a present that
        // waits for the refresh still catches each one); late frames are caught up on
        // for up to four refreshes, then the schedule starts again.
        let p = self.frame_period.mul_f64(0.98);
        self.next_due = Some(match self.next_due {
            Some(d) if now < d + 4 * p => d + p,
            _ => now + p,
        });
        for clean in std::mem::take(&mut self.pending_shots) {
            let path = self.screenshot_path(clean);
            let none = Overlay::default();
            let gfx = self.gfx.as_mut().expect("drawn above");
            let res = gfx
                .capture(&scene, &frame, &opts, if clean { &none } else { &overlay })
                .and_then(|(w, h, rgba)| write_capture(&path, w, h, &rgba));
            match res {
                Ok(()) => {
                    let name = path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    self.say_short(
                        format!(
                            "screenshot t = {:.3} s: {}",
                            self.playback.t_s(),
                            path.display()
                        ),
                        format!("screenshot {name}"),
                        false,
                    );
                    self.screenshots.push(path);
                }
                Err(e) => self.say(format!("screenshot failed: {e}"), true),
            }
        }
        if self.quit {
            event_loop.exit();
        }
    }
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        let scene = self.playback.scene();
        let title = format!(
            "slider-twin view: {} ({}, {})",
            scene.scenario_name,
            scene.controller_name,
            if self.playback.is_live() {
                "live"
            } else {
                "replay"
            }
        );
        let attrs = Window::default_attributes()
            .with_title(title)
            .with_inner_size(LogicalSize::new(self.cfg.size.0, self.cfg.size.1))
            .with_min_inner_size(LogicalSize::new(160, 120));
        let window = match event_loop.create_window(attrs) {
            Ok(w) => Arc::new(w),
            Err(e) => {
                self.fatal = Some(ViewerError::NoDisplay(format!(
                    "cannot create a window: {e}"
                )));
                event_loop.exit();
                return;
            }
        };
        match Gfx::new(event_loop, window, self.cfg) {
            Ok(g) => {
                eprintln!(
                    "adapter: {} ({}x{} px, scale factor {}, {}x MSAA, {:?})",
                    g.adapter,
                    g.config.width,
                    g.config.height,
                    g.window.scale_factor(),
                    g.samples,
                    g.config.format
                );
                let hz = g
                    .window
                    .current_monitor()
                    .and_then(|m| m.refresh_rate_millihertz())
                    .map(|mhz| f64::from(mhz) / 1000.0)
                    .filter(|hz| (30.0..=500.0).contains(hz))
                    .unwrap_or(60.0);
                self.frame_period = Duration::from_secs_f64(1.0 / hz);
                g.window.request_redraw();
                self.gfx = Some(g);
            }
            Err(e) => {
                self.fatal = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => self.command(Command::Quit, event_loop),
            WindowEvent::Resized(size) => {
                if let Some(g) = self.gfx.as_mut() {
                    g.resize(size);
                }
                self.redraw();
            }
            WindowEvent::ScaleFactorChanged { .. } => self.redraw(),
            WindowEvent::ModifiersChanged(m) => self.modifiers = m.state(),
            WindowEvent::KeyboardInput { event, .. } => {
                if event.state == ElementState::Pressed
                    && let Some(key) = key_of(&event.logical_key)
                {
                    let k = KeyPress {
                        key,
                        shift: self.modifiers.shift_key(),
                        ctrl: self.modifiers.control_key(),
                    };
                    self.key(k, event_loop);
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor_moved([position.x, position.y]);
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let b = match button {
                    MouseButton::Left => Button::Left,
                    MouseButton::Right => Button::Right,
                    _ => return,
                };
                self.button(b, state == ElementState::Pressed);
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.wheel(lines);
            }
            WindowEvent::RedrawRequested => self.frame_loop(event_loop),
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.run_script(event_loop);
        if self.quit && self.pending_shots.is_empty() {
            event_loop.exit();
            return;
        }
        let animating = self.playback.playing()
            || self.drag.is_some()
            || !self.pending_shots.is_empty()
            || self.first_frame.is_none();
        if animating {
            // With vsync, frames are paced at the display's refresh rate even where the
            // present does not wait for it (a virtual display): a little early, so a
            // present that does wait (FIFO) still catches every refresh.
            let due = match self.next_due {
                Some(t) if self.cfg.vsync => t,
                _ => Instant::now(),
            };
            if Instant::now() >= due {
                self.redraw();
                event_loop.set_control_flow(ControlFlow::Wait);
            } else {
                event_loop.set_control_flow(ControlFlow::WaitUntil(due));
            }
        } else {
            // Idle: sleep until the next scripted event or the message expires.
            let mut wake: Option<Instant> = None;
            if let (Some(t0), Some(ev)) = (self.first_frame, self.script.get(self.next_event))
                && let When::AtS(t) = ev.when
            {
                wake = Some(t0 + Duration::from_secs_f64(t));
            }
            if let Some((_, _, at)) = &self.message {
                let exp = *at + MESSAGE_FOR + Duration::from_millis(10);
                wake = Some(wake.map_or(exp, |w| w.min(exp)));
            }
            match wake {
                Some(w) => {
                    event_loop.set_control_flow(ControlFlow::WaitUntil(w));
                    if Instant::now() >= w {
                        self.redraw();
                    }
                }
                None => event_loop.set_control_flow(ControlFlow::Wait),
            }
        }
    }
}

/// Writes a captured frame to `path` as PNG, creating its directory first.
fn write_capture(path: &Path, w: u32, h: u32, rgba: &[u8]) -> Result<(), ScreenshotError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| ScreenshotError::CreateDir {
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    Ok(write_png(path, w, h, rgba)?)
}
