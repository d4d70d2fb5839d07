//! The `sweep` and `sweep-merge` commands behind the CLI's argument structs: progress
//! bar, output directories, what is printed.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::{
    RunInfo, Shard, Status, Sweep, SweepError, default_runner, engine, merge, progress, report,
    run_case_to_dir, run_cases, write_outputs,
};

/// `slider-twin sweep SWEEP.toml [--threads N] [--shard I/N] [--out DIR] [--case K]
/// [--emit-slurm N | --emit-k8s N [--image IMAGE] [--claim PVC]] [--binary PATH]`.
pub struct SweepCommand {
    /// The sweep file.
    pub sweep: PathBuf,
    /// `--threads`: worker threads; default: all cores.
    pub threads: Option<usize>,
    /// `--shard I/N`: run only that shard's cases.
    pub shard: Option<Shard>,
    /// `--out`: the output directory; default [`Sweep::default_out_dir`] (a shard: its
    /// `shard-I-of-N/` under it).
    pub out: Option<PathBuf>,
    /// `--case K`: run case K alone and print its metrics.
    pub case: Option<usize>,
    /// Write the Slurm job files for this many shards instead of running.
    pub emit_slurm: Option<usize>,
    /// Write the Kubernetes Indexed Job files for this many shards instead of running.
    pub emit_k8s: Option<usize>,
    /// The binary the job files run [default: this executable].
    pub binary: Option<PathBuf>,
    /// The container image of the Kubernetes jobs.
    pub image: Option<String>,
    /// The PersistentVolumeClaim holding the campaign directory (Kubernetes).
    pub claim: Option<String>,
}

fn absolute(p: &std::path::Path) -> Result<PathBuf, SweepError> {
    std::path::absolute(p).map_err(|e| SweepError::Read {
        path: p.display().to_string(),
        reason: e.to_string(),
    })
}

/// `--emit-slurm N` / `--emit-k8s N`: measures a pilot case and writes the job files.
fn emit_command(c: &SweepCommand, sweep: &Sweep) -> Result<(), SweepError> {
    let (flag, n) = match (c.emit_slurm, c.emit_k8s) {
        (Some(n), _) => ("--emit-slurm", n),
        (None, Some(n)) => ("--emit-k8s", n),
        (None, None) => unreachable!("called with an emit flag"),
    };
    let cases = sweep.n_cases();
    if n == 0 || n > cases {
        return Err(SweepError::Invalid {
            path: c.sweep.display().to_string(),
            key: flag.into(),
            value: n.to_string(),
            what: format!("1 to the sweep's {cases} cases"),
        });
    }
    let out = c
        .out
        .clone()
        .unwrap_or_else(|| sweep.default_out_dir().join(format!("{}-{n}", &flag[7..])));
    let binary = match &c.binary {
        Some(b) => absolute(b)?,
        None => std::env::current_exe().map_err(|e| SweepError::Read {
            path: "the current executable".into(),
            reason: e.to_string(),
        })?,
    };
    let resources = engine::Resources::measure(sweep, n, c.threads.unwrap_or(1))?;
    let plan = engine::JobPlan {
        binary,
        sweep_file: absolute(&c.sweep)?,
        out: absolute(&out)?,
        name: sweep.spec.name.clone(),
        shards: n,
        resources,
    };
    let files = if c.emit_slurm.is_some() {
        engine::emit_slurm(&plan)?
    } else {
        let image = c
            .image
            .clone()
            .unwrap_or_else(|| format!("slider-twin:{}", env!("CARGO_PKG_VERSION")));
        let claim = c
            .claim
            .clone()
            .unwrap_or_else(|| "slider-twin-sweeps".into());
        engine::emit_k8s(&plan, &image, &claim)?
    };
    let r = &plan.resources;
    eprintln!(
        "{} shards of {} cases: {} cpus, {} MiB, {} min each (pilot case 0: {:.2} s); wrote {}",
        n,
        r.cases_per_shard,
        r.cpus,
        r.mem_mib,
        r.time_min,
        r.pilot_wall_s,
        files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let submit = if c.emit_slurm.is_some() {
        "submit.sh"
    } else {
        "submit-k8s.sh"
    };
    println!("{}", plan.out.join(submit).display());
    Ok(())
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

/// Runs a sweep (or one case of it) and writes its directory, or writes job files.
pub fn sweep_command(c: &SweepCommand) -> Result<(), SweepError> {
    let sweep = Sweep::load(&c.sweep)?;
    if c.emit_slurm.is_some() || c.emit_k8s.is_some() {
        return emit_command(c, &sweep);
    }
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
    let (shard, shard_from) = match c.shard {
        Some(s) => (Some(s), Some("--shard")),
        None => match engine::shard_from_env(|k| std::env::var(k).ok())? {
            Some(e) => (Some(e.shard), Some(e.engine)),
            None => (None, None),
        },
    };
    let out = c.out.clone().unwrap_or_else(|| match shard {
        Some(s) => sweep
            .default_out_dir()
            .join(format!("shard-{}-of-{}", s.index, s.count)),
        None => sweep.default_out_dir(),
    });
    std::fs::create_dir_all(&out).map_err(|e| SweepError::Write {
        path: out.display().to_string(),
        reason: e.to_string(),
    })?;
    let cases = sweep.case_indices(shard);
    // resume: the complete rows of an earlier run of this shard are kept, the rest run
    let ppath = out.join(progress::FILE);
    let loaded = progress::load(&ppath, &sweep, shard, &cases)?;
    progress::rewrite(&ppath, &sweep, shard, &loaded.rows)?;
    let mut done = vec![false; sweep.n_cases()];
    for r in &loaded.rows {
        done[r.case] = true;
    }
    let todo: Vec<usize> = cases.iter().copied().filter(|&k| !done[k]).collect();
    if !loaded.rows.is_empty() || loaded.dropped_bytes > 0 {
        eprintln!(
            "resuming from {}: {} of {} cases complete, {} to run ({} bytes of an incomplete entry dropped)",
            ppath.display(),
            loaded.rows.len(),
            cases.len(),
            todo.len(),
            loaded.dropped_bytes
        );
    }
    let threads = c.threads.unwrap_or_else(rayon::current_num_threads).max(1);
    let label = match shard {
        Some(s) => format!("{} {}/{}", sweep.spec.name, s.index, s.count),
        None => sweep.spec.name.clone(),
    };
    let pb = bar(todo.len(), &label);
    let not_ok = AtomicUsize::new(0);
    let appender = progress::Appender::open(&ppath, &sweep.spec)?;
    let started = Instant::now();
    let new_rows = run_cases(&sweep, &todo, Some(threads), &default_runner, &|r| {
        appender.append(r);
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
    appender.finish()?;
    let resumed = loaded.rows.len();
    let mut rows = loaded.rows;
    rows.extend(new_rows);
    rows.sort_by_key(|r| r.case);
    progress::rewrite(&ppath, &sweep, shard, &rows)?;
    let mut meta = sweep.meta(shard);
    meta.run = Some(RunInfo {
        resumed,
        ran: todo.len(),
        ran_cases: (todo.len() <= 1000).then(|| todo.clone()),
        threads,
        seconds: secs,
        peak_rss_kib: engine::peak_rss_kib(),
        shard_from: shard_from.map(str::to_string),
    });
    let files = write_outputs(&out, &meta, &sweep.spec, &rows)?;
    print!("{}", report::overview_table(&rows));
    eprintln!(
        "{} cases in {secs:.1} s ({:.2} runs/s on {threads} threads{}); wrote {} files to {}",
        todo.len(),
        todo.len() as f64 / secs.max(1e-9),
        if resumed > 0 {
            format!(", {resumed} resumed")
        } else {
            String::new()
        },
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
