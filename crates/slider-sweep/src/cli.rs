//! The `sweep` and `sweep-merge` commands behind the CLI's argument structs: progress
//! bar, output directories, what is printed.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::{
    Shard, Status, Sweep, SweepError, default_runner, merge, report, run_case_to_dir, run_cases,
    write_outputs,
};

/// `slider-twin sweep SWEEP.toml [--threads N] [--shard I/N] [--out DIR] [--case K]`.
pub struct SweepCommand {
    pub sweep: PathBuf,
    pub threads: Option<usize>,
    pub shard: Option<Shard>,
    pub out: Option<PathBuf>,
    pub case: Option<usize>,
}

fn bar(total: usize, label: &str) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::new(total as u64).with_message(label.to_string());
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>24} [{bar:40}] {pos}/{len} runs {per_sec} {elapsed_precise} eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    Some(pb)
}

/// Runs a sweep (or one case of it) and writes its directory.
pub fn sweep_command(c: &SweepCommand) -> Result<(), SweepError> {
    let sweep = Sweep::load(&c.sweep)?;
    if let Some(k) = c.case {
        let out = c
            .out
            .clone()
            .unwrap_or_else(|| sweep.default_out_dir().join(format!("case-{k}")));
        let (row, metrics) = run_case_to_dir(&sweep, k, &out)?;
        let names = sweep.spec.columns();
        let values: Vec<String> = names
            .iter()
            .zip(&row.params)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        println!(
            "case {k} of {} (seed {}, controller {}): {}",
            sweep.spec.name,
            row.seed,
            row.controller,
            values.join(", ")
        );
        if let Some(m) = metrics {
            print!("{}", m.table());
        }
        eprintln!("wrote {}", out.display());
        if row.status != Status::Ok {
            return Err(SweepError::CaseNotOk {
                case: k,
                status: row.status.as_str(),
                reason: row.reason,
            });
        }
        return Ok(());
    }
    let out = c.out.clone().unwrap_or_else(|| match c.shard {
        Some(s) => sweep
            .default_out_dir()
            .join(format!("shard-{}-of-{}", s.index, s.count)),
        None => sweep.default_out_dir(),
    });
    let cases = sweep.case_indices(c.shard);
    let threads = c.threads.unwrap_or_else(rayon::current_num_threads).max(1);
    let label = match c.shard {
        Some(s) => format!("{} {}/{}", sweep.spec.name, s.index, s.count),
        None => sweep.spec.name.clone(),
    };
    let pb = bar(cases.len(), &label);
    let not_ok = AtomicUsize::new(0);
    let started = Instant::now();
    let rows = run_cases(&sweep, &cases, Some(threads), &default_runner, &|r| {
        if r.status != Status::Ok {
            let n = not_ok.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(pb) = &pb {
                pb.set_message(format!("{label} ({n} not ok)"));
            }
        }
        if let Some(pb) = &pb {
            pb.inc(1);
        }
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    let secs = started.elapsed().as_secs_f64();
    let files = write_outputs(&out, &sweep.meta(c.shard), &sweep.spec, &rows)?;
    print!("{}", report::overview_table(&rows));
    eprintln!(
        "{} cases in {secs:.1} s ({:.2} runs/s on {threads} threads); wrote {} files to {}",
        rows.len(),
        rows.len() as f64 / secs.max(1e-9),
        files.len(),
        out.display()
    );
    Ok(())
}

/// Joins shard directories into one sweep directory.
pub fn merge_command(dirs: &[PathBuf], out: Option<PathBuf>) -> Result<(), SweepError> {
    let (meta, spec, rows) = merge(dirs)?;
    let out = out.unwrap_or_else(|| PathBuf::from("captures").join("sweeps").join(&meta.name));
    let files = write_outputs(&out, &meta, &spec, &rows)?;
    print!("{}", report::overview_table(&rows));
    eprintln!(
        "merged {} cases from {} directories; wrote {} files to {}",
        rows.len(),
        dirs.len(),
        files.len(),
        out.display()
    );
    Ok(())
}
