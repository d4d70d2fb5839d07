//! `assets/report/calibration.toml`: the parameters the paper leaves out, with the reason
//! for each value (the report prints them and a sensitivity table: each value halved and
//! doubled), and the demonstrations of a misbehaviour and its remedy.
//!
//! ```toml
//! scenario = "../scenarios/tracking.toml"   # relative to this file
//! [[parameters]]
//! key = "blf.eps"                           # dotted key in the scenario, as in sweeps
//! label = "BLF boundary layer eps of sat(s, eps)"
//! reason = "markdown paragraph"
//! [[demo]]
//! name = "gain_growth"                      # letters, digits, - _ . (a directory name)
//! title = "Adaptive gains grow without end under saturation"
//! scenario = "../scenarios/tracking.toml"
//! set = { "blf.eps" = 0.5 }                 # overrides for both runs
//! remedy = { "blf.remedy" = "freeze_on_saturation" }   # extra overrides, "remedy on" run
//! text = "markdown paragraph"
//! ```
//!
//! The file is parsed strictly: an unknown key, a dotted key that does not parse, a
//! parameter whose value is not numbers, or a missing scenario file is an error that
//! names it. A parameter key the scenario file does not write (a default) is reported in
//! its rows (there is no value to halve). A perturbed value is never adjusted: if the scenario refuses it (a time that
//! is no longer a whole number of physics steps, say), the sensitivity row says why.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::spec::{KeyPath, KeyPathError, Seg};
use slider_core::scenario::ScenarioError;
use slider_sim::run::RunError;

/// Why a scenario derived from a base table and overrides could not be made or run, or
/// why the protocol around such runs stopped.
#[derive(Debug, thiserror::Error)]
pub enum DeriveError {
    /// A scenario file cannot be read.
    #[error("cannot read scenario {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A scenario file is not TOML.
    #[error("scenario {path}: {source}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's error.
        source: toml::de::Error,
    },
    /// The derived table cannot be written as TOML.
    #[error("cannot write the scenario: {0}")]
    Write(#[from] toml::ser::Error),
    /// An override's key cannot be set in the table.
    #[error(transparent)]
    KeyPath(#[from] KeyPathError),
    /// The derived table is not a valid scenario (it parses, and every stage builds).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run could not be built or stopped early.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The run panicked (caught).
    #[error("the run panicked")]
    Panic,
    /// A value cannot be scaled.
    #[error(transparent)]
    Scale(#[from] ScaleError),
    /// The tuning search stopped.
    #[error(transparent)]
    Search(#[from] super::search::SearchError),
    /// The platform fit's grid has no combination to run.
    #[error("platform_fit: no grid combination")]
    NoGridCombination,
    /// The result cannot be written as JSON.
    #[error("cannot write the result as JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// A value that [`scaled`] cannot scale.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScaleError {
    /// An integer value scaled is not a whole number.
    #[error("the integer {value} times {factor} is {product}, not a whole number")]
    NotWhole {
        /// The integer.
        value: i64,
        /// The factor.
        factor: f64,
        /// Their product.
        product: f64,
    },
    /// The value is not a number or an array of numbers.
    #[error("{value} is a {kind}, not a number or an array of numbers")]
    NotANumber {
        /// The value as TOML text.
        value: String,
        /// Its TOML type.
        kind: &'static str,
    },
}
use slider_core::scenario::Scenario;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileText {
    scenario: String,
    #[serde(default)]
    parameters: Vec<ParameterText>,
    #[serde(default)]
    demo: Vec<DemoText>,
    /// `[tuning]` and `[platform_fit]`: read by [`crate::calibrate::Protocol`].
    #[serde(default)]
    #[allow(dead_code)]
    tuning: Option<toml::Value>,
    #[serde(default)]
    #[allow(dead_code)]
    platform_fit: Option<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterText {
    key: String,
    label: String,
    reason: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DemoText {
    name: String,
    title: String,
    scenario: String,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    remedy: toml::Table,
    #[serde(default)]
    text: String,
}

/// One calibrated parameter.
#[derive(Debug, Clone)]
pub struct Parameter {
    /// `key`: the dotted key in the scenario.
    pub key: KeyPath,
    /// `label`: what the parameter is, for the report.
    pub label: String,
    /// `reason`: why it has its value (Markdown).
    pub reason: String,
    /// Its value in the calibration scenario file; None when the file does not write
    /// the key (the scenario then uses a default, which the report cannot perturb).
    pub value: Option<toml::Value>,
}

/// One misbehaviour and its remedy: a scenario run with `set`, and with `set` + `remedy`.
#[derive(Debug, Clone)]
pub struct Demo {
    /// `name`: a plain name, the demo's directory.
    pub name: String,
    /// `title`, for the report.
    pub title: String,
    /// The demo's scenario file (resolved against the calibration file).
    pub scenario_path: PathBuf,
    /// Its TOML, as written.
    pub scenario_table: toml::Table,
    /// `set`: overrides of both runs.
    pub set: Vec<(KeyPath, toml::Value)>,
    /// `remedy`: the extra overrides of the "remedy on" run.
    pub remedy: Vec<(KeyPath, toml::Value)>,
    /// `text`: what the demo shows (Markdown).
    pub text: String,
}

/// A loaded calibration file.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The calibration file.
    pub path: PathBuf,
    /// Its `scenario` (resolved against the file).
    pub scenario_path: PathBuf,
    /// The calibration scenario's TOML, as written.
    pub scenario_table: toml::Table,
    /// That scenario, loaded.
    pub scenario: Scenario,
    /// `[[parameters]]`, in file order.
    pub parameters: Vec<Parameter>,
    /// `[[demo]]`, in file order.
    pub demos: Vec<Demo>,
}

/// What is wrong with a calibration file.
#[derive(Debug, thiserror::Error)]
#[error("calibration {path}: {message}")]
pub struct CalibrationError {
    /// The calibration file.
    pub path: String,
    /// What is wrong, naming the key or the file.
    pub message: String,
}

/// The value at a key path, if there is one.
pub fn get<'a>(root: &'a toml::Table, key: &KeyPath) -> Option<&'a toml::Value> {
    let mut segs = key.segs.iter();
    let mut cur = match segs.next()? {
        Seg::Key(k) => root.get(k)?,
        Seg::Index(_) => return None,
    };
    for s in segs {
        cur = match (s, cur) {
            (Seg::Key(k), toml::Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), toml::Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// `v` times `factor`: a float, an integer whose product is whole, or an array of those
/// (every element). Anything else, or an integer that would stop being whole, is an
/// error (reported, not rounded).
pub fn scaled(v: &toml::Value, factor: f64) -> Result<toml::Value, ScaleError> {
    match v {
        toml::Value::Float(x) => Ok(toml::Value::Float(x * factor)),
        toml::Value::Integer(i) => {
            let r = *i as f64 * factor;
            if r.fract() == 0.0 && r.abs() < 9.0e15 {
                Ok(toml::Value::Integer(r as i64))
            } else {
                Err(ScaleError::NotWhole {
                    value: *i,
                    factor,
                    product: r,
                })
            }
        }
        toml::Value::Array(a) => a
            .iter()
            .map(|x| scaled(x, factor))
            .collect::<Result<Vec<_>, _>>()
            .map(toml::Value::Array),
        other => Err(ScaleError::NotANumber {
            value: slider_core::scenario::edit::inline_toml(other),
            kind: other.type_str(),
        }),
    }
}

/// `a/b/../c` as `a/c` (lexically, for paths relative to a file that are shown to people).
pub fn tidy(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir if !out.is_empty() => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// A scenario file as a TOML table.
pub fn read_table(path: &Path) -> Result<toml::Table, DeriveError> {
    let shown = || path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| DeriveError::Read {
        path: shown(),
        source,
    })?;
    toml::from_str(&text).map_err(|source| DeriveError::Parse {
        path: shown(),
        source,
    })
}

fn overrides(t: &toml::Table) -> Result<Vec<(KeyPath, toml::Value)>, KeyPathError> {
    t.iter()
        .map(|(k, v)| KeyPath::parse(k).map(|kp| (kp, v.clone())))
        .collect()
}

impl Calibration {
    /// Reads and checks a calibration file (its scenarios too).
    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let fail = |message: String| CalibrationError {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail(format!("cannot read: {e}")))?;
        let f: FileText = toml::from_str(&text).map_err(|e| fail(e.to_string()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let scenario_path = tidy(&base.join(&f.scenario));
        let scenario =
            Scenario::load(&scenario_path).map_err(|e| fail(format!("`scenario`: {e}")))?;
        slider_sim::sim::check(&scenario).map_err(|e| fail(format!("`scenario`: {e}")))?;
        let scenario_table = read_table(&scenario_path).map_err(|e| fail(e.to_string()))?;
        let mut parameters = Vec::new();
        for (i, p) in f.parameters.into_iter().enumerate() {
            let key =
                KeyPath::parse(&p.key).map_err(|e| fail(format!("parameters[{i}].key: {e}")))?;
            // A key the file does not write (a default) has no value to perturb: the
            // report says so in its rows instead of failing.
            let value = get(&scenario_table, &key).cloned();
            if let Some(v) = &value {
                scaled(v, 2.0).map_err(|e| {
                    fail(format!(
                        "parameters[{i}].key `{}`: cannot be halved and doubled: {e}",
                        p.key
                    ))
                })?;
            }
            parameters.push(Parameter {
                key,
                label: p.label,
                reason: p.reason,
                value,
            });
        }
        let mut demos: Vec<Demo> = Vec::new();
        for (i, d) in f.demo.into_iter().enumerate() {
            let plain = !d.name.is_empty()
                && !d.name.starts_with('.')
                && d.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
            if !plain {
                return Err(fail(format!(
                    "demo[{i}].name {:?} must be a plain name (letters, digits, - _ .)",
                    d.name
                )));
            }
            if demos.iter().any(|o| o.name == d.name) {
                return Err(fail(format!("demo[{i}].name {:?} is used twice", d.name)));
            }
            let sp = tidy(&base.join(&d.scenario));
            let table = read_table(&sp).map_err(|e| fail(format!("demo[{i}].scenario: {e}")))?;
            demos.push(Demo {
                set: overrides(&d.set).map_err(|e| fail(format!("demo[{i}].set: {e}")))?,
                remedy: overrides(&d.remedy).map_err(|e| fail(format!("demo[{i}].remedy: {e}")))?,
                name: d.name,
                title: d.title,
                scenario_path: sp,
                scenario_table: table,
                text: d.text,
            });
        }
        Ok(Calibration {
            path: path.to_path_buf(),
            scenario_path,
            scenario_table,
            scenario,
            parameters,
            demos,
        })
    }
}

/// A scenario table with overrides applied, parsed at `path` (so relative paths in it
/// resolve as in the original) and checked by building its stages.
pub fn scenario_with(
    table: &toml::Table,
    path: &Path,
    sets: &[(KeyPath, toml::Value)],
) -> Result<Scenario, DeriveError> {
    let mut t = table.clone();
    for (k, v) in sets {
        k.set(&mut t, v.clone())?;
    }
    let text = toml::to_string(&t)?;
    let s = Scenario::from_str_at(&text, Some(path))?;
    slider_sim::sim::check(&s)?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_reach_the_parsed_scenario_and_scaling_is_exact() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/report/short_tracking.toml"
        ));
        let table = read_table(path).unwrap();
        let key = KeyPath::parse("asmc.eps").unwrap();
        assert_eq!(get(&table, &key), Some(&toml::Value::Float(0.01)));
        let v = scaled(get(&table, &key).unwrap(), 2.0).unwrap();
        let s = scenario_with(&table, path, &[(key, v)]).unwrap();
        assert_eq!(s.file.asmc.eps, 0.02);
        let arr = KeyPath::parse("bounds.rho_ss").unwrap();
        let half = scaled(get(&table, &arr).unwrap(), 0.5).unwrap();
        assert_eq!(half.as_array().unwrap()[0].as_float(), Some(0.035));
        assert!(scaled(&toml::Value::Integer(3), 0.5).is_err());
        assert_eq!(
            scaled(&toml::Value::Integer(4), 0.5).unwrap(),
            toml::Value::Integer(2)
        );
        assert!(scaled(&toml::Value::String("drop".into()), 2.0).is_err());
        assert_eq!(
            tidy(Path::new("assets/report/../scenarios/./t.toml")),
            Path::new("assets/scenarios/t.toml")
        );
        assert_eq!(tidy(Path::new("../a/../../b")), Path::new("../../b"));
        assert_eq!(
            get(&table, &KeyPath::parse("payloads[1].mass_kg").unwrap()).and_then(|v| v.as_float()),
            Some(5.0)
        );
    }
}
