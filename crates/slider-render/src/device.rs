//! The one place that chooses a graphics adapter, requests a device from it, and reads
//! textures back into memory; the off-screen renderer ([`super::offscreen`]) and the
//! window viewer (`slider-viewer`) both use it.
//!
//! Adapter choice: the backends come from [`GpuRequest::backends`] (by default the
//! `WGPU_BACKEND` variable: `gl`, `vulkan` or a comma list; Vulkan and GL when unset).
//! Every adapter on them is listed and ranked by [`AdapterPreference`], then Vulkan,
//! Metal, DX12, GL, then by name; the first is taken and reported in [`Gpu::adapter`],
//! every one found in [`Gpu::candidates`]. A software adapter is taken first only when
//! asked (`SLIDER_ADAPTER=software` through [`GpuRequest::from_env`], or in code). For a
//! window, [`request_gpu`] is given the window's surface and considers only adapters that
//! can present to it (the test `RequestAdapterOptions::compatible_surface` makes,
//! applied to each listed adapter so that the ranking stays this one). With no GPU,
//! Mesa's llvmpipe serves through GL with nothing installed, lavapipe through Vulkan
//! with `mesa-vulkan-drivers` (see `docs/platform.md`).
//!
//! Device: features none, limits WebGL2's downlevel defaults raised to the adapter's
//! texture sizes, so the same code runs on GL and Vulkan.
//!
//! Readback ([`Readback`]): a texture of 4-byte texels (RGBA8 or BGRA8) is copied into a
//! buffer whose rows are padded to 256 bytes (`wgpu::COPY_BYTES_PER_ROW_ALIGNMENT`, see
//! [`padded_bytes_per_row`]) and unpadded into the caller's `Vec<u8>`: tightly packed
//! rows, top row first, texels as the texture stores them (no channel swap).
//!
//! Inputs: a [`GpuRequest`], and for a window an instance from [`create_instance`] with
//! the display handle and a `&wgpu::Surface` the caller made (no window types here).
//! Outputs: a [`Gpu`] (device, queue, adapter) or a [`GpuError`] that says what was
//! looked for and what was found.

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
    /// Which adapters to prefer ([`GpuRequest::from_env`] reads it from `SLIDER_ADAPTER`).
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
    pub fn from_env() -> Result<Self, GpuError> {
        let preference = match std::env::var("SLIDER_ADAPTER") {
            Err(_) => AdapterPreference::Hardware,
            Ok(v) => match v.trim().to_ascii_lowercase().as_str() {
                "" | "hardware" | "gpu" => AdapterPreference::Hardware,
                "software" | "cpu" => AdapterPreference::Software,
                "software-only" | "cpu-only" => AdapterPreference::SoftwareOnly,
                _ => return Err(GpuError::UnknownPreference(v)),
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

    /// The backends to look on: [`Self::backends`], or `WGPU_BACKEND` when that is `None`.
    pub fn resolved_backends(&self) -> Result<wgpu::Backends, GpuError> {
        match self.backends {
            Some(b) => Ok(b),
            None => backends_from_env(),
        }
    }
}

/// The adapter that was taken, for logs and reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    /// The adapter's name (`llvmpipe (LLVM 15.0.7, 256 bits)`).
    pub name: String,
    /// The backend it was found on.
    pub backend: wgpu::Backend,
    /// Discrete, integrated, virtual GPU, or CPU (software).
    pub device_type: wgpu::DeviceType,
    /// The driver's name, as the backend reports it (may be empty).
    pub driver: String,
    /// The driver's version text (may be empty).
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

/// Why no device could be had, or a texture could not be read back.
#[derive(Debug, Error)]
pub enum GpuError {
    /// `WGPU_BACKEND` names no backend of this build; its value.
    #[error("WGPU_BACKEND={0:?} names no backend this build has (use gl or vulkan)")]
    UnknownBackend(String),
    /// `SLIDER_ADAPTER` is not `hardware`, `software` or `software-only`; its value.
    #[error("SLIDER_ADAPTER={0:?} is not hardware, software or software-only")]
    UnknownPreference(String),
    /// No adapter at all on the backends looked at.
    #[error(
        "no graphics adapter on backends {backends:?} ({found}); without a GPU, Mesa's \
         llvmpipe serves GL with nothing installed, and lavapipe serves Vulkan after \
         `apt-get install mesa-vulkan-drivers libvulkan1`"
    )]
    NoAdapter {
        /// The backends looked at.
        backends: wgpu::Backends,
        /// What was found instead, as text.
        found: String,
    },
    /// [`AdapterPreference::SoftwareOnly`] and no software adapter.
    #[error("no software adapter on backends {backends:?}; found: {found}")]
    NoSoftwareAdapter {
        /// The backends looked at.
        backends: wgpu::Backends,
        /// The adapters found.
        found: String,
    },
    /// No adapter can present to the window's surface.
    #[error(
        "no graphics adapter on {backends:?} can present to this window \
         (SLIDER_ADAPTER={preference:?}); found: {found}"
    )]
    NoPresentableAdapter {
        /// The backends looked at.
        backends: wgpu::Backends,
        /// The preference in force.
        preference: AdapterPreference,
        /// The adapters found.
        found: String,
    },
    /// The chosen adapter refused to give a device.
    #[error("adapter {adapter} refused a device: {source}")]
    RequestDevice {
        /// The adapter, as text.
        adapter: String,
        /// wgpu's error.
        source: wgpu::RequestDeviceError,
    },
    /// A texture to read back does not have 4-byte texels; its format.
    #[error("readback copies textures of 4-byte texels, not {0:?}")]
    ReadbackFormat(wgpu::TextureFormat),
    /// A texture to read back is larger than the readback buffer.
    #[error(
        "a {}x{} px texture does not fit a readback buffer made for {}x{} px",
        texture_px[0], texture_px[1], readback_px[0], readback_px[1]
    )]
    ReadbackSize {
        /// The texture's `[width, height]` (px).
        texture_px: [u32; 2],
        /// The buffer's `[width, height]` (px).
        readback_px: [u32; 2],
    },
    /// Waiting for the GPU to finish failed.
    #[error("waiting for the GPU failed: {0}")]
    Poll(#[from] wgpu::PollError),
    /// Mapping the readback buffer failed.
    #[error("mapping the readback buffer failed: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
    /// wgpu dropped the mapping callback without an answer.
    #[error("mapping the readback buffer failed: wgpu dropped the mapping without an answer")]
    MapLost,
    /// Reading the mapped range failed.
    #[error("reading the mapped readback buffer failed: {0}")]
    MapRange(#[from] wgpu::MapRangeError),
}

/// A device and queue, and which adapter they came from.
#[derive(Debug, Clone)]
pub struct Gpu {
    /// The wgpu device made on `adapter`.
    pub device: wgpu::Device,
    /// The device's submission queue.
    pub queue: wgpu::Queue,
    /// The adapter taken.
    pub adapter: AdapterSummary,
    /// Every adapter that was found, in the order they were ranked (taken one first).
    pub candidates: Vec<AdapterSummary>,
    /// Whether the adapter renders `Rgba8Unorm` (the off-screen format) with 4x MSAA.
    pub msaa4: bool,
    /// The adapter itself (surface capabilities, format features).
    pub wgpu_adapter: wgpu::Adapter,
}

impl Gpu {
    /// Whether the adapter renders `format` with 4x MSAA.
    pub fn supports_msaa4(&self, format: wgpu::TextureFormat) -> bool {
        self.wgpu_adapter
            .get_texture_format_features(format)
            .flags
            .sample_count_supported(4)
    }
}

fn backends_from_env() -> Result<wgpu::Backends, GpuError> {
    match std::env::var("WGPU_BACKEND") {
        Ok(v) if !v.trim().is_empty() => {
            let b = wgpu::Backends::from_comma_list(&v);
            if b.is_empty() {
                Err(GpuError::UnknownBackend(v))
            } else {
                Ok(b)
            }
        }
        _ => Ok(wgpu::Backends::VULKAN | wgpu::Backends::GL),
    }
}

/// Rank of a device type under `pref` (lower is taken first).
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

/// Rank of a backend between adapters of the same device type (lower is taken first).
fn backend_rank(b: wgpu::Backend) -> u8 {
    match b {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        wgpu::Backend::Gl => 3,
        _ => 4,
    }
}

/// An instance on `backends` (other instance options from wgpu's environment variables).
/// A window passes its display handle (for GL through EGL on X11 or Wayland, wgpu needs
/// it to make surfaces); headless rendering passes `None`.
pub fn create_instance(
    backends: wgpu::Backends,
    display: Option<Box<dyn wgpu::wgt::WgpuHasDisplayHandle>>,
) -> wgpu::Instance {
    let mut desc = match display {
        Some(d) => wgpu::InstanceDescriptor::new_with_display_handle_from_env(d),
        None => wgpu::InstanceDescriptor::new_without_display_handle_from_env(),
    };
    desc.backends = backends;
    wgpu::Instance::new(desc)
}

/// Creates a headless device as `req` asks (see the module doc).
pub fn create_gpu(req: &GpuRequest) -> Result<Gpu, GpuError> {
    let instance = create_instance(req.resolved_backends()?, None);
    request_gpu(&instance, req, None)
}

/// Chooses an adapter of `instance` as `req` asks and requests a device from it; with a
/// `surface`, only adapters that can present to it are taken (see the module doc).
pub fn request_gpu(
    instance: &wgpu::Instance,
    req: &GpuRequest,
    surface: Option<&wgpu::Surface<'_>>,
) -> Result<Gpu, GpuError> {
    let backends = req.resolved_backends()?;
    let mut adapters = pollster::block_on(instance.enumerate_adapters(backends));
    adapters.sort_by_key(|a| {
        let i = a.get_info();
        (
            rank(req.preference, i.device_type),
            backend_rank(i.backend),
            i.name,
        )
    });
    let presents: Vec<bool> = adapters
        .iter()
        .map(|a| surface.is_none_or(|s| a.is_surface_supported(s)))
        .collect();
    let found = found_list(&adapters, &presents);
    let candidates: Vec<AdapterSummary> = adapters
        .iter()
        .zip(&presents)
        .filter(|(_, p)| **p)
        .map(|(a, _)| a.get_info().into())
        .collect();
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter { backends, found });
    }
    let software_only = req.preference == AdapterPreference::SoftwareOnly;
    let taken = adapters
        .into_iter()
        .zip(presents)
        .find(|(a, p)| *p && (!software_only || a.get_info().device_type == wgpu::DeviceType::Cpu));
    let Some((adapter, _)) = taken else {
        return Err(match surface {
            Some(_) => GpuError::NoPresentableAdapter {
                backends,
                preference: req.preference,
                found,
            },
            None => GpuError::NoSoftwareAdapter { backends, found },
        });
    };
    let info: AdapterSummary = adapter.get_info().into();
    let label = if surface.is_some() {
        "slider viewer"
    } else {
        "slider offscreen"
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some(label),
        required_features: wgpu::Features::empty(),
        required_limits:
            wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|source| GpuError::RequestDevice {
        adapter: info.to_string(),
        source,
    })?;
    let msaa4 = adapter
        .get_texture_format_features(wgpu::TextureFormat::Rgba8Unorm)
        .flags
        .sample_count_supported(4);
    Ok(Gpu {
        device,
        queue,
        adapter: info,
        candidates,
        msaa4,
        wgpu_adapter: adapter,
    })
}

/// The adapters found, for error messages: "none found", or each one's summary (those
/// that cannot present to the window marked so), `; ` between.
fn found_list(adapters: &[wgpu::Adapter], presents: &[bool]) -> String {
    if adapters.is_empty() {
        return "none found".to_string();
    }
    adapters
        .iter()
        .zip(presents)
        .map(|(a, p)| {
            let s = AdapterSummary::from(a.get_info()).to_string();
            if *p {
                s
            } else {
                format!("{s} cannot present to this window")
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Bytes per texel of every texture [`Readback`] reads (RGBA8 or BGRA8).
pub const BYTES_PER_PIXEL: u32 = 4;

/// Rows of a texture-to-buffer copy are padded to a multiple of this many bytes.
pub const ROW_ALIGN: u32 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;

/// Bytes per row in a readback buffer for a texture `width_px` wide at
/// [`BYTES_PER_PIXEL`]: `4 * width_px` rounded up to a multiple of [`ROW_ALIGN`].
/// `width_px` is at most a device's texture size (16384 or less), far from overflow.
pub fn padded_bytes_per_row(width_px: u32) -> u32 {
    (width_px * BYTES_PER_PIXEL).div_ceil(ROW_ALIGN) * ROW_ALIGN
}

/// Copies the first `row_bytes` of each `padded_row_bytes` row of `padded` into `out`
/// (cleared first), giving tightly packed rows. `padded` holds whole padded rows.
fn unpad_rows(padded: &[u8], row_bytes: usize, padded_row_bytes: usize, out: &mut Vec<u8>) {
    out.clear();
    if row_bytes == padded_row_bytes {
        out.extend_from_slice(padded);
        return;
    }
    out.reserve(padded.len() / padded_row_bytes * row_bytes);
    for row in padded.chunks_exact(padded_row_bytes) {
        out.extend_from_slice(&row[..row_bytes]);
    }
}

/// A buffer a texture of one size is copied into and read back from (see the module
/// doc). Reusable: one copy and read at a time.
#[derive(Debug)]
pub struct Readback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    padded_row_bytes: u32,
}

/// A copy submitted into a [`Readback`] whose buffer is being mapped.
#[derive(Debug)]
pub struct PendingReadback {
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

impl Readback {
    /// A readback buffer for `width` x `height` px textures of 4-byte texels.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, label: &str) -> Self {
        let padded_row_bytes = padded_bytes_per_row(width);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: u64::from(padded_row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            buffer,
            width,
            height,
            padded_row_bytes,
        }
    }

    /// Records the copy of `texture` (this readback's size, 4-byte texels, `COPY_SRC`)
    /// into the buffer.
    pub fn encode_copy(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> Result<(), GpuError> {
        let format = texture.format();
        if format.block_copy_size(None) != Some(BYTES_PER_PIXEL)
            || format.block_dimensions() != (1, 1)
        {
            return Err(GpuError::ReadbackFormat(format));
        }
        let size = texture.size();
        if (size.width, size.height) != (self.width, self.height) {
            return Err(GpuError::ReadbackSize {
                texture_px: [size.width, size.height],
                readback_px: [self.width, self.height],
            });
        }
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row_bytes),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        Ok(())
    }

    /// Starts mapping the buffer once `submission` (which holds the copy) is done.
    pub fn start(&self, submission: wgpu::SubmissionIndex) -> PendingReadback {
        let (tx, rx) = mpsc::channel();
        self.buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            // The receiver lives in the returned PendingReadback; a failed send cannot
            // matter.
            let _ = tx.send(r);
        });
        PendingReadback {
            submission,
            mapped: rx,
        }
    }

    /// Waits for `pending` and unpads the picture into `out` (resized to
    /// `width * height * 4`: tightly packed rows, top row first).
    pub fn finish(
        &self,
        device: &wgpu::Device,
        pending: PendingReadback,
        out: &mut Vec<u8>,
    ) -> Result<(), GpuError> {
        device.poll(wgpu::PollType::Wait {
            submission_index: Some(pending.submission),
            timeout: None,
        })?;
        pending.mapped.recv().map_err(|_| GpuError::MapLost)??;
        {
            let mapped = self.buffer.get_mapped_range(..)?;
            unpad_rows(
                &mapped,
                (self.width * BYTES_PER_PIXEL) as usize,
                self.padded_row_bytes as usize,
                out,
            );
        }
        self.buffer.unmap();
        Ok(())
    }
}

/// Copies `texture` (4-byte texels, `COPY_SRC`) into a new [`Readback`] after the work
/// already submitted to `queue`, and returns its texels as tightly packed rows, top row
/// first.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<u8>, GpuError> {
    let size = texture.size();
    let readback = Readback::new(device, size.width, size.height, "slider readback");
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("slider readback"),
    });
    readback.encode_copy(&mut encoder, texture)?;
    let pending = readback.start(queue.submit([encoder.finish()]));
    let mut out = Vec::new();
    readback.finish(device, pending, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_padded_to_256_bytes() {
        // ceil(4 w / 256) * 256, by hand.
        for (w, padded) in [(1, 256), (63, 256), (64, 256), (65, 512), (1280, 5120)] {
            assert_eq!(padded_bytes_per_row(w), padded, "width {w} px");
        }
    }

    #[test]
    fn unpadding_keeps_each_rows_texels_and_drops_the_padding() {
        // Two rows of 3 px (12 bytes) padded to 16: texel bytes 1..=12 and 101..=112,
        // padding 0xEE.
        let mut padded = Vec::new();
        for base in [0u8, 100] {
            padded.extend((1..=12).map(|b| base + b));
            padded.extend([0xEE; 4]);
        }
        let mut out = vec![9; 3];
        unpad_rows(&padded, 12, 16, &mut out);
        let want: Vec<u8> = (1..=12).chain(101..=112).collect();
        assert_eq!(out, want);
        // Unpadded rows come through as they are.
        unpad_rows(&want, 12, 12, &mut out);
        assert_eq!(out, want);
    }

    #[test]
    fn found_list_says_none_found_without_adapters() {
        assert_eq!(found_list(&[], &[]), "none found");
    }

    #[test]
    fn software_preference_ranks_the_cpu_adapter_first() {
        use wgpu::DeviceType as D;
        let order = |p| {
            let mut t = [
                D::Other,
                D::Cpu,
                D::VirtualGpu,
                D::IntegratedGpu,
                D::DiscreteGpu,
            ];
            t.sort_by_key(|t| rank(p, *t));
            t
        };
        assert_eq!(
            order(AdapterPreference::Hardware),
            [
                D::DiscreteGpu,
                D::IntegratedGpu,
                D::VirtualGpu,
                D::Cpu,
                D::Other
            ]
        );
        for p in [AdapterPreference::Software, AdapterPreference::SoftwareOnly] {
            assert_eq!(
                order(p),
                [
                    D::Cpu,
                    D::DiscreteGpu,
                    D::IntegratedGpu,
                    D::VirtualGpu,
                    D::Other
                ]
            );
        }
    }

    /// A 65 px wide texture (260 bytes a row, padded to 512) cleared to a colour on the
    /// software adapter reads back as exactly that colour in every texel, the padding
    /// gone; a texture of another size is refused naming both sizes.
    #[test]
    fn a_cleared_texture_reads_back_as_its_colour() {
        let gpu = create_gpu(&GpuRequest::software_on(wgpu::Backends::GL))
            .expect("llvmpipe through GL (Mesa)");
        let (w, h) = (65, 3);
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("readback test"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        // 0.2, 0.4, 0.6, 1.0 in a Unorm texture: round(255 x) = 51, 102, 153, 255.
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: None,
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: 0.2,
                        g: 0.4,
                        b: 0.6,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        gpu.queue.submit([encoder.finish()]);
        let bytes = read_texture(&gpu.device, &gpu.queue, &texture).unwrap();
        let want: Vec<u8> = [51u8, 102, 153, 255]
            .into_iter()
            .cycle()
            .take((w * h * 4) as usize)
            .collect();
        assert_eq!(bytes, want);

        let small = Readback::new(&gpu.device, 64, 3, "too small");
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let err = small.encode_copy(&mut encoder, &texture).unwrap_err();
        assert!(matches!(err, GpuError::ReadbackSize { .. }), "{err}");
        assert!(
            err.to_string().contains("65x3") && err.to_string().contains("64x3"),
            "{err}"
        );
    }
}
