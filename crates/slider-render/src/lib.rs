//! Off-screen renderer of the Slider scene: one frame, top-down, into any wgpu texture
//! view.
//!
//! What it does: draws the table and its grid, the desired path and pose, the trail
//! coloured by load phase (the paper's Fig. 11: blue unloaded, green payload 1, red
//! payload 2), the position bound `b(t)` around the desired position (red while the
//! error is outside it) and the dotted steady-state bound `rho_ss`, the Slider with its
//! attached payloads, eight nozzles and their plumes, a HUD, a legend and a scale bar.
//!
//! Inputs and outputs: [`SceneStatic`] once per run, [`FrameDesc`] per frame and
//! [`RenderOptions`] in; a picture out, into a caller's texture view ([`Renderer`], for a
//! window viewer) or as RGBA8 bytes ([`Offscreen`], [`OffscreenTarget`]), and on to PNG
//! files, an animated PNG or an MP4 ([`video`]). Adapter choice, device request and
//! texture readback, for off-screen rendering and the window viewer alike, are
//! [`device`].
//!
//! Assumptions and limits: the renderer knows neither rapier nor winit, only the plain
//! data of [`frame`]. Every number is validated first (a NaN is an error naming its
//! field). Geometry is tessellated on the CPU into one vertex buffer and drawn by one
//! shader (`shaders/scene.wgsl`); text is DejaVu Sans (`assets/fonts/`), rasterised once
//! with ab_glyph into a glyph atlas and drawn antialiased as one textured quad per
//! character (`shaders/text.wgsl`, [`text`]).
//! Output is deterministic for a given adapter and driver; pictures are compared across
//! machines with a tolerance (`tests/render/render_golden.rs`), with the backend pinned.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

pub mod device;
pub mod fonts;
pub mod frame;
pub mod gpu;
pub mod layered;
pub mod mesh;
pub mod offscreen;
pub mod panels;
pub mod replay;
pub mod scene;
pub mod scopes;
pub mod text;
pub mod video;

pub use device::{
    AdapterPreference, AdapterSummary, Gpu, GpuError, GpuRequest, Readback, create_gpu,
    read_texture, request_gpu,
};
pub use frame::{
    Camera, Colours, ContactFrame, ContactMarker, ContactScene, DockingGeom, FrameDesc,
    FreePayloadDraw, InputError, LatchDraw, Layers, MarkerKind, Overlay, OverlayLine, OverlayRect,
    OverlayText, PHASE_COLOURS, PayloadGeom, PayloadShape, RenderOptions, Rgba8, SceneStatic,
    ThrusterGeom, TrailPoint, View, body_to_world, phase_colour,
};
pub use gpu::{DrawStats, RenderError, Renderer, SCENE_WGSL, TEXT_WGSL};
pub use layered::{COMPOSITE_WGSL, TileMask};
pub use offscreen::{Offscreen, OffscreenError, OffscreenTarget, StaticCacheStats};
pub use panels::{FrameLayout, Layout, PanelRenderer, PanelsError};
pub use video::{
    ApngWriter, BackgroundSink, FrameSink, Mp4Writer, PngSequence, VideoError, VideoFormat,
    open_sink, write_png,
};

/// The egui the scope panels are drawn with, so a window viewer uses the same version.
pub use egui;
pub use egui_wgpu;
/// The wgpu the renderer is built on, so callers use the same version.
pub use wgpu;
