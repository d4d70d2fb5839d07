//! Sweeps: determinism (the same sweep twice, 1 vs 2 threads), shards merged equal the
//! unsharded sweep, failing cases (invalid, panicking, NaN) are reported while the rest
//! complete, `--case K` reproduces row K exactly, and the sweep file is checked strictly;
//! shards from Slurm's and Kubernetes' variables, resumes from `sweep.progress`, the
//! Parquet table (checked with pyarrow, `pip install pyarrow`, which `scripts/test`
//! installs) and the emitted job files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use slider_twin::metrics::Metrics;
use slider_twin::scenario::Scenario;
use slider_twin::sweep::{self, Shard, Status, Sweep, progress};

const HOLD_BOX: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/scenarios/hold_box.toml"
);

/// 2 controllers x 3 masses (one invalid) x 2 samples = 12 cases of 20 s, with noise and a
/// drawn start position so that the case seeds matter.
fn small_sweep() -> String {
    format!(
        r#"
name = "small"
scenario = "{HOLD_BOX}"
seed = 5
samples = 2

[set]
duration_s = 20.0
"measurement.noise_std" = [0.001, 0.001, 0.002]

[[parameters]]
key = "controller"
values = ["blf", "asmc"]

[[parameters]]
name = "mass_kg"
key = "payloads[0].mass_kg"
values = [0.7, 3.0, -1.0]

[[parameters]]
key = "initial.pose[0]"
normal = {{ mean = 0.45, std = 0.05, min = 0.3, max = 0.6 }}
"#
    )
}

fn write_sweep(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
}

fn run_cli(args: &[&str]) -> std::process::Output {
    let out = bin().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    out
}

fn ok(args: &[&str]) -> String {
    let out = run_cli(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Every file of a sweep directory but `sweep.json` and `sweep.progress` (which say how
/// it was made).
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for sub in ["", "plots"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap();
            if p.is_file() && name != "sweep.json" && name != "sweep.progress" {
                m.insert(
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    m
}

/// Every markdown table row has as many cells as its header.
fn assert_tables_consistent(md: &str) {
    let cells = |l: &str| l.replace("\\|", "").matches('|').count();
    let mut header: Option<usize> = None;
    for l in md.lines() {
        if !l.starts_with('|') {
            header = None;
            continue;
        }
        match header {
            None => header = Some(cells(l)),
            Some(n) => assert_eq!(cells(l), n, "row {l:?} in\n{md}"),
        }
    }
}

#[test]
fn same_sweep_twice_and_any_thread_count_give_identical_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), &small_sweep());
    let s = sweep.to_str().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let c = dir.path().join("c");
    ok(&["sweep", s, "--threads", "2", "--out", a.to_str().unwrap()]);
    ok(&["sweep", s, "--threads", "2", "--out", b.to_str().unwrap()]);
    ok(&["sweep", s, "--threads", "1", "--out", c.to_str().unwrap()]);
    let (oa, ob, oc) = (outputs(&a), outputs(&b), outputs(&c));
    for f in [
        "sweep.csv",
        "summary.md",
        "plots/box_plots.svg",
        "plots/histograms.svg",
        "plots/violation_map.svg",
    ] {
        assert!(oa.contains_key(f), "{f} written");
    }
    assert_eq!(oa, ob, "the same sweep twice");
    assert_eq!(oa, oc, "1 thread vs 2");
    let md = String::from_utf8(oa["summary.md"].clone()).unwrap();
    assert_tables_consistent(&md);
    for part in [
        "## Per controller",
        "## `blf`: distributions over 4 ok runs",
        "## By `mass_kg`",
        "| RMS position error | m |",
        "## Cases that did not run to the end",
    ] {
        assert!(md.contains(part), "{part:?} in\n{md}");
    }
    let csv = String::from_utf8(oa["sweep.csv"].clone()).unwrap();
    assert_eq!(csv.lines().count(), 1 + 12);
    // the case seeds differ, and the draws with them
    let seeds: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(seeds.len(), 12);
}

#[test]
fn shards_merged_equal_the_unsharded_sweep_and_bad_merges_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), &small_sweep());
    let s = sweep.to_str().unwrap();
    let whole = dir.path().join("whole");
    ok(&["sweep", s, "--out", whole.to_str().unwrap()]);
    let shard = |i: usize| dir.path().join(format!("shard{i}"));
    for i in 0..3 {
        let arg = format!("{i}/3");
        ok(&[
            "sweep",
            s,
            "--shard",
            &arg,
            "--threads",
            "1",
            "--out",
            shard(i).to_str().unwrap(),
        ]);
        // a shard writes only its rows and what it came from
        assert!(!shard(i).join("summary.md").exists());
        let rows = std::fs::read_to_string(shard(i).join("sweep.csv")).unwrap();
        assert_eq!(rows.lines().count(), 1 + 4);
    }
    let merged = dir.path().join("merged");
    // shards in any order
    ok(&[
        "sweep-merge",
        shard(2).to_str().unwrap(),
        shard(0).to_str().unwrap(),
        shard(1).to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(outputs(&merged), outputs(&whole));

    // a missing shard, a duplicated one, and a shard of another sweep are refused
    let refused = |args: &[&str], needle: &str| {
        let out = run_cli(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{needle:?} in {stderr}");
    };
    let m2 = dir.path().join("m2");
    let m2s = m2.to_str().unwrap();
    let (s0, s1, s2) = (shard(0), shard(1), shard(2));
    let (s0, s1, s2) = (
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
    );
    refused(&["sweep-merge", s0, s1, "--out", m2s], "a shard is missing");
    refused(&["sweep-merge", s0, s1, s2, s1, "--out", m2s], "is in both");
    let other_dir = dir.path().join("other");
    std::fs::create_dir_all(&other_dir).unwrap();
    let other = write_sweep(&other_dir, &small_sweep().replace("seed = 5", "seed = 6"));
    let o2 = dir.path().join("o2");
    ok(&[
        "sweep",
        other.to_str().unwrap(),
        "--shard",
        "2/3",
        "--out",
        o2.to_str().unwrap(),
    ]);
    refused(
        &["sweep-merge", s0, s1, o2.to_str().unwrap(), "--out", m2s],
        "another sweep",
    );
    assert!(!m2.exists(), "nothing written for a refused merge");
}

#[test]
fn failing_cases_are_reported_and_the_rest_complete() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(dir.path(), &small_sweep());
    let sweep = Sweep::load(&path).unwrap();
    assert_eq!(sweep.n_cases(), 12);
    // a runner that panics for 3 kg with asmc, and gives a NaN metric for 3 kg with blf
    let runner = |s: &Scenario| -> Result<Metrics, sweep::CaseError> {
        let heavy = s.file.payloads[0].mass_kg == 3.0;
        match (heavy, s.file.controller.as_str()) {
            (true, "asmc") => panic!("deliberate test panic"),
            (true, "blf") => {
                let mut m = sweep::default_runner(s)?;
                m.rms.x = f64::NAN;
                Ok(m)
            }
            _ => sweep::default_runner(s),
        }
    };
    let cases = sweep.case_indices(None);
    let rows = sweep::run_cases(&sweep, &cases, Some(2), &runner, &|_| {}).unwrap();
    assert_eq!(rows.len(), 12);
    let mass_of = |r: &sweep::CaseRow| r.params[0].clone();
    for r in &rows {
        match (mass_of(r).as_str(), r.controller.as_str()) {
            ("-1", _) => {
                assert_eq!(r.status, Status::Invalid, "{r:?}");
                assert!(
                    r.reason.contains("payloads[0].mass_kg") && r.reason.contains("-1"),
                    "{}",
                    r.reason
                );
                assert!(r.metrics.is_none());
            }
            ("3", "asmc") => {
                assert_eq!(r.status, Status::Failed);
                assert_eq!(r.reason, "panic: deliberate test panic");
                assert!(r.metrics.is_none());
            }
            ("3", "blf") => {
                assert_eq!(r.status, Status::Failed);
                assert_eq!(r.reason, "non-finite metric `rms_x_m` = NaN");
            }
            _ => {
                assert_eq!(r.status, Status::Ok, "{r:?}");
                assert!(r.metrics.as_ref().unwrap().ticks == 200);
            }
        }
    }
    assert_eq!(rows.iter().filter(|r| r.status == Status::Ok).count(), 4);
    // the summary lists them and counts only the ok runs
    let md = sweep::report::summary_md(&sweep.spec, &sweep.hash_hex(), &rows);
    assert!(md.contains("Status: 4 ok, 4 invalid, 4 failed."), "{md}");
    assert!(md.contains("deliberate test panic"), "{md}");
    // and the CSV says so, in case order
    let csv = sweep::report::csv_text(&sweep.spec, &rows);
    let back = sweep::report::read_csv_text(&sweep.spec, &csv, "t").unwrap();
    assert_eq!(back.len(), 12);
    for (a, b) in rows.iter().zip(&back) {
        assert_eq!(a.status, b.status);
        assert_eq!(a.reason, b.reason);
        assert_eq!(a.case, b.case);
    }
    // no NaN reaches the file: the failed row's non-finite metric is an empty cell (its
    // reason names it), its other metrics are kept, and Parquet holds a null there
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in csv.lines().skip(1) {
        let metric_cells = &line.split(',').collect::<Vec<_>>()[col("ticks")..];
        for c in metric_cells {
            assert!(
                c.is_empty() || c.parse::<f64>().unwrap().is_finite(),
                "{line}"
            );
        }
    }
    let nan_case = rows
        .iter()
        .find(|r| r.reason.starts_with("non-finite"))
        .unwrap()
        .case;
    let line: Vec<&str> = csv.lines().nth(1 + nan_case).unwrap().split(',').collect();
    assert_eq!(line[col("rms_x_m")], "", "{line:?}");
    assert_eq!(line[col("ticks")], "200", "{line:?}");
    assert!(line[col("rms_y_m")].parse::<f64>().unwrap().is_finite());
    let pq = dir.path().join("failing.parquet");
    std::fs::write(
        &pq,
        sweep::table::parquet_bytes(&sweep.spec, &rows).unwrap(),
    )
    .unwrap();
    let from_pq = sweep::table::read_parquet(&sweep.spec, &pq, "failing.parquet").unwrap();
    assert_eq!(sweep::report::csv_text(&sweep.spec, &from_pq), csv);
    if python_pyarrow("failing_cases_are_reported_and_the_rest_complete") {
        // 2 samples x 2 controllers at -1 kg are invalid and 2 asmc runs at 3 kg panicked
        // (no metrics), and the 2 blf runs at 3 kg have a NaN here: 8 nulls
        let code = format!(
            "import pyarrow.parquet as pq; c = pq.read_table({:?}).column('rms_x_m'); \
             assert c.null_count == 8, c.null_count; assert c[{nan_case}].as_py() is None",
            pq.to_str().unwrap()
        );
        let out = Command::new("python3")
            .args(["-c", &code])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // an ok row with an empty metric is refused, naming the column
    let mut bad: Vec<String> = csv.lines().map(str::to_string).collect();
    let ok_case = rows.iter().find(|r| r.status == Status::Ok).unwrap().case;
    let mut cells: Vec<&str> = bad[1 + ok_case].split(',').collect();
    cells[col("delta_v_mps")] = "";
    bad[1 + ok_case] = cells.join(",");
    let err = sweep::report::read_csv_text(&sweep.spec, &(bad.join("\n") + "\n"), "t")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("delta_v_mps") && err.contains("empty"),
        "{err}"
    );
}

#[test]
fn case_k_reproduces_its_row_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let sweep_path = write_sweep(dir.path(), &small_sweep());
    let s = sweep_path.to_str().unwrap();
    let whole = dir.path().join("whole");
    ok(&["sweep", s, "--out", whole.to_str().unwrap()]);
    let csv = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    for k in [3usize, 8] {
        let case_dir = dir.path().join(format!("case{k}"));
        let stdout = ok(&[
            "sweep",
            s,
            "--case",
            &k.to_string(),
            "--out",
            case_dir.to_str().unwrap(),
        ]);
        assert!(stdout.contains(&format!("case {k} of small")), "{stdout}");
        for f in ["log.csv", "metrics.json", "scenario.toml", "sweep_row.csv"] {
            assert!(case_dir.join(f).is_file(), "{f}");
        }
        let row = std::fs::read_to_string(case_dir.join("sweep_row.csv")).unwrap();
        let row_lines: Vec<&str> = row.lines().collect();
        assert_eq!(row_lines, vec![lines[0], lines[1 + k]], "case {k}");
        // and metrics.json holds the same numbers
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(case_dir.join("metrics.json")).unwrap())
                .unwrap();
        let header: Vec<&str> = lines[0].split(',').collect();
        let cells: Vec<&str> = lines[1 + k].split(',').collect();
        let cell = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()];
        assert_eq!(
            m["rms"]["x"].as_f64().unwrap(),
            cell("rms_x_m").parse::<f64>().unwrap()
        );
        assert_eq!(
            m["delta_v_mps"].as_f64().unwrap(),
            cell("delta_v_mps").parse::<f64>().unwrap()
        );
        assert_eq!(
            m["violations"]["ticks"].as_u64().unwrap(),
            cell("violation_ticks").parse::<u64>().unwrap()
        );
        // the run directory replays alone: its scenario is the case's
        let replayed = Scenario::load(&case_dir.join("scenario.toml")).unwrap();
        assert_eq!(replayed.file.seed.to_string(), cell("seed"));
        assert_eq!(replayed.file.controller.as_str(), cell("controller"));
    }
    // an invalid case is refused with its reason; a case beyond the sweep too
    let out = run_cli(&[
        "sweep",
        s,
        "--case",
        "4",
        "--out",
        dir.path().join("c4").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("case 4 is invalid") && stderr.contains("mass_kg"),
        "{stderr}"
    );
    let out = run_cli(&["sweep", s, "--case", "12"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("has 12 cases"));
}

#[test]
fn case_building_follows_the_documented_order() {
    let dir = tempfile::tempdir().unwrap();
    // a whole fault table per level, then a key inside it; a grid of 2 x 3 x 2 samples
    let text = format!(
        r#"
name = "order"
scenario = "{HOLD_BOX}"
seed = 11
samples = 2

[set]
duration_s = 20.0

[[parameters]]
name = "fault"
key = "actuators.faults[0]"
values = [
  {{ thruster = 1, at_s = 5.0, kind = "stuck-closed", allocation_knows = true }},
  {{ thruster = 6, at_s = 5.0, kind = "degraded", fraction = 0.5, allocation_knows = true }},
]

[[parameters]]
key = "actuators.faults[0].allocation_knows"
values = [true, false, true]

[[parameters]]
key = "measurement.latency_s"
uniform = [0.0, 0.05]
"#
    );
    let sweep = Sweep::from_str_at(&text, &dir.path().join("s.toml")).unwrap();
    assert_eq!(sweep.n_cases(), 12);
    for k in 0..12 {
        let c = sweep.case(k);
        let s = c.scenario.as_ref().unwrap();
        let (g, sample) = (k / 2, k % 2);
        let (i_fault, i_knows) = (g / 3, g % 3);
        let f = &s.file.actuators.as_ref().unwrap().faults[0];
        assert_eq!(f.thruster, [1, 6][i_fault], "case {k}");
        assert_eq!(f.allocation_knows, [true, false, true][i_knows], "case {k}");
        assert_eq!(s.file.seed, sweep::spec::case_seed(11, k));
        let lat = s.file.measurement.as_ref().unwrap().latency_s;
        assert!((0.0..0.05).contains(&lat));
        assert_eq!(c.labels[2], format!("{lat}"));
        // the two samples of a grid point draw differently
        if sample == 1 {
            let prev = sweep.case(k - 1);
            assert_ne!(prev.labels[2], c.labels[2]);
        }
        assert_eq!(
            c.labels[0],
            if i_fault == 0 {
                "{allocation_knows = true, at_s = 5.0, kind = \"stuck-closed\", thruster = 1}"
            } else {
                "{allocation_knows = true, at_s = 5.0, fraction = 0.5, kind = \"degraded\", thruster = 6}"
            }
        );
    }
    // the same file gives the same cases
    let again = Sweep::from_str_at(&text, &dir.path().join("s.toml")).unwrap();
    assert_eq!(again.case(7).labels, sweep.case(7).labels);
    assert_eq!(again.hash, sweep.hash);
}

#[test]
fn bad_sweep_files_are_refused_with_the_key_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let at = dir.path().join("s.toml");
    let base = small_sweep();
    let refused = |text: String, parts: &[&str]| {
        let e = Sweep::from_str_at(&text, &at).unwrap_err().to_string();
        for p in parts {
            assert!(e.contains(p), "{p:?} in {e}");
        }
    };
    refused(
        base.replace("samples = 2", "samples = 2\nthreads = 4"),
        &["unknown field `threads`"],
    );
    refused(
        base.replace("samples = 2", "samples = 0"),
        &["`samples` = 0"],
    );
    refused(
        base.replace(
            "key = \"payloads[0].mass_kg\"",
            "key = \"payload[0].mass_kg\"",
        ),
        &["case 0", "unknown field `payload`"],
    );
    refused(
        base.replace(
            "key = \"payloads[0].mass_kg\"",
            "key = \"payloads[0]..mass_kg\"",
        ),
        &["parameters[1].key", "payloads[0]..mass_kg"],
    );
    refused(
        base.replace(
            "values = [0.7, 3.0, -1.0]",
            "range = { start = 0.0, stop = 1.0, count = 0 }",
        ),
        &["parameters[1].range.count", "0"],
    );
    refused(
        base.replace(
            "values = [0.7, 3.0, -1.0]",
            "values = [0.7]\nuniform = [0.0, 1.0]",
        ),
        &["parameters[1]", "exactly one of"],
    );
    refused(
        base.replace("min = 0.3, max = 0.6", "min = 0.6, max = 0.3"),
        &["parameters[2].normal", "min <= max"],
    );
    refused(
        base.replace("name = \"mass_kg\"", "name = \"status\""),
        &["parameters[1].name", "fixed sweep.csv columns"],
    );
    refused(
        base.replace("name = \"small\"", "name = \"../x\""),
        &["`name`", "directory name"],
    );
    refused(
        base.replace(HOLD_BOX, "no/such/base.toml"),
        &["cannot read", "no/such/base.toml"],
    );
    refused(
        base.clone() + "[[parameters]]\nkey = \"events[5].attach_s\"\nvalues = [1.0]\n",
        &["case 0", "events[5]", "beyond"],
    );
    refused(
        base.clone() + "[plots]\nmap = [\"mass_kg\", \"nope\"]\n",
        &["plots.map", "nope"],
    );
    assert!("1/0".parse::<Shard>().is_err());
    assert!("3/3".parse::<Shard>().is_err());
    assert_eq!(
        "2/3".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 3 }
    );
    let out = run_cli(&["sweep", at.to_str().unwrap(), "--shard", "4/2"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn shipped_sweeps_load_and_every_case_validates() {
    let mut n = 0;
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/sweeps")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let sweep = Sweep::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            sweep.n_cases() <= 200,
            "{}: keep shipped sweeps affordable",
            p.display()
        );
        for k in 0..sweep.n_cases() {
            if let Err(e) = sweep.case(k).scenario {
                panic!("{} case {k}: {e}", p.display());
            }
        }
        n += 1;
    }
    assert_eq!(n, 4);
}

/// Numbers of one markdown table row (cells after the first `skip`), parsed as f64.
fn md_numbers(md: &str, section: &str, first: &[&str]) -> Vec<String> {
    let mut lines = md.lines().skip_while(|l| *l != section);
    assert!(lines.next().is_some(), "no section {section:?}");
    for l in lines.take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<String> = l
            .trim()
            .trim_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_string())
            .collect();
        if cells.len() >= first.len() && cells.iter().zip(first).all(|(c, f)| c == f) {
            return cells;
        }
    }
    panic!("no row {first:?} in {section:?}");
}

/// Type-7 percentile (R's and NumPy's default), written out independently of the code.
fn pct(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let (lo, hi) = (
        h.floor() as usize,
        (h.floor() as usize + 1).min(sorted.len() - 1),
    );
    sorted[lo] + (h - h.floor()) * (sorted[hi] - sorted[lo])
}

fn close4(cell: &str, want: f64, what: &str) {
    // The summary prints 4 significant digits.
    let got: f64 = cell
        .parse()
        .unwrap_or_else(|e| panic!("{what}: {cell:?}: {e}"));
    assert!(
        (got - want).abs() <= 5e-4 * want.abs().max(1e-12) + 1e-15,
        "{what}: summary {got}, recomputed from sweep.csv {want}"
    );
}

#[test]
fn summary_numbers_are_recomputed_from_sweep_csv() {
    // Means, percentiles, violation rates and the per-level table of summary.md are
    // recomputed here from sweep.csv's rows (read by column name), not taken from the
    // code that wrote them.
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), &small_sweep());
    let out = dir.path().join("o");
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let mut rdr = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| {
        h.iter()
            .position(|c| c == n)
            .unwrap_or_else(|| panic!("no {n}"))
    };
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    let num = |r: &csv::StringRecord, n: &str| -> f64 { r[col(n)].parse().unwrap() };
    for c in ["blf", "asmc"] {
        let mine: Vec<&csv::StringRecord> =
            rows.iter().filter(|r| &r[col("controller")] == c).collect();
        let okr: Vec<&&csv::StringRecord> =
            mine.iter().filter(|r| &r[col("status")] == "ok").collect();
        assert!(okr.len() >= 2, "{c}: {} ok runs", okr.len());
        let viol = okr
            .iter()
            .filter(|r| num(r, "violation_ticks") > 0.0)
            .count();
        let pos: Vec<f64> = okr
            .iter()
            .map(|r| num(r, "rms_x_m").hypot(num(r, "rms_y_m")))
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let row = md_numbers(&md, "## Per controller", &[c]);
        assert_eq!(row[1], mine.len().to_string(), "{c} runs");
        assert_eq!(row[2], okr.len().to_string(), "{c} ok");
        assert_eq!(
            row[5],
            format!(
                "{:.1}% ({viol}/{})",
                100.0 * viol as f64 / okr.len() as f64,
                okr.len()
            ),
            "{c} violation rate"
        );
        close4(&row[7], mean(&pos), &format!("{c} RMS position mean"));
        let dv: Vec<f64> = okr.iter().map(|r| num(r, "delta_v_mps")).collect();
        close4(&row[11], mean(&dv), &format!("{c} delta-V mean"));
        // The distribution row of RMS position: mean, min, p5, median, p95, max.
        let section = format!("## `{c}`: distributions over {} ok runs", okr.len());
        let d = md_numbers(&md, &section, &["RMS position error", "m"]);
        let mut s = pos.clone();
        s.sort_by(f64::total_cmp);
        for (k, (what, v)) in [
            ("mean", mean(&pos)),
            ("min", s[0]),
            ("p5", pct(&s, 0.05)),
            ("median", pct(&s, 0.5)),
            ("p95", pct(&s, 0.95)),
            ("max", s[s.len() - 1]),
        ]
        .iter()
        .enumerate()
        {
            close4(&d[2 + k], *v, &format!("{c} RMS position {what}"));
        }
        // The per-level table: the 0.7 kg level's RMS position mean and ok count.
        let lvl: Vec<&&csv::StringRecord> = mine
            .iter()
            .filter(|r| &r[col("mass_kg")] == "0.7")
            .collect();
        let lvl_ok: Vec<f64> = lvl
            .iter()
            .filter(|r| &r[col("status")] == "ok")
            .map(|r| num(r, "rms_x_m").hypot(num(r, "rms_y_m")))
            .collect();
        let row = md_numbers(&md, "## By `mass_kg`", &["0.7", c]);
        assert_eq!(row[2], format!("{}/{}", lvl_ok.len(), lvl.len()));
        close4(
            &row[5],
            mean(&lvl_ok),
            &format!("{c} 0.7 kg RMS position mean"),
        );
    }
}

/// `(cx, cy, fill)` of every filled circle of an SVG file, read from its text.
fn filled_circles(svg: &str) -> Vec<(f64, f64, String)> {
    let attr = |el: &str, name: &str| -> Option<String> {
        let key = format!(" {name}=\"");
        let i = el.find(&key)? + key.len();
        Some(el[i..i + el[i..].find('"')?].to_string())
    };
    svg.split("<circle")
        .skip(1)
        .map(|rest| &rest[..rest.find('>').expect("a closed element")])
        .filter_map(|el| {
            let fill = attr(el, "fill")?;
            (fill != "none").then(|| {
                let n = |k: &str| attr(el, k).unwrap().parse::<f64>().unwrap();
                (n("cx"), n("cy"), fill)
            })
        })
        .collect()
}

/// The colour ramp of the violation map as documented (green 0, yellow 0.5, red 1),
/// written out here independently of the plot code, as SVG prints it.
fn ramp(r: f64) -> String {
    let (g, y, red) = (
        [44.0, 160.0, 44.0],
        [240.0, 200.0, 40.0],
        [214.0, 39.0, 40.0],
    );
    let (a, b, u): ([f64; 3], [f64; 3], f64) = if r <= 0.5 {
        (g, y, r / 0.5)
    } else {
        (y, red, (r - 0.5) / 0.5)
    };
    let c: Vec<u8> = (0..3)
        .map(|i| (a[i] + (b[i] - a[i]) * u).round() as u8)
        .collect();
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

#[test]
fn violation_scatter_draws_one_dot_per_run_where_and_in_the_colour_of_its_row() {
    // 2 controllers x 2 masses (one invalid) x 8 samples = 32 cases, two drawn start
    // coordinates mapped: 32 distinct values > 30, so the map is a scatter plot.
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"
name = "scatter"
scenario = "{HOLD_BOX}"
seed = 11
samples = 8

[set]
duration_s = 3.0
"metrics.peak_after_s" = 1.0

[[parameters]]
key = "controller"
values = ["blf", "asmc"]

[[parameters]]
name = "mass_kg"
key = "payloads[0].mass_kg"
values = [0.7, -1.0]

[[parameters]]
name = "x0"
key = "initial.pose[0]"
uniform = [0.2, 0.45]

[[parameters]]
name = "y0"
key = "initial.pose[1]"
uniform = [-0.45, -0.2]

[plots]
map = ["x0", "y0"]
"#
    );
    let sweep = write_sweep(dir.path(), &text);
    let out = dir.path().join("o");
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(out.join("plots/violation_map.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "an SVG file");
    let width: f64 = {
        let i = svg.find("width=\"").unwrap() + 7;
        svg[i..i + svg[i..].find('"').unwrap()].parse().unwrap()
    };
    let dots = filled_circles(&svg);
    let mut rdr = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let h: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 32);
    assert_eq!(dots.len(), rows.len(), "one dot per case");
    // the panels side by side in order of first appearance: blf left, asmc right
    for (k, c) in ["blf", "asmc"].iter().enumerate() {
        let in_panel = |x: f64| x >= width * k as f64 / 2.0 && x < width * (k + 1) as f64 / 2.0;
        let mut mine: Vec<&(f64, f64, String)> = dots.iter().filter(|d| in_panel(d.0)).collect();
        let mut want: Vec<(f64, f64, String)> = rows
            .iter()
            .filter(|r| &r[col("controller")] == *c)
            .map(|r| {
                let fill = if &r[col("status")] == "ok" {
                    ramp(r[col("violation_time_fraction")].parse().unwrap())
                } else {
                    "#999999".to_string()
                };
                let n = |k: &str| r[col(k)].parse::<f64>().unwrap();
                (n("x0"), n("y0"), fill)
            })
            .collect();
        assert_eq!(mine.len(), want.len(), "{c}: dots in its panel");
        assert_eq!(
            want.iter().filter(|w| w.2 == "#999999").count(),
            8,
            "{c}: the invalid mass gives 8 grey dots"
        );
        // colours: the same multiset as the rows'
        let mut got_fills: Vec<&str> = mine.iter().map(|d| d.2.as_str()).collect();
        let mut want_fills: Vec<&str> = want.iter().map(|w| w.2.as_str()).collect();
        got_fills.sort();
        want_fills.sort();
        assert_eq!(got_fills, want_fills, "{c}: dot colours");
        // positions: pixel x is an increasing affine function of x0 (rank-matched, fitted
        // on the extremes), pixel y a decreasing one of y0; within 1.5 px (integer pixels)
        for (axis, flip) in [(0usize, false), (1, true)] {
            let key = |t: &(f64, f64, String)| if axis == 0 { t.0 } else { t.1 };
            mine.sort_by(|a, b| key(a).total_cmp(&key(b)));
            want.sort_by(|a, b| key(a).total_cmp(&key(b)));
            if flip {
                mine.reverse();
            }
            let (p0, p1) = (key(mine[0]), key(mine[mine.len() - 1]));
            let (v0, v1) = (key(&want[0]), key(&want[want.len() - 1]));
            assert!(
                (p1 - p0).abs() > 100.0,
                "{c}: the dots spread over the panel"
            );
            for (d, w) in mine.iter().zip(&want) {
                let px = p0 + (p1 - p0) * (key(w) - v0) / (v1 - v0);
                assert!(
                    (key(d) - px).abs() <= 1.5,
                    "{c}: axis {axis}: value {} drawn at {} px, expected {px:.1}",
                    key(w),
                    key(d)
                );
            }
        }
    }
}

// ---------------------------------------------------------------- engines, resume, Parquet

/// FNV-1a 64 as the progress file's format says: the record's bytes, then one zero byte
/// (offset basis and prime from the FNV specification).
fn fnv1a64_of(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes.iter().chain(&[0u8]) {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// The entries of a progress file as (checksum, record) after checking its framing.
fn progress_entries(bytes: &[u8]) -> (String, Vec<(u64, Vec<u8>)>) {
    let nl = bytes.iter().position(|&c| c == b'\n').unwrap();
    let header = String::from_utf8(bytes[..nl].to_vec()).unwrap();
    let mut at = nl + 1;
    let mut v = Vec::new();
    while at < bytes.len() {
        let rest = &bytes[at..];
        let sp1 = rest.iter().position(|&c| c == b' ').unwrap();
        let sum = u64::from_str_radix(std::str::from_utf8(&rest[..sp1]).unwrap(), 16).unwrap();
        let rest2 = &rest[sp1 + 1..];
        let sp2 = rest2.iter().position(|&c| c == b' ').unwrap();
        let len: usize = std::str::from_utf8(&rest2[..sp2]).unwrap().parse().unwrap();
        let rec = rest2[sp2 + 1..sp2 + 1 + len].to_vec();
        assert_eq!(rest2[sp2 + 1 + len], b'\n');
        v.push((sum, rec));
        at += sp1 + 1 + sp2 + 1 + len + 1;
    }
    (header, v)
}

fn sweep_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap()
}

#[test]
fn a_rerun_resumes_from_complete_progress_entries_and_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), &small_sweep());
    let s = sweep.to_str().unwrap();
    let a = dir.path().join("a");
    ok(&["sweep", s, "--threads", "2", "--out", a.to_str().unwrap()]);
    let full = std::fs::read(a.join(progress::FILE)).unwrap();
    let (header, entries) = progress_entries(&full);
    let meta = sweep_json(&a);
    assert_eq!(
        header,
        format!(
            "slider-twin sweep progress 1 {} 12 all",
            meta["sweep_hash"].as_str().unwrap()
        )
    );
    // a finished progress file: every case once, in case order, each checksum right, each
    // record the row of sweep.csv
    let csv = std::fs::read_to_string(a.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(entries.len(), 12);
    for (k, (sum, rec)) in entries.iter().enumerate() {
        assert_eq!(*sum, fnv1a64_of(rec), "entry {k}");
        assert_eq!(std::str::from_utf8(rec).unwrap(), lines[k]);
    }
    assert_eq!(meta["run"]["resumed"], 0);
    assert_eq!(meta["run"]["ran"], 12);

    // killed after 5 complete entries, in the middle of the 6th: 5 resumed, 7 run
    let cut = |n_entries: usize, extra: usize| -> Vec<u8> {
        let mut at = full.iter().position(|&c| c == b'\n').unwrap() + 1;
        for (sum, rec) in &entries[..n_entries] {
            at += format!("{sum:016x} {} ", rec.len()).len() + rec.len() + 1;
        }
        full[..at + extra].to_vec()
    };
    let b = dir.path().join("b");
    std::fs::create_dir_all(&b).unwrap();
    std::fs::write(b.join(progress::FILE), cut(5, 30)).unwrap();
    let out = run_cli(&["sweep", s, "--threads", "2", "--out", b.to_str().unwrap()]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr
            .contains("5 of 12 cases complete, 7 to run (30 bytes of an incomplete entry dropped)"),
        "{stderr}"
    );
    let mb = sweep_json(&b);
    assert_eq!(mb["run"]["resumed"], 5);
    assert_eq!(mb["run"]["ran"], 7);
    assert_eq!(
        mb["run"]["ran_cases"],
        serde_json::json!([5, 6, 7, 8, 9, 10, 11])
    );
    assert_eq!(
        outputs(&b),
        outputs(&a),
        "resumed = uninterrupted, every output"
    );
    assert_eq!(std::fs::read(b.join(progress::FILE)).unwrap(), full);

    // a flipped byte in entry 3's record: its checksum fails, it and what follows rerun
    let c = dir.path().join("c");
    std::fs::create_dir_all(&c).unwrap();
    let mut bad = cut(6, 0);
    let at3 = cut(3, 0).len() + 20;
    bad[at3] ^= 0x01;
    std::fs::write(c.join(progress::FILE), &bad).unwrap();
    ok(&["sweep", s, "--threads", "1", "--out", c.to_str().unwrap()]);
    let mc = sweep_json(&c);
    assert_eq!(mc["run"]["resumed"], 3);
    assert_eq!(mc["run"]["ran"], 9);
    assert_eq!(outputs(&c), outputs(&a));

    // a finished directory rerun runs nothing and writes the same bytes
    ok(&["sweep", s, "--out", a.to_str().unwrap()]);
    assert_eq!(sweep_json(&a)["run"]["ran"], 0);
    assert_eq!(outputs(&b), outputs(&a));

    // the progress of another shard is refused, not mixed in
    let out = run_cli(&["sweep", s, "--shard", "1/3", "--out", a.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("is the progress of another sweep, version or shard"),
        "{stderr}"
    );
}

#[test]
fn shards_come_from_slurm_and_kubernetes_variables() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = write_sweep(dir.path(), &small_sweep());
    let s = sweep.to_str().unwrap();
    let by_flag = dir.path().join("flag");
    ok(&[
        "sweep",
        s,
        "--shard",
        "1/3",
        "--threads",
        "1",
        "--out",
        by_flag.to_str().unwrap(),
    ]);
    let run_env = |vars: &[(&str, &str)], out: &Path| {
        let mut cmd = bin();
        cmd.args(["sweep", s, "--threads", "1", "--out", out.to_str().unwrap()]);
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "SLURM_ARRAY_TASK_MIN",
            "SLURM_ARRAY_TASK_MAX",
            "JOB_COMPLETION_INDEX",
            "SLIDER_TWIN_SHARD_COUNT",
        ] {
            cmd.env_remove(v);
        }
        cmd.envs(vars.iter().copied());
        cmd.output().unwrap()
    };
    // shard 1 of 3, from Slurm (count, and min/max of an array 4-6) and from Kubernetes
    for (vars, engine) in [
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ][..],
            "slurm",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_MIN", "4"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
            ][..],
            "slurm",
        ),
        (
            &[
                ("JOB_COMPLETION_INDEX", "1"),
                ("SLIDER_TWIN_SHARD_COUNT", "3"),
            ][..],
            "kubernetes",
        ),
    ] {
        let out = dir.path().join(format!("env-{}", vars[0].1));
        let o = run_env(vars, &out);
        assert!(
            o.status.success(),
            "{vars:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(
            std::fs::read(out.join("sweep.csv")).unwrap(),
            std::fs::read(by_flag.join("sweep.csv")).unwrap(),
            "{vars:?}"
        );
        let m = sweep_json(&out);
        assert_eq!(m["shard"], serde_json::json!([1, 3]));
        assert_eq!(m["run"]["shard_from"], engine);
    }
    // conflicting or out-of-range values are refused, naming them
    for (vars, needle) in [
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ][..],
            "shard 3 of 3",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
            ][..],
            "a step or gaps",
        ),
        (
            &[("SLURM_ARRAY_TASK_ID", "0"), ("JOB_COMPLETION_INDEX", "0")][..],
            "which engine",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "2")][..],
            "SLIDER_TWIN_SHARD_COUNT",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "x1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ][..],
            "\"x1\" is not a whole number",
        ),
    ] {
        let o = run_env(vars, &dir.path().join("refused"));
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{vars:?}: {stderr}");
        assert!(stderr.contains(needle), "{needle:?} in {stderr}");
    }
    assert!(!dir.path().join("refused").exists());
}

/// A sweep whose parameter columns have every Parquet type: an integer axis, a float
/// range, a boolean-free text column (variant labels) and a drawn float; 2 s cases.
fn typed_sweep() -> String {
    format!(
        r#"
name = "typed"
scenario = "{HOLD_BOX}"
seed = 9

[set]
duration_s = 2.0
"metrics.peak_after_s" = 0.5

[[parameters]]
name = "scenario_seed"
key = "seed"
values = [3, 4]

[[parameters]]
name = "mass_kg"
key = "payloads[0].mass_kg"
range = {{ start = 0.5, stop = 1.5, count = 2 }}

[[parameters]]
name = "load"
variants = [
  {{ label = "light", set = {{ "payloads[0].mass_kg" = 0.2 }} }},
  {{ label = "bad", set = {{ "payloads[0].mass_kg" = -1.0 }} }},
]

[[parameters]]
key = "initial.pose[0]"
uniform = [0.4, 0.5]
"#
    )
}

fn python_pyarrow(test: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import pyarrow.parquet"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return true;
    }
    if std::env::var("SLIDER_TWIN_ALLOW_MISSING_TOOLS").as_deref() == Ok("1") {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: {test}: python3 with pyarrow missing"
        );
        return false;
    }
    panic!("{test}: python3 with pyarrow is missing: pip install pyarrow (scripts/test does)");
}

#[test]
fn sweep_parquet_has_typed_columns_and_the_rows_of_sweep_csv() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(dir.path(), &typed_sweep());
    let out = dir.path().join("out");
    ok(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let again = dir.path().join("again");
    ok(&[
        "sweep",
        path.to_str().unwrap(),
        "--threads",
        "1",
        "--out",
        again.to_str().unwrap(),
    ]);
    // deterministic: the same rows, the same bytes
    assert_eq!(
        std::fs::read(out.join("sweep.parquet")).unwrap(),
        std::fs::read(again.join("sweep.parquet")).unwrap()
    );
    // read back in Rust: the rows of sweep.csv exactly
    let sweep = Sweep::load(&path).unwrap();
    let from_csv = sweep::report::read_csv_text(
        &sweep.spec,
        &std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        "sweep.csv",
    )
    .unwrap();
    let from_pq =
        sweep::table::read_parquet(&sweep.spec, &out.join("sweep.parquet"), "sweep.parquet")
            .unwrap();
    assert_eq!(from_pq, from_csv);
    assert_eq!(from_pq.len(), 2 * 2 * 2);
    assert_eq!(
        from_pq
            .iter()
            .filter(|r| r.status == Status::Invalid)
            .count(),
        4,
        "the `bad` variant (negative mass) is invalid: its metric columns are null"
    );
    // and with pyarrow, an independent reader
    if !python_pyarrow("sweep_parquet_has_typed_columns_and_the_rows_of_sweep_csv") {
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/sweep_parquet_check.py");
    let types = "case=int64,seed=int64,scenario_seed=int64,mass_kg=double,load=string,\
                 initial.pose[0]=double,controller=string,status=string,reason=string,\
                 ticks=int64,rms_x_m=double,violation_ticks_x=int64,solver_failures=int64";
    let o = Command::new("python3")
        .args([script, out.to_str().unwrap(), types])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok 8 rows"));
}

#[test]
fn emitted_slurm_and_kubernetes_files_run_every_shard_then_the_merge() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(dir.path(), &typed_sweep());
    let p = path.to_str().unwrap();
    let slurm = dir.path().join("slurm");
    let printed = ok(&[
        "sweep",
        p,
        "--emit-slurm",
        "4",
        "--threads",
        "2",
        "--out",
        slurm.to_str().unwrap(),
    ]);
    assert_eq!(
        printed.trim(),
        slurm.join("submit.sh").display().to_string()
    );
    let shards = std::fs::read_to_string(slurm.join("shards.sbatch")).unwrap();
    let bin_path = env!("CARGO_BIN_EXE_slider-twin");
    for want in [
        "#SBATCH --array=0-3\n".to_string(),
        "#SBATCH --cpus-per-task=2\n".to_string(),
        format!(
            "exec '{bin_path}' sweep '{p}' --shard \"${{SLURM_ARRAY_TASK_ID}}/4\" --threads 2 --out \"{}/shard-${{SLURM_ARRAY_TASK_ID}}-of-4\"",
            slurm.display()
        ),
    ] {
        assert!(shards.contains(&want), "{want:?} in\n{shards}");
    }
    // memory: at least the resident set of a process that has loaded and run a case
    let mem: u64 = shards
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --mem="))
        .and_then(|m| m.strip_suffix('M'))
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        mem > 64,
        "{mem} MiB: the 64 MiB margin and the measured part"
    );
    let merge = std::fs::read_to_string(slurm.join("merge.sbatch")).unwrap();
    assert!(merge.contains("for i in $(seq 0 3)"), "{merge}");
    assert!(merge.contains("sweep-merge"), "{merge}");
    let submit = std::fs::read_to_string(slurm.join("submit.sh")).unwrap();
    assert!(
        submit.contains("--dependency=afterok:\"$array\" merge.sbatch"),
        "{submit}"
    );
    for f in ["shards.sbatch", "merge.sbatch", "submit.sh"] {
        let o = Command::new("bash")
            .args(["-n", slurm.join(f).to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    let k8s = dir.path().join("k8s");
    ok(&[
        "sweep",
        p,
        "--emit-k8s",
        "4",
        "--out",
        k8s.to_str().unwrap(),
    ]);
    let job: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(k8s.join("shards-job.json")).unwrap())
            .unwrap();
    assert_eq!(job["kind"], "Job");
    assert_eq!(job["spec"]["completionMode"], "Indexed");
    assert_eq!(job["spec"]["completions"], 4);
    let c = &job["spec"]["template"]["spec"]["containers"][0];
    assert_eq!(
        c["env"][0],
        serde_json::json!({"name": "SLIDER_TWIN_SHARD_COUNT", "value": "4"})
    );
    assert!(
        c["command"][2]
            .as_str()
            .unwrap()
            .contains("shard-${JOB_COMPLETION_INDEX}-of-4")
    );
    assert_eq!(job["metadata"]["name"], "typed-shards");
    let merge: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(k8s.join("merge-job.json")).unwrap())
            .unwrap();
    assert!(
        merge["spec"]["template"]["spec"]["containers"][0]["command"][2]
            .as_str()
            .unwrap()
            .contains("sweep-merge")
    );

    // the shard commands run here as the engines would run them: 4 shards, then the merge
    let whole = dir.path().join("whole");
    ok(&["sweep", p, "--out", whole.to_str().unwrap()]);
    for i in 0..4 {
        let o = Command::new("bash")
            .arg(slurm.join("shards.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", i.to_string())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "shard {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        // the memory asked for covers what a real shard of 2 threads used at its peak
        let m = sweep_json(&slurm.join(format!("shard-{i}-of-4")));
        let peak_kib = m["run"]["peak_rss_kib"].as_u64().unwrap();
        assert!(
            peak_kib > 1024,
            "a process of the twin uses more than 1 MiB: {peak_kib}"
        );
        assert!(
            peak_kib <= mem * 1024,
            "peak {peak_kib} KiB within --mem={mem}M"
        );
        assert_eq!(m["run"]["threads"], 2);
    }
    let o = Command::new("bash")
        .arg(slurm.join("merge.sbatch"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "merge: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(outputs(&slurm.join("merged")), outputs(&whole));
    assert!(shards.contains("# typed: 8 cases in 4 shards"), "{shards}");

    // the merge reads both tables of every shard: a shard whose sweep.parquet is not its
    // sweep.csv (here: shard 1's table in shard 0), or that has none, is refused
    let (s0, s1) = (slurm.join("shard-0-of-4"), slurm.join("shard-1-of-4"));
    std::fs::copy(s1.join("sweep.parquet"), s0.join("sweep.parquet")).unwrap();
    let o = Command::new("bash")
        .arg(slurm.join("merge.sbatch"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("do not hold the same rows (first difference at row 0)"),
        "{stderr}"
    );
    std::fs::remove_file(s0.join("sweep.parquet")).unwrap();
    let o = Command::new("bash")
        .arg(slurm.join("merge.sbatch"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("shard-0-of-4/sweep.parquet"), "{stderr}");

    // a count that is not 1 to the number of cases is refused
    let o = run_cli(&[
        "sweep",
        p,
        "--emit-slurm",
        "9",
        "--out",
        slurm.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 to the sweep's 8 cases"));
}
