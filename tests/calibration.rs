//! The tuning protocol and the platform fit (`slider-twin calibrate`): the shipped
//! scenarios carry the shipped result, the evaluation is held out, and the command runs
//! end to end on a small protocol and writes what it found into scenario copies.
//! The search itself is tested against known optima in `src/calibrate/search.rs`.

use std::path::{Path, PathBuf};
use std::process::Command;

use slider_twin::calibrate::Protocol;
use slider_twin::calibrate::apply::apply_to_text;
use slider_twin::sweep::spec::KeyPath;

fn final_sets(result: &serde_json::Value) -> Vec<(KeyPath, toml::Value)> {
    result["final_sets"]
        .as_array()
        .expect("final_sets")
        .iter()
        .map(|kv| {
            let k = KeyPath::parse(kv[0].as_str().unwrap()).unwrap();
            let v: toml::Value = serde_json::from_value(kv[1].clone()).unwrap();
            (k, v)
        })
        .collect()
}

#[test]
fn shipped_scenarios_carry_the_shipped_calibration_result() {
    // If someone edits a calibrated value by hand (or reruns the calibration without
    // --apply), the scenarios and the result the report shows disagree: applying the
    // result's final values to each scenario must change nothing.
    let p = Protocol::load(Path::new("assets/report/calibration.toml")).unwrap();
    let text = std::fs::read_to_string("assets/report/calibration_result.json").unwrap();
    let result: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        result["converged"],
        serde_json::Value::Bool(true),
        "the shipped calibration converged"
    );
    let sets = final_sets(&result);
    assert!(sets.iter().any(|(k, _)| k.text == "blf.eps"));
    assert!(sets.iter().any(|(k, _)| k.text == "asmc.eps"));
    let files = p.scenario_files();
    assert_eq!(files.len(), 4, "{files:?}");
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let applied = apply_to_text(&text, &sets).unwrap();
        assert!(
            applied == text,
            "{} does not carry the calibration result",
            f.display()
        );
    }
}

fn write_protocol(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let src = Path::new("tests/fixtures/calibrate/protocol.toml");
    let text = std::fs::read_to_string(src).unwrap();
    // Paths in the fixture are relative to tests/fixtures/calibrate/.
    let abs = std::fs::canonicalize("tests/fixtures/report").unwrap();
    let text = text.replace("\"../report/", &format!("\"{}/", abs.display()));
    let p = dir.join("protocol.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

#[test]
fn the_evaluation_must_be_held_out_and_bad_protocols_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_protocol(dir.path(), |t| {
        t.replace(
            "evaluation = [\"",
            "evaluation = [\"/nonexistent.toml\", \"",
        )
    });
    let e = Protocol::load(&p).unwrap_err().to_string();
    assert!(e.contains("tuning.evaluation[0]"), "{e}");
    let p = write_protocol(dir.path(), |t| {
        let training = t
            .lines()
            .find(|l| l.starts_with("training"))
            .unwrap()
            .replace("training", "evaluation");
        t.lines()
            .map(|l| {
                if l.starts_with("evaluation") {
                    training.clone()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    });
    let e = Protocol::load(&p).unwrap_err().to_string();
    assert!(e.contains("held out"), "{e}");
    let p = write_protocol(dir.path(), |t| t.replace("lo = 1e6", "lo = -1.0"));
    let e = Protocol::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("tuning.controllers[0].parameters[0]") && e.contains("-1"),
        "{e}"
    );
    let p = write_protocol(dir.path(), |t| {
        t.replace("table2_row = \"no load\"", "table2_row = \"2 kg\"")
    });
    let e = Protocol::load(&p).unwrap_err().to_string();
    assert!(e.contains("table2_row") && e.contains("2 kg"), "{e}");
}

/// Copies of the two report fixture scenarios under `root`, so that `--apply` writes
/// there; they name their platform as `../../../assets/platform/slider.toml`, so the
/// copies sit three levels down with a copy of the platform file. Returns their folder.
fn fixture_copies(root: &Path) -> PathBuf {
    let dir = root.join("tests/fixtures/report");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::create_dir_all(root.join("assets/platform")).unwrap();
    std::fs::copy(
        "assets/platform/slider.toml",
        root.join("assets/platform/slider.toml"),
    )
    .unwrap();
    for f in ["short_hold.toml", "short_tracking.toml"] {
        std::fs::copy(Path::new("tests/fixtures/report").join(f), dir.join(f)).unwrap();
    }
    dir
}

/// `slider-twin calibrate --calibration P --out OUT --apply`.
fn calibrate_apply(p: &Path, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .args([
            "calibrate",
            "--calibration",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--apply",
        ])
        .output()
        .unwrap()
}

#[test]
fn calibrate_runs_the_protocol_and_applies_its_result_to_the_scenarios() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = fixture_copies(tmp.path());
    let text = std::fs::read_to_string("tests/fixtures/calibrate/protocol.toml")
        .unwrap()
        .replace("\"../report/", "\"");
    let p = dir.join("protocol.toml");
    std::fs::write(&p, text).unwrap();
    let out = dir.join("result.json");
    let run = calibrate_apply(&p, &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "calibrate failed: {stderr}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(r["converged"], serde_json::Value::Bool(true));
    // Round 1 and 2 each tuned both controllers within their ranges.
    for round in ["round1", "round2"] {
        let ts = r[round].as_array().unwrap();
        assert_eq!(ts.len(), 2);
        let eps = ts[0]["values"][0].as_f64().unwrap();
        assert!((1e6..=1e10).contains(&eps), "{eps}");
        let wn = ts[1]["values"][0].as_f64().unwrap();
        assert!((0.5..=2.0).contains(&wn), "{wn}");
        // The grid has 3 BLF points (1e6, 1e8, 1e10 at 0.5 per decade over 4 decades).
        assert_eq!(ts[0]["grid"].as_array().unwrap().len(), 3);
    }
    // The fit reports 12 numbers (one Table 2 row) and tried both grid values.
    assert_eq!(r["fit"]["entries"].as_array().unwrap().len(), 12);
    assert_eq!(r["fit"]["combinations"].as_array().unwrap().len(), 2);
    let residual = r["fit"]["residual"].as_f64().unwrap();
    assert!(residual.is_finite() && residual > 0.0);
    // The prediction ran the held-out scenario with both controllers.
    assert_eq!(r["predictions"].as_array().unwrap().len(), 2);
    // --apply wrote the final values into the copies: applying again changes nothing, and
    // the copies now parse with the tuned BLF eps.
    let sets = final_sets(&r);
    for f in ["short_hold.toml", "short_tracking.toml"] {
        let path = dir.join(f);
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(apply_to_text(&text, &sets).unwrap(), text);
        let s = slider_twin::scenario::Scenario::load(&path).unwrap();
        assert_eq!(
            s.file.blf.eps,
            r["round2"][0]["values"][0].as_f64().unwrap()
        );
        assert_eq!(
            s.file.pd.natural_frequency_radps[1],
            r["round2"][1]["values"][0].as_f64().unwrap()
        );
    }
    assert!(stderr.contains("updated"), "{stderr}");
}

#[test]
fn a_search_that_does_not_converge_says_so_and_changes_no_scenario() {
    // One Nelder-Mead iteration with a tolerance no simplex meets: the command must write
    // the best point marked `converged = false`, exit with code 2 naming the cause, and
    // leave the scenario files as they were even with --apply.
    let tmp = tempfile::tempdir().unwrap();
    let dir = fixture_copies(tmp.path());
    let text = std::fs::read_to_string("tests/fixtures/calibrate/protocol.toml")
        .unwrap()
        .replace("\"../report/", "\"")
        .replace(
            "max_iterations = 10, cost_sd_tolerance = 1.0",
            "max_iterations = 1, cost_sd_tolerance = 1e-300",
        );
    let p = dir.join("protocol.toml");
    std::fs::write(&p, text).unwrap();
    let before: Vec<String> = ["short_hold.toml", "short_tracking.toml"]
        .iter()
        .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
        .collect();
    let out = dir.join("result.json");
    let run = calibrate_apply(&p, &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("iteration cap") && stderr.contains("no scenario was changed"),
        "{stderr}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(r["converged"], serde_json::Value::Bool(false));
    // A flat cost converges at once (its simplex has no spread); at least one search hit
    // the cap and says so, and every best point is still written.
    let searches: Vec<&serde_json::Value> = r["round1"]
        .as_array()
        .unwrap()
        .iter()
        .chain(r["round2"].as_array().unwrap())
        .chain(std::iter::once(&r["fit"]))
        .collect();
    assert!(
        searches
            .iter()
            .any(|t| t["converged"] == serde_json::Value::Bool(false))
    );
    for t in &searches {
        let cost = t.get("cost").or_else(|| t.get("residual")).unwrap();
        assert!(
            cost.as_f64().unwrap().is_finite(),
            "the best point is still written: {t}"
        );
    }
    for (f, b) in ["short_hold.toml", "short_tracking.toml"]
        .iter()
        .zip(&before)
    {
        assert_eq!(
            &std::fs::read_to_string(dir.join(f)).unwrap(),
            b,
            "{f} changed"
        );
    }
}
