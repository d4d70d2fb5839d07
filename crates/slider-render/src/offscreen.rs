//! Headless rendering: a texture to draw into and readback of the picture as RGBA8
//! bytes, on a device from [`super::device`] (adapter choice, device request and the
//! padded readback live there, shared with the window viewer; [`GpuRequest`], [`Gpu`]
//! and [`create_gpu`] are re-exported here for callers that name them through this
//! module).
//!
//! [`OffscreenTarget`] keeps its textures and readback buffers across frames: a frame is
//! drawn into a 4x MSAA texture, resolved into an `Rgba8Unorm` texture, copied into a
//! [`Readback`] buffer with rows padded to 256 bytes, and unpadded into the caller's
//! `Vec<u8>`. By default the parts of a frame that stay the same while the view does
//! (table, grid, desired path, legend, scale bar) are drawn once and each frame draws and
//! resolves only what changes, over a copy of them (`super::layered`;
//! [`OffscreenTarget::set_static_cache`] turns that off).
//! [`Offscreen`] bundles device, renderer and target for the common case.

use super::device::{GpuError, PendingReadback, Readback};
use super::frame::{Camera, FrameDesc, InputError, RenderOptions, SceneStatic};
use super::gpu::{DrawStats, RenderError, Renderer};
use super::layered::{Layered, TileMask};
use thiserror::Error;

pub use super::device::{AdapterPreference, AdapterSummary, Gpu, GpuRequest, create_gpu};

/// Why headless rendering could not start or a frame could not be read back.
#[derive(Debug, Error)]
pub enum OffscreenError {
    /// No adapter or device, or the readback failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The adapter cannot render `Rgba8Unorm` with this many samples.
    #[error("adapter {adapter} cannot render Rgba8Unorm with {samples} samples")]
    NoMsaa {
        /// The adapter.
        adapter: String,
        /// Samples per pixel asked.
        samples: u32,
    },
    /// The target format is not `Rgba8Unorm`, `Rgba8UnormSrgb` or `Bgra8Unorm`; the
    /// format asked.
    #[error("off-screen targets are Rgba8Unorm, Rgba8UnormSrgb or Bgra8Unorm, not {0:?}")]
    Format(wgpu::TextureFormat),
    /// The frame could not be drawn.
    #[error(transparent)]
    Render(#[from] RenderError),
}

impl From<InputError> for OffscreenError {
    fn from(e: InputError) -> Self {
        OffscreenError::Render(RenderError::Input(e))
    }
}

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
    readback: Readback,
    /// Second readback buffer for pipelined rendering ([`OffscreenTarget::render_pipelined`]).
    readback_next: Readback,
    /// The frame submitted but not read back yet: (which buffer, its submission, its map).
    in_flight: Option<InFlight>,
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
    pending: PendingReadback,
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
    /// are sRGB either way), or `Bgra8Unorm` (an X11 window surface's format, so that a
    /// window can copy the frame into its surface instead of drawing it once more; the
    /// bytes read back are then in B, G, R, A order).
    pub fn with_format(
        gpu: &Gpu,
        width: u32,
        height: u32,
        sample_count: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Self, OffscreenError> {
        if !matches!(
            format,
            wgpu::TextureFormat::Rgba8Unorm
                | wgpu::TextureFormat::Rgba8UnormSrgb
                | wgpu::TextureFormat::Bgra8Unorm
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
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let resolved_view = resolved.create_view(&Default::default());
        let readback = Readback::new(device, width, height, "slider readback");
        let readback_next = Readback::new(device, width, height, "slider readback (pipelined)");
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
        })
    }

    /// Target width (px).
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Target height (px).
    pub fn height(&self) -> u32 {
        self.height
    }
    /// MSAA samples per pixel, 1 or 4.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }
    /// The target's texture format.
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
        let stats = self.encode_frame(gpu, renderer, &mut encoder, scene, frame, opts)?;
        let readback = if second_buffer {
            &self.readback_next
        } else {
            &self.readback
        };
        readback.encode_copy(&mut encoder, &self.resolved)?;
        let pending = readback.start(gpu.queue.submit([encoder.finish()]));
        Ok((
            stats,
            InFlight {
                second_buffer,
                pending,
            },
        ))
    }

    /// Records the drawing of `frame` into this target's resolved (single-sample)
    /// texture, [`OffscreenTarget::resolved_view`], without reading it back: for a
    /// caller that composes the picture into a larger one on the GPU (the scope panels
    /// of `super::panels`). Same pixels as [`OffscreenTarget::render`] reads back.
    pub fn encode_frame(
        &mut self,
        gpu: &Gpu,
        renderer: &mut Renderer,
        encoder: &mut wgpu::CommandEncoder,
        scene: &SceneStatic,
        frame: &FrameDesc,
        opts: &RenderOptions,
    ) -> Result<DrawStats, OffscreenError> {
        let follow = matches!(opts.camera, Camera::Follow { .. });
        let stats = match (&mut self.layered, &self.msaa_view) {
            (Some(layered), msaa) if !follow => {
                let (triangles, view) = layered.encode(
                    &gpu.device,
                    &gpu.queue,
                    renderer,
                    encoder,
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
                        encoder,
                        msaa,
                        Some(&self.resolved_view),
                        scene,
                        frame,
                        opts,
                    )?,
                    None => {
                        renderer.draw(encoder, &self.resolved_view, None, scene, frame, opts)?
                    }
                }
            }
        };
        Ok(stats)
    }

    /// The texture of [`OffscreenTarget::resolved_view`] (`COPY_SRC`).
    pub fn resolved_texture(&self) -> &wgpu::Texture {
        &self.resolved
    }

    /// The single-sample texture each frame ends in (`TEXTURE_BINDING`, so another pass
    /// can sample it).
    pub fn resolved_view(&self) -> &wgpu::TextureView {
        &self.resolved_view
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
        let readback = if f.second_buffer {
            &self.readback_next
        } else {
            &self.readback
        };
        readback.finish(&gpu.device, f.pending, out)?;
        Ok(())
    }
}

/// Device, renderer and target together: the usual way to make pictures headless.
pub struct Offscreen {
    /// The device, queue and adapter.
    pub gpu: Gpu,
    /// The renderer, made for the target's format and samples.
    pub renderer: Renderer,
    /// The target frames are drawn into and read back from.
    pub target: OffscreenTarget,
    /// How frames are drawn.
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
