//! Sweeps: determinism (the same sweep twice, 1 vs 2 threads), shards merged equal the
//! unsharded sweep, failing cases (invalid, panicking, NaN) are reported while the rest
//! complete, `--case K` reproduces row K exactly, and the sweep file is checked strictly.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use slider_twin::metrics::Metrics;
use slider_twin::scenario::Scenario;
use slider_twin::sweep::{self, Shard, Status, Sweep};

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

/// Every file of a sweep directory but `sweep.json` (which says how it was made).
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for sub in ["", "plots"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() && p.file_name().unwrap() != "sweep.json" {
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
