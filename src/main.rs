//! The `slider-twin` command line: a thin layer over the library.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use slider_twin::control::ControllerKind;
use slider_twin::metrics::compare_table;
use slider_twin::render::frame::{Camera, RenderOptions};
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::panels::{Layout, render_panel_frames, render_panel_still};
use slider_twin::render::replay::{
    DEFAULT_TABLE_SIZE_M, MAX_VIDEO_FRAMES, Output, Replay, output_path, record_of, render_frames,
    render_overview, render_still,
};
use slider_twin::render::video::{
    BackgroundSink, FrameSink, VideoFormat, ffmpeg_available, open_sink,
};
use slider_twin::run::{default_out_dir, with_controller};
use slider_twin::scenario::Scenario;
use slider_twin::session::{Interrupt, ObserverError, Progress, RunOutcome, RunSession, Stop};
use slider_twin::sim::check;

/// mimalloc rather than the system allocator: rapier allocates solver buffers every physics
/// step (README, "Speed").
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "slider-twin",
    version,
    about = "Digital twin of the LTU Slider air-bearing testbed: BLF and ASMC payload experiments"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario; writes log.csv, metrics.json and scenario.toml and prints the metrics.
    Run {
        /// Scenario file (TOML), e.g. assets/scenarios/tracking.toml
        scenario: PathBuf,
        /// Controller to use instead of the scenario's own.
        #[arg(long, value_parser = parse_controller)]
        controller: Option<ControllerKind>,
        /// Output directory [default: captures/<scenario name>/<controller>]
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also render the run while it runs, into <out>/render/ (see `render` for the options)
        #[arg(long)]
        render: bool,
        #[command(flatten)]
        video: VideoArgs,
    },
    /// Replay a run directory (log.csv + scenario.toml) into frames, an MP4 or an animated PNG.
    Render {
        /// A run directory, as `run` writes it
        log_dir: PathBuf,
        /// Output directory [default: <LOG_DIR>/render]
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only this time range of the log (s)
        #[arg(long)]
        from: Option<f64>,
        #[arg(long)]
        to: Option<f64>,
        /// One PNG at this time (s) instead of a video
        #[arg(long, conflicts_with = "overview")]
        still: Option<f64>,
        /// One PNG of the whole run (path, trail by load phase, bounds), like the paper's Fig. 11
        #[arg(long)]
        overview: bool,
        /// scene (the table alone), scene+scopes (the table beside time plots of the errors in
        /// their bounds, wrench, valves and gains, with a cursor) or auto: scene+scopes for
        /// videos of at least 960x540, the scene for stills, the overview and smaller frames
        #[arg(long, default_value = "auto", value_parser = parse_layout)]
        layout: LayoutArg,
        /// Further run directories overlaid on LOG_DIR's (scene+scopes: each run in its
        /// colour in the legend and the scopes, a ghost Slider in the scene), comma-separated
        #[arg(long, value_delimiter = ',')]
        runs: Vec<PathBuf>,
        #[command(flatten)]
        video: VideoArgs,
    },
    /// Run a scenario with both controllers and print the paper's Table 3 layout.
    Compare {
        /// Scenario file (TOML)
        scenario: PathBuf,
        /// Parent directory for the two runs [default: captures/<scenario name>]
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a scenario file without running it.
    Validate {
        /// Scenario file (TOML)
        scenario: PathBuf,
    },
    /// Watch a scenario live in a window, or replay a run directory (keys: press h in the window).
    View(slider_twin::viewer::ViewArgs),
    /// Run a sweep file: many cases of a scenario in parallel; writes sweep.csv, summary.md, plots/.
    Sweep(SweepArgs),
    /// Join the sweep.csv of shards (`sweep --shard I/N`) into one sweep directory.
    SweepMerge(SweepMergeArgs),
    /// Run scenarios with every controller and write report.md and report.html (Tables 2 and 3, figures, calibration).
    Report(ReportArgs),
    /// Tune every controller by the written protocol and fit the platform to the paper's Table 2.
    Calibrate(CalibrateArgs),
    /// Import a recording (rosbag2 .mcap/.db3/bag directory, or CSV/TSV) into a run directory.
    Import(ImportArgs),
    /// Write a run directory (twin or imported) as a file of another format (MCAP).
    Export(ExportArgs),
    /// Fit platform parameters to a recording (multiple shooting, Levenberg-Marquardt); writes identified.toml, residual figures and a fitted scenario.toml.
    Identify(IdentifyArgs),
    /// Compare a recording with the twin closed loop (its reference) and open loop (its commands); figures, residuals, metrics, both run directories.
    CompareReal(CompareRealArgs),
    /// The twin as a ROS 2 participant (software in the loop): publishes the measured pose, takes thrust, valve or wrench commands; writes a run directory.
    Bridge(BridgeArgs),
    /// One of the twin's controllers as a ROS 2 node (`--ros`): odometry in, thrust commands or valve states out, to drive a table or a bridge; writes a run directory.
    Control(ControlArgs),
}

/// `control --ros`: see the README's "ROS 2 bridge".
#[derive(clap::Args)]
struct ControlArgs {
    #[command(flatten)]
    common: RosArgs,
    /// Run as a ROS 2 node (the only mode: the in-process loop is `run`)
    #[arg(long)]
    ros: bool,
    /// Controller to use instead of the scenario's own
    #[arg(long, value_parser = parse_controller)]
    controller: Option<ControllerKind>,
    /// thrusts (/slider/thrust_cmd, the receiver's PWM makes the pulses) or valves (the scenario's PWM in the node, /slider/valves per physics step)
    #[arg(long, default_value = "thrusts", value_parser = parse_publish)]
    publish: slider_twin::ros::node::Publish,
    /// No odometry for this long (s) after the first: the node stops
    #[arg(long, default_value_t = 2.0)]
    pose_timeout_s: f64,
}

/// What `bridge` and `control --ros` both take.
#[derive(clap::Args)]
struct RosArgs {
    /// Scenario file (TOML)
    scenario: PathBuf,
    /// realtime (paced by the wall clock) or lockstep (one tick per message of the peer: a command for bridge, with /clock published; an odometry message for control)
    #[arg(long, default_value = "realtime", value_parser = parse_clock)]
    clock: slider_twin::ros::bridge::ClockMode,
    /// Output directory [default: captures/<scenario name>/bridge, or control-<controller>]
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    dds: DdsArgs,
    /// How long to wait for the ROS 2 peer before the first tick (s) (control: the table, a publisher of /slider/odom)
    #[arg(long, default_value_t = 30.0)]
    wait_peer_s: f64,
}

impl RosArgs {
    /// The scenario (changed by `edit`), checked; the output directory (`default` below
    /// `captures/<scenario name>/` unless `--out`).
    fn scenario_and_out(
        &self,
        edit: impl FnOnce(Scenario) -> Scenario,
        default: impl FnOnce(&Scenario) -> String,
    ) -> Result<(Scenario, PathBuf)> {
        let s = edit(Scenario::load(&self.scenario)?);
        check(&s)?;
        let out = self.out.clone().unwrap_or_else(|| {
            PathBuf::from("captures")
                .join(&s.file.name)
                .join(default(&s))
        });
        Ok((s, out))
    }
}

fn control_command(a: ControlArgs) -> Result<()> {
    use slider_twin::ros::node::{NodeConfig, run_control};
    anyhow::ensure!(
        a.ros,
        "control runs the controller as a ROS 2 node: add --ros (the in-process loop is `run`)"
    );
    let r = &a.common;
    let (s, out) = r.scenario_and_out(
        |s| match a.controller {
            Some(c) => with_controller(&s, c),
            None => s,
        },
        |s| format!("control-{}", s.file.controller.as_str()),
    )?;
    let cfg = NodeConfig {
        clock: r.clock,
        publish: a.publish,
        dds: r.dds.config()?,
        wait_peer_s: r.wait_peer_s,
        pose_timeout_s: a.pose_timeout_s,
    };
    eprintln!(
        "control: {} with {} on DDS domain {} ({}, publishing {}), waiting for odometry",
        s.file.name,
        s.file.controller.as_str(),
        cfg.dds.domain_id,
        r.clock.as_str(),
        a.publish.as_str()
    );
    let done = run_control(&s, &out, &cfg, interrupt()?)
        .with_context(|| format!("control node of {} into {}", s.file.name, out.display()))?;
    if done.refused_odometry > 0 {
        eprintln!(
            "control: {} odometry messages refused (undecodable or not finite)",
            done.refused_odometry
        );
    }
    eprintln!("wrote {}", out.display());
    if !done.metrics.complete {
        return Err(RunStopped {
            message: format!(
                "control node stopped after {} of {} ticks: {}; {} holds what it logged",
                done.rows.len(),
                s.n_ticks(),
                done.metrics.stop_reason.clone().unwrap_or_default(),
                out.display()
            ),
            code: 3,
        }
        .into());
    }
    print!("{}", done.metrics.table());
    Ok(())
}

/// `bridge`: see the README's "ROS 2 bridge".
#[derive(clap::Args)]
struct BridgeArgs {
    #[command(flatten)]
    common: RosArgs,
    /// No valid command for this long (s, wall time): every valve closed, counted, logged
    #[arg(long, default_value_t = 0.5)]
    command_timeout_s: f64,
}

/// Where the DDS participant talks.
#[derive(clap::Args)]
struct DdsArgs {
    /// DDS domain ID [default: $ROS_DOMAIN_ID, else 0]
    #[arg(long)]
    domain_id: Option<u16>,
    /// Use and advertise 127.0.0.1 only (a peer on this machine)
    #[arg(long)]
    loopback: bool,
}

impl DdsArgs {
    fn config(&self) -> Result<slider_twin::ros::dds::DdsConfig> {
        let domain_id = match self.domain_id {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(v) => v
                    .trim()
                    .parse()
                    .with_context(|| format!("ROS_DOMAIN_ID = {v:?} is not a domain ID"))?,
                Err(_) => 0,
            },
        };
        anyhow::ensure!(
            domain_id <= 232,
            "--domain-id {domain_id}: a DDS domain ID is 0 to 232"
        );
        Ok(slider_twin::ros::dds::DdsConfig {
            domain_id,
            loopback: self.loopback,
        })
    }
}

fn parse_clock(s: &str) -> Result<slider_twin::ros::bridge::ClockMode, String> {
    use slider_twin::ros::bridge::ClockMode;
    match s {
        "realtime" => Ok(ClockMode::Realtime),
        "lockstep" => Ok(ClockMode::Lockstep),
        other => Err(format!("{other:?}: realtime or lockstep")),
    }
}

fn parse_publish(s: &str) -> Result<slider_twin::ros::node::Publish, String> {
    use slider_twin::ros::node::Publish;
    match s {
        "thrusts" => Ok(Publish::Thrusts),
        "valves" => Ok(Publish::Valves),
        other => Err(format!("{other:?}: thrusts or valves")),
    }
}

fn bridge_command(a: BridgeArgs) -> Result<()> {
    use slider_twin::ros::bridge::{BridgeConfig, run_bridge};
    let r = &a.common;
    let (s, out) = r.scenario_and_out(|s| s, |_| "bridge".into())?;
    let cfg = BridgeConfig {
        clock: r.clock,
        dds: r.dds.config()?,
        command_timeout_s: a.command_timeout_s,
        wait_peer_s: r.wait_peer_s,
    };
    eprintln!(
        "bridge: {} on DDS domain {} ({}), waiting for a peer",
        s.file.name,
        cfg.dds.domain_id,
        r.clock.as_str()
    );
    let done = run_bridge(&s, &out, &cfg, interrupt()?)
        .with_context(|| format!("bridge of {} into {}", s.file.name, out.display()))?;
    let st = &done.stats;
    eprintln!(
        "bridge: {} ticks, {} on commands, {} timed out ({} timeouts), {} refused, {} late",
        st.ticks,
        st.commanded_ticks,
        st.timeout_ticks,
        st.timeouts,
        st.refused.values().sum::<usize>(),
        st.late_ticks
    );
    if let Some(l) = st.latency_ms {
        eprintln!(
            "bridge: pose to command {:.3} ms median, {:.3} ms p99 ({} samples)",
            l.median, l.p99, l.n
        );
    }
    if let Some(r) = st.ticks_per_s {
        eprintln!("bridge: {r:.0} ticks/s");
    }
    let m = outcome_or_stop(&s, &out, done.run)?;
    eprintln!("wrote {}", out.display());
    print!("{}", m.table());
    Ok(())
}

/// `identify`: see the README's "Identification".
#[derive(clap::Args)]
struct IdentifyArgs {
    /// A run directory (from `import`, or any twin run)
    real_dir: PathBuf,
    /// Parameters to fit, comma separated (mass_kg, izz_kgm2, com_x_m, com_y_m, thrust_factor_1..8 or thrust_factors, open_delay_s, close_delay_s, latency_s, force_bias_x_n, force_bias_y_n, torque_bias_nm, tilt_x_rad, tilt_y_rad; groups com, force_bias, tilt)
    #[arg(long)]
    params: String,
    /// Window length of the multiple shooting (s)
    #[arg(long, default_value_t = slider_twin::ident::fit::DEFAULT_WINDOW_S)]
    window: f64,
    /// Output directory (identified.toml, residuals.png/.svg, scenario.toml)
    #[arg(long)]
    out: PathBuf,
}

/// `compare-real`: see the README's "Real against twin".
#[derive(clap::Args)]
struct CompareRealArgs {
    /// A run directory (from `import`, or any twin run)
    real_dir: PathBuf,
    /// Scenario for the twin [default: the recording's scenario.toml]
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Controller of the closed-loop twin [default: the scenario's]
    #[arg(long, value_parser = parse_controller)]
    controller: Option<ControllerKind>,
    /// Output directory
    #[arg(long)]
    out: PathBuf,
    /// Skip the video (DIR/render/): the recording with both twins as ghosts, scene+scopes
    #[arg(long)]
    no_video: bool,
    #[command(flatten)]
    video: VideoArgs,
}

fn identify_command(a: IdentifyArgs) -> Result<()> {
    use slider_twin::ident;
    let params = ident::parse_list(&a.params)?;
    let rec = ident::Recording::load(&a.real_dir)?;
    for w in &rec.warnings {
        eprintln!("warning: {w}");
    }
    let bar = ProgressBar::new(1).with_message("identify");
    bar.set_style(
        ProgressStyle::with_template("{msg:>16} [{bar:40}] {pos}/{len} replays {elapsed_precise}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let opts = ident::Options {
        params,
        window_s: a.window,
    };
    let id = ident::identify(&rec, &opts, &mut |p: ident::fit::Progress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        bar.set_message(p.stage);
    })?;
    bar.finish_and_clear();
    if !id.unidentifiable.is_empty() {
        let names: Vec<String> = id.unidentifiable.iter().map(|(p, _)| p.name()).collect();
        eprintln!(
            "warning: not identifiable from this recording, held at their nominal values and not fitted: {} \
             (scaling them together gives the same motion; fix one of them, e.g. the mass, and fit the others)",
            names.join(", ")
        );
    }
    ident::output::write_outputs(&id, &rec, &a.out)?;
    for e in &id.estimates {
        eprintln!(
            "{:>16} = {:.6} +- {:.2e} (nominal {})",
            e.param.name(),
            e.value,
            e.std_error,
            e.nominal
        );
    }
    let pos = |r: [f64; 3]| (r[0] * r[0] + r[1] * r[1]).sqrt();
    eprintln!(
        "residual RMS: position {:.3e} m -> {:.3e} m, heading {:.3e} rad -> {:.3e} rad; wrote {}",
        pos(id.rms_before),
        pos(id.rms_after),
        id.rms_before[2],
        id.rms_after[2],
        a.out.display()
    );
    Ok(())
}

fn compare_real_command(a: CompareRealArgs) -> Result<()> {
    use slider_twin::ident;
    if !a.no_video {
        a.video.check()?;
    }
    let rec = ident::Recording::load(&a.real_dir)?;
    let scenario = a.scenario.as_deref().map(Scenario::load).transpose()?;
    let c = ident::compare::compare_real(
        &rec,
        scenario.as_ref(),
        a.controller,
        &a.out,
        Some(interrupt()?),
        |_, _| {},
    )?;
    for (i, (n, u, _)) in ident::compare::STATES.iter().enumerate() {
        eprintln!(
            "{n:>6} ({u}): closed loop RMS {:.3e} max {:.3e}; open loop RMS {:.3e} max {:.3e}",
            c.closed_stats.rms[i], c.closed_stats.max[i], c.open_stats.rms[i], c.open_stats.max[i]
        );
    }
    eprintln!("wrote {}", a.out.join("comparison.md").display());
    // The video of the three: the recording, each twin a ghost in the scene and a trace in
    // the scopes, labelled by what it is. Not after a stop: the closed loop is cut short.
    if !a.no_video && c.closed_stop.is_none() {
        let label = |dir: &Path, what: String| -> Result<Replay> {
            let run = slider_core::rundir::read_run_dir(dir)?;
            for w in &run.warnings {
                eprintln!("warning: {}: {w}", dir.display());
            }
            let mut r = Replay::of_run(run)?;
            r.scene.controller_name = what;
            Ok(r)
        };
        let ctrl = c.closed_loop_controller.to_uppercase();
        let real = label(&a.real_dir, "real".into())?;
        let others = [
            label(&c.closed_dir, format!("twin, closed loop ({ctrl})"))?,
            label(&c.open_dir, "twin, open loop".into())?,
        ];
        render_replays(
            &real,
            &others,
            &a.out.join("render"),
            RenderRange::default(),
            LayoutArg::Fixed(Layout::SceneScopes),
            &a.video,
        )?;
    }
    if let Some(st) = &c.closed_stop {
        return Err(RunStopped {
            message: format!(
                "compare-real: the closed-loop twin stopped after {} of {} ticks: {}; {} holds its rows, comparison.md covers the first {} rows of the recording (no video)",
                st.ticks,
                st.total_ticks,
                st.reason,
                c.closed_dir.display(),
                st.rows_compared
            ),
            code: st.signal.map_or(3, |s| (128 + s).clamp(0, 255) as u8),
        }
        .into());
    }
    Ok(())
}

/// `import`: see the README's "ROS 2 interface" for the rules and the map file.
#[derive(clap::Args)]
struct ImportArgs {
    /// A rosbag2 recording (.mcap, .db3 or its directory) or a CSV/TSV file
    recording: PathBuf,
    /// Map file (TOML): topic and column names, TF frame, units, time offset, payload events
    #[arg(long)]
    map: Option<PathBuf>,
    /// Scenario that describes the platform, payloads and bounds of the recording
    #[arg(long, default_value = "assets/scenarios/tracking.toml")]
    scenario: PathBuf,
    /// Output run directory (log.csv, metrics.json, scenario.toml, import.json)
    #[arg(long)]
    out: PathBuf,
}

/// `export`.
#[derive(clap::Args)]
struct ExportArgs {
    /// A run directory (log.csv)
    run_dir: PathBuf,
    /// Output format: mcap
    #[arg(long, default_value = "mcap", value_parser = ["mcap"])]
    format: String,
    /// Output file
    #[arg(long)]
    out: PathBuf,
}

fn import_command(a: ImportArgs) -> Result<()> {
    let map = match &a.map {
        Some(p) => slider_twin::record::ImportMap::load(p)?,
        None => slider_twin::record::ImportMap::default(),
    };
    let base = Scenario::load(&a.scenario)?;
    let imported = slider_twin::record::import(&a.recording, &map, &base)?;
    for w in &imported.report.warnings {
        eprintln!("warning: {w}");
    }
    slider_twin::record::write_run_dir(&a.out, &imported)?;
    eprintln!(
        "imported {} rows ({} warning(s)) into {}",
        imported.rows.len(),
        imported.report.warnings.len(),
        a.out.display()
    );
    Ok(())
}

fn export_command(a: ExportArgs) -> Result<()> {
    slider_twin::record::export_mcap(&a.run_dir, &a.out)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

/// `calibrate`: see `src/calibrate/mod.rs` for the protocol.
#[derive(clap::Args)]
struct CalibrateArgs {
    /// Calibration file with `[tuning]` and `[platform_fit]`
    #[arg(long, default_value = "assets/report/calibration.toml")]
    calibration: PathBuf,
    /// Result file (JSON) [the shipped one is assets/report/calibration_result.json]
    #[arg(long, default_value = "captures/calibrate/calibration_result.json")]
    out: PathBuf,
    /// Write the result into every scenario file the protocol names (comments kept), only when every search converged
    #[arg(long)]
    apply: bool,
}

/// `report`: see `src/report/mod.rs` for what it writes.
#[derive(clap::Args)]
struct ReportArgs {
    /// Scenario files [default: every assets/scenarios/*.toml]
    scenarios: Vec<PathBuf>,
    /// Output directory
    #[arg(long, default_value = "captures/report")]
    out: PathBuf,
    /// Calibration file (reasons, sensitivity, remedy demos) [default: assets/report/calibration.toml, skipped when missing]
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Skip the sensitivity runs (each calibrated parameter halved and doubled)
    #[arg(long)]
    no_sensitivity: bool,
    /// Skip the ablations, sweeps and conclusions
    #[arg(long)]
    no_ablations: bool,
}

/// `sweep`: see `src/sweep/mod.rs` for the sweep file format.
#[derive(clap::Args)]
struct SweepArgs {
    /// Sweep file (TOML), e.g. assets/sweeps/latency.toml
    sweep: PathBuf,
    /// Worker threads [default: all cores]
    #[arg(long)]
    threads: Option<usize>,
    /// Run only the cases with index % N == I (I/N), for a campaign over many machines [default: from SLURM_ARRAY_TASK_ID/_COUNT or JOB_COMPLETION_INDEX/SLIDER_TWIN_SHARD_COUNT when set]
    #[arg(long, conflicts_with = "case")]
    shard: Option<slider_twin::sweep::Shard>,
    /// Output directory [default: captures/sweeps/<name>/, shard-I-of-N/ or case-K/ in it; with --emit-*: slurm-N/ or k8s-N/ in it]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Rerun case K alone and write its full run directory (log.csv, metrics.json, scenario.toml)
    #[arg(long)]
    case: Option<usize>,
    /// Write a Slurm job array of N shards, its afterok merge job and submit.sh into --out (runs a pilot case to size them) instead of running
    #[arg(long, value_name = "N", conflicts_with_all = ["case", "shard", "emit_k8s"])]
    emit_slurm: Option<usize>,
    /// Write a Kubernetes Indexed Job of N shards, its merge Job and submit-k8s.sh into --out instead of running
    #[arg(long, value_name = "N", conflicts_with_all = ["case", "shard"])]
    emit_k8s: Option<usize>,
    /// The slider-twin binary the job files run [default: this executable]
    #[arg(long, value_name = "PATH")]
    binary: Option<PathBuf>,
    /// Container image of the Kubernetes jobs [default: slider-twin:<version>]
    #[arg(long, requires = "emit_k8s")]
    image: Option<String>,
    /// PersistentVolumeClaim mounted at --out in the Kubernetes jobs [default: slider-twin-sweeps]
    #[arg(long, requires = "emit_k8s")]
    claim: Option<String>,
}

/// `sweep-merge`.
#[derive(clap::Args)]
struct SweepMergeArgs {
    /// Shard directories (each with sweep.csv and sweep.json)
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output directory [default: captures/sweeps/<name>/]
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Video settings shared by `render` and `run --render`.
#[derive(clap::Args, Clone)]
struct VideoArgs {
    /// Frames per second of the video
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Frame size WIDTHxHEIGHT in pixels
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: (u32, u32),
    /// png (numbered frames), mp4 (H.264 through ffmpeg) or apng (animated PNG)
    #[arg(long, default_value = "mp4", value_parser = parse_format)]
    format: VideoFormat,
    /// Multisampling: 1 or 4
    #[arg(long, default_value_t = 4)]
    msaa: u32,
    /// Keep the Slider at the centre of the frame (metres per pixel)
    #[arg(long)]
    follow: Option<f64>,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("size `{s}` must be WIDTHxHEIGHT in pixels, e.g. 1280x720");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!(
            "size `{s}`: width and height must be 16 to 8192 pixels"
        ));
    }
    Ok((w, h))
}

/// `--layout`: a layout, or auto (see `Render`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum LayoutArg {
    Auto,
    Fixed(Layout),
}

fn parse_layout(s: &str) -> Result<LayoutArg, String> {
    match s {
        "auto" => Ok(LayoutArg::Auto),
        other => other
            .parse::<Layout>()
            .map(LayoutArg::Fixed)
            .map_err(|e| format!("{e}, or auto")),
    }
}

/// Smallest frame `--layout auto` draws with the scopes: below it their text is too small
/// to read.
const AUTO_SCOPES_MIN_PX: (u32, u32) = (960, 540);

fn parse_format(s: &str) -> Result<VideoFormat, String> {
    match s {
        "png" => Ok(VideoFormat::PngSequence),
        "mp4" => Ok(VideoFormat::Mp4),
        "apng" => Ok(VideoFormat::Apng),
        other => Err(format!(
            "unknown format `{other}` (expected png, mp4 or apng)"
        )),
    }
}

impl VideoArgs {
    fn check(&self) -> Result<()> {
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 240.0) {
            anyhow::bail!("--fps {} must be a number in (0, 240]", self.fps);
        }
        if self.msaa != 1 && self.msaa != 4 {
            anyhow::bail!("--msaa {} must be 1 or 4", self.msaa);
        }
        if let Some(m) = self.follow.filter(|m| !(m.is_finite() && *m > 0.0)) {
            anyhow::bail!("--follow {m} must be a positive number of metres per pixel");
        }
        if self.format == VideoFormat::Mp4 && !ffmpeg_available() {
            anyhow::bail!(
                "--format mp4 needs the `ffmpeg` program on PATH (apt-get install ffmpeg), or use --format apng or png"
            );
        }
        Ok(())
    }

    fn options(&self) -> RenderOptions {
        let mut o = RenderOptions {
            width: self.size.0,
            height: self.size.1,
            samples: self.msaa,
            ..RenderOptions::default()
        };
        if let Some(m) = self.follow {
            o.camera = Camera::Follow { metres_per_px: m };
        }
        o
    }
}

/// A headless renderer on the adapter the environment asks for (WGPU_BACKEND,
/// SLIDER_ADAPTER), announced on stderr.
fn offscreen(opts: RenderOptions) -> Result<Offscreen> {
    let req = GpuRequest::from_env()?;
    let o = Offscreen::new(&req, opts)?;
    eprintln!("adapter: {}", o.gpu.adapter);
    Ok(o)
}

fn frame_bar(total: usize) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::new(total as u64).with_message("render");
    pb.set_style(
        ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} frames {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    Some(pb)
}

#[allow(clippy::too_many_arguments)]
fn render_dir(
    log_dir: &Path,
    out: Option<PathBuf>,
    from: Option<f64>,
    to: Option<f64>,
    still: Option<f64>,
    overview: bool,
    layout: LayoutArg,
    runs: &[PathBuf],
    video: &VideoArgs,
) -> Result<()> {
    if still.is_none() && !overview {
        video.check()?;
    } else if let Some(t) = still.filter(|t| !t.is_finite()) {
        anyhow::bail!("--still {t} must be a finite time in seconds");
    }
    for (name, v) in [("--from", from), ("--to", to)] {
        if let Some(v) = v.filter(|v| !v.is_finite()) {
            anyhow::bail!("{name} {v} must be a finite time in seconds");
        }
    }
    let run = slider_core::rundir::read_run_dir(log_dir)?;
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    let replay = Replay::of_run(run)?;
    let mut others = Vec::new();
    for dir in runs {
        let run = slider_core::rundir::read_run_dir(dir)?;
        for w in &run.warnings {
            eprintln!("warning: {}: {w}", dir.display());
        }
        others.push(Replay::of_run(run)?);
    }
    let out = out.unwrap_or_else(|| log_dir.join("render"));
    let range = RenderRange {
        from,
        to,
        still,
        overview,
    };
    render_replays(&replay, &others, &out, range, layout, video)
}

/// What of a replay `render` draws: a time range of a video, one still, or the overview.
#[derive(Debug, Clone, Copy, Default)]
struct RenderRange {
    from: Option<f64>,
    to: Option<f64>,
    still: Option<f64>,
    overview: bool,
}

/// Renders `replay` (with `others` overlaid in scene+scopes) into `out`.
fn render_replays(
    replay: &Replay,
    others: &[Replay],
    out: &Path,
    range: RenderRange,
    layout: LayoutArg,
    video: &VideoArgs,
) -> Result<()> {
    let RenderRange {
        from,
        to,
        still,
        overview,
    } = range;
    let layout = match layout {
        LayoutArg::Fixed(l) => l,
        LayoutArg::Auto
            if still.is_none()
                && !overview
                && video.size.0 >= AUTO_SCOPES_MIN_PX.0
                && video.size.1 >= AUTO_SCOPES_MIN_PX.1 =>
        {
            Layout::SceneScopes
        }
        LayoutArg::Auto => Layout::Scene,
    };
    if overview && layout == Layout::SceneScopes {
        anyhow::bail!("--overview draws the scene only; drop --layout scene+scopes");
    }
    if !others.is_empty() && layout == Layout::Scene {
        anyhow::bail!("--runs overlays runs in the scene+scopes layout; add --layout scene+scopes");
    }
    let replays: Vec<&Replay> = std::iter::once(replay).chain(others.iter()).collect();
    let (t0, t1) = replay.time_range();
    for (name, v) in [("--still", still), ("--from", from), ("--to", to)] {
        if let Some(v) = v.filter(|v| *v < t0 - 1e-9 || *v > t1 + 1e-9) {
            anyhow::bail!("{name} {v} s is outside the log, which runs from {t0} s to {t1} s");
        }
    }
    if let Some((a, b)) = from.zip(to).filter(|(a, b)| b < a) {
        anyhow::bail!("--to {b} s is before --from {a} s");
    }
    let span = to.unwrap_or(t1) - from.unwrap_or(t0);
    if still.is_none() && !overview && span * video.fps + 1.0 > MAX_VIDEO_FRAMES as f64 {
        anyhow::bail!(
            "{span} s at {} fps is more than {MAX_VIDEO_FRAMES} frames; use --from/--to or a lower --fps",
            video.fps
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut off = offscreen(video.options())?;
    let started = Instant::now();
    let (what, path) = if layout == Layout::SceneScopes {
        let opts = video.options();
        if let Some(t) = still {
            let path = output_path(out, Output::Still(t));
            render_panel_still(&replays, &off.gpu, &opts, t, &path)?;
            ("1 still (scene+scopes)".to_string(), path)
        } else {
            let times = replay.frame_times(video.fps, from, to);
            let path = output_path(out, Output::Frames(video.format));
            let pb = frame_bar(times.len());
            let n = render_panel_frames(
                &replays,
                &off.gpu,
                &opts,
                video.format,
                &path,
                video.fps,
                &times,
                |k, _| {
                    if let Some(pb) = &pb {
                        pb.set_position(k as u64);
                    }
                },
            )?;
            if let Some(pb) = pb {
                pb.finish_and_clear();
            }
            (format!("{n} frames (scene+scopes)"), path)
        }
    } else if let Some(t) = still {
        let path = output_path(out, Output::Still(t));
        render_still(replay, &mut off, t, &path)?;
        ("1 still".to_string(), path)
    } else if overview {
        let path = output_path(out, Output::Overview);
        render_overview(replay, &mut off, &path)?;
        ("the overview".to_string(), path)
    } else {
        let times = replay.frame_times(video.fps, from, to);
        let path = output_path(out, Output::Frames(video.format));
        let pb = frame_bar(times.len());
        let n = render_frames(
            replay,
            &mut off,
            video.format,
            &path,
            video.fps,
            &times,
            |k, _| {
                if let Some(pb) = &pb {
                    pb.set_position(k as u64);
                }
            },
        )?;
        if let Some(pb) = pb {
            pb.finish_and_clear();
        }
        (format!("{n} frames"), path)
    };
    let secs = started.elapsed().as_secs_f64();
    eprintln!("wrote {what} to {} in {secs:.1} s", path.display());
    Ok(())
}

/// Runs a scenario and renders its frames as the rows come.
fn run_and_render(
    s: &Scenario,
    out: &Path,
    video: &VideoArgs,
) -> Result<slider_twin::metrics::Metrics> {
    video.check()?;
    let mut off = offscreen(video.options())?;
    let mut replay = Replay::empty(&s.run_info(), s.desired_path_m(), DEFAULT_TABLE_SIZE_M);
    let tc = s.file.timing.control_period_s;
    let last_t = (s.n_ticks().saturating_sub(1)) as f64 * tc;
    let n_frames = (last_t * video.fps).floor() as usize + 1;
    let render_out = out.join("render");
    std::fs::create_dir_all(&render_out)
        .with_context(|| format!("cannot create {}", render_out.display()))?;
    let path = output_path(&render_out, Output::Frames(video.format));
    let sink = open_sink(
        video.format,
        &path,
        video.size.0,
        video.size.1,
        video.fps,
        n_frames as u32,
    )?;
    let mut sink: Box<dyn FrameSink> = Box::new(BackgroundSink::new(sink, 3));
    let mut next_frame = 0usize;
    let mut buf = Vec::new();
    let pb = progress_bar(
        format!("{}/{}+render", s.file.name, s.file.controller.as_str()),
        s.n_ticks(),
    );
    let mut draw_until = |replay: &Replay,
                          t_limit: f64,
                          next: &mut usize,
                          sink: &mut Box<dyn FrameSink>|
     -> Result<(), String> {
        while *next < n_frames && (*next as f64) / video.fps <= t_limit + 1e-9 {
            let frame = replay
                .frame_at(*next as f64 / video.fps)
                .expect("rows were pushed");
            off.render_rgba(&replay.scene, &frame, &mut buf)
                .map_err(|e| e.to_string())?;
            sink.write_frame(&buf).map_err(|e| e.to_string())?;
            *next += 1;
        }
        Ok(())
    };
    let render_rows = |row: &slider_twin::log::LogRow, p: Progress| {
        if let Some(pb) = pb.as_ref().filter(|_| p.done.is_multiple_of(50)) {
            pb.set_position(p.done as u64);
        }
        replay
            .push(record_of(row))
            .map_err(|e| ObserverError::new("render", e))?;
        // A frame between two rows needs the later one: draw up to the previous row.
        let t_prev = replay
            .records
            .len()
            .checked_sub(2)
            .map(|i| replay.records[i].t_s);
        match t_prev {
            Some(t) => draw_until(&replay, t, &mut next_frame, &mut sink)
                .map_err(|e| ObserverError::new("render", e)),
            None => Ok(()),
        }
    };
    let outcome = run_session(s, out, render_rows)?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let metrics = outcome_or_stop(s, out, outcome)?;
    draw_until(&replay, f64::INFINITY, &mut next_frame, &mut sink).map_err(anyhow::Error::msg)?;
    let n = sink.finish()?;
    eprintln!(
        "wrote {} and {n} frames to {}",
        out.display(),
        path.display()
    );
    Ok(metrics)
}

/// The exit status of a run that stopped early (the README's table): 130 for SIGINT,
/// 143 for SIGTERM (128 + the signal), 3 for a stage error, a non-finite value, a
/// renderer's error or a panic.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
struct RunStopped {
    message: String,
    code: u8,
}

/// SIGINT and SIGTERM stop a run at the next tick, keeping what it wrote.
fn interrupt() -> Result<Interrupt> {
    let i = Interrupt::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_usize(sig, i.flag(), sig as usize)
            .with_context(|| format!("cannot install a handler for signal {sig}"))?;
    }
    Ok(i)
}

/// One run into `out` through the run session, stoppable by SIGINT/SIGTERM.
fn run_session<'a>(
    s: &Scenario,
    out: &Path,
    observer: impl slider_twin::session::Observer + 'a,
) -> Result<RunOutcome> {
    let mut session = RunSession::to_dir(s, out)
        .with_context(|| format!("run of {} into {}", s.file.name, out.display()))?
        .interruptible(interrupt()?)
        .observe(observer);
    session.run_to_end()?;
    Ok(session.finish()?)
}

/// The metrics of a complete run, or the one-line report of a stopped one as an error
/// carrying its exit status.
fn outcome_or_stop(
    s: &Scenario,
    out: &Path,
    outcome: RunOutcome,
) -> Result<slider_twin::metrics::Metrics> {
    let Some(stop) = outcome.stop else {
        return Ok(outcome.metrics);
    };
    let code = match &stop {
        Stop::Interrupted { signal } => (128 + signal).clamp(0, 255) as u8,
        _ => 3,
    };
    let tc = s.file.timing.control_period_s;
    Err(RunStopped {
        message: format!(
            "run of {} with {} stopped at t = {:.3} s after {} of {} ticks: {stop}; {} holds log.csv with those rows and metrics.json with \"complete\": false",
            s.file.name,
            s.file.controller.as_str(),
            outcome.rows.len() as f64 * tc,
            outcome.rows.len(),
            s.n_ticks(),
            out.display()
        ),
        code,
    }
    .into())
}

fn parse_controller(s: &str) -> Result<ControllerKind, String> {
    s.parse()
        .map_err(|e: slider_twin::control::UnknownController| e.to_string())
}

fn progress_bar(label: String, total: usize) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::new(total as u64).with_message(label);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>18} [{bar:40}] {pos}/{len} ticks {elapsed_precise} eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    Some(pb)
}

fn run_one(s: &Scenario, out: Option<PathBuf>) -> Result<slider_twin::metrics::Metrics> {
    let out = out.unwrap_or_else(|| default_out_dir(s));
    let label = format!("{}/{}", s.file.name, s.file.controller.as_str());
    let pb = progress_bar(label, s.n_ticks());
    let outcome = run_session(s, &out, |_: &slider_twin::log::LogRow, p: Progress| {
        if let Some(pb) = pb.as_ref().filter(|_| p.done.is_multiple_of(50)) {
            pb.set_position(p.done as u64);
        }
        Ok(())
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let metrics = outcome_or_stop(s, &out, outcome)?;
    eprintln!("wrote {}", out.display());
    Ok(metrics)
}

fn report_command(a: ReportArgs) -> Result<()> {
    use slider_twin::report::{
        CalibrationSource, DEFAULT_CALIBRATION, ReportConfig, default_scenarios, generate,
    };
    let scenarios = if a.scenarios.is_empty() {
        default_scenarios()?
    } else {
        a.scenarios
    };
    let cfg = ReportConfig {
        scenarios,
        out: a.out,
        calibration: match a.calibration {
            Some(p) => CalibrationSource::Given(p),
            None => CalibrationSource::Default(PathBuf::from(DEFAULT_CALIBRATION)),
        },
        sensitivity: !a.no_sensitivity,
        fidelity: !a.no_ablations,
    };
    let pb = std::io::stderr().is_terminal().then(|| {
        let pb = ProgressBar::new(0).with_message("report");
        pb.set_style(
            ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} runs {elapsed_precise}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        pb
    });
    let started = Instant::now();
    let res = generate(&cfg, &|done, total| {
        if let Some(pb) = &pb {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        }
    });
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let summary = res?;
    for n in &summary.notes {
        eprintln!("note: {n}");
    }
    eprintln!(
        "wrote {} and {} ({} runs) in {:.1} s",
        summary.markdown.display(),
        summary.html.display(),
        summary.runs,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn calibrate_command(a: CalibrateArgs) -> Result<()> {
    use slider_twin::calibrate::{Progress, Protocol, calibrate, result_json};
    let p = Protocol::load(&a.calibration)?;
    let started = Instant::now();
    let pb = if std::io::stderr().is_terminal() {
        let pb = ProgressBar::new(p.estimated_runs() as u64).with_message("calibrate");
        pb.set_style(
            ProgressStyle::with_template(
                "{msg:>12} [{bar:40}] {pos}/~{len} runs {per_sec} {elapsed}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        Some(pb)
    } else {
        None
    };
    let on_run = |n: usize| {
        if let Some(pb) = &pb {
            pb.set_position(n as u64);
        } else if n.is_multiple_of(500) {
            eprintln!("calibrate: {n} runs");
        }
    };
    let progress = Progress::new(&on_run);
    let result = calibrate(&p, &progress).map_err(|e| anyhow::anyhow!("calibrate: {e}"))?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let json = result_json(&p, &result).map_err(|e| anyhow::anyhow!("calibrate: {e}"))?;
    std::fs::write(&a.out, json).with_context(|| format!("cannot write {}", a.out.display()))?;
    print!("{}", slider_twin::calibrate::summary_text(&p, &result));
    eprintln!(
        "wrote {} ({} runs) in {:.1} s",
        a.out.display(),
        result.runs,
        started.elapsed().as_secs_f64()
    );
    if !result.converged() {
        anyhow::bail!(
            "a search stopped at its iteration cap before its tolerance (see `converged` in {}); the best points found are written, marked as not converged, and no scenario was changed",
            a.out.display()
        );
    }
    if a.apply {
        let sets = result
            .final_sets(&p)
            .map_err(|e| anyhow::anyhow!("calibrate: {e}"))?;
        for f in p.scenario_files() {
            let changed = slider_twin::calibrate::apply::apply_to_file(&f, &sets)
                .map_err(|e| anyhow::anyhow!("calibrate --apply: {e}"))?;
            eprintln!(
                "{} {}",
                if changed { "updated" } else { "unchanged" },
                f.display()
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => match e.downcast_ref::<RunStopped>() {
            Some(stopped) => {
                eprintln!("stopped: {}", stopped.message);
                ExitCode::from(stopped.code)
            }
            None => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}

fn real_main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            scenario,
            controller,
            out,
            render,
            video,
        } => {
            let mut s = Scenario::load(&scenario)?;
            if let Some(c) = controller {
                s = with_controller(&s, c);
            }
            // The run session builds every stage before it creates the run directory;
            // `--render` creates its output first, so it checks the stages before.
            let m = if render {
                check(&s)?;
                let out = out.unwrap_or_else(|| default_out_dir(&s));
                run_and_render(&s, &out, &video)?
            } else {
                run_one(&s, out)?
            };
            print!("{}", m.table());
        }
        Command::Render {
            log_dir,
            out,
            from,
            to,
            still,
            overview,
            layout,
            runs,
            video,
        } => {
            render_dir(
                &log_dir, out, from, to, still, overview, layout, &runs, &video,
            )?;
        }
        Command::Compare { scenario, out } => {
            let s = Scenario::load(&scenario)?;
            let parent = out.unwrap_or_else(|| PathBuf::from("captures").join(&s.file.name));
            let blf = with_controller(&s, ControllerKind::Blf);
            let asmc = with_controller(&s, ControllerKind::Asmc);
            check(&blf)?;
            check(&asmc)?;
            let mb = run_one(&blf, Some(parent.join("blf")))?;
            let ma = run_one(&asmc, Some(parent.join("asmc")))?;
            println!("{}", compare_table(&mb, &ma));
        }
        Command::View(args) => slider_twin::viewer::run_cli(&args)?,
        Command::Sweep(a) => {
            slider_twin::sweep::cli::sweep_command(&slider_twin::sweep::cli::SweepCommand {
                sweep: a.sweep,
                threads: a.threads,
                shard: a.shard,
                out: a.out,
                case: a.case,
                emit_slurm: a.emit_slurm,
                emit_k8s: a.emit_k8s,
                binary: a.binary,
                image: a.image,
                claim: a.claim,
            })?
        }
        Command::SweepMerge(a) => slider_twin::sweep::cli::merge_command(&a.dirs, a.out)?,
        Command::Report(a) => report_command(a)?,
        Command::Calibrate(a) => calibrate_command(a)?,
        Command::Import(a) => import_command(a)?,
        Command::Export(a) => export_command(a)?,
        Command::Identify(a) => identify_command(a)?,
        Command::CompareReal(a) => compare_real_command(a)?,
        Command::Bridge(a) => bridge_command(a)?,
        Command::Control(a) => control_command(a)?,
        Command::Validate { scenario } => {
            let s = Scenario::load(&scenario)?;
            check(&s)?;
            println!(
                "{}: ok ({} s, {} ticks of {} s, physics step {} s, controller {})",
                scenario.display(),
                s.file.duration_s,
                s.n_ticks(),
                s.file.timing.control_period_s,
                s.file.timing.physics_dt_s,
                s.file.controller.as_str()
            );
        }
    }
    Ok(())
}
