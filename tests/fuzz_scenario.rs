//! Hostile scenario text: every input is either refused with a message or accepted, and an
//! accepted one runs (a shortened run: at most 2 s and 2000 physics steps) without a
//! non-finite value and writes a run directory that loads again; nothing panics.
//!
//! Inputs are mutations of the shipped scenarios (plus variants with every realism table,
//! waypoints, and the inline platform of a run directory's `scenario.toml`): keys deleted,
//! values replaced by random numbers (NaN, infinities, huge, tiny, negative, random bits),
//! strings, arrays and tables, numbers scaled, tables and keys inserted, array elements
//! duplicated, then text-level damage (random bytes, lines deleted, duplicated, swapped or
//! inserted, truncation).
//!
//! CI runs `fuzz_scenario_short` (seeded, a few thousand inputs). The long run:
//! `FUZZ_CASES=1000000 cargo test --release --test integration fuzz_scenario:: -- --ignored --nocapture`
//! (`FUZZ_SEED` picks another seed, `FUZZ_THREADS` the number of runners, all cores by
//! default).

use crate::common;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestError, TestRunner};

use slider_twin::scenario::Scenario;
use slider_twin::sim::Sim;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/base");

/// Every realism table with all its keys, timed inside the first 2 s.
const REALISM: &str = r#"
[measurement]
noise_std = [0.001, 0.001, 0.005]
rate_hz = 100.0
latency_s = 0.02
jitter_s = 0.005
jitter = "gaussian"
drop_probability = 0.05
velocity = "differentiated"
velocity_cutoff_hz = 10.0

[actuators]
thrust_scatter_rel_std = 0.05
open_delay_s = 0.01
close_delay_s = 0.005
rise_time_constant_s = 0.01
fall_time_constant_s = 0.02

[[actuators.faults]]
thruster = 2
at_s = 0.5
kind = "stuck-closed"
allocation_knows = true

[[actuators.faults]]
thruster = 5
at_s = 0.3
until_s = 1.5
kind = "stuck-open"
allocation_knows = false

[[actuators.faults]]
thruster = 7
at_s = 0.2
kind = "degraded"
fraction = 0.4
allocation_knows = true

[disturbances]
tilt_rad = [0.001, -0.0005]
linear_drag_n_s_per_m = 0.5
angular_drag_n_m_s_per_rad = 0.01

[[disturbances.pushes]]
at_s = 0.4
duration_s = 0.2
force_n = [2.0, -1.0]
point_in_body_m = [0.1, 0.05]
"#;

/// Keys a mutation may insert: the schema's own names (so inserted tables can be valid)
/// and a few that are not.
const KEYS: &[&str] = &[
    "name",
    "description",
    "duration_s",
    "seed",
    "controller",
    "platform",
    "initial",
    "pose",
    "velocity",
    "reference",
    "kind",
    "center_m",
    "radius_m",
    "period_s",
    "phase_rad",
    "direction",
    "heading",
    "theta_rad",
    "offset_rad",
    "points",
    "bounds",
    "rho0",
    "rho_ss",
    "alpha",
    "rho0_d",
    "rho_ss_d",
    "alpha_d",
    "blf",
    "phi",
    "lambda",
    "k0",
    "eta",
    "eps",
    "barrier_margin",
    "asmc",
    "allocation",
    "thrust_weights",
    "wrench_weights",
    "solver",
    "timing",
    "physics_dt_s",
    "control_period_s",
    "pwm",
    "min_on_time_s",
    "min_on_policy",
    "metrics",
    "peak_after_s",
    "payloads",
    "mass_kg",
    "shape",
    "size_m",
    "position_in_body_m",
    "angle_rad",
    "events",
    "payload",
    "attach_s",
    "detach_s",
    "measurement",
    "noise_std",
    "rate_hz",
    "latency_s",
    "jitter_s",
    "jitter",
    "drop_probability",
    "velocity_cutoff_hz",
    "actuators",
    "thrust_scatter_rel_std",
    "thrust_factors",
    "open_delay_s",
    "close_delay_s",
    "rise_time_constant_s",
    "fall_time_constant_s",
    "faults",
    "thruster",
    "at_s",
    "until_s",
    "fraction",
    "allocation_knows",
    "disturbances",
    "tilt_rad",
    "linear_drag_n_s_per_m",
    "angular_drag_n_m_s_per_rad",
    "pushes",
    "force_n",
    "point_in_body_m",
    "izz_kgm2",
    "footprint_m",
    "thrust_max_n",
    "thrusters",
    "direction_deg",
    "x",
    "",
    "mass",
];

/// String values worth trying: the schema's enum variants and names.
const STRINGS: &[&str] = &[
    "blf",
    "asmc",
    "pid",
    "hold",
    "circle",
    "waypoints",
    "ccw",
    "cw",
    "constant",
    "tangent",
    "box",
    "disk",
    "active-set",
    "clarabel",
    "drop",
    "stretch",
    "nearest",
    "uniform",
    "gaussian",
    "true",
    "differentiated",
    "stuck-closed",
    "stuck-open",
    "degraded",
    "../platform/slider.toml",
    "slider.toml",
    "/dev/null",
    "",
    "none",
    "box+disk",
];

struct Base {
    label: &'static str,
    path: PathBuf,
    table: toml::Table,
}

fn bases() -> Vec<Base> {
    let read = |f: &str| {
        common::without_measurement(&std::fs::read_to_string(Path::new(DIR).join(f)).unwrap())
    };
    let at = |f: &str| Path::new(DIR).join(f);
    let waypoints = read("hold_box.toml").replace(
        "kind = \"hold\"\npose = [0.0, 0.0, 0.0]",
        "kind = \"waypoints\"\npoints = [[0.0, 0.45, -0.40, 0.5], [1.0, 0.3, -0.2, 0.3], [2.5, 0.0, 0.0, 0.0]]",
    );
    assert!(waypoints.contains("waypoints"));
    // The tracking run with its payload events moved from 40-150 s into the first 2 s,
    // which is as far as a shortened run goes: mutations then reach the attach and
    // detach code (at 40 s and later they never would).
    let early = read("tracking.toml")
        .replace("attach_s = 40.0", "attach_s = 0.4")
        .replace("detach_s = 87.0", "detach_s = 0.9")
        .replace("attach_s = 102.0", "attach_s = 1.1")
        .replace("detach_s = 150.0", "detach_s = 1.5");
    assert!(early.contains("attach_s = 1.1") && early.contains("detach_s = 1.5"));
    let resolved = common::without_measurement(
        &Scenario::load(&at("hold_box.toml"))
            .unwrap()
            .resolved_toml(),
    );
    let texts: Vec<(&'static str, String, PathBuf)> = vec![
        ("tracking", read("tracking.toml"), at("tracking.toml")),
        ("hold_box", read("hold_box.toml"), at("hold_box.toml")),
        ("hold_disk", read("hold_disk.toml"), at("hold_disk.toml")),
        (
            "hold_noload",
            read("hold_noload.toml"),
            at("hold_noload.toml"),
        ),
        (
            "tracking+realism",
            read("tracking.toml") + REALISM,
            at("tracking.toml"),
        ),
        ("tracking+early-events", early.clone(), at("tracking.toml")),
        (
            "tracking+early-events+realism",
            early + REALISM,
            at("tracking.toml"),
        ),
        (
            "hold_box+realism",
            read("hold_box.toml") + REALISM,
            at("hold_box.toml"),
        ),
        (
            "waypoints+realism",
            waypoints + REALISM,
            at("hold_box.toml"),
        ),
        (
            "resolved+realism",
            resolved + REALISM,
            PathBuf::from("/nonexistent/scenario.toml"),
        ),
    ];
    texts
        .into_iter()
        .map(|(label, text, path)| {
            // every base is itself a valid scenario
            Scenario::from_str_at(&text, Some(&path)).unwrap_or_else(|e| panic!("{label}: {e}"));
            Base {
                label,
                path,
                table: toml::from_str(&text).unwrap(),
            }
        })
        .collect()
}

// ---------------------------------------------------------------- mutations

#[derive(Debug, Clone)]
enum Val {
    F(f64),
    I(i64),
    S(String),
    B(bool),
    Floats(Vec<f64>),
    Table(Vec<(String, Val)>),
    Array(Vec<Val>),
}

impl Val {
    fn to_toml(&self) -> toml::Value {
        match self {
            Val::F(x) => toml::Value::Float(*x),
            Val::I(i) => toml::Value::Integer(*i),
            Val::S(s) => toml::Value::String(s.clone()),
            Val::B(b) => toml::Value::Boolean(*b),
            Val::Floats(v) => {
                toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect())
            }
            Val::Table(kv) => {
                toml::Value::Table(kv.iter().map(|(k, v)| (k.clone(), v.to_toml())).collect())
            }
            Val::Array(v) => toml::Value::Array(v.iter().map(Val::to_toml).collect()),
        }
    }
}

fn special() -> impl Strategy<Value = f64> {
    prop::sample::select(vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        1e308,
        -1e308,
        f64::MAX,
        f64::MIN,
        f64::MIN_POSITIVE,
        5e-324,
        1e-300,
        1e300,
        1e20,
        -1e20,
        1e9,
        -1.0,
        1e-9,
        0.5,
        1.0,
        2.0,
        10.0,
        100.0,
        1e6,
    ])
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => special(),
        2 => any::<f64>(),
        3 => -10.0f64..10.0,
        1 => -1e6f64..1e6,
    ]
}

fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(KEYS).prop_map(str::to_string),
        1 => "[a-z_]{1,8}",
        1 => "\\PC{0,6}",
    ]
}

fn val() -> impl Strategy<Value = Val> {
    let leaf = prop_oneof![
        8 => number().prop_map(Val::F),
        3 => (-3i64..12).prop_map(Val::I),
        1 => any::<i64>().prop_map(Val::I),
        3 => prop::sample::select(STRINGS).prop_map(|s| Val::S(s.to_string())),
        1 => "\\PC{0,12}".prop_map(Val::S),
        1 => any::<bool>().prop_map(Val::B),
        3 => prop::collection::vec(number(), 0..10).prop_map(Val::Floats),
    ];
    leaf.prop_recursive(2, 24, 6, |inner| {
        prop_oneof![
            3 => prop::collection::vec((key(), inner.clone()), 0..6).prop_map(Val::Table),
            1 => prop::collection::vec(inner, 0..4).prop_map(Val::Array),
        ]
    })
}

#[derive(Debug, Clone)]
enum TreeOp {
    Delete(Index),
    Replace(Index, Val),
    Scale(Index, f64),
    Insert(Index, String, Val),
    /// Appends a copy of an element of an array (another payload, fault, push, event).
    Duplicate(Index, Index),
}

#[derive(Debug, Clone)]
enum TextOp {
    InsertByte(Index, u8),
    ReplaceByte(Index, u8),
    DeleteRange(Index, usize),
    Truncate(Index),
    DeleteLine(Index),
    DuplicateLine(Index),
    SwapLines(Index, Index),
    InsertLine(Index, String),
}

fn tree_op() -> impl Strategy<Value = TreeOp> {
    let factor = prop::sample::select(vec![
        0.0, -1.0, 0.5, 2.0, 10.0, 1e-3, 1e3, 1e100, 1e-100, 1.0000001, 0.9999999, 1e308,
    ]);
    prop_oneof![
        3 => any::<Index>().prop_map(TreeOp::Delete),
        6 => (any::<Index>(), val()).prop_map(|(i, v)| TreeOp::Replace(i, v)),
        4 => (any::<Index>(), factor).prop_map(|(i, f)| TreeOp::Scale(i, f)),
        3 => (any::<Index>(), key(), val()).prop_map(|(i, k, v)| TreeOp::Insert(i, k, v)),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(i, j)| TreeOp::Duplicate(i, j)),
    ]
}

fn text_op() -> impl Strategy<Value = TextOp> {
    let line = prop_oneof![
        prop::sample::select(vec![
            "[measurement]",
            "[actuators]",
            "[disturbances]",
            "[[actuators.faults]]",
            "[[disturbances.pushes]]",
            "[[payloads]]",
            "[[events]]",
            "[platform]",
            "[initial]",
            "duration_s = 1e-300",
            "duration_s = 1e300",
            "latency_s = 1e400",
            "x = nan",
            "seed = -1",
            "seed = 18446744073709551615",
            "a.b.c = 1",
            "= =",
            "pose = [",
            "\"\\u0000\" = 1",
            "[[reference.points]]",
            "kind = \"box\"",
            "inf",
            "'''",
        ])
        .prop_map(str::to_string),
        "\\PC{0,30}",
    ];
    prop_oneof![
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| TextOp::InsertByte(i, b)),
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| TextOp::ReplaceByte(i, b)),
        1 => (any::<Index>(), 1usize..40).prop_map(|(i, n)| TextOp::DeleteRange(i, n)),
        1 => any::<Index>().prop_map(TextOp::Truncate),
        2 => any::<Index>().prop_map(TextOp::DeleteLine),
        1 => any::<Index>().prop_map(TextOp::DuplicateLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(i, j)| TextOp::SwapLines(i, j)),
        2 => (any::<Index>(), line).prop_map(|(i, l)| TextOp::InsertLine(i, l)),
    ]
}

#[derive(Debug, Clone)]
struct Input {
    base: Index,
    tree: Vec<TreeOp>,
    text: Vec<TextOp>,
}

fn input() -> impl Strategy<Value = Input> {
    (
        any::<Index>(),
        prop::collection::vec(tree_op(), 0..5),
        prop_oneof![
            3 => Just(Vec::new()),
            1 => prop::collection::vec(text_op(), 1..4),
        ],
    )
        .prop_map(|(base, tree, text)| Input { base, tree, text })
}

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Idx(usize),
}

fn nodes(v: &toml::Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, c) in t {
                path.push(Seg::Key(k.clone()));
                out.push(path.clone());
                nodes(c, path, out);
                path.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                path.push(Seg::Idx(i));
                out.push(path.clone());
                nodes(c, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'a>(v: &'a mut toml::Value, path: &[Seg]) -> Option<&'a mut toml::Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get_mut(k)?,
            (Seg::Idx(i), toml::Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn node_ref<'a>(v: &'a toml::Value, path: &[Seg]) -> Option<&'a toml::Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get(k)?,
            (Seg::Idx(i), toml::Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn apply_tree(root: &mut toml::Value, op: &TreeOp) {
    let mut all = Vec::new();
    nodes(root, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    match op {
        TreeOp::Delete(i) => {
            let p = i.get(&all).clone();
            let (last, parent) = p.split_last().unwrap();
            match (node_mut(root, parent), last) {
                (Some(toml::Value::Table(t)), Seg::Key(k)) => {
                    t.remove(k);
                }
                (Some(toml::Value::Array(a)), Seg::Idx(i)) => {
                    a.remove(*i);
                }
                _ => {}
            }
        }
        TreeOp::Replace(i, v) => {
            let p = i.get(&all[..]).clone();
            if let Some(n) = node_mut(root, &p) {
                *n = v.to_toml();
            }
        }
        TreeOp::Scale(i, f) => {
            let nums: Vec<&Vec<Seg>> = all
                .iter()
                .filter(|p| {
                    matches!(
                        node_ref(root, p),
                        Some(toml::Value::Float(_) | toml::Value::Integer(_))
                    )
                })
                .collect();
            if nums.is_empty() {
                return;
            }
            let p = i.get(&nums).to_vec();
            if let Some(n) = node_mut(root, &p) {
                let scaled = match &*n {
                    toml::Value::Float(x) => toml::Value::Float(*x * f),
                    toml::Value::Integer(k) => toml::Value::Float(*k as f64 * f),
                    other => other.clone(),
                };
                *n = scaled;
            }
        }
        TreeOp::Insert(i, k, v) => {
            let mut containers: Vec<Vec<Seg>> = vec![Vec::new()];
            containers.extend(
                all.iter()
                    .filter(|p| {
                        matches!(
                            node_ref(root, p),
                            Some(toml::Value::Table(_) | toml::Value::Array(_))
                        )
                    })
                    .cloned(),
            );
            let p = i.get(&containers).clone();
            match node_mut(root, &p) {
                Some(toml::Value::Table(t)) => {
                    t.insert(k.clone(), v.to_toml());
                }
                Some(toml::Value::Array(a)) => a.push(v.to_toml()),
                _ => {}
            }
        }
        TreeOp::Duplicate(i, j) => {
            let arrays: Vec<&Vec<Seg>> = all
                .iter()
                .filter(
                    |p| matches!(node_ref(root, p), Some(toml::Value::Array(a)) if !a.is_empty()),
                )
                .collect();
            if arrays.is_empty() {
                return;
            }
            let p = i.get(&arrays).to_vec();
            if let Some(toml::Value::Array(a)) = node_mut(root, &p) {
                let e = j.get(a).clone();
                a.push(e);
            }
        }
    }
}

fn apply_text(bytes: &mut Vec<u8>, op: &TextOp) {
    let lines =
        |b: &[u8]| -> Vec<Vec<u8>> { b.split(|c| *c == b'\n').map(<[u8]>::to_vec).collect() };
    let join = |l: Vec<Vec<u8>>| l.join(&b'\n');
    let pos = |i: &Index, n: usize| if n == 0 { 0 } else { i.index(n) };
    match op {
        TextOp::InsertByte(i, b) => {
            let p = pos(i, bytes.len() + 1);
            bytes.insert(p.min(bytes.len()), *b);
        }
        TextOp::ReplaceByte(i, b) => {
            if !bytes.is_empty() {
                let p = pos(i, bytes.len());
                bytes[p] = *b;
            }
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
        TextOp::DeleteLine(i) => {
            let mut l = lines(bytes);
            let p = pos(i, l.len());
            l.remove(p);
            *bytes = join(l);
        }
        TextOp::DuplicateLine(i) => {
            let mut l = lines(bytes);
            let p = pos(i, l.len());
            let d = l[p].clone();
            l.insert(p, d);
            *bytes = join(l);
        }
        TextOp::SwapLines(i, j) => {
            let mut l = lines(bytes);
            let (a, b) = (pos(i, l.len()), pos(j, l.len()));
            l.swap(a, b);
            *bytes = join(l);
        }
        TextOp::InsertLine(i, s) => {
            let mut l = lines(bytes);
            let p = pos(i, l.len() + 1);
            l.insert(p, s.as_bytes().to_vec());
            *bytes = join(l);
        }
    }
}

/// The text an input makes from its base.
fn text_of(input: &Input, bases: &[Base]) -> (String, PathBuf, &'static str) {
    let base = input.base.get(bases);
    let mut root = toml::Value::Table(base.table.clone());
    for op in &input.tree {
        apply_tree(&mut root, op);
    }
    let toml::Value::Table(t) = root else {
        unreachable!()
    };
    let text = toml::to_string(&t).expect("a table serialises");
    let mut bytes = text.into_bytes();
    for op in &input.text {
        apply_text(&mut bytes, op);
    }
    (
        String::from_utf8_lossy(&bytes).into_owned(),
        base.path.clone(),
        base.label,
    )
}

// ---------------------------------------------------------------- the property

/// Physics steps a shortened run may take, and per tick.
const MAX_STEPS: usize = 2000;

#[derive(Debug, Default, Clone)]
struct Tally {
    inputs: u64,
    refused: u64,
    accepted_ran: u64,
    accepted_too_slow: u64,
    ticks: u64,
    /// Accepted runs whose shortened run went past a payload event (an attach after 0 s, or
    /// a detach).
    events_reached: u64,
    /// Refusals by the key they name (or the kind of error).
    why: BTreeMap<String, u64>,
    /// Accepted inputs hitting a known finding (see `KNOWN`), by finding.
    known: BTreeMap<&'static str, u64>,
    /// `FUZZ_EXPLORE=1`: every finding by class (message without digits), with an example.
    explore: BTreeMap<String, (u64, String)>,
}

/// Findings not fixed yet (each has a regression test in
/// `tests/fuzz_regressions.rs`), matched by the message; empty once fixed.
const KNOWN: &[(&str, &str)] = &[];

fn known(msg: &str) -> Option<&'static str> {
    KNOWN
        .iter()
        .find(|(_, m)| msg.contains(m))
        .map(|(name, _)| *name)
}

fn check(text: &str, path: &Path, tally: &mut Tally) -> Result<(), TestCaseError> {
    match check_inner(text, path, tally) {
        Err(TestCaseError::Fail(why)) if known(why.message()).is_some() => {
            *tally
                .known
                .entry(known(why.message()).unwrap())
                .or_default() += 1;
            Ok(())
        }
        Err(TestCaseError::Fail(why)) if std::env::var("FUZZ_EXPLORE").is_ok() => {
            let class: String = why
                .message()
                .chars()
                .filter(|c| !c.is_ascii_digit())
                .take(90)
                .collect();
            let e = tally.explore.entry(class).or_insert((0, String::new()));
            e.0 += 1;
            if e.1.is_empty() {
                e.1 = format!("{}\n{}", why.message(), text);
            }
            Ok(())
        }
        r => r,
    }
}

fn reason_key(msg: &str) -> String {
    for kind in [
        "unknown field",
        "missing field",
        "invalid type",
        "unknown variant",
        "duplicate key",
        "invalid length",
        "a finite number",
        "data did not match any variant",
    ] {
        if msg.contains(kind) {
            return kind.into();
        }
    }
    if msg.contains("TOML parse error") {
        return "TOML syntax".into();
    }
    // "`key` = value must be ...": the key without indices
    if let Some(a) = msg.find('`')
        && let Some(b) = msg[a + 1..].find('`')
    {
        let k = &msg[a + 1..a + 1 + b];
        return format!("`{}`", k.split('[').next().unwrap_or(k));
    }
    msg.split_whitespace().take(4).collect::<Vec<_>>().join(" ")
}

/// Checks one input; `Err` is a finding.
fn check_inner(text: &str, path: &Path, tally: &mut Tally) -> Result<(), TestCaseError> {
    tally.inputs += 1;
    // Accepted = parsed and every stage built (`sim::check`).
    let s = match Scenario::from_str_at(text, Some(path)).and_then(|s| {
        slider_twin::sim::check(&s)?;
        Ok(s)
    }) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.len() > 10, "a refusal without a message: {msg:?}");
            tally.refused += 1;
            *tally.why.entry(reason_key(&msg)).or_default() += 1;
            return Ok(());
        }
        Ok(s) => s,
    };
    // the run directory of an accepted scenario loads again (its scenario.toml)
    let resolved = s.resolved_toml();
    if let Err(e) = Scenario::from_str_at(&resolved, None) {
        return Err(TestCaseError::fail(format!(
            "accepted, but its resolved scenario.toml is refused: {e}"
        )));
    }
    let spt = s.steps_per_tick();
    if spt > MAX_STEPS {
        tally.accepted_too_slow += 1;
        return Ok(());
    }
    let cap = (MAX_STEPS / spt)
        .min((2.0 / s.file.timing.control_period_s).ceil() as usize)
        .max(1);
    let mut sim = Sim::new(&s)
        .map_err(|e| TestCaseError::fail(format!("accepted, but Sim::new refused it: {e}")))?;
    let mut k = 0;
    while !sim.done() && k < cap {
        let row = sim
            .tick()
            .map_err(|e| TestCaseError::fail(format!("accepted, but the run stopped: {e}")))?;
        prop_assert!(row.first_non_finite().is_none());
        k += 1;
    }
    tally.accepted_ran += 1;
    tally.ticks += k as u64;
    let ran_s = k as f64 * s.file.timing.control_period_s;
    if s.file
        .events
        .iter()
        // an attach at 0 s is the start configuration, not an event the run went through
        .any(|e| (e.attach_s > 0.0 && e.attach_s < ran_s) || e.detach_s.is_some_and(|d| d < ran_s))
    {
        tally.events_reached += 1;
    }
    Ok(())
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Runs `cases` inputs on `threads` runners (seeds `seed + i`); panics with the first
/// finding (minimised by proptest) and returns the tally.
fn fuzz(cases: u64, seed: u64, threads: u64) -> Tally {
    let bases = bases();
    let total = Mutex::new(Tally::default());
    std::thread::scope(|sc| {
        let mut handles = Vec::new();
        for t in 0..threads {
            let share = cases / threads + u64::from(t < cases % threads);
            let (bases, total) = (&bases, &total);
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
                    let (text, path, _) = text_of(&inp, bases);
                    check(&text, &path, &mut tally.borrow_mut())
                });
                let mut tot = total.lock().unwrap();
                let mine = tally.into_inner();
                tot.inputs += mine.inputs;
                tot.refused += mine.refused;
                tot.accepted_ran += mine.accepted_ran;
                tot.accepted_too_slow += mine.accepted_too_slow;
                tot.ticks += mine.ticks;
                tot.events_reached += mine.events_reached;
                for (k, v) in mine.why {
                    *tot.why.entry(k).or_default() += v;
                }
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
                            let (text, _, label) = text_of(inp, bases);
                            format!(
                                "{why}\nbase {label}, minimal input {inp:?}\n--- text ---\n{text}"
                            )
                        }
                        other => other.to_string(),
                    };
                    panic!(
                        "fuzz_scenario runner {t} (seed {}): {detail}",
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
        "fuzz_scenario: {} inputs (seed {seed}, {threads} runners): {} refused with a message, {} accepted and ran ({} ticks, {} past a payload event), {} accepted but not run here (> {MAX_STEPS} physics steps per tick)",
        t.inputs, t.refused, t.accepted_ran, t.ticks, t.events_reached, t.accepted_too_slow
    );
    let mut why: Vec<(&String, &u64)> = t.why.iter().collect();
    why.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    let top: Vec<String> = why
        .iter()
        .take(25)
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    eprintln!("refusals by key: {}", top.join(", "));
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
        eprintln!("accepted inputs hitting known findings: {:?}", t.known);
    }
    t
}

#[test]
fn fuzz_scenario_short() {
    let t = fuzz(
        env_u64("FUZZ_SHORT_CASES", 3000),
        env_u64("FUZZ_SEED", 0x5C3A_A210),
        1,
    );
    // the mutations reach both sides
    assert!(t.refused > t.inputs / 10, "{t:?}");
    assert!(t.accepted_ran > t.inputs / 20, "{t:?}");
    // and accepted runs reach payload events (the early-events bases)
    assert!(t.events_reached > t.inputs / 50, "{t:?}");
}

#[test]
#[ignore = "long: FUZZ_CASES=1000000 cargo test --release --test integration fuzz_scenario:: -- --ignored --nocapture"]
fn fuzz_scenario_long() {
    let threads = env_u64(
        "FUZZ_THREADS",
        std::thread::available_parallelism().map_or(1, |n| n.get() as u64),
    );
    fuzz(
        env_u64("FUZZ_CASES", 1_000_000),
        env_u64("FUZZ_SEED", 0x5C3A_A210),
        threads,
    );
}
