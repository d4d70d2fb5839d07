//! A sweep on a real Slurm cluster: one node on localhost (a private `munged`, then
//! `slurmctld` and `slurmd` with a `slurm.conf` written here, on ports 16817/16818), the
//! job files of `sweep --emit-slurm 4` submitted with their `submit.sh`, and:
//! - the merged `sweep.csv` equals the unsharded run byte for byte, and `sweep.parquet`
//!   holds the same rows;
//! - a second campaign with array task 1 cancelled (`scancel`) after it wrote some of its
//!   rows: the merge never runs (its `afterok` cannot be met), the resubmitted campaign
//!   resumes, shard 1 runs only the cases it had not finished and the others none, and
//!   the merge again equals the unsharded run.
//!
//! Needs root and Debian's `slurm-wlm` and `munge` (`scripts/test` installs them). A
//! missing program fails the test naming the packages, unless
//! `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1` (then a printed skip); a cluster that does not
//! start fails the test with its logs. Every wait is bounded; the daemons are stopped by
//! the PIDs in their pid files when the test ends, also when it fails (a guard), and a
//! lock file (`/tmp/slider-twin-slurm.lock`) keeps two test processes from starting two
//! clusters at once.

use crate::system_tools;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use slider_twin::sweep::{Sweep, table};

const SWEEP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/slurm/sweep.toml"
);
const BIN: &str = env!("CARGO_BIN_EXE_slider-twin");
const PROGRAMS: [&str; 8] = [
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "squeue",
    "scancel",
    "scontrol",
    "sinfo",
];

/// A running one-node cluster; dropping it cancels every job and stops the daemons.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    _lock: std::fs::File,
}

fn run(cmd: &mut Command) -> std::process::Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd in `dir`; `None` only for a permitted skip.
    fn start(test: &str, dir: &Path) -> Option<Self> {
        if !system_tools::require(test, &PROGRAMS) {
            return None;
        }
        let uid = text(&run(Command::new("id").arg("-u")).stdout);
        assert_eq!(
            uid.trim(),
            "0",
            "{test}: the cluster's daemons run as root (slurmd starts the jobs): run as root"
        );
        let lock = std::fs::File::create("/tmp/slider-twin-slurm.lock").unwrap();
        lock.lock().unwrap();
        // munged refuses a socket directory that others cannot traverse
        std::fs::create_dir_all(dir).unwrap();
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o711)).unwrap();
        }
        let cluster = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
            _lock: lock,
        };
        let key = dir.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        use std::io::Read;
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut bytes)
            .unwrap();
        std::fs::write(&key, &bytes).unwrap();
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).unwrap();
        }
        let p = |n: &str| dir.join(n).display().to_string();
        let o = run(Command::new("munged").args([
            "--force",
            &format!("--key-file={}", p("munge.key")),
            &format!("--socket={}", p("munge.socket")),
            &format!("--pid-file={}", p("munged.pid")),
            &format!("--log-file={}", p("munged.log")),
            &format!("--seed-file={}", p("munged.seed")),
        ]));
        cluster.check_started(o, "munged");
        let host = text(&run(Command::new("hostname").arg("-s")).stdout)
            .trim()
            .to_string();
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mem_total_kib: u64 = std::fs::read_to_string("/proc/meminfo")
            .unwrap()
            .lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .and_then(|v| v.trim().strip_suffix("kB"))
            .and_then(|v| v.trim().parse().ok())
            .unwrap();
        std::fs::create_dir_all(dir.join("state")).unwrap();
        std::fs::create_dir_all(dir.join("spool")).unwrap();
        // The scheduler's passes every second and batch jobs started without delay: with
        // Slurm's defaults (60 s and 30 s passes) the test waited 42 s, mostly for them.
        let conf = format!(
            "ClusterName=slidertwin\n\
             SlurmctldHost={host}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={sock}\n\
             CredType=cred/munge\n\
             SlurmctldPort=16817\n\
             SlurmdPort=16818\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\n\
             ReturnToService=2\n\
             SchedulerType=sched/backfill\n\
             SchedulerParameters=bf_interval=1,sched_interval=1,batch_sched_delay=0\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             MpiDefault=none\n\
             MinJobAge=600\n\
             DependencyParameters=kill_invalid_depend\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctldpid}\n\
             SlurmdPidFile={dpid}\n\
             SlurmctldLogFile={ctldlog}\n\
             SlurmdLogFile={dlog}\n\
             NodeName={host} CPUs={cpus} RealMemory={mem} State=UNKNOWN\n\
             PartitionName=main Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            sock = p("munge.socket"),
            state = p("state"),
            spool = p("spool"),
            ctldpid = p("slurmctld.pid"),
            dpid = p("slurmd.pid"),
            ctldlog = p("slurmctld.log"),
            dlog = p("slurmd.log"),
            mem = mem_total_kib / 1024 / 2,
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        let o = run(Command::new("slurmctld").arg("-f").arg(&cluster.conf));
        cluster.check_started(o, "slurmctld");
        let o = run(Command::new("slurmd").arg("-f").arg(&cluster.conf));
        cluster.check_started(o, "slurmd");
        let t0 = Instant::now();
        loop {
            let o = run(cluster.cmd("sinfo").args(["-h", "-o", "%T"]));
            let state = text(&o.stdout);
            if state.trim() == "idle" {
                break;
            }
            if t0.elapsed() > Duration::from_secs(30) {
                panic!(
                    "{test}: the node is not idle 30 s after the daemons started (sinfo: {:?} {:?})\n{}",
                    state.trim(),
                    text(&o.stderr),
                    cluster.logs()
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        Some(cluster)
    }

    fn check_started(&self, o: std::process::Output, what: &str) {
        assert!(
            o.status.success(),
            "the cluster cannot start: {what} failed ({}): {}{}\n{}",
            o.status,
            text(&o.stdout),
            text(&o.stderr),
            self.logs()
        );
    }

    /// A client command that talks to this cluster.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// The last lines of the daemons' logs, for failure messages.
    fn logs(&self) -> String {
        let mut s = String::new();
        for f in ["munged.log", "slurmctld.log", "slurmd.log"] {
            let t = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
            let lines: Vec<&str> = t.lines().collect();
            s += &format!(
                "--- {f} (last lines)\n{}\n",
                lines[lines.len().saturating_sub(15)..].join("\n")
            );
        }
        s
    }

    /// Waits until the queue is empty (every job ended), at most `limit`.
    fn wait_idle(&self, limit: Duration, what: &str) {
        let t0 = Instant::now();
        loop {
            let o = run(self.cmd("squeue").args(["-h", "-o", "%i %T %r"]));
            let q = text(&o.stdout);
            if o.status.success() && q.trim().is_empty() {
                return;
            }
            if t0.elapsed() > limit {
                panic!(
                    "{what}: jobs still queued after {limit:?}:\n{q}{}\n{}",
                    text(&o.stderr),
                    self.logs()
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// `JobState` of a job (or an array task `J_I`), from `scontrol show job`.
    fn state(&self, job: &str) -> String {
        let o = run(self.cmd("scontrol").args(["show", "job", job, "-o"]));
        let t = text(&o.stdout);
        t.split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("UNKNOWN")
            .to_string()
    }

    /// Runs a campaign's `submit.sh`: the array job's id and the merge job's id.
    fn submit(&self, campaign: &Path) -> (String, String) {
        let o = run(self.cmd("sh").arg(campaign.join("submit.sh")));
        let out = text(&o.stdout);
        assert!(
            o.status.success(),
            "submit.sh failed: {out}{}\n{}",
            text(&o.stderr),
            self.logs()
        );
        // "array job <id>, merge job <id>"
        let w: Vec<&str> = out.split_whitespace().collect();
        assert_eq!(w.len(), 6, "{out}");
        (w[2].trim_end_matches(',').to_string(), w[5].to_string())
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = self.cmd("scancel").args(["--user", "root"]).output();
        for f in ["slurmd.pid", "slurmctld.pid", "munged.pid"] {
            let Ok(pid) = std::fs::read_to_string(self.dir.join(f)) else {
                continue;
            };
            let pid = pid.trim().to_string();
            let _ = Command::new("kill").arg(&pid).output();
            let t0 = Instant::now();
            while Path::new(&format!("/proc/{pid}")).exists()
                && t0.elapsed() < Duration::from_secs(10)
            {
                std::thread::sleep(Duration::from_millis(100));
            }
            if Path::new(&format!("/proc/{pid}")).exists() {
                let _ = Command::new("kill").args(["-9", &pid]).output();
            }
        }
    }
}

/// Complete entries of a progress file, by its documented framing (the checksum itself is
/// checked in tests/sweep.rs): the count of entries whose length and newline are whole.
fn complete_entries(path: &Path) -> usize {
    let Ok(b) = std::fs::read(path) else {
        return 0;
    };
    let Some(nl) = b.iter().position(|&c| c == b'\n') else {
        return 0;
    };
    let (mut at, mut n) = (nl + 1, 0);
    loop {
        let rest = &b[at..];
        let mut parts = rest.splitn(3, |&c| c == b' ');
        let (Some(_sum), Some(len)) = (parts.next(), parts.next()) else {
            return n;
        };
        let Some(len) = std::str::from_utf8(len)
            .ok()
            .and_then(|l| l.parse::<usize>().ok())
        else {
            return n;
        };
        let head = 16 + 1 + len.to_string().len() + 1;
        if rest.len() < head + len + 1 || rest[head + len] != b'\n' {
            return n;
        }
        n += 1;
        at += head + len + 1;
    }
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn emit(campaign: &Path) {
    let o = run(Command::new(BIN).args([
        "sweep",
        SWEEP,
        "--emit-slurm",
        "4",
        "--binary",
        BIN,
        "--out",
        campaign.to_str().unwrap(),
    ]));
    assert!(o.status.success(), "--emit-slurm: {}", text(&o.stderr));
}

fn shard_logs(campaign: &Path) -> String {
    let mut s = String::new();
    if let Ok(rd) = std::fs::read_dir(campaign.join("logs")) {
        for e in rd.flatten() {
            s += &format!(
                "--- {}\n{}\n",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    s
}

#[test]
fn an_emitted_array_runs_merges_and_resumes_on_a_one_node_slurm_cluster() {
    let test = "an_emitted_array_runs_merges_and_resumes_on_a_one_node_slurm_cluster";
    let tmp = tempfile::tempdir().unwrap();
    let Some(cluster) = Cluster::start(test, &tmp.path().join("cluster")) else {
        return;
    };
    // the reference: the whole sweep in one process
    let whole = tmp.path().join("whole");
    let o = run(Command::new(BIN).args(["sweep", SWEEP, "--out", whole.to_str().unwrap()]));
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sweep = Sweep::load(Path::new(SWEEP)).unwrap();
    let whole_rows =
        table::read_parquet(&sweep.spec, &whole.join("sweep.parquet"), "whole").unwrap();
    assert_eq!(whole_rows.len(), 16);

    // 1. the emitted array and its merge, submitted as they are
    let c1 = tmp.path().join("campaign1");
    emit(&c1);
    let (array, merge) = cluster.submit(&c1);
    cluster.wait_idle(Duration::from_secs(300), "campaign 1");
    assert_eq!(
        cluster.state(&merge),
        "COMPLETED",
        "merge job {merge} (array {array})\n{}\n{}",
        shard_logs(&c1),
        cluster.logs()
    );
    let merged = c1.join("merged");
    assert_eq!(
        std::fs::read(merged.join("sweep.csv")).unwrap(),
        std::fs::read(whole.join("sweep.csv")).unwrap(),
        "merged sweep.csv = the unsharded run, byte for byte"
    );
    let merged_rows =
        table::read_parquet(&sweep.spec, &merged.join("sweep.parquet"), "merged").unwrap();
    assert_eq!(
        merged_rows, whole_rows,
        "the Parquet tables hold the same rows"
    );
    for i in 0..4 {
        let m = json(&c1.join(format!("shard-{i}-of-4/sweep.json")));
        assert_eq!(m["shard"], serde_json::json!([i, 4]));
        assert_eq!(m["run"]["shard_from"], "--shard");
        assert_eq!(m["run"]["ran"], 4);
    }

    // 2. task 1 cancelled after some of its rows: the merge cannot run
    let c2 = tmp.path().join("campaign2");
    emit(&c2);
    let (array2, merge2) = cluster.submit(&c2);
    let s1 = c2.join("shard-1-of-4");
    let t0 = Instant::now();
    while complete_entries(&s1.join("sweep.progress")) == 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "shard 1 wrote no row in 120 s\n{}\n{}",
            shard_logs(&c2),
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = run(cluster.cmd("scancel").arg(format!("{array2}_1")));
    assert!(o.status.success(), "scancel: {}", text(&o.stderr));
    cluster.wait_idle(Duration::from_secs(300), "campaign 2");
    assert!(
        !s1.join("sweep.csv").exists(),
        "shard 1 finished before it was cancelled: the test did not interrupt it (its cases are too short)"
    );
    assert_eq!(cluster.state(&format!("{array2}_1")), "CANCELLED");
    assert_eq!(
        cluster.state(&merge2),
        "CANCELLED",
        "afterok never satisfied"
    );
    assert!(!c2.join("merged").exists());
    let done = complete_entries(&s1.join("sweep.progress"));
    assert!((1..4).contains(&done), "{done} of 4 rows before the cancel");

    // 3. resubmitted: shard 1 runs only its missing cases, the others none
    let (_, merge3) = cluster.submit(&c2);
    cluster.wait_idle(Duration::from_secs(300), "campaign 2, resubmitted");
    assert_eq!(
        cluster.state(&merge3),
        "COMPLETED",
        "{}\n{}",
        shard_logs(&c2),
        cluster.logs()
    );
    for i in [0, 2, 3] {
        let m = json(&c2.join(format!("shard-{i}-of-4/sweep.json")));
        assert_eq!(m["run"]["resumed"], 4, "shard {i}");
        assert_eq!(m["run"]["ran"], 0, "shard {i}");
    }
    let m1 = json(&s1.join("sweep.json"));
    // shard 1 holds cases 1, 5, 9, 13; one thread runs them in that order
    let shard_cases = [1, 5, 9, 13];
    assert_eq!(m1["run"]["resumed"], done);
    assert_eq!(
        m1["run"]["ran_cases"],
        serde_json::json!(shard_cases[done..].to_vec())
    );
    assert_eq!(
        std::fs::read(c2.join("merged/sweep.csv")).unwrap(),
        std::fs::read(whole.join("sweep.csv")).unwrap(),
        "the resumed campaign's merge = the unsharded run"
    );
    let rows2 =
        table::read_parquet(&sweep.spec, &c2.join("merged/sweep.parquet"), "merged").unwrap();
    assert_eq!(rows2, whole_rows);
    drop(cluster);
}
