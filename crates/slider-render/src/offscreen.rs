//! Headless rendering: a device with no window, a texture to draw into, and readback of
//! the picture as RGBA8 bytes.
//!
//! [`create_gpu`] chooses the adapter deliberately: the backends come from
//! [`GpuRequest::backends`] (by default the `WGPU_BACKEND` variable: `gl` or `vulkan`;
//! Vulkan and GL when unset), every adapter on them is listed and ranked by
//! [`AdapterPreference`] (then Vulkan before GL, then by name), and the one taken is
//! reported in [`Gpu::adapter`]; a software adapter is taken first only when asked
//! (`SLIDER_ADAPTER=software` through [`GpuRequest::from_env`], or in code). With no GPU, Mesa's llvmpipe serves through GL with
//! nothing installed, lavapipe through Vulkan with `mesa-vulkan-drivers`.
//!
//! [`OffscreenTarget`] keeps its textures and readback buffer across frames: a frame is
//! drawn into a 4x MSAA texture, resolved into an `Rgba8Unorm` texture, copied into a
//! buffer with rows padded to 256 bytes, and unpadded into the caller's `Vec<u8>`. By
//! default the parts of a frame that stay the same while the view does (table, grid,
//! desired path, legend, scale bar) are drawn once and each frame draws and resolves only
//! what changes, over a copy of them (`super::layered`;
//! [`OffscreenTarget::set_static_cache`] turns that off).
//! [`Offscreen`] bundles device, renderer and target for the common case.

use super::frame::{Camera, FrameDesc, InputError, RenderOptions, SceneStatic};
use super::gpu::{DrawStats, RenderError, Renderer};
use super::layered::{Layered, TileMask};
use std::fmt;
use std::sync::mpsc;
use thiserror::Error;

/// Which adapters to prefer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A software adapter (device type `Cpu`) first, others if there is none.
    Software,
    /// Only a software adapter; an error when there is none (golden tests use this).
    SoftwareOnly,
    /// A discrete, then an integrated, then a virtual GPU, then software.
    Hardware,
}

/// How to choose the adapter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GpuRequest {
    /// Backends to look on; `None` reads `WGPU_BACKEND` (`gl`, `vulkan`, or a comma
    /// list) and takes Vulkan and GL when it is not set.
    pub backends: Option<wgpu::Backends>,
    pub preference: AdapterPreference,
}

impl Default for GpuRequest {
    /// Backends from `WGPU_BACKEND`, a hardware adapter first.
    fn default() -> Self {
        Self {
            backends: None,
            preference: AdapterPreference::Hardware,
        }
    }
}

impl GpuRequest {
    /// Backends from `WGPU_BACKEND` and the preference from `SLIDER_ADAPTER`
    /// (`hardware`, the default; `software`; or `software-only`).
    pub fn from_env() -> Result<Self, OffscreenError> {
        let preference = match std::env::var("SLIDER_ADAPTER") {
            Err(_) => AdapterPreference::Hardware,
            Ok(v) => match v.trim().to_ascii_lowercase().as_str() {
                "" | "hardware" | "gpu" => AdapterPreference::Hardware,
                "software" | "cpu" => AdapterPreference::Software,
                "software-only" | "cpu-only" => AdapterPreference::SoftwareOnly,
                _ => return Err(OffscreenError::UnknownPreference(v)),
            },
        };
        Ok(Self {
            backends: Some(backends_from_env()?),
            preference,
        })
    }

    /// Software adapter only, on exactly `backends` (for reproducible pictures).
    pub fn software_on(backends: wgpu::Backends) -> Self {
        Self {
            backends: Some(backends),
            preference: AdapterPreference::SoftwareOnly,
        }
    }
}

/// The adapter that was taken, for logs and reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: wgpu::Backend,
    pub device_type: wgpu::DeviceType,
    pub driver: String,
    pub driver_info: String,
}

impl From<wgpu::AdapterInfo> for AdapterSummary {
    fn from(i: wgpu::AdapterInfo) -> Self {
        Self {
            name: i.name,
            backend: i.backend,
            device_type: i.device_type,
            driver: i.driver,
            driver_info: i.driver_info,
        }
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({:?}, {:?}",
            self.name, self.backend, self.device_type
        )?;
        if !self.driver.is_empty() || !self.driver_info.is_empty() {
            write!(f, ", driver {} {}", self.driver, self.driver_info)?;
        }
        write!(f, ")")
    }
}

/// Why headless rendering could not start or a frame could not be read back.
#[derive(Debug, Error)]
pub enum OffscreenError {
    #[error("WGPU_BACKEND={0:?} names no backend this build has (use gl or vulkan)")]
    UnknownBackend(String),
    #[error("SLIDER_ADAPTER={0:?} is not hardware, software or software-only")]
    UnknownPreference(String),
    #[error(
        "no graphics adapter on backends {backends:?} ({found}); without a GPU, Mesa's \
         llvmpipe serves GL with nothing installed, and lavapipe serves Vulkan after \
         `apt-get install mesa-vulkan-drivers libvulkan1`"
    )]
    NoAdapter {
        backends: wgpu::Backends,
        found: String,
    },
    #[error("no software adapter on backends {backends:?}; found: {found}")]
    NoSoftwareAdapter {
        backends: wgpu::Backends,
        found: String,
    },
    #[error("adapter {adapter} cannot render Rgba8Unorm with {samples} samples")]
    NoMsaa { adapter: String, samples: u32 },
    #[error("adapter {adapter} refused a device: {source}")]
    RequestDevice {
        adapter: String,
        source: wgpu::RequestDeviceError,
    },
    #[error("off-screen targets are Rgba8Unorm or Rgba8UnormSrgb, not {0:?}")]
    Format(wgpu::TextureFormat),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error("waiting for the GPU failed: {0}")]
    Poll(#[from] wgpu::PollError),
    #[error("mapping the readback buffer failed: {0}")]
    Map(String),
}

impl From<InputError> for OffscreenError {
    fn from(e: InputError) -> Self {
        OffscreenError::Render(RenderError::Input(e))
    }
}

/// A device and queue with no window, and which adapter they came from.
#[derive(Debug, Clone)]
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    /// Every adapter that was found, in the order they were ranked (taken one first).
    pub candidates: Vec<AdapterSummary>,
    /// Whether the adapter renders [`OffscreenTarget::FORMAT`] with 4x MSAA.
    pub msaa4: bool,
}

fn backends_from_env() -> Result<wgpu::Backends, OffscreenError> {
    match std::env::var("WGPU_BACKEND") {
        Ok(v) if !v.trim().is_empty() => {
            let b = wgpu::Backends::from_comma_list(&v);
            if b.is_empty() {
                Err(OffscreenError::UnknownBackend(v))
            } else {
                Ok(b)
            }
        }
        _ => Ok(wgpu::Backends::VULKAN | wgpu::Backends::GL),
    }
}

fn rank(pref: AdapterPreference, t: wgpu::DeviceType) -> u8 {
    use wgpu::DeviceType as D;
    let hardware = match t {
        D::DiscreteGpu => 0,
        D::IntegratedGpu => 1,
        D::VirtualGpu => 2,
        D::Cpu => 3,
        D::Other => 4,
    };
    match pref {
        AdapterPreference::Hardware => hardware,
        AdapterPreference::Software | AdapterPreference::SoftwareOnly => {
            if t == D::Cpu {
                0
            } else {
                1 + hardware
            }
        }
    }
}

fn backend_rank(b: wgpu::Backend) -> u8 {
    match b {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        wgpu::Backend::Gl => 3,
        _ => 4,
    }
}

/// Creates a headless device as `req` asks (see the module doc).
pub fn create_gpu(req: &GpuRequest) -> Result<Gpu, OffscreenError> {
    let backends = match req.backends {
        Some(b) => b,
        None => backends_from_env()?,
    };
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
    adapters.sort_by_key(|a| {
        let i = a.get_info();
        (
            rank(req.preference, i.device_type),
            backend_rank(i.backend),
            i.name,
        )
    });
    let candidates: Vec<AdapterSummary> = adapters.iter().map(|a| a.get_info().into()).collect();
    let found = if candidates.is_empty() {
        "none found".to_string()
    } else {
        candidates
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join("; ")
    };
    let Some(adapter) = adapters.into_iter().next() else {
        return Err(OffscreenError::NoAdapter { backends, found });
    };
    let info: AdapterSummary = adapter.get_info().into();
    if req.preference == AdapterPreference::SoftwareOnly
        && info.device_type != wgpu::DeviceType::Cpu
    {
        return Err(OffscreenError::NoSoftwareAdapter { backends, found });
    }
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("slider offscreen"),
        required_features: wgpu::Features::empty(),
        required_limits:
            wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|source| OffscreenError::RequestDevice {
        adapter: info.to_string(),
        source,
    })?;
    let msaa4 = adapter
        .get_texture_format_features(OffscreenTarget::FORMAT)
        .flags
        .sample_count_supported(4);
    Ok(Gpu {
        device,
        queue,
        adapter: info,
        candidates,
        msaa4,
    })
}

/// Rows of a texture-to-buffer copy are padded to this many bytes.
const ROW_ALIGN: u32 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;

/// A reusable off-screen colour target of one size and sample count, with readback.
#[derive(Debug)]
pub struct OffscreenTarget {
    width: u32,
    height: u32,
    sample_count: u32,
    format: wgpu::TextureFormat,
    msaa_view: Option<wgpu::TextureView>,
    /// The cached static picture; `None` draws every frame whole.
    layered: Option<Layered>,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    /// Second readback buffer for pipelined rendering ([`OffscreenTarget::render_pipelined`]).
    readback_next: wgpu::Buffer,
    /// The frame submitted but not read back yet: (which buffer, its submission, its map).
    in_flight: Option<InFlight>,
    padded_row_bytes: u32,
}

/// What the static cache of an [`OffscreenTarget`] did.
#[derive(Debug, Clone, Copy)]
pub struct StaticCacheStats<'a> {
    /// How often the static picture was drawn (once per change of scene, options or view).
    pub static_draws: u64,
    /// The 16 px tiles the changing part of the last frame touched.
    pub changing_tiles: &'a TileMask,
    /// The part of the last frame drawn multisampled, `[x0, y0, width, height]` (px);
    /// `None` without multisampling or when nothing changing was in view.
    pub multisampled_part_px: Option<[u32; 4]>,
}

/// A submitted frame whose readback buffer is being mapped.
#[derive(Debug)]
struct InFlight {
    second_buffer: bool,
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

impl OffscreenTarget {
    /// Pixel format of the picture: RGBA, 8 bits per channel, sRGB values stored as is.
    pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

    /// Makes the textures and the readback buffer for `width` x `height` frames with
    /// `sample_count` (1 or 4) samples, in [`Self::FORMAT`].
    pub fn new(
        gpu: &Gpu,
        width: u32,
        height: u32,
        sample_count: u32,
    ) -> Result<Self, OffscreenError> {
        Self::with_format(gpu, width, height, sample_count, Self::FORMAT)
    }

    /// The same in `Rgba8Unorm` or `Rgba8UnormSrgb` (what a window surface often is: the
    /// renderer then writes linear colours that the texture encodes; the bytes read back
    /// are sRGB either way).
    pub fn with_format(
        gpu: &Gpu,
        width: u32,
        height: u32,
        sample_count: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Self, OffscreenError> {
        if !matches!(
            format,
            wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Rgba8UnormSrgb
        ) {
            return Err(OffscreenError::Format(format));
        }
        let probe = RenderOptions {
            width,
            height,
            samples: sample_count,
            ..RenderOptions::default()
        };
        probe.validate()?;
        if sample_count > 1 && !gpu.msaa4 {
            return Err(OffscreenError::NoMsaa {
                adapter: gpu.adapter.to_string(),
                samples: sample_count,
            });
        }
        let device = &gpu.device;
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let make = |label, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa_view = (sample_count > 1).then(|| {
            make(
                "slider msaa",
                sample_count,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        });
        let resolved = make(
            "slider frame",
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
        );
        let resolved_view = resolved.create_view(&Default::default());
        let padded_row_bytes = (width * 4).div_ceil(ROW_ALIGN) * ROW_ALIGN;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slider readback"),
            size: u64::from(padded_row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let readback_next = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slider readback (pipelined)"),
            size: u64::from(padded_row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layered = Some(Layered::new(
            device,
            &gpu.queue,
            width,
            height,
            format,
            sample_count,
        )?);
        Ok(Self {
            width,
            height,
            sample_count,
            format,
            msaa_view,
            layered,
            resolved,
            resolved_view,
            readback,
            readback_next,
            in_flight: None,
            padded_row_bytes,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// Turns the static cache on (the default) or off. Off, every frame is drawn and
    /// resolved whole, as [`Renderer::draw`] draws it into a window; on, the pictures
    /// differ only in pixels where an edge of a static part and one of a changing part
    /// cross (see `super::layered`); without multisampling they are the same bytes. A
    /// frame pending in a pipelined sequence is not affected.
    pub fn set_static_cache(&mut self, gpu: &Gpu, on: bool) -> Result<(), OffscreenError> {
        match (on, self.layered.is_some()) {
            (true, false) => {
                self.layered = Some(Layered::new(
                    &gpu.device,
                    &gpu.queue,
                    self.width,
                    self.height,
                    self.format,
                    self.sample_count,
                )?)
            }
            (false, true) => self.layered = None,
            _ => {}
        }
        Ok(())
    }

    /// Whether the static cache is on.
    pub fn static_cache(&self) -> bool {
        self.layered.is_some()
    }

    /// What the static cache did; `None` when it is off.
    pub fn static_cache_stats(&self) -> Option<StaticCacheStats<'_>> {
        self.layered.as_ref().map(|l| StaticCacheStats {
            static_draws: l.rebuilds,
            changing_tiles: l.last_tiles(),
            multisampled_part_px: l.last_part(),
        })
    }

    /// Draws one frame and reads it back into `out` as tightly packed RGBA8 rows, top row
    /// first (`out` is resized to `width * height * 4`). `renderer` must have been made
    /// for this target's format and sample count.
    pub fn render(
        &mut self,
        gpu: &Gpu,
        renderer: &mut Renderer,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        out: &mut Vec<u8>,
    ) -> Result<DrawStats, OffscreenError> {
        // A frame still in flight from a pipelined sequence uses the other buffer.
        let second_buffer = self.in_flight.as_ref().is_some_and(|f| !f.second_buffer);
        let (stats, this) = self.submit(gpu, renderer, scene, frame, opts, second_buffer)?;
        self.read_in_flight(gpu, this, out)?;
        Ok(stats)
    }

    /// Draws `frame`, copies it into one of the two readback buffers, submits, and starts
    /// mapping that buffer.
    fn submit(
        &mut self,
        gpu: &Gpu,
        renderer: &mut Renderer,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        second_buffer: bool,
    ) -> Result<(DrawStats, InFlight), OffscreenError> {
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slider offscreen frame"),
            });
        let follow = matches!(opts.camera, Camera::Follow { .. });
        let stats = match (&mut self.layered, &self.msaa_view) {
            (Some(layered), msaa) if !follow => {
                let (triangles, view) = layered.encode(
                    &gpu.device,
                    &gpu.queue,
                    renderer,
                    &mut encoder,
                    msaa.as_ref(),
                    &self.resolved,
                    &self.resolved_view,
                    scene,
                    frame,
                    opts,
                )?;
                DrawStats { triangles, view }
            }
            (layered, msaa) => {
                if let Some(l) = layered {
                    l.forget_frame();
                }
                match msaa {
                    Some(msaa) => renderer.draw(
                        &mut encoder,
                        msaa,
                        Some(&self.resolved_view),
                        scene,
                        frame,
                        opts,
                    )?,
                    None => renderer.draw(
                        &mut encoder,
                        &self.resolved_view,
                        None,
                        scene,
                        frame,
                        opts,
                    )?,
                }
            }
        };
        let buffer = if second_buffer {
            &self.readback_next
        } else {
            &self.readback
        };
        encoder.copy_texture_to_buffer(
            self.resolved.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row_bytes),
                    rows_per_image: Some(self.height),
                },
            },
            self.resolved.size(),
        );
        let submission = gpu.queue.submit([encoder.finish()]);
        let (tx, rx) = mpsc::channel();
        buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            // The receiver lives in the returned InFlight; a failed send cannot matter.
            let _ = tx.send(r);
        });
        Ok((
            stats,
            InFlight {
                second_buffer,
                submission,
                mapped: rx,
            },
        ))
    }

    /// Pipelined rendering, for sequences: submits `frame` and reads back the frame
    /// submitted before it into `out`, so drawing one frame overlaps with copying out the
    /// previous one (on adapters that execute submissions asynchronously, as lavapipe
    /// does). Returns whether `out` holds a frame (false for the first call). Frames come
    /// out in order, one call late; [`OffscreenTarget::finish_pipeline`] gives the last.
    /// The bytes are the same as [`OffscreenTarget::render`]'s.
    pub fn render_pipelined(
        &mut self,
        gpu: &Gpu,
        renderer: &mut Renderer,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
        out: &mut Vec<u8>,
    ) -> Result<bool, OffscreenError> {
        let second_buffer = !self.in_flight.as_ref().is_some_and(|f| f.second_buffer);
        let (_, this) = self.submit(gpu, renderer, scene, frame, opts, second_buffer)?;
        let previous = self.in_flight.replace(this);
        match previous {
            Some(prev) => {
                self.read_in_flight(gpu, prev, out)?;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// The last frame of a pipelined sequence, if one is still in flight.
    pub fn finish_pipeline(
        &mut self,
        gpu: &Gpu,
        out: &mut Vec<u8>,
    ) -> Result<bool, OffscreenError> {
        match self.in_flight.take() {
            Some(prev) => {
                self.read_in_flight(gpu, prev, out)?;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    fn read_in_flight(
        &self,
        gpu: &Gpu,
        f: InFlight,
        out: &mut Vec<u8>,
    ) -> Result<(), OffscreenError> {
        gpu.device.poll(wgpu::PollType::Wait {
            submission_index: Some(f.submission),
            timeout: None,
        })?;
        f.mapped
            .recv()
            .map_err(|e| OffscreenError::Map(e.to_string()))?
            .map_err(|e| OffscreenError::Map(e.to_string()))?;
        let buffer = if f.second_buffer {
            &self.readback_next
        } else {
            &self.readback
        };
        {
            let mapped = buffer
                .get_mapped_range(..)
                .map_err(|e| OffscreenError::Map(e.to_string()))?;
            let row = (self.width * 4) as usize;
            out.clear();
            if row == self.padded_row_bytes as usize {
                out.extend_from_slice(&mapped[..row * self.height as usize]);
            } else {
                out.reserve(row * self.height as usize);
                for chunk in mapped.chunks_exact(self.padded_row_bytes as usize) {
                    out.extend_from_slice(&chunk[..row]);
                }
            }
        }
        buffer.unmap();
        Ok(())
    }
}

/// Device, renderer and target together: the usual way to make pictures headless.
pub struct Offscreen {
    pub gpu: Gpu,
    pub renderer: Renderer,
    pub target: OffscreenTarget,
    pub options: RenderOptions,
}

impl Offscreen {
    /// A device as `req` asks, and a renderer and target for `options` (size, samples).
    pub fn new(req: &GpuRequest, options: RenderOptions) -> Result<Self, OffscreenError> {
        options.validate()?;
        let gpu = create_gpu(req)?;
        Self::with_gpu(gpu, options)
    }

    /// The same on a device made earlier.
    pub fn with_gpu(gpu: Gpu, options: RenderOptions) -> Result<Self, OffscreenError> {
        options.validate()?;
        let renderer = Renderer::new(
            &gpu.device,
            &gpu.queue,
            OffscreenTarget::FORMAT,
            options.samples,
        )?;
        let target = OffscreenTarget::new(&gpu, options.width, options.height, options.samples)?;
        Ok(Self {
            gpu,
            renderer,
            target,
            options,
        })
    }

    /// Changes the options; size or sample count changes remake the target (and the
    /// pipeline).
    pub fn set_options(&mut self, options: RenderOptions) -> Result<(), OffscreenError> {
        options.validate()?;
        if options.samples != self.renderer.sample_count() {
            self.renderer = Renderer::new(
                &self.gpu.device,
                &self.gpu.queue,
                OffscreenTarget::FORMAT,
                options.samples,
            )?;
        }
        if (options.width, options.height, options.samples)
            != (
                self.target.width(),
                self.target.height(),
                self.target.sample_count(),
            )
        {
            self.target =
                OffscreenTarget::new(&self.gpu, options.width, options.height, options.samples)?;
        }
        self.options = options;
        Ok(())
    }

    /// Draws one frame into `out` (RGBA8, tightly packed, top row first).
    pub fn render_rgba(
        &mut self,
        scene: &SceneStatic,
        frame: &FrameDesc,
        out: &mut Vec<u8>,
    ) -> Result<DrawStats, OffscreenError> {
        self.target.render(
            &self.gpu,
            &mut self.renderer,
            scene,
            frame,
            &self.options,
            out,
        )
    }

    /// [`OffscreenTarget::render_pipelined`] on this target.
    pub fn render_rgba_pipelined(
        &mut self,
        scene: &SceneStatic,
        frame: &FrameDesc,
        out: &mut Vec<u8>,
    ) -> Result<bool, OffscreenError> {
        self.target.render_pipelined(
            &self.gpu,
            &mut self.renderer,
            scene,
            frame,
            &self.options,
            out,
        )
    }

    /// [`OffscreenTarget::finish_pipeline`] on this target.
    pub fn finish_pipeline(&mut self, out: &mut Vec<u8>) -> Result<bool, OffscreenError> {
        self.target.finish_pipeline(&self.gpu, out)
    }

    /// Draws one frame into a new image.
    pub fn render_image(
        &mut self,
        scene: &SceneStatic,
        frame: &FrameDesc,
    ) -> Result<image::RgbaImage, OffscreenError> {
        let mut buf = Vec::new();
        self.render_rgba(scene, frame, &mut buf)?;
        Ok(
            image::RgbaImage::from_raw(self.target.width(), self.target.height(), buf)
                .expect("readback has width * height * 4 bytes"),
        )
    }
}
