//! The `slider-twin` command line: a thin layer over the library.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use slider_twin::control::ControllerKind;
use slider_twin::metrics::compare_table;
use slider_twin::run::{default_out_dir, run_to_dir, with_controller};
use slider_twin::scenario::Scenario;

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
}

fn parse_controller(s: &str) -> Result<ControllerKind, String> {
    s.parse()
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
    let res = run_to_dir(s, &out, |k, _| {
        if let Some(pb) = pb.as_ref().filter(|_| k % 50 == 0) {
            pb.set_position(k as u64);
        }
    });
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let res = res.with_context(|| {
        format!(
            "run of {} with {} into {}",
            s.file.name,
            s.file.controller.as_str(),
            out.display()
        )
    })?;
    eprintln!("wrote {}", out.display());
    Ok(res.metrics)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn real_main(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            scenario,
            controller,
            out,
        } => {
            let mut s = Scenario::load(&scenario)?;
            if let Some(c) = controller {
                s = with_controller(&s, c);
            }
            let m = run_one(&s, out)?;
            print!("{}", m.table());
        }
        Command::Compare { scenario, out } => {
            let s = Scenario::load(&scenario)?;
            let parent = out.unwrap_or_else(|| PathBuf::from("captures").join(&s.file.name));
            let blf = with_controller(&s, ControllerKind::Blf);
            let asmc = with_controller(&s, ControllerKind::Asmc);
            let mb = run_one(&blf, Some(parent.join("blf")))?;
            let ma = run_one(&asmc, Some(parent.join("asmc")))?;
            print!("{}", compare_table(&mb, &ma));
        }
        Command::Validate { scenario } => {
            let s = Scenario::load(&scenario)?;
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
