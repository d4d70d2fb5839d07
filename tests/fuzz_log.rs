//! Hostile log files given to `render` / `view`: every CSV is either refused by
//! [`read_csv`] (or by [`Replay::push`], for a payload the scenario does not have) with a
//! message, or accepted, and then every frame the replay builds (at each row, between
//! rows, before and after the log, and the video's frame times) passes
//! [`FrameDesc::validate`] against the scene and lays out on the CPU
//! ([`build_frame`]); nothing panics.
//!
//! Inputs are mutations of real logs of short runs (cells replaced by NaN, infinities,
//! huge and tiny numbers, garbage, payload names; columns scaled, deleted, renamed,
//! duplicated; rows deleted, duplicated, swapped, truncated or lengthened; random bytes,
//! truncation) and wholly random CSVs with the documented columns.
//!
//! CI runs `fuzz_log_short`; the long run:
//! `FUZZ_CASES=1000000 cargo test --release --test integration fuzz_log:: -- --ignored --nocapture`
//! (`FUZZ_SEED`, `FUZZ_THREADS` as for `fuzz_scenario`).

use std::path::Path;
use std::sync::Mutex;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestError, TestRunner};

use slider_twin::log::{COLUMNS, read_csv, write_csv};
use slider_twin::render::frame::{Camera, RenderOptions, View};
use slider_twin::render::mesh::Mesh;
use slider_twin::render::replay::{DEFAULT_TABLE_SIZE_M, Replay};
use slider_twin::render::scene::build_frame;
use slider_twin::scenario::Scenario;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenarios");

/// Video frames (30 fps) this test builds for one log; longer logs skip the video times.
const MAX_FRAMES: f64 = 20_000.0;
/// A log asking for more video frames than this (a 92-hour log at 30 fps) is a finding:
/// the renderer would try to hold all frame times at once.
const MAX_VIDEO_FRAMES: f64 = 1e7;

struct Bases {
    scenarios: Vec<Scenario>,
    logs: Vec<Vec<Vec<String>>>,
}

fn grid_of(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn bases() -> Bases {
    let load = |f: &str| Scenario::load(&Path::new(DIR).join(f)).unwrap();
    let read = |f: &str| std::fs::read_to_string(Path::new(DIR).join(f)).unwrap();
    let short = |text: String, path: &str| {
        let t = text
            .replace("duration_s = 60.0", "duration_s = 3.0")
            .replace("duration_s = 180.0", "duration_s = 3.0")
            .replace("peak_after_s = 15.0", "peak_after_s = 1.0");
        Scenario::from_str_at(&t, Some(&Path::new(DIR).join(path))).unwrap()
    };
    // tracking with both payloads on and off inside 3 s
    let tracking = read("tracking.toml")
        .replace(
            "attach_s = 40.0\ndetach_s = 87.0",
            "attach_s = 0.5\ndetach_s = 1.5",
        )
        .replace("attach_s = 102.0\ndetach_s = 150.0", "attach_s = 2.0");
    let runs = [
        short(read("hold_box.toml"), "hold_box.toml"),
        short(tracking, "tracking.toml"),
    ];
    let logs = runs
        .iter()
        .map(|s| {
            let rows = slider_twin::run::run(s, |_, _| {}).unwrap().rows;
            let mut buf = Vec::new();
            write_csv(&mut buf, &rows).unwrap();
            grid_of(&String::from_utf8(buf).unwrap())
        })
        .collect();
    Bases {
        scenarios: vec![
            load("hold_box.toml"),
            load("tracking.toml"),
            load("hold_noload.toml"),
        ],
        logs,
    }
}

// ---------------------------------------------------------------- mutations

fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(vec![
            "NaN", "nan", "inf", "-inf", "infinity", "1e308", "-1e308", "1.7976931348623157e308",
            "1e309", "-1e400", "5e-324", "1e-300", "0", "-0", "1e300", "-1e300", "1e15", "1e20",
            "-1", "0.1", "", " ", "abc", "0x10", "1_000", "+1", ".5", "5.", "1e", "--1", "1,5",
            "\"1\"", "99999999999999999999999999",
        ])
        .prop_map(str::to_string),
        3 => any::<f64>().prop_map(|x| format!("{x}")),
        2 => (-1e3f64..1e3).prop_map(|x| format!("{x}")),
        1 => any::<f64>().prop_map(|x| format!("{x:e}")),
    ]
}

fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => number_text(),
        2 => prop::sample::select(vec![
            "box", "disk", "box+disk", "disk+box", "none", "", "+", "nope", "box+box", " box + disk ",
        ])
        .prop_map(str::to_string),
        1 => "\\PC{0,10}",
    ]
}

#[derive(Debug, Clone)]
enum GridOp {
    SetCell(Index, Index, String),
    SetColumn(Index, String),
    ScaleColumn(Index, f64),
    /// Adds `k * step` to row `k` of a column (times that grow too fast or not at all).
    RampColumn(Index, f64),
    DeleteRow(Index),
    DuplicateRow(Index),
    SwapRows(Index, Index),
    TruncateRow(Index, Index),
    ExtraCell(Index, String),
    DeleteColumn(Index),
    RenameHeader(Index, String),
    DuplicateColumn(Index),
    SwapColumns(Index, Index),
    KeepRows(usize),
}

#[derive(Debug, Clone)]
enum TextOp {
    InsertByte(Index, u8),
    DeleteRange(Index, usize),
    Truncate(Index),
}

fn grid_op() -> impl Strategy<Value = GridOp> {
    let factor = prop::sample::select(vec![
        0.0,
        -1.0,
        1e300,
        1e-300,
        1e10,
        1e-10,
        2.0,
        0.5,
        1e308,
        f64::INFINITY,
    ]);
    let step = prop::sample::select(vec![1e300, 1e10, 1e-12, -0.1, 0.0, 1e-300]);
    let header = prop_oneof![
        3 => prop::sample::select(COLUMNS.to_vec()).prop_map(str::to_string),
        1 => "\\PC{0,8}",
    ];
    prop_oneof![
        8 => (any::<Index>(), any::<Index>(), cell()).prop_map(|(r, c, v)| GridOp::SetCell(r, c, v)),
        2 => (any::<Index>(), cell()).prop_map(|(c, v)| GridOp::SetColumn(c, v)),
        3 => (any::<Index>(), factor).prop_map(|(c, f)| GridOp::ScaleColumn(c, f)),
        2 => (any::<Index>(), step).prop_map(|(c, s)| GridOp::RampColumn(c, s)),
        2 => any::<Index>().prop_map(GridOp::DeleteRow),
        1 => any::<Index>().prop_map(GridOp::DuplicateRow),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| GridOp::SwapRows(a, b)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| GridOp::TruncateRow(a, b)),
        1 => (any::<Index>(), cell()).prop_map(|(a, v)| GridOp::ExtraCell(a, v)),
        2 => any::<Index>().prop_map(GridOp::DeleteColumn),
        1 => (any::<Index>(), header).prop_map(|(c, h)| GridOp::RenameHeader(c, h)),
        1 => any::<Index>().prop_map(GridOp::DuplicateColumn),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| GridOp::SwapColumns(a, b)),
        1 => (0usize..4).prop_map(GridOp::KeepRows),
    ]
}

fn text_op() -> impl Strategy<Value = TextOp> {
    prop_oneof![
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| TextOp::InsertByte(i, b)),
        1 => (any::<Index>(), 1usize..200).prop_map(|(i, n)| TextOp::DeleteRange(i, n)),
        1 => any::<Index>().prop_map(TextOp::Truncate),
    ]
}

#[derive(Debug, Clone)]
enum Input {
    Mutated {
        log: Index,
        scenario: Index,
        grid: Vec<GridOp>,
        text: Vec<TextOp>,
    },
    /// A random CSV: a random choice of the documented columns (all the required ones
    /// most of the time) and random cells.
    Random {
        scenario: Index,
        drop_columns: Vec<Index>,
        rows: Vec<Vec<String>>,
    },
}

fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        6 => (
            any::<Index>(),
            any::<Index>(),
            prop::collection::vec(grid_op(), 0..6),
            prop_oneof![4 => Just(Vec::new()), 1 => prop::collection::vec(text_op(), 1..3)],
        )
            .prop_map(|(log, scenario, grid, text)| Input::Mutated { log, scenario, grid, text }),
        1 => (
            any::<Index>(),
            prop_oneof![3 => Just(Vec::new()), 1 => prop::collection::vec(any::<Index>(), 1..3)],
            prop::collection::vec(prop::collection::vec(cell(), COLUMNS.len()), 0..6),
        )
            .prop_map(|(scenario, drop_columns, rows)| Input::Random { scenario, drop_columns, rows }),
    ]
}

fn apply_grid(g: &mut Vec<Vec<String>>, op: &GridOp) {
    let n_rows = g.len().saturating_sub(1);
    let n_cols = g.first().map_or(0, Vec::len);
    if n_cols == 0 {
        return;
    }
    let row = |i: &Index| 1 + i.index(n_rows.max(1)).min(n_rows.saturating_sub(1));
    let scale = |s: &str, f: &dyn Fn(f64) -> f64| match s.parse::<f64>() {
        Ok(x) => format!("{}", f(x)),
        Err(_) => s.to_string(),
    };
    match op {
        GridOp::SetCell(r, c, v) if n_rows > 0 => {
            let r = row(r);
            let c = c.index(g[r].len().max(1));
            if let Some(x) = g[r].get_mut(c) {
                *x = v.clone();
            }
        }
        GridOp::SetColumn(c, v) => {
            let c = c.index(n_cols);
            for r in g.iter_mut().skip(1) {
                if let Some(x) = r.get_mut(c) {
                    *x = v.clone();
                }
            }
        }
        GridOp::ScaleColumn(c, f) => {
            let c = c.index(n_cols);
            for r in g.iter_mut().skip(1) {
                if let Some(x) = r.get_mut(c) {
                    *x = scale(x, &|v| v * f);
                }
            }
        }
        GridOp::RampColumn(c, s) => {
            let c = c.index(n_cols);
            for (k, r) in g.iter_mut().skip(1).enumerate() {
                if let Some(x) = r.get_mut(c) {
                    *x = scale(x, &|v| v + k as f64 * s);
                }
            }
        }
        GridOp::DeleteRow(r) if n_rows > 0 => {
            g.remove(row(r));
        }
        GridOp::DuplicateRow(r) if n_rows > 0 => {
            let r = row(r);
            let d = g[r].clone();
            g.insert(r, d);
        }
        GridOp::SwapRows(a, b) if n_rows > 0 => {
            let (a, b) = (row(a), row(b));
            g.swap(a, b);
        }
        GridOp::TruncateRow(r, k) if n_rows > 0 => {
            let r = row(r);
            let k = k.index(g[r].len().max(1));
            g[r].truncate(k);
        }
        GridOp::ExtraCell(r, v) if n_rows > 0 => {
            let r = row(r);
            g[r].push(v.clone());
        }
        GridOp::DeleteColumn(c) => {
            let c = c.index(n_cols);
            for r in g.iter_mut() {
                if c < r.len() {
                    r.remove(c);
                }
            }
        }
        GridOp::RenameHeader(c, h) => {
            let c = c.index(n_cols);
            g[0][c] = h.clone();
        }
        GridOp::DuplicateColumn(c) => {
            let c = c.index(n_cols);
            for r in g.iter_mut() {
                if let Some(x) = r.get(c).cloned() {
                    r.push(x);
                }
            }
        }
        GridOp::SwapColumns(a, b) => {
            let (a, b) = (a.index(n_cols), b.index(n_cols));
            for r in g.iter_mut() {
                if a < r.len() && b < r.len() {
                    r.swap(a, b);
                }
            }
        }
        GridOp::KeepRows(k) => g.truncate(1 + k),
        _ => {}
    }
}

fn apply_text(bytes: &mut Vec<u8>, op: &TextOp) {
    let pos = |i: &Index, n: usize| if n == 0 { 0 } else { i.index(n) };
    match op {
        TextOp::InsertByte(i, b) => {
            let p = pos(i, bytes.len() + 1).min(bytes.len());
            bytes.insert(p, *b);
        }
        TextOp::DeleteRange(i, n) => {
            if !bytes.is_empty() {
                let p = pos(i, bytes.len());
                let e = (p + n).min(bytes.len());
                bytes.drain(p..e);
            }
        }
        TextOp::Truncate(i) => {
            let p = pos(i, bytes.len() + 1);
            bytes.truncate(p);
        }
    }
}

fn join(g: &[Vec<String>]) -> String {
    let mut s = String::new();
    for r in g {
        s += &r.join(",");
        s.push('\n');
    }
    s
}

/// The CSV text and the scenario an input gives.
fn make<'a>(input: &Input, b: &'a Bases) -> (String, &'a Scenario) {
    match input {
        Input::Mutated {
            log,
            scenario,
            grid,
            text,
        } => {
            let mut g = log.get(&b.logs).clone();
            for op in grid {
                apply_grid(&mut g, op);
            }
            let mut bytes = join(&g).into_bytes();
            for op in text {
                apply_text(&mut bytes, op);
            }
            (
                String::from_utf8_lossy(&bytes).into_owned(),
                scenario.get(&b.scenarios),
            )
        }
        Input::Random {
            scenario,
            drop_columns,
            rows,
        } => {
            let mut g = vec![COLUMNS.iter().map(|c| c.to_string()).collect::<Vec<_>>()];
            g.extend(rows.iter().cloned());
            for c in drop_columns {
                apply_grid(&mut g, &GridOp::DeleteColumn(*c));
            }
            (join(&g), scenario.get(&b.scenarios))
        }
    }
}

// ---------------------------------------------------------------- the property

#[derive(Debug, Default, Clone)]
struct Tally {
    inputs: u64,
    refused_by_reader: u64,
    refused_by_replay: u64,
    accepted: u64,
    frames: u64,
    /// Accepted logs too long for this test to build every video frame of.
    long_logs: u64,
    /// Accepted logs hitting a known finding (see `KNOWN`), by finding.
    known: std::collections::BTreeMap<&'static str, u64>,
    /// `FUZZ_EXPLORE=1`: every finding by class (message without digits), with an example.
    explore: std::collections::BTreeMap<String, (u64, String)>,
}

/// Findings not fixed yet (each has a regression test in
/// `tests/fuzz_regressions.rs`): an accepted log whose frames the renderer refuses, with
/// a message (no panic). Matched by the message; empty once fixed.
const KNOWN: &[(&str, &str)] = &[];

fn known(msg: &str) -> Option<&'static str> {
    KNOWN
        .iter()
        .find(|(_, m)| msg.contains(m))
        .map(|(name, _)| *name)
}

fn check(text: &str, scenario: &Scenario, tally: &mut Tally) -> Result<(), TestCaseError> {
    match check_inner(text, scenario, tally) {
        Err(TestCaseError::Fail(why)) if known(why.message()).is_some() => {
            *tally
                .known
                .entry(known(why.message()).unwrap())
                .or_default() += 1;
            Ok(())
        }
        Err(TestCaseError::Fail(why)) if std::env::var("FUZZ_EXPLORE").is_ok() => {
            // group by the message without its numbers
            let class: String = why
                .message()
                .chars()
                .filter(|c| !c.is_ascii_digit())
                .take(90)
                .collect();
            let e = tally.explore.entry(class).or_insert((0, String::new()));
            e.0 += 1;
            if e.1.is_empty() {
                e.1 = format!(
                    "{}\n{}",
                    why.message(),
                    text.chars().take(3000).collect::<String>()
                );
            }
            Ok(())
        }
        r => r,
    }
}

fn check_inner(text: &str, scenario: &Scenario, tally: &mut Tally) -> Result<(), TestCaseError> {
    tally.inputs += 1;
    let records = match read_csv(text, "fuzz.csv") {
        Err(e) => {
            prop_assert!(e.to_string().len() > 10);
            tally.refused_by_reader += 1;
            return Ok(());
        }
        Ok(r) => {
            // a dropped line is only ever the last one, named in a warning
            for w in &r.warnings {
                prop_assert!(w.to_string().contains("line"));
            }
            r.records
        }
    };
    prop_assert!(!records.is_empty());
    let path = records
        .iter()
        .map(|r| [r.pose_des[0], r.pose_des[1]])
        .collect();
    let mut replay = Replay::empty(&scenario.run_info(), path, DEFAULT_TABLE_SIZE_M);
    for r in records {
        if let Err(e) = replay.push(r) {
            prop_assert!(e.to_string().len() > 10);
            tally.refused_by_replay += 1;
            return Ok(());
        }
    }
    tally.accepted += 1;
    let scene = &replay.scene;
    scene
        .validate()
        .map_err(|e| TestCaseError::fail(format!("accepted log, invalid scene: {e}")))?;
    let (t0, t1) = replay.time_range();
    let mut times: Vec<f64> = Vec::new();
    for (k, r) in replay.records.iter().enumerate() {
        times.push(r.t_s);
        if let Some(n) = replay.records.get(k + 1) {
            times.push(r.t_s + 0.5 * (n.t_s - r.t_s));
        }
    }
    times.extend([t0 - 1.0, t1 + 1.0, f64::NEG_INFINITY, f64::INFINITY]);
    // a video of the whole log at 30 fps: its frame count must be one a renderer can
    // schedule (`Replay::frame_times` collects them into a Vec)
    let n_video = ((t1 - t0) * 30.0).floor() + 1.0;
    if n_video > MAX_VIDEO_FRAMES {
        return Err(TestCaseError::fail(format!(
            "accepted log asks for {n_video:e} video frames ({t0} s to {t1} s at 30 fps)"
        )));
    }
    if n_video <= MAX_FRAMES {
        let video = replay.frame_times(30.0, None, None);
        prop_assert_eq!(video.len() as f64, n_video);
        times.extend(video.iter().step_by(7));
    } else {
        tally.long_logs += 1;
    }
    let opts = RenderOptions {
        width: 320,
        height: 180,
        samples: 1,
        ..RenderOptions::default()
    };
    let mut mesh = Mesh::default();
    for (i, t) in times.iter().enumerate() {
        let f = replay
            .frame_at(*t)
            .ok_or_else(|| TestCaseError::fail("no frame from a non-empty replay"))?;
        f.validate(scene).map_err(|e| {
            TestCaseError::fail(format!("accepted log, frame at t = {t} s is invalid: {e}"))
        })?;
        if let Some(l) = f
            .hud_lines
            .iter()
            .find(|l| l.contains("NaN") || l.contains("inf"))
        {
            return Err(TestCaseError::fail(format!(
                "accepted log, the HUD at t = {t} s shows a non-finite number: {l:?}"
            )));
        }
        tally.frames += 1;
        if i % 16 == 0 {
            for camera in [
                opts.camera,
                Camera::Follow {
                    metres_per_px: 0.01,
                },
            ] {
                let view = View::new(
                    &camera,
                    scene,
                    [f.pose_in_world[0], f.pose_in_world[1]],
                    320,
                    180,
                );
                build_frame(&mut mesh, scene, &f, &opts, &view);
            }
        }
    }
    let dv = replay.delta_v_total();
    if !dv.is_finite() {
        return Err(TestCaseError::fail(format!(
            "accepted log, the total delta-V is not finite: {dv}"
        )));
    }
    Ok(())
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn fuzz(cases: u64, seed: u64, threads: u64) -> Tally {
    let b = bases();
    let total = Mutex::new(Tally::default());
    std::thread::scope(|sc| {
        let mut handles = Vec::new();
        for t in 0..threads {
            let share = cases / threads + u64::from(t < cases % threads);
            let (b, total) = (&b, &total);
            handles.push(sc.spawn(move || {
                let config = Config {
                    cases: share as u32,
                    rng_seed: RngSeed::Fixed(seed.wrapping_add(t)),
                    failure_persistence: None,
                    max_shrink_iters: 4096,
                    ..Config::default()
                };
                let mut runner = TestRunner::new(config);
                let tally = std::cell::RefCell::new(Tally::default());
                let result = runner.run(&input(), |inp| {
                    let (text, s) = make(&inp, b);
                    check(&text, s, &mut tally.borrow_mut())
                });
                let mine = tally.into_inner();
                let mut tot = total.lock().unwrap();
                tot.inputs += mine.inputs;
                tot.refused_by_reader += mine.refused_by_reader;
                tot.refused_by_replay += mine.refused_by_replay;
                tot.accepted += mine.accepted;
                tot.frames += mine.frames;
                tot.long_logs += mine.long_logs;
                for (k, v) in mine.known {
                    *tot.known.entry(k).or_default() += v;
                }
                for (k, v) in mine.explore {
                    let e = tot.explore.entry(k).or_insert((0, v.1));
                    e.0 += v.0;
                }
                drop(tot);
                if let Err(e) = result {
                    let detail = match &e {
                        TestError::Fail(why, inp) => {
                            let (text, s) = make(inp, b);
                            format!(
                                "{why}\nscenario {}, minimal input {inp:?}\n--- csv ---\n{text}",
                                s.file.name
                            )
                        }
                        other => other.to_string(),
                    };
                    panic!(
                        "fuzz_log runner {t} (seed {}): {detail}",
                        seed.wrapping_add(t)
                    );
                }
            }));
        }
        for h in handles {
            if let Err(p) = h.join() {
                std::panic::resume_unwind(p);
            }
        }
    });
    let t = total.into_inner().unwrap();
    eprintln!(
        "fuzz_log: {} inputs (seed {seed}, {threads} runners): {} refused by the reader, {} by the replay (unknown payload), {} accepted ({} frames built and validated)",
        t.inputs, t.refused_by_reader, t.refused_by_replay, t.accepted, t.frames
    );
    for (class, (n, example)) in &t.explore {
        eprintln!("FINDING x{n}: {class}\n  example:\n{example}\n");
    }
    // FUZZ_EXPLORE=1 collects every finding instead of stopping at the first; it never
    // turns a finding into a pass.
    assert!(
        t.explore.is_empty(),
        "{} classes of findings (printed above)",
        t.explore.len()
    );
    if !t.known.is_empty() {
        eprintln!(
            "accepted logs hitting known findings (see tests/fuzz_regressions.rs): {:?}",
            t.known
        );
    }
    t
}

#[test]
fn fuzz_log_short() {
    let t = fuzz(
        env_u64("FUZZ_SHORT_CASES", 3000),
        env_u64("FUZZ_SEED", 0x10C5_F00D),
        1,
    );
    assert!(t.refused_by_reader > t.inputs / 10, "{t:?}");
    assert!(t.accepted > t.inputs / 10, "{t:?}");
}

#[test]
#[ignore = "long: FUZZ_CASES=1000000 cargo test --release --test integration fuzz_log:: -- --ignored --nocapture"]
fn fuzz_log_long() {
    let threads = env_u64(
        "FUZZ_THREADS",
        std::thread::available_parallelism().map_or(1, |n| n.get() as u64),
    );
    fuzz(
        env_u64("FUZZ_CASES", 1_000_000),
        env_u64("FUZZ_SEED", 0x10C5_F00D),
        threads,
    );
}
