//! `slider-twin report` on short fixtures (tests/fixtures/report/: an 8 s tracking run
//! with payload changes and fast-tightening bounds, a 6 s hold with the 0.7 kg box, and a
//! tiny calibration file): every table and figure file is written, the numbers in
//! report.md are the runs' metrics.json numbers, the error plots show the bound envelope
//! and the error curves at the right pixels (checked against the logs mapped through the
//! axes), the HTML is self-contained, and bad input is refused with a message that names
//! what was wrong.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use slider_twin::log::{LogRecord, read_log};

const FIXTURES: &str = "tests/fixtures/report";
const SCENARIOS: [&str; 2] = ["short-tracking", "short-hold"];
const CONTROLLERS: [(&str, &str); 3] = [("blf", "BLF"), ("asmc", "ASMC"), ("pd", "PD")];
/// The curve colours of report::figures (BLF, ASMC, PD) and the envelope's, as plotters
/// writes them in SVG.
const BLF_STROKE: &str = "#1F77B4";
const ASMC_STROKE: &str = "#D62728";
const ENVELOPE_FILL: &str = "#969696";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
}

fn fixture(name: &str) -> String {
    format!("{FIXTURES}/{name}")
}

/// The report of both fixtures with the fixture calibration (sensitivity included),
/// written once for all the tests of this file.
fn report() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep().join("report");
        let out = bin()
            .args([
                "report",
                &fixture("short_tracking.toml"),
                &fixture("short_hold.toml"),
                "--calibration",
                &fixture("calibration.toml"),
                "--out",
                dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "report failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        dir
    })
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
}

fn metrics(dir: &Path, scenario: &str, controller: &str) -> serde_json::Value {
    let p = dir
        .join("runs")
        .join(scenario)
        .join(controller)
        .join("metrics.json");
    serde_json::from_str(&read(&p)).unwrap()
}

/// The cells of the first table row under heading `heading` (a whole line of report.md)
/// whose first cells are `first`, before the next heading.
fn md_row(md: &str, heading: &str, first: &[&str]) -> Vec<String> {
    let mut lines = md.lines().skip_while(|l| *l != heading);
    assert!(
        lines.next().is_some(),
        "no heading {heading:?} in report.md"
    );
    for l in lines.take_while(|l| !l.starts_with('#')) {
        if !l.starts_with("| ") {
            continue;
        }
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
    panic!("no row {first:?} under {heading:?}");
}

fn f4(v: &serde_json::Value) -> String {
    format!("{:.4}", v.as_f64().unwrap())
}
fn f3(v: &serde_json::Value) -> String {
    format!("{:.3}", v.as_f64().unwrap())
}
const STATES: [&str; 6] = ["x", "y", "theta", "vx", "vy", "omega"];

#[test]
fn report_writes_every_table_and_figure_file() {
    let dir = report();
    let mut expected: Vec<String> = vec!["report.md".into(), "report.html".into()];
    for s in SCENARIOS {
        for (c, _) in CONTROLLERS {
            for f in ["log.csv", "metrics.json", "scenario.toml"] {
                expected.push(format!("runs/{s}/{c}/{f}"));
            }
        }
        for fig in [
            "pose",
            "errors",
            "rate_errors",
            "inputs_blf",
            "inputs_asmc",
            "inputs_pd",
            "xy",
            "gains",
        ] {
            for ext in ["png", "svg", "axes.json"] {
                expected.push(format!("figures/{s}/{fig}.{ext}"));
            }
        }
        expected.push(format!("tables/runs_{s}_states.csv"));
        expected.push(format!("tables/runs_{s}_summary.csv"));
    }
    for t in [
        "table2_rms",
        "table2_peak",
        "holding_shape",
        "table3_short-tracking_rms",
        "table3_short-tracking_peak",
        "table3_short-tracking_delta_v",
        "tracking_shape_short-tracking",
        "calibration",
        "sensitivity",
        "demo_gain_growth",
        "versions",
    ] {
        expected.push(format!("tables/{t}.csv"));
    }
    for run in ["off", "on"] {
        for f in ["log.csv", "metrics.json", "scenario.toml"] {
            expected.push(format!("demos/gain_growth/{run}/{f}"));
        }
    }
    for ext in ["png", "svg", "axes.json"] {
        expected.push(format!("figures/demo-gain_growth/remedy.{ext}"));
    }
    for case in [
        "as-calibrated",
        "blf.eps-x0.5",
        "blf.eps-x2",
        "pwm.min_on_time_s-x0.5",
    ] {
        for (c, _) in CONTROLLERS {
            expected.push(format!("sensitivity/{case}/{c}.json"));
        }
    }
    let missing: Vec<&String> = expected.iter().filter(|p| !dir.join(p).is_file()).collect();
    assert!(missing.is_empty(), "missing: {missing:?}");

    // every PNG is a PNG of the figure width; every SVG an SVG of the same size
    for p in expected.iter().filter(|p| p.ends_with(".png")) {
        let b = std::fs::read(dir.join(p)).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{p}");
        let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
        assert_eq!(w, 1600, "{p}");
        let svg = read(&dir.join(p.replace(".png", ".svg")));
        assert!(
            svg.starts_with("<svg") && svg.contains("width=\"1600\""),
            "{p}"
        );
    }
    // the renderer's overview: Mesa's software adapter is always there (scripts/test installs
    // it), so a missing overview is a failure, not a note; and it is a real picture (a
    // blank or one-colour image would pass a file check)
    let md = read(&dir.join("report.md"));
    assert!(
        !md.contains("No renderer overview"),
        "the overview failed: see report.md"
    );
    for s in SCENARIOS {
        let ov = dir.join(format!("figures/{s}/overview.png"));
        let img = image::open(&ov)
            .unwrap_or_else(|e| panic!("{}: {e}", ov.display()))
            .to_rgba8();
        let colours: std::collections::HashSet<[u8; 4]> = img.pixels().map(|p| p.0).collect();
        assert!(
            img.width() >= 640 && img.height() >= 360,
            "{s}: {}x{}",
            img.width(),
            img.height()
        );
        assert!(
            colours.len() > 50,
            "{s}: overview has only {} colours",
            colours.len()
        );
    }
    // the sections that apply
    for h in [
        "## Table 2: position holding",
        "## Table 3: tracking, `short-tracking`",
        "## Calibration",
        "## Remedy",
        "## Parameters of every run",
        "## Platform and software",
    ] {
        assert!(md.lines().any(|l| l == h), "no {h}");
    }
    assert!(
        !md.contains("## Table 3: tracking, `short-hold`"),
        "a holding scenario got a Table 3"
    );
}

#[test]
fn numbers_in_report_md_are_the_metrics_json_numbers() {
    let dir = report();
    let md = read(&dir.join("report.md"));
    for s in SCENARIOS {
        let states = format!("### Errors and violations per state, `{s}`");
        let summary = format!("### Delta-V, saturation and settling, `{s}`");
        for (c, label) in CONTROLLERS {
            let m = metrics(dir, s, c);
            let rms = md_row(&md, &states, &[label, "RMS"]);
            let peak_label = format!("peak after {} s", m["peak_after_s"].as_f64().unwrap());
            let peak = md_row(&md, &states, &[label, &peak_label]);
            let ticks = md_row(&md, &states, &[label, "violation ticks"]);
            let frac = md_row(&md, &states, &[label, "violation time fraction"]);
            for (i, st) in STATES.iter().enumerate() {
                assert_eq!(rms[2 + i], f4(&m["rms"][st]), "{s} {c} rms {st}");
                assert_eq!(peak[2 + i], f4(&m["peak"][st]), "{s} {c} peak {st}");
                assert_eq!(
                    ticks[2 + i],
                    m["violations"][st]["ticks"].to_string(),
                    "{s} {c} ticks {st}"
                );
                assert_eq!(
                    frac[2 + i],
                    f4(&m["violations"][st]["time_fraction"]),
                    "{s} {c} fraction {st}"
                );
            }
            let row = md_row(&md, &summary, &[label]);
            assert_eq!(row[1], m["ticks"].to_string());
            assert_eq!(row[2], f4(&m["delta_v_mps"]), "{s} {c} delta-V");
            assert_eq!(row[3], m["violations"]["ticks"].to_string());
            assert_eq!(row[4], f4(&m["violations"]["time_fraction"]));
            assert_eq!(row[5], m["allocation"]["saturated_ticks"].to_string());
            assert_eq!(row[6], m["allocation"]["solver_failures"].to_string());
        }
    }
    // Table 3 (3 decimals, as the paper) and the paper's own numbers beside them
    let t3 = "### Table 3 `short-tracking`, RMS over the whole run";
    let b = metrics(dir, "short-tracking", "blf");
    let a = metrics(dir, "short-tracking", "asmc");
    let row = md_row(&md, t3, &["twin", "BLF"]);
    let paper = md_row(&md, t3, &["paper", "BLF"]);
    let imp = md_row(&md, t3, &["twin", "% improvement BLF vs ASMC"]);
    for (i, st) in STATES.iter().enumerate() {
        assert_eq!(row[2 + i], f3(&b["rms"][st]));
        assert_eq!(
            paper[2 + i],
            format!("{:.3}", slider_twin::paper::TABLE3[0].rms.to_array()[i])
        );
        let (vb, va) = (
            b["rms"][st].as_f64().unwrap(),
            a["rms"][st].as_f64().unwrap(),
        );
        // independent of paper::improvement_pct: 100 (ASMC - BLF) / ASMC
        let want = if va == 0.0 {
            0.0
        } else {
            100.0 * (va - vb) / va
        };
        assert_eq!(imp[2 + i], format!("{want:.1}"), "improvement {st}");
    }
    let dv = md_row(
        &md,
        "### Delta-V and violations, `short-tracking`",
        &["BLF"],
    );
    assert_eq!(dv[1], f3(&b["delta_v_mps"]));
    assert_eq!(dv[2], "4.650");
    // Table 2: the 0.7 kg hold against the paper's 0.7 kg row
    let t2 = "### Table 2, RMS over the whole run";
    let hb = metrics(dir, "short-hold", "blf");
    let row = md_row(&md, t2, &["0.7 kg", "twin `short-hold`", "BLF"]);
    let paper = md_row(&md, t2, &["0.7 kg", "paper", "BLF"]);
    for (i, st) in STATES.iter().enumerate() {
        assert_eq!(row[3 + i], f3(&hb["rms"][st]));
        assert_eq!(
            paper[3 + i],
            format!("{:.3}", slider_twin::paper::TABLE2[1].rms.to_array()[i])
        );
    }
    // the shape criteria are printed with a verdict
    let shape = md_row(
        &md,
        "### Tracking shape, `short-tracking`",
        &[
            "BLF vs ASMC",
            "BLF keeps every error inside its bound for the whole run",
        ],
    );
    let blf_ticks = b["violations"]["ticks"].as_u64().unwrap();
    assert!(shape[2].contains(&blf_ticks.to_string()));
    assert_eq!(shape[4], if blf_ticks == 0 { "pass" } else { "FAIL" });
}

#[test]
fn sensitivity_rows_are_the_perturbed_runs_and_a_refused_value_is_a_row() {
    let dir = report();
    let md = read(&dir.join("report.md"));
    let h = "### Sensitivity";
    let rms_pos = |m: &serde_json::Value| {
        format!(
            "{:.4}",
            m["rms"]["x"]
                .as_f64()
                .unwrap()
                .hypot(m["rms"]["y"].as_f64().unwrap())
        )
    };
    // as calibrated: the same numbers as the main runs of the same scenario
    let row = md_row(&md, h, &["(as calibrated)"]);
    let b = metrics(dir, "short-tracking", "blf");
    let a = metrics(dir, "short-tracking", "asmc");
    assert_eq!(row[3], rms_pos(&b));
    assert_eq!(row[4], rms_pos(&a));
    assert_eq!(row[8], b["violations"]["ticks"].to_string());
    let axy = a["violations"]["x"]["ticks"].as_u64().unwrap()
        + a["violations"]["y"]["ticks"].as_u64().unwrap();
    assert_eq!(row[9], axy.to_string());
    // a perturbed row: its numbers are those of its metrics file
    let row = md_row(&md, h, &["`blf.eps`", "x0.5"]);
    assert_eq!(row[2], "`50000000.0`");
    let pb: serde_json::Value =
        serde_json::from_str(&read(&dir.join("sensitivity/blf.eps-x0.5/blf.json"))).unwrap();
    assert_eq!(row[3], rms_pos(&pb));
    assert_eq!(row[7], f3(&pb["delta_v_mps"]));
    // doubled, the minimum on-time (0.12 s) is longer than the PWM period: refused, said
    let row = md_row(&md, h, &["`pwm.min_on_time_s`", "x2"]);
    assert_eq!(row[2], "`0.12`");
    assert!(
        row[11].contains("pwm.min_on_time_s") && row[11].contains("PWM period"),
        "{row:?}"
    );
    assert_eq!(row[3], "-");
    // the calibration table prints each value and the reasons
    let cal = md_row(&md, "## Calibration", &["`pwm.min_on_time_s`"]);
    assert_eq!(cal[2], "`0.06`");
    assert!(md.contains("Doubled it is longer than the PWM period"));
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    let j = tag[i..].find('"')? + i;
    Some(&tag[i..j])
}

/// Every `<name .../>` element of an SVG.
fn elements<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name} ");
    svg.match_indices(&open)
        .map(|(i, _)| {
            let j = svg[i..].find("/>").map_or(svg.len(), |j| i + j);
            &svg[i..j]
        })
        .collect()
}

fn points(tag: &str) -> Vec<(f64, f64)> {
    attr(tag, "points")
        .unwrap()
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

/// A panel's data-to-pixel map from `<figure>.axes.json`.
struct Axes {
    x: [f64; 2],
    y: [f64; 2],
    p0: [f64; 2],
    p1: [f64; 2],
}

impl Axes {
    fn load(path: &Path) -> Vec<Axes> {
        let v: serde_json::Value = serde_json::from_str(&read(path)).unwrap();
        v.as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let f = |k: &str, i: usize| p[k][i].as_f64().unwrap();
                Axes {
                    x: [f("x_range", 0), f("x_range", 1)],
                    y: [f("y_range", 0), f("y_range", 1)],
                    p0: [f("pixel_at_min", 0), f("pixel_at_min", 1)],
                    p1: [f("pixel_at_max", 0), f("pixel_at_max", 1)],
                }
            })
            .collect()
    }
    fn px(&self, t: f64, v: f64) -> (f64, f64) {
        (
            self.p0[0] + (t - self.x[0]) / (self.x[1] - self.x[0]) * (self.p1[0] - self.p0[0]),
            self.p0[1] + (v - self.y[0]) / (self.y[1] - self.y[0]) * (self.p1[1] - self.p0[1]),
        )
    }
    fn inside(&self, p: (f64, f64)) -> bool {
        let (xl, xh) = (self.p0[0].min(self.p1[0]), self.p0[0].max(self.p1[0]));
        let (yl, yh) = (self.p0[1].min(self.p1[1]), self.p0[1].max(self.p1[1]));
        p.0 >= xl - 1.0 && p.0 <= xh + 1.0 && p.1 >= yl - 1.0 && p.1 <= yh + 1.0
    }
}

fn near(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() <= 1.5 && (a.1 - b.1).abs() <= 1.5
}

fn log_of(dir: &Path, c: &str) -> Vec<LogRecord> {
    read_log(&dir.join(format!("runs/short-tracking/{c}/log.csv")))
        .unwrap()
        .records
}

#[test]
fn error_plots_hold_the_bound_envelope_the_error_curves_and_the_violations() {
    let dir = report();
    let blf = log_of(dir, "blf");
    let asmc = log_of(dir, "asmc");
    let n = blf.len();
    assert_eq!(n, 80, "8 s at 10 Hz");
    let mut markers_checked = 0;
    for (stem, rates) in [("errors", false), ("rate_errors", true)] {
        let base = dir.join("figures/short-tracking");
        let svg = read(&base.join(format!("{stem}.svg")));
        let axes = Axes::load(&base.join(format!("{stem}.axes.json")));
        assert_eq!(axes.len(), 3, "{stem}: x, y and theta panels");
        let e = |r: &LogRecord, i: usize| if rates { r.ed[i] } else { r.e[i] };
        let b = |r: &LogRecord, i: usize| if rates { r.bd[i] } else { r.b[i] };

        // the envelope: one filled polygon per panel, b(t) left to right then -b(t) back
        let bands: Vec<&str> = elements(&svg, "polygon")
            .into_iter()
            .filter(|t| attr(t, "fill") == Some(ENVELOPE_FILL))
            .collect();
        assert_eq!(bands.len(), 3, "{stem}: one envelope per panel");
        for (i, (band, ax)) in bands.iter().zip(&axes).enumerate() {
            let pts = points(band);
            assert_eq!(pts.len(), 2 * n, "{stem} panel {i}");
            for k in 0..n {
                let up = ax.px(blf[k].t_s, b(&blf[k], i));
                let down = ax.px(blf[n - 1 - k].t_s, -b(&blf[n - 1 - k], i));
                assert!(
                    near(pts[k], up),
                    "{stem} {i} +b at row {k}: {:?} {up:?}",
                    pts[k]
                );
                assert!(
                    near(pts[n + k], down),
                    "{stem} {i} -b at row {}: {:?} {down:?}",
                    n - 1 - k,
                    pts[n + k]
                );
            }
            // the band is as wide as the bound: at t = 0 it spans +-rho0
            assert!(pts[0].1 < pts[2 * n - 1].1, "+b is above -b");
        }

        // the error curves: one polyline per controller and panel with a point per row
        for (stroke, log) in [(BLF_STROKE, &blf), (ASMC_STROKE, &asmc)] {
            let curves: Vec<Vec<(f64, f64)>> = elements(&svg, "polyline")
                .into_iter()
                .filter(|t| attr(t, "stroke") == Some(stroke))
                .map(points)
                .filter(|p| p.len() == log.len())
                .collect();
            assert_eq!(curves.len(), 3, "{stem} {stroke}: one curve per panel");
            for (i, (c, ax)) in curves.iter().zip(&axes).enumerate() {
                for (k, r) in log.iter().enumerate() {
                    let want = ax.px(r.t_s, e(r, i));
                    assert!(near(c[k], want), "{stem} {stroke} {i} row {k}");
                }
            }
        }

        // the violation instants: a circle at every row with |e| >= b, none elsewhere
        for (stroke, log) in [(BLF_STROKE, &blf), (ASMC_STROKE, &asmc)] {
            let circles: Vec<(f64, f64)> = elements(&svg, "circle")
                .into_iter()
                .filter(|t| attr(t, "stroke") == Some(stroke))
                .map(|t| {
                    (
                        attr(t, "cx").unwrap().parse().unwrap(),
                        attr(t, "cy").unwrap().parse().unwrap(),
                    )
                })
                .collect();
            for (i, ax) in axes.iter().enumerate() {
                let want: Vec<(f64, f64)> = log
                    .iter()
                    .filter(|r| e(r, i).abs() >= b(r, i))
                    .map(|r| ax.px(r.t_s, e(r, i)))
                    .collect();
                let got: Vec<&(f64, f64)> = circles.iter().filter(|c| ax.inside(**c)).collect();
                assert_eq!(got.len(), want.len(), "{stem} {stroke} panel {i}");
                for w in &want {
                    assert!(got.iter().any(|g| near(**g, *w)), "{stem} {stroke} {i}");
                }
                markers_checked += want.len();
            }
        }
    }
    assert!(
        markers_checked > 0,
        "the fixture leaves its bounds somewhere"
    );
}

#[test]
fn html_is_self_contained_with_every_figure_inline() {
    let dir = report();
    let md = read(&dir.join("report.md"));
    let html = read(&dir.join("report.html"));
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(!html.contains("<script") && !html.contains("<link"));
    let figures: Vec<&str> = md
        .lines()
        .filter_map(|l| l.strip_prefix("!["))
        .map(|l| l.rsplit_once("](").unwrap().1.trim_end_matches(')'))
        .collect();
    let imgs: Vec<&str> = html
        .match_indices("<img ")
        .map(|(i, _)| &html[i..])
        .collect();
    assert_eq!(imgs.len(), figures.len());
    assert!(
        figures.len() > 2 * 8,
        "per-scenario figures and the remedy's"
    );
    for (img, png) in imgs.iter().zip(&figures) {
        let src = attr(img, "src").unwrap();
        let data = src
            .strip_prefix("data:image/png;base64,")
            .expect("inline PNG");
        let bytes = std::fs::read(dir.join(png)).unwrap();
        assert_eq!(data, slider_twin::report::doc::base64(&bytes), "{png}");
    }
    // every run's parameters, collapsible
    let details = html.matches("<details>").count();
    assert!(details >= SCENARIOS.len() * CONTROLLERS.len(), "{details}");
    assert!(html.contains("plotters") && html.contains("0.3.7"));
}

fn run_report(args: &[&str], cwd: Option<&Path>) -> (bool, String) {
    let mut cmd = bin();
    cmd.arg("report").args(args);
    if let Some(d) = cwd {
        cmd.current_dir(d);
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (out.status.success(), stderr)
}

#[test]
fn missing_scenario_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_scenario.toml");
    let out = dir.path().join("out");
    let (ok, stderr) = run_report(
        &[missing.to_str().unwrap(), "--out", out.to_str().unwrap()],
        None,
    );
    assert!(!ok);
    assert!(stderr.contains("no_such_scenario.toml"), "{stderr}");
    assert!(!out.join("report.md").exists());
}

#[test]
fn bad_calibration_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let scen = format!("{root}/{FIXTURES}/short_hold.toml");
    let cases = [
        (
            "unknown_key.toml",
            format!("scenario = \"{root}/{FIXTURES}/short_tracking.toml\"\nsensitivity = true\n"),
            "sensitivity",
        ),
        (
            "bad_dotted_key.toml",
            format!(
                "scenario = \"{root}/{FIXTURES}/short_tracking.toml\"\n[[parameters]]\nkey = \"blf..eps\"\nlabel = \"x\"\nreason = \"y\"\n"
            ),
            "blf..eps",
        ),
        (
            "bad_demo_key.toml",
            format!(
                "scenario = \"{root}/{FIXTURES}/short_tracking.toml\"\n[[demo]]\nname = \"d\"\ntitle = \"t\"\nscenario = \"{root}/{FIXTURES}/short_tracking.toml\"\nset = {{ \"blf.eps[\" = 1.0 }}\n"
            ),
            "blf.eps[",
        ),
        (
            "missing_scenario.toml",
            "scenario = \"nowhere.toml\"\n".to_string(),
            "nowhere.toml",
        ),
    ];
    for (file, text, named) in cases {
        let p = dir.path().join(file);
        std::fs::write(&p, text).unwrap();
        let out = dir.path().join(format!("out-{file}"));
        let (ok, stderr) = run_report(
            &[
                &scen,
                "--calibration",
                p.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert!(!ok, "{file} was accepted");
        assert!(
            stderr.contains(named) && stderr.contains(file),
            "{file}: {stderr}"
        );
        assert_eq!(stderr.matches(file).count(), 1, "said once: {stderr}");
    }
    // a calibration file given on the command line must exist
    let (ok, stderr) = run_report(
        &[
            &scen,
            "--calibration",
            "/nonexistent/cal.toml",
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
        None,
    );
    assert!(!ok && stderr.contains("/nonexistent/cal.toml"), "{stderr}");
}

#[test]
fn without_the_default_calibration_the_sections_are_skipped_with_a_note() {
    // run from an empty directory: assets/report/calibration.toml is not there
    let dir = tempfile::tempdir().unwrap();
    let scen = format!("{}/{FIXTURES}/short_hold.toml", env!("CARGO_MANIFEST_DIR"));
    let (ok, stderr) = run_report(
        &[&scen, "--no-sensitivity", "--out", "rep"],
        Some(dir.path()),
    );
    assert!(ok, "{stderr}");
    let md = read(&dir.path().join("rep/report.md"));
    assert!(md.contains("No calibration file at assets/report/calibration.toml"));
    assert!(!md.lines().any(|l| l == "## Calibration"));
    assert!(
        !md.lines().any(|l| l.starts_with("## Table 3")),
        "no tracking scenario"
    );
    assert!(md.lines().any(|l| l == "## Table 2: position holding"));
}

#[test]
fn the_report_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let scen = fixture("short_tracking.toml");
    let mut texts = Vec::new();
    for k in 0..2 {
        let out = dir.path().join(format!("r{k}"));
        let (ok, stderr) = run_report(
            &[
                &scen,
                "--calibration",
                &fixture("calibration.toml"),
                "--no-sensitivity",
                "--out",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert!(ok, "{stderr}");
        texts.push((
            read(&out.join("report.md")),
            std::fs::read(out.join("figures/short-tracking/errors.png")).unwrap(),
            read(&out.join("runs/short-tracking/asmc/log.csv")),
        ));
    }
    assert!(texts[0] == texts[1], "two reports of the same input differ");
    assert!(texts[0].0.contains("Skipped (`--no-sensitivity`)."));
}

/// The cells of a CSV table the report wrote (`tables/<name>.csv`), header first.
fn csv_rows(dir: &Path, name: &str) -> Vec<Vec<String>> {
    let p = dir.join("tables").join(format!("{name}.csv"));
    let mut r = csv::Reader::from_path(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    r.records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect()
}

#[test]
fn conclusions_numbers_come_from_the_report_runs() {
    // Every number of the Conclusions is computed from the runs' metrics, none is written
    // in prose: each cell is rebuilt here from metrics.json and compared as text.
    let dir = report();
    let rows = csv_rows(dir, "conclusions");
    let find = |start: &str| -> Vec<String> {
        rows.iter()
            .find(|r| r[0].starts_with(start))
            .unwrap_or_else(|| panic!("no conclusion row starting {start:?}: {rows:?}"))
            .clone()
    };
    let t = "short-tracking";
    let b = metrics(dir, t, "blf");
    let a = metrics(dir, t, "asmc");
    let pd = metrics(dir, t, "pd");
    let ticks = |m: &serde_json::Value| m["violations"]["ticks"].as_u64().unwrap();
    let row = find("The ASMC leaves the bounds");
    assert!(
        row[2].starts_with(&format!(
            "{} ticks ({:.1} % of the run)",
            ticks(&a),
            100.0 * a["violations"]["time_fraction"].as_f64().unwrap()
        )),
        "{row:?}"
    );
    assert_eq!(
        row[4],
        if ticks(&a) > 0 {
            "holds in the twin"
        } else {
            "does not hold in the twin"
        }
    );
    let dv = b["delta_v_mps"].as_f64().unwrap();
    let row = find("The BLF's delta-V");
    assert_eq!(row[1], "4.65 m/s", "the paper's number (section 5.2)");
    assert_eq!(
        row[2],
        format!(
            "{dv:.2} m/s (ratio {:.2}); ASMC {:.2} m/s",
            dv / 4.65,
            a["delta_v_mps"].as_f64().unwrap()
        )
    );
    let imp = |k: &str| {
        let (bb, aa) = (b["rms"][k].as_f64().unwrap(), a["rms"][k].as_f64().unwrap());
        100.0 * (aa - bb) / aa
    };
    let row = find("The BLF tracks better than the ASMC");
    assert_eq!(
        row[2],
        format!(
            "x {:.1} %, y {:.1} %, theta {:.1} %",
            imp("x"),
            imp("y"),
            imp("theta")
        )
    );
    let pos = |m: &serde_json::Value| {
        m["rms"]["x"]
            .as_f64()
            .unwrap()
            .hypot(m["rms"]["y"].as_f64().unwrap())
    };
    let row = find("A non-adaptive controller");
    assert!(
        row[2].contains(&format!(
            "RMS position {:.4} m, {} violation ticks; BLF {:.4} m, {} ticks",
            pos(&pd),
            ticks(&pd),
            pos(&b),
            ticks(&b)
        )),
        "{row:?}"
    );
    let row = find("The BLF keeps every error inside its bound");
    let hold = metrics(dir, "short-hold", "blf");
    assert!(
        row[2].contains(&format!("short-hold: {} ticks", ticks(&hold))),
        "{row:?}"
    );
    assert!(
        row[2].contains(&format!("short-tracking: {} ticks", ticks(&b))),
        "{row:?}"
    );
    // The adaptation-off ablation is a separate run: its row in the ablation table is the
    // number the conclusion quotes.
    let abl = csv_rows(dir, &format!("ablations_{t}"));
    let off = abl
        .iter()
        .find(|r| r[0].starts_with("BLF, adaptation off"))
        .expect("adaptation-off row");
    let row = find("The adaptive term is what handles");
    assert!(
        row[2].contains(&format!("{} m without", off[2])),
        "{row:?} vs {off:?}"
    );
    assert!(
        row[2].contains(&format!("RMS position {:.4} m with adaptation", pos(&b))),
        "{row:?}"
    );
}
