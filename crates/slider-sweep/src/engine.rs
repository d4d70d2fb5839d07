//! Sweeps on batch engines: the shard from the engine's environment (Slurm job arrays,
//! Kubernetes Indexed Jobs), the job files for a campaign of `N` shards and the merge
//! that follows them, and the measured resources a shard asks for.
//!
//! **Shard from the environment** ([`shard_from_env`]), used by `sweep` without `--shard`:
//! - Slurm: `SLURM_ARRAY_TASK_ID` is the task; the count is `SLURM_ARRAY_TASK_COUNT`, or
//!   `SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1` (the shard is then `ID - MIN`).
//!   When both are set they must agree: an array with a step or gaps (`--array=0-9:2`,
//!   `1,5,7`) is refused, since its tasks would not cover every shard.
//! - Kubernetes: `JOB_COMPLETION_INDEX` is the shard and `SLIDER_TWIN_SHARD_COUNT` (set by
//!   the emitted manifest to `.spec.completions`) the count; Kubernetes has no variable
//!   of its own for the count.
//! - Both engines' variables at once, a value that is not a number, a count of zero or
//!   an index out of range are errors naming the variables and values.
//!
//! **Job files** ([`emit_slurm`], [`emit_k8s`]) for `N` shards into a directory: for
//! Slurm `shards.sbatch` (an array `0-(N-1)`, one task per shard), `merge.sbatch` (the
//! `sweep-merge` of the `N` shard directories) and `submit.sh` (submits both, the merge
//! with `--dependency=afterok:<array job>`); for Kubernetes `shards-job.json` (an Indexed
//! Job, `completions = parallelism = N`, the shard from `JOB_COMPLETION_INDEX`),
//! `merge-job.json` and `submit-k8s.sh` (applies
//! the first, waits for its `Complete` condition, applies the second). Every shard
//! writes `<out>/shard-I-of-N/`, and the merge `<out>/merged/`. A rerun of a shard
//! resumes from its `sweep.progress`, so resubmitting after a pre-emption redoes no work.
//!
//! **Resources** ([`Resources::measure`]): a pilot run of case 0 in this process, one
//! thread, gives the wall time, the CPU time and the growth of the peak resident set
//! (`VmHWM` in `/proc/self/status`). A shard asks for `threads x ceil(cpu / wall)` cores
//! (a case runs on one thread, so `threads` cores); memory `1.5 x (resident before the
//! pilot + threads x growth of the peak) + 64 MiB`, rounded up to a MiB; a time limit of
//! `3 x ceil(cases per shard / threads) x pilot wall time + 10 min`, in whole minutes. A
//! shard that still hits its limit resumes when resubmitted. Limits: case 0 stands for
//! every case; measured on this machine, with the binary that emits (a debug build is
//! many times slower than a release build).

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{Shard, Sweep, SweepError, default_runner, run_case};

/// A shard from the environment that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvShardError {
    /// A shard variable is not a whole number at least zero.
    #[error("`{var}` = {value:?} is not a whole number >= 0")]
    NotANumber {
        /// The variable.
        var: &'static str,
        /// Its value.
        value: String,
    },
    /// A shard index variable is set without any count variable.
    #[error("`{id_var}` is set ({id}) but none of `{count_vars}` gives the shard count")]
    NoCount {
        /// The index variable.
        id_var: &'static str,
        /// Its value.
        id: usize,
        /// The count variables looked for.
        count_vars: &'static str,
    },
    /// A Slurm array whose count does not match its min..max span (a step or gaps).
    #[error(
        "SLURM_ARRAY_TASK_COUNT = {count} but SLURM_ARRAY_TASK_MIN..MAX = {min}..{max} spans {span} tasks: an array with a step or gaps does not cover every shard (submit --array=0-{last})",
        span = max + 1 - min, last = count.saturating_sub(1)
    )]
    Conflict {
        /// `SLURM_ARRAY_TASK_COUNT`.
        count: usize,
        /// `SLURM_ARRAY_TASK_MIN`.
        min: usize,
        /// `SLURM_ARRAY_TASK_MAX`.
        max: usize,
    },
    /// The index is not in `0..count`.
    #[error("shard {index} of {count} (from {vars}) must satisfy 0 <= index < count")]
    OutOfRange {
        /// The shard index (for Slurm, the task id minus the array's minimum).
        index: i64,
        /// The shard count.
        count: usize,
        /// The variables they came from.
        vars: &'static str,
    },
    /// Both a Slurm and a Kubernetes index are set.
    #[error(
        "both a Slurm array task (SLURM_ARRAY_TASK_ID = {slurm}) and a Kubernetes index (JOB_COMPLETION_INDEX = {k8s}) are set: which engine runs this?"
    )]
    TwoEngines {
        /// `SLURM_ARRAY_TASK_ID`.
        slurm: String,
        /// `JOB_COMPLETION_INDEX`.
        k8s: String,
    },
}

/// A shard and the engine it came from (`slurm` or `kubernetes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnvShard {
    /// The shard.
    pub shard: Shard,
    /// `slurm` or `kubernetes`.
    pub engine: &'static str,
}

/// The shard the environment gives (`get` reads a variable), or `None` when no engine
/// variable is set. See the module docs for the rules.
pub fn shard_from_env(
    get: impl Fn(&str) -> Option<String>,
) -> Result<Option<EnvShard>, EnvShardError> {
    let num = |var: &'static str| -> Result<Option<usize>, EnvShardError> {
        match get(var) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse::<usize>()
                .map(Some)
                .map_err(|_| EnvShardError::NotANumber { var, value: v }),
        }
    };
    let slurm = get("SLURM_ARRAY_TASK_ID");
    let k8s = get("JOB_COMPLETION_INDEX");
    if let (Some(s), Some(k)) = (&slurm, &k8s) {
        return Err(EnvShardError::TwoEngines {
            slurm: s.clone(),
            k8s: k.clone(),
        });
    }
    let (index, count, vars, engine) = if slurm.is_some() {
        let id = num("SLURM_ARRAY_TASK_ID")?.expect("set");
        let count = num("SLURM_ARRAY_TASK_COUNT")?;
        let min = num("SLURM_ARRAY_TASK_MIN")?;
        let max = num("SLURM_ARRAY_TASK_MAX")?;
        let span = match (min, max) {
            (Some(lo), Some(hi)) if hi >= lo => Some((lo, hi)),
            _ => None,
        };
        let count = match (count, span) {
            (Some(c), Some((lo, hi))) if c != hi - lo + 1 => {
                return Err(EnvShardError::Conflict {
                    count: c,
                    min: lo,
                    max: hi,
                });
            }
            (Some(c), _) => c,
            (None, Some((lo, hi))) => hi - lo + 1,
            (None, None) => {
                return Err(EnvShardError::NoCount {
                    id_var: "SLURM_ARRAY_TASK_ID",
                    id,
                    count_vars: "SLURM_ARRAY_TASK_COUNT, SLURM_ARRAY_TASK_MIN and _MAX",
                });
            }
        };
        let lo = span.map_or(0, |(lo, _)| lo);
        (
            id as i64 - lo as i64,
            count,
            "SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT",
            "slurm",
        )
    } else if k8s.is_some() {
        let id = num("JOB_COMPLETION_INDEX")?.expect("set");
        let Some(count) = num("SLIDER_TWIN_SHARD_COUNT")? else {
            return Err(EnvShardError::NoCount {
                id_var: "JOB_COMPLETION_INDEX",
                id,
                count_vars: "SLIDER_TWIN_SHARD_COUNT",
            });
        };
        (
            id as i64,
            count,
            "JOB_COMPLETION_INDEX, SLIDER_TWIN_SHARD_COUNT",
            "kubernetes",
        )
    } else {
        return Ok(None);
    };
    if count == 0 || index < 0 || index as usize >= count {
        return Err(EnvShardError::OutOfRange { index, count, vars });
    }
    Ok(Some(EnvShard {
        shard: Shard {
            index: index as usize,
            count,
        },
        engine,
    }))
}

/// The peak resident set of this process so far (`VmHWM`, KiB), on Linux.
pub fn peak_rss_kib() -> Option<u64> {
    status_kib("VmHWM:")
}

/// The resident set of this process now (`VmRSS`, KiB), on Linux.
pub fn rss_kib() -> Option<u64> {
    status_kib("VmRSS:")
}

fn status_kib(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.trim().strip_suffix("kB"))
        .and_then(|v| v.trim().parse().ok())
}

/// CPU time of this process so far (user + system, every thread, s), from
/// `CLOCK_PROCESS_CPUTIME_ID` (nanoseconds; `/proc/self/stat` counts in 10 ms ticks, which
/// made a pilot of a few milliseconds look like several cores).
fn cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// What a shard asks the engine for, and the pilot measurement it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Resources {
    /// Worker threads per shard.
    pub threads: usize,
    /// CPUs per shard: threads times the pilot's cores per case.
    pub cpus: usize,
    /// Memory per shard (MiB): 1.5 x (resident + threads x peak growth) + 64.
    pub mem_mib: u64,
    /// Time limit per shard (min): 3 x rounds x the pilot's wall time + 10.
    pub time_min: u64,
    /// Cases of the largest shard.
    pub cases_per_shard: usize,
    /// Cases of the whole sweep (the merge holds all their rows).
    pub total_cases: usize,
    /// Wall time of the pilot case (s).
    pub pilot_wall_s: f64,
    /// CPU time of the pilot case (s).
    pub pilot_cpu_s: f64,
    /// Resident set before the pilot (KiB).
    pub rss_before_kib: u64,
    /// Growth of the peak resident set during the pilot (KiB).
    pub peak_growth_kib: u64,
}

/// Why the resources could not be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "cannot measure a shard's memory and CPU time: /proc/self/status and the process CPU clock are needed (Linux)"
)]
pub struct MeasureError;

impl Resources {
    /// Runs case 0 of `sweep` here, one thread, and applies the rule of the module docs
    /// for `shards` shards of `threads` threads each.
    pub fn measure(sweep: &Sweep, shards: usize, threads: usize) -> Result<Self, MeasureError> {
        let threads = threads.max(1);
        let rss_before_kib = rss_kib().ok_or(MeasureError)?;
        let hwm_before = peak_rss_kib().ok_or(MeasureError)?;
        // the wall-clock window holds the CPU-time window, so a one-thread case has
        // cpu <= wall and asks for one core
        let t0 = Instant::now();
        let cpu0 = cpu_seconds().ok_or(MeasureError)?;
        let _row = run_case(sweep, 0, &default_runner);
        let pilot_cpu_s = (cpu_seconds().ok_or(MeasureError)? - cpu0).max(0.0);
        let pilot_wall_s = t0.elapsed().as_secs_f64();
        let peak_growth_kib = peak_rss_kib()
            .ok_or(MeasureError)?
            .saturating_sub(hwm_before);
        let per_case_cores = (pilot_cpu_s / pilot_wall_s.max(1e-9)).ceil().max(1.0) as usize;
        let mem_kib = 1.5 * (rss_before_kib + threads as u64 * peak_growth_kib) as f64;
        let mem_mib = (mem_kib / 1024.0).ceil() as u64 + 64;
        let cases_per_shard = sweep.n_cases().div_ceil(shards.max(1));
        let rounds = cases_per_shard.div_ceil(threads) as f64;
        let time_min = ((3.0 * rounds * pilot_wall_s) / 60.0).ceil() as u64 + 10;
        Ok(Resources {
            threads,
            cpus: threads * per_case_cores,
            mem_mib,
            time_min,
            cases_per_shard,
            total_cases: sweep.n_cases(),
            pilot_wall_s,
            pilot_cpu_s,
            rss_before_kib,
            peak_growth_kib,
        })
    }

    /// The merge's memory: a shard's, or 64 MiB + 4 KiB per case if more (it holds every
    /// row, about 1 KiB each in memory, and writes the summary and plots).
    pub fn merge_mem_mib(&self) -> u64 {
        self.mem_mib
            .max(64 + (self.total_cases as u64 * 4).div_ceil(1024))
    }

    /// `HH:MM:00` of the time limit.
    pub fn time_hms(&self) -> String {
        format!("{:02}:{:02}:00", self.time_min / 60, self.time_min % 60)
    }

    fn note(&self) -> String {
        format!(
            "# resources from a pilot of case 0 ({:.2} s wall, {:.2} s CPU, resident {} KiB, peak +{} KiB):\n\
             # cpus = threads x ceil(cpu / wall), mem = 1.5 x (resident + threads x peak growth) + 64 MiB,\n\
             # time = 3 x ceil({} cases per shard / {} threads) x wall + 10 min\n",
            self.pilot_wall_s,
            self.pilot_cpu_s,
            self.rss_before_kib,
            self.peak_growth_kib,
            self.cases_per_shard,
            self.threads
        )
    }
}

/// What the emitters need: the binary, the sweep file and where the shards write.
#[derive(Debug, Clone)]
pub struct JobPlan {
    /// The `slider-twin` binary the jobs run (absolute).
    pub binary: PathBuf,
    /// The sweep file (absolute).
    pub sweep_file: PathBuf,
    /// The campaign directory: job files, `shard-I-of-N/`, `merged/`, `logs/` (absolute).
    pub out: PathBuf,
    /// The sweep's name, which names the jobs.
    pub name: String,
    /// Number of shards (array tasks).
    pub shards: usize,
    /// What each shard asks for.
    pub resources: Resources,
}

/// Single-quotes a word for sh/bash.
fn sh(p: &Path) -> String {
    let s = p.display().to_string();
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn shard_dir_pattern(plan: &JobPlan, index_expr: &str) -> String {
    format!(
        "{}/shard-{index_expr}-of-{}",
        plan.out.display(),
        plan.shards
    )
}

/// Writes `shards.sbatch`, `merge.sbatch` and `submit.sh` into `plan.out`.
pub fn emit_slurm(plan: &JobPlan) -> Result<Vec<PathBuf>, SweepError> {
    let r = &plan.resources;
    let n = plan.shards;
    let logs = plan.out.join("logs");
    let shards = format!(
        "#!/bin/bash\n\
         # {name}: {cases} cases in {n} shards (Slurm job array), written by `slider-twin sweep --emit-slurm {n}`.\n\
         # Each task runs shard SLURM_ARRAY_TASK_ID of {n} into shard-I-of-{n}/; a task that is rerun\n\
         # resumes from its sweep.progress. The shard is given with --shard, not taken from the\n\
         # array's count, so resubmitting some tasks (sbatch --array=1,3 shards.sbatch) works too.\n\
         {note}\
         #SBATCH --job-name={name}-shards\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --mem={mem}M\n\
         #SBATCH --time={time}\n\
         #SBATCH --output={logs}/shard-%a.out\n\
         set -euo pipefail\n\
         exec {bin} sweep {sweep} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --threads {threads} --out \"{dir}\"\n",
        name = plan.name,
        cases = r.total_cases,
        note = r.note(),
        last = n - 1,
        cpus = r.cpus,
        mem = r.mem_mib,
        time = r.time_hms(),
        logs = logs.display(),
        bin = sh(&plan.binary),
        sweep = sh(&plan.sweep_file),
        threads = r.threads,
        dir = shard_dir_pattern(plan, "${SLURM_ARRAY_TASK_ID}"),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # {name}: joins the {n} shard directories into merged/ (checks every case is there exactly once).\n\
         #SBATCH --job-name={name}-merge\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --mem={mem}M\n\
         #SBATCH --time=00:30:00\n\
         #SBATCH --output={logs}/merge.out\n\
         set -euo pipefail\n\
         dirs=()\n\
         for i in $(seq 0 {last}); do dirs+=(\"{dir}\"); done\n\
         exec {bin} sweep-merge \"${{dirs[@]}}\" --out {merged}\n",
        name = plan.name,
        mem = r.merge_mem_mib(),
        logs = logs.display(),
        last = n - 1,
        dir = shard_dir_pattern(plan, "$i"),
        bin = sh(&plan.binary),
        merged = sh(&plan.out.join("merged")),
    );
    let submit = format!(
        "#!/bin/sh\n\
         # Submits the {n}-shard array and the merge that runs after every task succeeded.\n\
         # Run it again after a pre-emption or a failure: finished shards skip their cases.\n\
         set -eu\n\
         cd {out}\n\
         mkdir -p {logs}\n\
         array=$(sbatch --parsable shards.sbatch)\n\
         array=${{array%%;*}}\n\
         merge=$(sbatch --parsable --dependency=afterok:\"$array\" merge.sbatch)\n\
         echo \"array job $array, merge job ${{merge%%;*}}\"\n",
        out = sh(&plan.out),
        logs = sh(&logs),
    );
    write_files(
        &plan.out,
        &[
            ("shards.sbatch", shards, false),
            ("merge.sbatch", merge, false),
            ("submit.sh", submit, true),
        ],
    )
}

/// Writes `shards-job.json`, `merge-job.json` (Kubernetes manifests; JSON is YAML, and
/// `kubectl apply -f` takes it) and `submit-k8s.sh` into `plan.out`. The container image
/// must hold `slider-twin` at `plan.binary` and the sweep and scenario files at their
/// paths; the campaign directory is the PersistentVolumeClaim `claim` mounted at
/// `plan.out`.
pub fn emit_k8s(plan: &JobPlan, image: &str, claim: &str) -> Result<Vec<PathBuf>, SweepError> {
    let r = &plan.resources;
    let n = plan.shards;
    let volume = |name: &str| {
        serde_json::json!({
            "volumes": [{"name": "campaign", "persistentVolumeClaim": {"claimName": claim}}],
            "restartPolicy": "OnFailure",
            "containers": [{
                "name": name,
                "image": image,
                "volumeMounts": [{"name": "campaign", "mountPath": plan.out.display().to_string()}],
                "resources": {
                    "requests": {"cpu": r.cpus.to_string(), "memory": format!("{}Mi", r.mem_mib)},
                    "limits": {"memory": format!("{}Mi", r.mem_mib)},
                },
            }],
        })
    };
    let mut shard_pod = volume("shard");
    shard_pod["containers"][0]["env"] =
        serde_json::json!([{"name": "SLIDER_TWIN_SHARD_COUNT", "value": n.to_string()}]);
    shard_pod["containers"][0]["command"] = serde_json::json!([
        "/bin/sh",
        "-c",
        format!(
            "exec {} sweep {} --threads {} --out \"{}\"",
            sh(&plan.binary),
            sh(&plan.sweep_file),
            r.threads,
            shard_dir_pattern(plan, "${JOB_COMPLETION_INDEX}")
        )
    ]);
    let shards = serde_json::json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": {"name": format!("{}-shards", k8s_name(&plan.name))},
        "spec": {
            "completionMode": "Indexed",
            "completions": n,
            "parallelism": n,
            "backoffLimitPerIndex": 3,
            "maxFailedIndexes": n,
            "activeDeadlineSeconds": r.time_min * 60,
            "template": {"spec": shard_pod},
        },
    });
    let mut merge_pod = volume("merge");
    merge_pod["containers"][0]["command"] = serde_json::json!([
        "/bin/sh",
        "-c",
        format!(
            "dirs=''; i=0; while [ $i -lt {n} ]; do dirs=\"$dirs {}\"; i=$((i+1)); done; exec {} sweep-merge $dirs --out {}",
            shard_dir_pattern(plan, "$i"),
            sh(&plan.binary),
            sh(&plan.out.join("merged"))
        )
    ]);
    let merge = serde_json::json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": {"name": format!("{}-merge", k8s_name(&plan.name))},
        "spec": {"backoffLimit": 2, "template": {"spec": merge_pod}},
    });
    let submit = format!(
        "#!/bin/sh\n\
         # Runs the {n}-shard Indexed Job, waits for it to complete, then the merge Job.\n\
         # Rerun after a failure: finished shards skip their cases (delete the old Jobs first).\n\
         set -eu\n\
         cd {out}\n\
         kubectl apply -f shards-job.json\n\
         kubectl wait --for=condition=Complete --timeout={secs}s job/{name}-shards\n\
         kubectl apply -f merge-job.json\n\
         kubectl wait --for=condition=Complete --timeout=1800s job/{name}-merge\n",
        out = sh(&plan.out),
        secs = r.time_min * 60,
        name = k8s_name(&plan.name),
    );
    let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).expect("json") + "\n";
    write_files(
        &plan.out,
        &[
            ("shards-job.json", pretty(&shards), false),
            ("merge-job.json", pretty(&merge), false),
            ("submit-k8s.sh", submit, true),
        ],
    )
}

/// A Kubernetes object name from a sweep name: lower case, `-` for anything else.
pub fn k8s_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    s.trim_matches('-').to_string()
}

fn write_files(dir: &Path, files: &[(&str, String, bool)]) -> Result<Vec<PathBuf>, SweepError> {
    let err = |p: &Path, e: std::io::Error| SweepError::Write {
        path: p.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| err(dir, e))?;
    let mut out = Vec::new();
    for (name, text, exec) in files {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| err(&p, e))?;
        #[cfg(unix)]
        if *exec {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                .map_err(|e| err(&p, e))?;
        }
        #[cfg(not(unix))]
        let _ = exec;
        out.push(p);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    fn shard(vars: &[(&str, &str)]) -> Result<Option<(usize, usize, &'static str)>, EnvShardError> {
        shard_from_env(env(vars)).map(|o| o.map(|e| (e.shard.index, e.shard.count, e.engine)))
    }

    #[test]
    fn the_cpu_clock_resolves_less_than_a_scheduler_tick() {
        // Spin until the process CPU clock moves: with /proc/self/stat's 10 ms ticks the
        // first step seen is a whole tick (or more), which made a pilot of a few
        // milliseconds ask for several cores. (The other tests' threads count in this
        // process's clock too, so only the step is checked, not CPU against wall time.)
        let c0 = cpu_seconds().unwrap();
        let mut c1 = c0;
        while c1 == c0 {
            c1 = cpu_seconds().unwrap();
        }
        let step = c1 - c0;
        assert!(
            step > 0.0 && step < 2e-3,
            "first step of the CPU clock: {step} s"
        );
    }

    #[test]
    fn slurm_and_kubernetes_variables_give_the_shard() {
        assert_eq!(shard(&[]), Ok(None));
        assert_eq!(
            shard(&[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]),
            Ok(Some((2, 4, "slurm")))
        );
        // --array=10-13: task 12 is shard 2 of 4
        assert_eq!(
            shard(&[
                ("SLURM_ARRAY_TASK_ID", "12"),
                ("SLURM_ARRAY_TASK_MIN", "10"),
                ("SLURM_ARRAY_TASK_MAX", "13"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
            Ok(Some((2, 4, "slurm")))
        );
        assert_eq!(
            shard(&[
                ("JOB_COMPLETION_INDEX", "0"),
                ("SLIDER_TWIN_SHARD_COUNT", "1")
            ]),
            Ok(Some((0, 1, "kubernetes")))
        );
    }

    #[test]
    fn conflicting_and_out_of_range_variables_are_refused() {
        let e = |v: &[(&str, &str)]| shard(v).unwrap_err();
        assert_eq!(
            e(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]),
            EnvShardError::OutOfRange {
                index: 4,
                count: 4,
                vars: "SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT"
            }
        );
        // --array=0-6:2 has 4 tasks spanning 7 ids
        assert_eq!(
            e(&[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
            EnvShardError::Conflict {
                count: 4,
                min: 0,
                max: 6
            }
        );
        assert!(matches!(
            e(&[("SLURM_ARRAY_TASK_ID", "1")]),
            EnvShardError::NoCount { id: 1, .. }
        ));
        assert!(matches!(
            e(&[("SLURM_ARRAY_TASK_ID", "1"), ("JOB_COMPLETION_INDEX", "1")]),
            EnvShardError::TwoEngines { .. }
        ));
        assert_eq!(
            e(&[
                ("JOB_COMPLETION_INDEX", "-1"),
                ("SLIDER_TWIN_SHARD_COUNT", "2")
            ]),
            EnvShardError::NotANumber {
                var: "JOB_COMPLETION_INDEX",
                value: "-1".into()
            }
        );
        assert!(matches!(
            e(&[
                ("JOB_COMPLETION_INDEX", "0"),
                ("SLIDER_TWIN_SHARD_COUNT", "0")
            ]),
            EnvShardError::OutOfRange { count: 0, .. }
        ));
    }

    #[test]
    fn k8s_names_are_dns_labels() {
        assert_eq!(k8s_name("payload_mass_offset"), "payload-mass-offset");
        assert_eq!(k8s_name("Latency.v2"), "latency-v2");
    }
}
