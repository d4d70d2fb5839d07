//! The sweep file: its strict schema, its validation, and the cases it describes (the
//! format is documented in [`crate`]). Pure: nothing here reads files, so a merge
//! can rebuild the spec from the text a shard recorded.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use slider_core::random::StdNormal;

/// Largest number of cases a sweep file may describe.
pub const MAX_CASES: usize = 100_000_000;

/// Columns of `sweep.csv` that are not parameters, in order around the parameter columns.
pub const LEAD_COLUMNS: [&str; 2] = ["case", "seed"];
/// The metric and status columns after the parameters.
pub const TAIL_COLUMNS: [&str; 28] = [
    "controller",
    "status",
    "reason",
    "ticks",
    "rms_x_m",
    "rms_y_m",
    "rms_position_m",
    "rms_theta_rad",
    "rms_vx_mps",
    "rms_vy_mps",
    "rms_omega_radps",
    "peak_x_m",
    "peak_y_m",
    "peak_theta_rad",
    "peak_vx_mps",
    "peak_vy_mps",
    "peak_omega_radps",
    "delta_v_mps",
    "violation_ticks",
    "violation_time_fraction",
    "violation_ticks_x",
    "violation_ticks_y",
    "violation_ticks_theta",
    "violation_ticks_vx",
    "violation_ticks_vy",
    "violation_ticks_omega",
    "saturated_ticks",
    "solver_failures",
];

pub use slider_core::scenario::edit::{KeyPath, KeyPathError, Seg, inline_toml, label_of};

/// splitmix64's output function applied to `x` (Steele, Lea and Flood 2014).
pub fn splitmix64_mix(x: u64) -> u64 {
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of case `k`: the `(k + 1)`-th output of splitmix64 started at the sweep
/// seed, shifted right by one bit so that it is a TOML integer (below 2^63).
pub fn case_seed(sweep_seed: u64, k: usize) -> u64 {
    const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;
    splitmix64_mix(sweep_seed.wrapping_add((k as u64).wrapping_add(1).wrapping_mul(GOLDEN))) >> 1
}

/// 64-bit FNV-1a of the parts, each followed by a zero byte.
pub fn fnv1a64(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in p.iter().chain(&[0u8]) {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

// ---------------------------------------------------------------- the file as written

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    #[serde(default)]
    description: String,
    scenario: String,
    seed: u64,
    #[serde(default = "one")]
    samples: u64,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    parameters: Vec<ParamFile>,
    #[serde(default)]
    plots: PlotsFile,
}

fn one() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamFile {
    #[serde(default)]
    key: Option<String>,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    values: Option<Vec<toml::Value>>,
    #[serde(default)]
    range: Option<RangeFile>,
    #[serde(default)]
    variants: Option<Vec<VariantFile>>,
    #[serde(default)]
    uniform: Option<[f64; 2]>,
    #[serde(default)]
    normal: Option<NormalFile>,
    #[serde(default)]
    choice: Option<Vec<toml::Value>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeFile {
    start: toml::Value,
    stop: toml::Value,
    count: u64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalFile {
    mean: f64,
    std: f64,
    #[serde(default)]
    min: Option<f64>,
    #[serde(default)]
    max: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantFile {
    label: String,
    set: toml::Table,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PlotsFile {
    #[serde(default)]
    map: Option<Vec<String>>,
}

// ---------------------------------------------------------------- the checked spec

/// One level of a grid axis: its label (the CSV cell) and the keys it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Its label, the CSV cell.
    pub label: String,
    /// The keys it sets and their values.
    pub sets: Vec<(KeyPath, toml::Value)>,
}

/// A seeded distribution, drawn once per case.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// `low + (high - low) u`, `u` uniform in [0, 1).
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end (not reached).
        high: f64,
    },
    /// `mean + std z` clamped to `[min, max]`, `z` standard normal (Box-Muller,
    /// [`StdNormal`]).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
        /// Lower clamp.
        min: f64,
        /// Upper clamp.
        max: f64,
    },
    /// `values[floor(u n)]`, `u` uniform in [0, 1).
    Choice(Vec<toml::Value>),
}

/// How a parameter varies.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamKind {
    /// A grid axis: `values`, `range` or `variants`.
    Axis(Vec<Level>),
    /// A distribution drawn per case: `uniform`, `normal` or `choice`.
    Draw {
        /// The key the draw is written to.
        key: KeyPath,
        /// Its distribution.
        dist: Dist,
    },
}

/// One parameter of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The parameter's name: `name`, or its key.
    pub name: String,
    /// Its `sweep.csv` column, `None` when it is the `seed` or `controller` key itself
    /// (those have their own columns, holding what the case ran with).
    pub column: Option<String>,
    /// How it varies.
    pub kind: ParamKind,
    /// The type of its values, which types its Parquet column.
    pub value_type: ValueType,
}

/// The type of a column's values in `sweep.parquet`, from the TOML values that fill it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueType {
    /// Every value a TOML integer: Int64.
    Int,
    /// Integers and floats, at least one float: Float64.
    Float,
    /// Every value a boolean: Boolean.
    Bool,
    /// Anything else (strings, dates, arrays, tables, mixed types, variant labels): Utf8,
    /// the `sweep.csv` cell.
    Text,
}

impl ValueType {
    /// The type of a column holding these values (Text when there are none).
    pub fn of<'a>(values: impl IntoIterator<Item = &'a toml::Value>) -> Self {
        let mut t: Option<ValueType> = None;
        for v in values {
            let vt = match v {
                toml::Value::Integer(_) => ValueType::Int,
                toml::Value::Float(_) => ValueType::Float,
                toml::Value::Boolean(_) => ValueType::Bool,
                _ => ValueType::Text,
            };
            t = Some(match (t, vt) {
                (None, x) => x,
                (Some(a), b) if a == b => a,
                (Some(ValueType::Int | ValueType::Float), ValueType::Int | ValueType::Float) => {
                    ValueType::Float
                }
                _ => ValueType::Text,
            });
        }
        t.unwrap_or(ValueType::Text)
    }
}

/// A checked sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// `name`: the output directory `captures/sweeps/<name>/`.
    pub name: String,
    /// `description`, free text.
    pub description: String,
    /// The base scenario, relative to the sweep file.
    pub scenario: String,
    /// `seed`: the sweep seed, from which case seeds and draws come.
    pub seed: u64,
    /// Cases per grid point.
    pub samples: usize,
    /// `[set]`: fixed values for every case, applied in key order.
    pub set: Vec<(KeyPath, toml::Value)>,
    /// `[[parameters]]`, in file order.
    pub params: Vec<Param>,
    /// The two parameters (names) of the violation map.
    pub map: Vec<String>,
    /// The file's text.
    pub text: String,
}

/// What is wrong with a sweep file's text (the caller adds the path).
#[derive(Debug, Clone, PartialEq)]
pub enum SpecError {
    /// Not TOML, or not the schema (an unknown or missing key, a wrong type).
    Parse(String),
    /// A value out of its range, naming the key and the value.
    Invalid {
        /// The key.
        key: String,
        /// Its value as written.
        value: String,
        /// What it must be.
        what: String,
    },
}

impl SpecError {
    fn new(key: impl Into<String>, value: impl ToString, what: impl Into<String>) -> Self {
        SpecError::Invalid {
            key: key.into(),
            value: value.to_string(),
            what: what.into(),
        }
    }
}

fn number_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// Rounds to 12 significant digits, so a linspace step of 0.03 prints as 0.09, not
/// 0.09000000000000001.
fn round12(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn linspace(
    start: &toml::Value,
    stop: &toml::Value,
    count: u64,
    key: &str,
) -> Result<Vec<toml::Value>, SpecError> {
    let (Some(a), Some(b)) = (number_of(start), number_of(stop)) else {
        return Err(SpecError::new(
            format!("{key}.range"),
            format!(
                "{{start = {}, stop = {}}}",
                inline_toml(start),
                inline_toml(stop)
            ),
            "numbers",
        ));
    };
    if !(a.is_finite() && b.is_finite()) {
        return Err(SpecError::new(
            format!("{key}.range"),
            format!("[{a}, {b}]"),
            "finite numbers",
        ));
    }
    if count == 0 || count as usize > MAX_CASES {
        return Err(SpecError::new(
            format!("{key}.range.count"),
            count,
            format!("at least 1 and at most {MAX_CASES}"),
        ));
    }
    if count == 1 {
        return Ok(vec![start.clone()]);
    }
    let n = count - 1;
    if let (toml::Value::Integer(i0), toml::Value::Integer(i1)) = (start, stop) {
        let span = i1.checked_sub(*i0);
        if let Some(span) = span.filter(|s| s % n as i64 == 0) {
            let step = span / n as i64;
            return Ok((0..count as i64)
                .map(|k| toml::Value::Integer(i0 + k * step))
                .collect());
        }
    }
    Ok((0..count)
        .map(|k| {
            let v = if k == n {
                b
            } else {
                round12(a + (b - a) * (k as f64 / n as f64))
            };
            toml::Value::Float(v)
        })
        .collect())
}

/// `k` as a key path; errors name `at`.
fn key_path(k: &str, at: &str) -> Result<KeyPath, SpecError> {
    KeyPath::parse(k).map_err(|w| SpecError::new(at, format!("{k:?}"), w))
}

/// One `[[parameters]]` entry, checked (all but the uniqueness of its name).
fn parse_param(i: usize, p: &ParamFile) -> Result<Param, SpecError> {
    let at = format!("parameters[{i}]");
    let given = [
        ("values", p.values.is_some()),
        ("range", p.range.is_some()),
        ("variants", p.variants.is_some()),
        ("uniform", p.uniform.is_some()),
        ("normal", p.normal.is_some()),
        ("choice", p.choice.is_some()),
    ];
    let kinds: Vec<&str> = given.iter().filter(|g| g.1).map(|g| g.0).collect();
    if kinds.len() != 1 {
        return Err(SpecError::new(
            at,
            format!("{kinds:?}"),
            "exactly one of `values`, `range`, `variants`, `uniform`, `normal`, `choice`",
        ));
    }
    let kind = kinds[0];
    let key = match (&p.key, kind) {
        (Some(k), "variants") => {
            return Err(SpecError::new(
                format!("{at}.key"),
                format!("{k:?}"),
                "absent with `variants` (each variant's `set` names its keys)",
            ));
        }
        (None, "variants") => None,
        (Some(k), _) => Some(key_path(k, &format!("{at}.key"))?),
        (None, _) => {
            return Err(SpecError::new(
                format!("{at}.key"),
                "absent",
                "a key path into the scenario, e.g. \"payloads[0].mass_kg\"",
            ));
        }
    };
    let name = match (&p.name, &key) {
        (Some(n), _) => n.clone(),
        (None, Some(k)) => k.text.clone(),
        (None, None) => {
            return Err(SpecError::new(
                format!("{at}.name"),
                "absent",
                "given with `variants` (it names the sweep.csv column)",
            ));
        }
    };
    if name.is_empty() {
        return Err(SpecError::new(format!("{at}.name"), "\"\"", "not empty"));
    }
    let single = |vals: Vec<toml::Value>| -> Vec<Level> {
        let k = key.clone().expect("checked");
        vals.into_iter()
            .map(|v| Level {
                label: label_of(&v),
                sets: vec![(k.clone(), v)],
            })
            .collect()
    };
    let nonempty = |n: usize, what: &str| {
        if n == 0 {
            Err(SpecError::new(format!("{at}.{what}"), "[]", "not empty"))
        } else {
            Ok(())
        }
    };
    let pk = match kind {
        "values" => {
            let v = p.values.clone().expect("checked");
            nonempty(v.len(), "values")?;
            ParamKind::Axis(single(v))
        }
        "range" => {
            let r = p.range.as_ref().expect("checked");
            let v = linspace(&r.start, &r.stop, r.count, &at)?;
            ParamKind::Axis(single(v))
        }
        "variants" => {
            let vs = p.variants.as_ref().expect("checked");
            nonempty(vs.len(), "variants")?;
            let mut levels: Vec<Level> = Vec::new();
            for (j, v) in vs.iter().enumerate() {
                if v.label.is_empty() || levels.iter().any(|l| l.label == v.label) {
                    return Err(SpecError::new(
                        format!("{at}.variants[{j}].label"),
                        format!("{:?}", v.label),
                        "not empty and unique in its parameter",
                    ));
                }
                let mut sets = Vec::new();
                for (k, val) in &v.set {
                    sets.push((
                        key_path(k, &format!("{at}.variants[{j}].set.{k:?}"))?,
                        val.clone(),
                    ));
                }
                levels.push(Level {
                    label: v.label.clone(),
                    sets,
                });
            }
            ParamKind::Axis(levels)
        }
        "uniform" => {
            let [low, high] = p.uniform.expect("checked");
            if !(low.is_finite() && high.is_finite() && low <= high) {
                return Err(SpecError::new(
                    format!("{at}.uniform"),
                    format!("[{low}, {high}]"),
                    "[low, high] with finite low <= high",
                ));
            }
            ParamKind::Draw {
                key: key.clone().expect("checked"),
                dist: Dist::Uniform { low, high },
            }
        }
        "normal" => {
            let n = p.normal.as_ref().expect("checked");
            let min = n.min.unwrap_or(f64::NEG_INFINITY);
            let max = n.max.unwrap_or(f64::INFINITY);
            if !(n.mean.is_finite() && n.std.is_finite() && n.std >= 0.0) {
                return Err(SpecError::new(
                    format!("{at}.normal"),
                    format!("{{mean = {}, std = {}}}", n.mean, n.std),
                    "a finite mean and a finite std >= 0",
                ));
            }
            if min.is_nan() || max.is_nan() || min > max {
                return Err(SpecError::new(
                    format!("{at}.normal"),
                    format!("{{min = {min}, max = {max}}}"),
                    "min <= max",
                ));
            }
            ParamKind::Draw {
                key: key.clone().expect("checked"),
                dist: Dist::Normal {
                    mean: n.mean,
                    std: n.std,
                    min,
                    max,
                },
            }
        }
        _ => {
            let c = p.choice.clone().expect("checked");
            nonempty(c.len(), "choice")?;
            ParamKind::Draw {
                key: key.clone().expect("checked"),
                dist: Dist::Choice(c),
            }
        }
    };
    let own = |k: &str| key.as_ref().is_some_and(|p| p.text == k) && name == k;
    let column = if own("seed") || own("controller") {
        None
    } else {
        Some(name.clone())
    };
    let reserved = LEAD_COLUMNS.contains(&name.as_str()) || TAIL_COLUMNS.contains(&name.as_str());
    if column.is_some() && reserved {
        return Err(SpecError::new(
            format!("{at}.name"),
            format!("{name:?}"),
            "not one of the fixed sweep.csv columns (give the parameter a `name`)",
        ));
    }
    let value_type = match &pk {
        ParamKind::Axis(levels) if kind != "variants" => {
            ValueType::of(levels.iter().flat_map(|l| l.sets.iter().map(|(_, v)| v)))
        }
        ParamKind::Axis(_) => ValueType::Text,
        ParamKind::Draw {
            dist: Dist::Choice(c),
            ..
        } => ValueType::of(c),
        ParamKind::Draw { .. } => ValueType::Float,
    };
    Ok(Param {
        name,
        column,
        kind: pk,
        value_type,
    })
}

impl SweepSpec {
    /// Parses and checks a sweep file's text.
    pub fn parse(text: &str) -> Result<Self, SpecError> {
        let f: SweepFile = toml::from_str(text).map_err(|e| SpecError::Parse(e.to_string()))?;
        let name_ok = !f.name.is_empty()
            && !f.name.starts_with('.')
            && f.name
                .bytes()
                .all(|c| c.is_ascii_alphanumeric() || b"_-.".contains(&c));
        if !name_ok {
            return Err(SpecError::new(
                "name",
                format!("{:?}", f.name),
                "a directory name: letters, digits, `_`, `-`, `.`, not starting with `.`",
            ));
        }
        if f.samples == 0 || f.samples as usize > MAX_CASES {
            return Err(SpecError::new(
                "samples",
                f.samples,
                format!("1 to {MAX_CASES}"),
            ));
        }
        let mut set = Vec::new();
        for (k, v) in &f.set {
            set.push((key_path(k, &format!("set.{k:?}"))?, v.clone()));
        }
        let mut params: Vec<Param> = Vec::new();
        for (i, p) in f.parameters.iter().enumerate() {
            let param = parse_param(i, p)?;
            if params.iter().any(|q| q.name == param.name) {
                return Err(SpecError::new(
                    format!("parameters[{i}].name"),
                    format!("{:?}", param.name),
                    "unique among the parameters",
                ));
            }
            params.push(param);
        }
        let mut spec = SweepSpec {
            name: f.name,
            description: f.description,
            scenario: f.scenario,
            seed: f.seed,
            samples: f.samples as usize,
            set,
            params,
            map: Vec::new(),
            text: text.to_string(),
        };
        let mut grid: usize = 1;
        for p in &spec.params {
            if let ParamKind::Axis(l) = &p.kind {
                grid = grid.saturating_mul(l.len());
            }
        }
        let total = grid.saturating_mul(spec.samples);
        if total > MAX_CASES {
            return Err(SpecError::new(
                "parameters",
                format!("{total} cases"),
                format!("at most {MAX_CASES} cases (grid points x samples)"),
            ));
        }
        spec.map = match f.plots.map {
            Some(m) => {
                let known = |n: &String| spec.params.iter().any(|p| &p.name == n);
                if m.len() != 2 || m[0] == m[1] || !m.iter().all(known) {
                    let names: Vec<&str> = spec.params.iter().map(|p| p.name.as_str()).collect();
                    return Err(SpecError::new(
                        "plots.map",
                        format!("{m:?}"),
                        format!("two different parameter names of {names:?}"),
                    ));
                }
                m
            }
            None => spec
                .params
                .iter()
                .filter(|p| p.name != "controller" && p.column.is_some())
                .take(2)
                .map(|p| p.name.clone())
                .collect(),
        };
        Ok(spec)
    }

    /// Grid points (product of the axis lengths).
    pub fn grid_points(&self) -> usize {
        self.params
            .iter()
            .map(|p| match &p.kind {
                ParamKind::Axis(l) => l.len(),
                ParamKind::Draw { .. } => 1,
            })
            .product()
    }

    /// Number of cases: grid points times samples.
    pub fn n_cases(&self) -> usize {
        self.grid_points() * self.samples
    }

    /// The parameters that have a `sweep.csv` column, in order.
    pub fn columns(&self) -> Vec<&str> {
        self.params
            .iter()
            .filter_map(|p| p.column.as_deref())
            .collect()
    }

    /// The type of the `seed` column: integers, unless `[set]` or a parameter sets the
    /// `seed` key to other values.
    pub fn seed_type(&self) -> ValueType {
        let own = toml::Value::Integer(0);
        let mut vals: Vec<&toml::Value> = vec![&own];
        vals.extend(
            self.set
                .iter()
                .filter(|(k, _)| k.text == "seed")
                .map(|(_, v)| v),
        );
        for p in &self.params {
            match &p.kind {
                ParamKind::Axis(levels) => vals.extend(
                    levels
                        .iter()
                        .flat_map(|l| l.sets.iter().filter(|(k, _)| k.text == "seed"))
                        .map(|(_, v)| v),
                ),
                ParamKind::Draw { key, dist } if key.text == "seed" => match dist {
                    Dist::Choice(c) => vals.extend(c.iter()),
                    _ => return ValueType::Float,
                },
                ParamKind::Draw { .. } => {}
            }
        }
        ValueType::of(vals)
    }

    /// The full `sweep.csv` header.
    pub fn header(&self) -> Vec<String> {
        LEAD_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .chain(self.columns().iter().map(|s| s.to_string()))
            .chain(TAIL_COLUMNS.iter().map(|s| s.to_string()))
            .collect()
    }

    /// Case `k`'s scenario table from the base: `seed` = [`case_seed`], then `[set]`,
    /// then every parameter's value in file order. Returns the table (or why a value
    /// could not be set) and one label per parameter.
    pub fn apply(
        &self,
        base: &toml::Table,
        k: usize,
    ) -> (u64, Result<toml::Table, KeyPathError>, Vec<String>) {
        let seed = case_seed(self.seed, k);
        let mut t = base.clone();
        let mut labels = Vec::with_capacity(self.params.len());
        let mut err: Option<KeyPathError> = None;
        let mut set = |t: &mut toml::Table, p: &KeyPath, v: toml::Value| {
            if err.is_none()
                && let Err(e) = p.set(t, v)
            {
                err = Some(e);
            }
        };
        set(
            &mut t,
            &KeyPath::parse("seed").expect("a key"),
            toml::Value::Integer(seed as i64),
        );
        for (p, v) in &self.set {
            set(&mut t, p, v.clone());
        }
        // mixed radix over the axes, the last axis fastest
        let mut g = k / self.samples;
        let mut level_of = vec![0usize; self.params.len()];
        for (i, p) in self.params.iter().enumerate().rev() {
            if let ParamKind::Axis(l) = &p.kind {
                level_of[i] = g % l.len();
                g /= l.len();
            }
        }
        for (i, p) in self.params.iter().enumerate() {
            match &p.kind {
                ParamKind::Axis(levels) => {
                    let l = &levels[level_of[i]];
                    for (kp, v) in &l.sets {
                        set(&mut t, kp, v.clone());
                    }
                    labels.push(l.label.clone());
                }
                ParamKind::Draw { key, dist } => {
                    let v = draw(dist, seed, i);
                    labels.push(label_of(&v));
                    set(&mut t, key, v);
                }
            }
        }
        (seed, err.map_or(Ok(t), Err), labels)
    }
}

/// Parameter `i`'s draw in the case with seed `case_seed`: ChaCha8 seeded with the case
/// seed, stream `2^32 + i` (the scenario's own streams are small numbers).
fn draw(dist: &Dist, case_seed: u64, i: usize) -> toml::Value {
    let mut rng = ChaCha8Rng::seed_from_u64(case_seed);
    rng.set_stream((1u64 << 32) + i as u64);
    match dist {
        Dist::Uniform { low, high } => {
            let u: f64 = rng.random();
            toml::Value::Float(low + (high - low) * u)
        }
        Dist::Normal {
            mean,
            std,
            min,
            max,
        } => {
            let z = StdNormal::new().sample(&mut rng);
            toml::Value::Float((mean + std * z).clamp(*min, *max))
        }
        Dist::Choice(values) => {
            let u: f64 = rng.random();
            let j = ((u * values.len() as f64) as usize).min(values.len() - 1);
            values[j].clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_parse_and_set() {
        let p = KeyPath::parse("payloads[1].position_in_body_m[0]").unwrap();
        assert_eq!(
            p.segs,
            vec![
                Seg::Key("payloads".into()),
                Seg::Index(1),
                Seg::Key("position_in_body_m".into()),
                Seg::Index(0)
            ]
        );
        for bad in ["", ".a", "a.", "a[", "a[x]", "a..b", "a b", "[0]"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad}");
        }
        let mut t: toml::Table = toml::from_str("a = [1, 2]\n[b]\nc = 1").unwrap();
        KeyPath::parse("a[2]")
            .unwrap()
            .set(&mut t, 3.into())
            .unwrap();
        KeyPath::parse("b.d.e")
            .unwrap()
            .set(&mut t, true.into())
            .unwrap();
        KeyPath::parse("f[0].g")
            .unwrap()
            .set(&mut t, 1.5.into())
            .unwrap();
        assert_eq!(
            inline_toml(&toml::Value::Table(t.clone())),
            "{a = [1, 2, 3], b = {c = 1, d = {e = true}}, f = [{g = 1.5}]}"
        );
        let e = KeyPath::parse("a[5]")
            .unwrap()
            .set(&mut t, 3.into())
            .unwrap_err();
        let m = e.to_string();
        assert!(m.contains("a[5]") && m.contains("beyond"), "{e}");
        let e = KeyPath::parse("b.c.x")
            .unwrap()
            .set(&mut t, 3.into())
            .unwrap_err();
        assert!(e.to_string().contains("`b.c` is not a table"), "{e}");
    }

    #[test]
    fn linspace_is_exact_at_the_ends_and_tidy_inside() {
        let f = |a: f64, b: f64, n| linspace(&a.into(), &b.into(), n, "p").unwrap();
        let v: Vec<String> = f(0.0, 0.15, 6).iter().map(label_of).collect();
        assert_eq!(v, ["0", "0.03", "0.06", "0.09", "0.12", "0.15"]);
        let ints = linspace(&1.into(), &8.into(), 8, "p").unwrap();
        assert_eq!(ints[7], toml::Value::Integer(8));
        assert_eq!(
            linspace(&1.into(), &8.into(), 3, "p").unwrap()[1],
            toml::Value::Float(4.5)
        );
    }

    #[test]
    fn case_seeds_are_splitmix64() {
        // splitmix64 from state 0: first output 0xe220a8397b1dcdaf (the reference values)
        assert_eq!(case_seed(0, 0), 0xe220_a839_7b1d_cdaf >> 1);
        assert_eq!(case_seed(0, 1), 0x6e78_9e6a_a1b9_65f4 >> 1);
        assert!((0..1000).all(|k| case_seed(7, k) < 1 << 63));
    }
}
