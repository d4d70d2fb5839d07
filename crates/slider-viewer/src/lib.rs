//! The interactive viewer: a winit window over the same renderer as the off-screen
//! path, to watch a scenario run live or to replay a run directory.
//!
//! What it does: `slider-twin view SCENARIO.toml` runs the twin live; `slider-twin view
//! RUN_DIR` (or `RUN_DIR/log.csv`) replays a recorded run. Each displayed frame is
//! [`slider_render::replay::Replay::frame_at`] of the view time drawn by
//! [`slider_render::Renderer`] into the window's surface texture (with MSAA: into a
//! multisampled texture resolved into the surface texture), plus the viewer's own chrome
//! as a render [`slider_render::frame::Overlay`]: a timeline bar at the bottom, a help
//! panel (`h`), a message top-right. The keys are in [`input::HELP`] and [`AFTER_HELP`].
//!
//! Choices made here:
//! - MSAA `auto` (the default): 4x on a GPU, 1x on a software adapter, where a 4x frame
//!   costs about five times the CPU (1280x720 under Xvfb: ~35 fps at 4x, 110+ at 1x).
//!   Screenshots are always drawn with 4x, so they match `slider-twin render`.
//! - Screenshots are drawn again off-screen at the window's size into a texture of the
//!   window's format and read back (not read from the swapchain, which need not allow
//!   copies): `s` is the window as seen, `S` the frame alone (no timeline, help or
//!   message, the pixels `render` would give with this camera); PNG files
//!   `<captures>/<scenario>/screenshots/<controller>[-live]_t<time>s[_frame].png`.
//! - Frames are paced at the display's refresh rate (from winit, 60 Hz if unknown) as
//!   well as presented with vsync, so a virtual display that does not wait does not burn
//!   the CPU; `--no-vsync` draws as fast as it can.
//! - Script times are wall-clock seconds after the first frame was shown.
//! - The live run directory is `<captures>/<name>/<controller>-live` unless `--out`;
//!   it holds the latest run (restart `r` starts a new one).
//!
//! Modules: [`playback`] (view time, speed, stepping, the live simulation and its
//! accumulator, the live run directory), [`camera`] (fit, zoom, pan, follow, high-DPI
//! layout), [`chrome`] (the overlay and the timeline's hit test), [`input`] (keys to
//! commands), [`script`] (timed input for tests), and the private winit/wgpu loop.
//! Everything but that loop is free of winit and of the GPU and is unit-tested.
//!
//! Assumptions and limits: one window; the simulation runs on the event-loop thread
//! within a compute budget per frame (a frame that cannot keep up shows "sim behind", it
//! never skips ticks); the renderer's own pixel sizes (line widths, margins) do not grow
//! with the scale factor, its text does; winit needs DISPLAY (X11) or WAYLAND_DISPLAY, and
//! without either, or when the window or event loop cannot be made, [`run`] returns
//! [`ViewerError::NoDisplay`], whose one-line message points to `slider-twin render`.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

mod app;
pub mod camera;
pub mod chrome;
pub mod input;
pub mod playback;
pub mod scopes_ui;
pub mod script;

use std::path::{Path, PathBuf};

use slider_core::control::ControllerKind;
use slider_core::scenario::Scenario;
use slider_render::replay::Replay;
use slider_sim::run::with_controller;

pub use camera::{Layout, fit_view};
pub use playback::Playback;
pub use script::Script;

/// Why the viewer could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No display to open a window on (no `DISPLAY`/`WAYLAND_DISPLAY`, or the event loop
    /// could not start); the reason.
    #[error(
        "no display: {0}; `slider-twin view` needs a window, `slider-twin render` makes pictures and videos without one"
    )]
    NoDisplay(String),
    /// `--controller` was given for a replay.
    #[error("--controller applies to live runs (a scenario file), not to a replay")]
    ControllerOnReplay,
    /// `--msaa` is not 1, 4 or auto; its value.
    #[error("--msaa {0} must be 1, 4 or auto")]
    Msaa(u32),
    /// `--speed` is outside the playback speeds.
    #[error("--speed {speed} must be {lo} to {hi}")]
    Speed {
        /// The speed given.
        speed: f64,
        /// Slowest speed.
        lo: f64,
        /// Fastest speed.
        hi: f64,
    },
    /// `--script` does not parse.
    #[error(transparent)]
    Script(#[from] script::ScriptArgError),
    /// The run directory cannot be replayed.
    #[error(transparent)]
    Replay(#[from] slider_render::replay::ReplayError),
    /// The scenario file is refused.
    #[error(transparent)]
    Scenario(#[from] slider_core::scenario::ScenarioError),
    /// Starting or saving the live run.
    #[error(transparent)]
    Session(#[from] slider_sim::session::SessionError),
    /// No adapter or device, or a screenshot readback failed.
    #[error("graphics: {0}")]
    Gpu(#[from] slider_render::device::GpuError),
    /// A frame could not be drawn.
    #[error("graphics: {0}")]
    Render(#[from] slider_render::gpu::RenderError),
    /// wgpu cannot make a surface for the window.
    #[error("graphics: cannot make a surface for the window: {0}")]
    Surface(#[source] wgpu::CreateSurfaceError),
    /// The adapter (named) offers no format for the window's surface.
    #[error("graphics: adapter {0} offers no surface format")]
    NoSurfaceFormat(String),
    /// The surface refused a frame with a validation error.
    #[error("graphics: the surface refused a frame (validation error)")]
    SurfaceValidation,
    /// winit's event loop failed.
    #[error("event loop: {0}")]
    EventLoop(#[source] winit::error::EventLoopError),
    /// The scene+scopes frame cannot be laid out or drawn.
    #[error("graphics: {0}")]
    Panels(#[from] slider_render::panels::PanelsError),
    /// `--runs` was given with `--layout scene`.
    #[error("--runs overlays runs in the scene+scopes layout, not in --layout scene")]
    RunsNeedScopes,
    /// A `--runs` directory cannot be replayed.
    #[error("--runs {}: {source}", dir.display())]
    OtherRun {
        /// The directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: Box<slider_render::replay::ReplayError>,
    },
}

/// A command-line value that is not one of the accepted ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArgError {
    /// A size is not `WIDTHxHEIGHT`; the text.
    #[error("size `{0}` must be WIDTHxHEIGHT in logical pixels, e.g. 1280x720")]
    SizeSyntax(String),
    /// A size is outside 160x120 to 8192x8192; the text.
    #[error("size `{0}`: 160x120 to 8192x8192")]
    SizeRange(String),
    /// `--msaa` is not `1`, `4` or `auto`; the text.
    #[error("--msaa `{0}` must be 1, 4 or auto")]
    Msaa(String),
}

/// Multisampling of the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Msaa {
    /// 4x on a hardware adapter, 1x on a software one (lavapipe spent ~39 ms of CPU on a
    /// 4x frame at 1280x720 under Xvfb, ~8 ms on a 1x one).
    Auto,
    /// 1 or 4 samples (4 falls back to 1 where the adapter cannot do it).
    Samples(u32),
}

/// What to show and how.
#[derive(Debug, Clone)]
pub struct ViewConfig {
    /// A scenario file (live) or a run directory / its `log.csv` (replay).
    pub path: PathBuf,
    /// Live runs: the controller instead of the scenario's own.
    pub controller: Option<ControllerKind>,
    /// Live runs: the run directory (default: `<captures>/<name>/<controller>-live`).
    pub out: Option<PathBuf>,
    /// Where screenshots go (`<captures>/<scenario>/screenshots/`) and the default live
    /// run directory's parent.
    pub captures_dir: PathBuf,
    /// Initial inner size in logical pixels.
    pub size: (u32, u32),
    /// MSAA of the window (screenshots always use 4x when the adapter can).
    pub msaa: Msaa,
    /// Initial playback speed, 0.1 to 50.
    pub speed: f64,
    /// Start paused.
    pub paused: bool,
    /// Start with the follow camera.
    pub follow: bool,
    /// Timed actions to run (`--script`); empty by default.
    pub script: Script,
    /// Present with vsync (the display rate); off to measure how fast frames can be made.
    pub vsync: bool,
    /// What the window shows: the scene alone, or (the default) the egui window of the
    /// scene beside the scopes ([`scopes_ui`]).
    pub layout: slider_render::panels::Layout,
    /// Run directories overlaid on the main run (scene+scopes: a ghost Slider each in the
    /// scene, a trace each in the scopes, in the legend's colours).
    pub runs: Vec<PathBuf>,
}

impl ViewConfig {
    /// Defaults for `path`: 1280x720, automatic MSAA, 1x, playing, vsync, `captures/`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            controller: None,
            out: None,
            captures_dir: PathBuf::from("captures"),
            size: (1280, 720),
            msaa: Msaa::Auto,
            speed: 1.0,
            paused: false,
            follow: false,
            script: Script::default(),
            vsync: true,
            layout: slider_render::panels::Layout::SceneScopes,
            runs: Vec::new(),
        }
    }
}

/// Frame-rate figures of a session (continuous drawing only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FpsReport {
    /// Frames drawn.
    pub frames: u64,
    /// Frame intervals measured (frames drawn right after another while playing).
    pub intervals: usize,
    /// Intervals over their total time (frames per second).
    pub mean_fps: f64,
    /// Median interval (ms).
    pub median_ms: f64,
    /// 95th percentile interval (ms).
    pub p95_ms: f64,
    /// Longest interval (ms).
    pub worst_ms: f64,
}

impl FpsReport {
    /// The figures of these frame intervals (s), with `frames` frames drawn in all.
    pub fn from_intervals(intervals_s: &[f64], frames: u64) -> Self {
        if intervals_s.is_empty() {
            return Self {
                frames,
                ..Self::default()
            };
        }
        let mut v = intervals_s.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize] * 1e3;
        let total: f64 = v.iter().sum();
        Self {
            frames,
            intervals: v.len(),
            mean_fps: v.len() as f64 / total,
            median_ms: q(0.5),
            p95_ms: q(0.95),
            worst_ms: v[v.len() - 1] * 1e3,
        }
    }
}

/// What a session did.
#[derive(Debug, Clone)]
pub struct ViewReport {
    /// Frame-rate figures.
    pub fps: FpsReport,
    /// The adapter used, as text.
    pub adapter: String,
    /// Window size at the end (physical pixels).
    pub size_px: (u32, u32),
    /// MSAA samples of the window.
    pub samples: u32,
    /// The surface's present mode (`Fifo`, `Immediate`, ...).
    pub present_mode: String,
    /// Screenshots written, in order.
    pub screenshots: Vec<PathBuf>,
    /// The live run's directory, for a live session.
    pub live_dir: Option<PathBuf>,
}

impl ViewReport {
    /// The `--fps-report` line.
    pub fn fps_line(&self) -> String {
        let f = &self.fps;
        format!(
            "fps: {:.1} frames/s mean over {} frame intervals ({} frames drawn); median {:.1} ms, 95th percentile {:.1} ms, worst {:.1} ms; {}x{} px, {}x MSAA, {}, adapter {}",
            f.mean_fps,
            f.intervals,
            f.frames,
            f.median_ms,
            f.p95_ms,
            f.worst_ms,
            self.size_px.0,
            self.size_px.1,
            self.samples,
            self.present_mode,
            self.adapter
        )
    }
}

/// Whether a display is named in the environment: `Err` is [`ViewerError::NoDisplay`].
pub fn display_available() -> Result<(), ViewerError> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") || set("WAYLAND_DISPLAY") || set("WAYLAND_SOCKET") {
        Ok(())
    } else {
        Err(ViewerError::NoDisplay(
            "neither DISPLAY nor WAYLAND_DISPLAY is set".into(),
        ))
    }
}

/// Loads what `cfg.path` names: a replay for a directory or a `log.csv`, a live run for
/// anything else (a scenario file).
pub fn load(cfg: &ViewConfig) -> Result<Playback, ViewerError> {
    let p = &cfg.path;
    let dir: Option<&Path> = if p.is_dir() {
        Some(p)
    } else if p.file_name().is_some_and(|n| n == "log.csv") {
        Some(p.parent().unwrap_or(Path::new(".")))
    } else {
        None
    };
    match dir {
        Some(d) => {
            if cfg.controller.is_some() {
                return Err(ViewerError::ControllerOnReplay);
            }
            let run = slider_core::rundir::read_run_dir(d)
                .map_err(slider_render::replay::ReplayError::from)?;
            // A truncated last line (a run killed mid-write) was dropped: say which.
            for w in &run.warnings {
                eprintln!("warning: {w}");
            }
            Ok(Playback::replay(Replay::of_run(run)?))
        }
        None => {
            let mut s = Scenario::load(p)?;
            if let Some(c) = cfg.controller {
                s = with_controller(&s, c);
            }
            let out = cfg.out.clone().unwrap_or_else(|| {
                cfg.captures_dir
                    .join(&s.file.name)
                    .join(format!("{}-live", s.file.controller.as_str()))
            });
            Ok(Playback::live(s, out)?)
        }
    }
}

/// Opens the window and runs until quit: checks the input first, then the display.
pub fn run(cfg: &ViewConfig) -> Result<ViewReport, ViewerError> {
    if let Msaa::Samples(n) = cfg.msaa
        && n != 1
        && n != 4
    {
        return Err(ViewerError::Msaa(n));
    }
    let (lo, hi) = playback::SPEED_RANGE;
    if !(cfg.speed.is_finite() && (lo..=hi).contains(&cfg.speed)) {
        return Err(ViewerError::Speed {
            speed: cfg.speed,
            lo,
            hi,
        });
    }
    if !cfg.runs.is_empty() && cfg.layout == slider_render::panels::Layout::Scene {
        return Err(ViewerError::RunsNeedScopes);
    }
    let others = cfg
        .runs
        .iter()
        .map(|dir| {
            Replay::load(dir).map_err(|source| ViewerError::OtherRun {
                dir: dir.clone(),
                source: Box::new(source),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let playback = load(cfg)?;
    display_available()?;
    app::run(cfg, playback, cfg.script.clone(), others)
}

fn parse_size(s: &str) -> Result<(u32, u32), ArgError> {
    let bad = || ArgError::SizeSyntax(s.to_string());
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(160..=8192).contains(&w) || !(120..=8192).contains(&h) {
        return Err(ArgError::SizeRange(s.to_string()));
    }
    Ok((w, h))
}

fn parse_msaa(s: &str) -> Result<Msaa, ArgError> {
    match s {
        "auto" => Ok(Msaa::Auto),
        "1" => Ok(Msaa::Samples(1)),
        "4" => Ok(Msaa::Samples(4)),
        other => Err(ArgError::Msaa(other.to_string())),
    }
}

fn parse_controller(s: &str) -> Result<ControllerKind, slider_core::control::UnknownController> {
    s.parse()
}

/// What `slider-twin view --help` prints after the options.
pub const AFTER_HELP: &str = "\
Keys (h in the window shows them): space play/pause; left/right one control tick when paused
(shift: 1 s); home/end; up/down or +/- speed 0.1x..50x, 0 real time; r restart; t b p g u toggle
trail, bounds, plumes, grid, HUD; wheel or pgup/pgdn zoom at the cursor, left-drag pan, c fit the
table, f follow the Slider; click or drag the timeline bar to scrub; s screenshot of the window, S of
the frame alone (captures/<scenario>/screenshots/); live runs: 1..9 attach/detach that payload,
right-drag from the Slider pushes it (0.5 N s per metre of drag, at most 0.25 N s); q or esc quits.

Live runs step the simulation by whole control ticks as the view time needs them, so the log does
not depend on the frame rate; it is written (log.csv, metrics.json, scenario.toml, and inputs.csv
for anything done by hand) to --out when the run ends and on quit. Stepping back in a live run
moves through the ticks computed so far; the simulation is not rewound.

--script: one event per line or per `;`: `at SECONDS ACTION` (wall-clock seconds after the first
frame) or `at end ACTION` (when playback reaches the end); actions: key NAME (a character, space,
left, right, up, down, home, end, esc, pageup, pagedown, with shift+ or ctrl+), click X Y,
drag left|right X0 Y0 X1 Y1, wheel LINES [X Y], move X Y, resize W H (physical pixels), quit.
Example: --script 'at 0.5 key space; at 1 key s; at 2 quit'.

Without a display (DISPLAY or WAYLAND_DISPLAY) it says so and exits with code 2; use
`slider-twin render` for pictures and videos without a window.";

/// The `slider-twin view` command line.
#[derive(clap::Args, Debug, Clone)]
#[command(after_help = AFTER_HELP)]
pub struct ViewArgs {
    /// A scenario file (.toml) to run live, or a run directory (log.csv + scenario.toml) to replay
    pub path: PathBuf,
    /// Live runs: the controller to use instead of the scenario's own
    #[arg(long, value_parser = parse_controller)]
    pub controller: Option<ControllerKind>,
    /// Live runs: the run directory written on quit or at the end [default: captures/<name>/<controller>-live]
    // This doc comment is also the `--help` text, where `<name>` reads as a placeholder,
    // not an HTML tag.
    #[allow(rustdoc::invalid_html_tags)]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Window size WIDTHxHEIGHT in logical pixels
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Multisampling of the window: 1, 4, or auto (4 on a GPU, 1 on a software adapter,
    /// where 4x costs about five times the CPU per frame); screenshots always use 4
    #[arg(long, default_value = "auto", value_parser = parse_msaa)]
    pub msaa: Msaa,
    /// Initial playback speed, 0.1 to 50 (keys up/down or + - change it)
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Start paused
    #[arg(long)]
    pub paused: bool,
    /// Start with the camera following the Slider
    #[arg(long)]
    pub follow: bool,
    /// Scripted input: a file, or the text itself (`at 0.5 key space; at 2 quit`); see below
    #[arg(long)]
    pub script: Option<String>,
    /// Print the measured frame rate at exit
    #[arg(long)]
    pub fps_report: bool,
    /// Present as fast as possible instead of at the display rate
    #[arg(long)]
    pub no_vsync: bool,
    /// scene+scopes (default: the scene beside the scopes, a timeline with the payload
    /// events, buttons, an inspector) or scene (the scene alone with the overlay bar)
    #[arg(long, default_value = "scene+scopes")]
    pub layout: slider_render::panels::Layout,
    /// Further run directories overlaid on PATH's run or live run (scene+scopes: a ghost
    /// Slider each in the scene, a trace each in the scopes), comma-separated
    #[arg(long, value_delimiter = ',')]
    pub runs: Vec<PathBuf>,
}

impl ViewArgs {
    /// The configuration these arguments give; fails on a script that does not parse.
    pub fn config(&self) -> Result<ViewConfig, ViewerError> {
        let script = match &self.script {
            Some(s) => Script::from_arg(s)?,
            None => Script::default(),
        };
        Ok(ViewConfig {
            controller: self.controller,
            out: self.out.clone(),
            size: self.size,
            msaa: self.msaa,
            speed: self.speed,
            paused: self.paused,
            follow: self.follow,
            script,
            vsync: !self.no_vsync,
            layout: self.layout,
            runs: self.runs.clone(),
            ..ViewConfig::new(&self.path)
        })
    }
}

/// `slider-twin view`: runs the viewer and prints the frame-rate line if asked.
pub fn run_cli(args: &ViewArgs) -> Result<(), ViewerError> {
    let cfg = args.config()?;
    let report = run(&cfg)?;
    if args.fps_report {
        println!("{}", report.fps_line());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_report_of_intervals() {
        let r = FpsReport::from_intervals(&[0.02, 0.01, 0.03, 0.02], 5);
        assert!((r.mean_fps - 50.0).abs() < 1e-9);
        assert!((r.median_ms - 20.0).abs() < 1e-9 || (r.median_ms - 30.0).abs() < 1e-9);
        assert!((r.worst_ms - 30.0).abs() < 1e-9);
        assert_eq!(FpsReport::from_intervals(&[], 1).mean_fps, 0.0);
    }

    #[test]
    fn bad_options_are_refused_before_any_window() {
        let mut cfg = ViewConfig::new("assets/scenarios/hold_noload.toml");
        cfg.msaa = Msaa::Samples(2);
        assert!(matches!(run(&cfg), Err(ViewerError::Msaa(2))));
        cfg.msaa = Msaa::Samples(4);
        cfg.speed = 100.0;
        assert!(matches!(run(&cfg), Err(ViewerError::Speed { .. })));
        let cfg = ViewConfig::new("no/such/scenario.toml");
        let e = load(&cfg).err().unwrap().to_string();
        assert!(e.contains("no/such/scenario.toml"), "{e}");
    }
}
