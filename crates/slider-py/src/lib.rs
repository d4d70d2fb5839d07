//! `slider_twin._native`: the twin's pipeline as a Python extension module (pyo3, numpy).
//! The Python package `slider_twin` (in `python/`) wraps it; its docstrings are the manual.
//!
//! - [`PyScenario`] (`Scenario`): a scenario file loaded and edited by dotted keys, as
//!   sweeps edit it;
//! - [`Twin`]: one run on the same [`RunSession`] as the binary, with a built-in
//!   controller, a Python callable ([`PyController`]) or a commanded wrench or duties;
//!   rows, metrics and the run directory as the binary writes them;
//! - [`VecEnv`]: N twins stepped in one call, the GIL released, on a rayon pool:
//!   the core of the Gymnasium environments (observation, reward, termination here);
//! - `_sweep_csv`: a sweep file run on all cores, its table returned.
//!
//! Errors: a bad scenario or key raises `ScenarioError` (a `ValueError`) naming the key
//! and the value; a wrong array shape or a non-finite number raises `ValueError` naming
//! the argument and the shape; an exception of a Python controller propagates with a note;
//! after any of them the twin is unchanged and usable.

#![warn(missing_docs)]

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use slider_core::actuation::allocation::Allocator;
use slider_core::control::blf::bound_violations;
use slider_core::control::{Controller, ControllerError, ControllerKind};
use slider_core::log::{COLUMNS, LogRow};
use slider_core::msg::{ControlInput, ControlOutput, N_GAINS, N_THRUSTERS, Vec3};
use slider_core::scenario::Scenario;
use slider_core::scenario::edit::KeyPath;
use slider_sim::commanded::{Command, CommandSlot};
use slider_sim::session::{ManualInput, ManualKind, RunSession, SessionError};
use slider_sim::sim::{Pipeline, Sim, SimError};

create_exception!(
    _native,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be loaded, edited or built; the message names the key and the value."
);

/// The scenario files shipped with the package (`Scenario.builtin(name)`), with the
/// platform file they name written inline.
const BUILTIN: &[(&str, &str)] = &[
    (
        "hold_noload",
        include_str!("../../../assets/scenarios/hold_noload.toml"),
    ),
    (
        "hold_box",
        include_str!("../../../assets/scenarios/hold_box.toml"),
    ),
    (
        "hold_disk",
        include_str!("../../../assets/scenarios/hold_disk.toml"),
    ),
    (
        "tracking",
        include_str!("../../../assets/scenarios/tracking.toml"),
    ),
];
const BUILTIN_PLATFORM: &str = include_str!("../../../assets/platform/slider.toml");

fn scenario_err(e: impl ToString) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

// ---------------------------------------------------------------------------------------
// Scenario
// ---------------------------------------------------------------------------------------

/// A validated scenario and the TOML table it came from (edits apply to the table).
#[pyclass(name = "Scenario", module = "slider_twin", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    table: toml::Table,
    /// The file it was loaded from (relative platform paths resolve from it).
    path: Option<PathBuf>,
    scenario: Scenario,
}

impl PyScenario {
    fn from_table(table: toml::Table, path: Option<PathBuf>) -> PyResult<Self> {
        let text = toml::to_string(&table).map_err(scenario_err)?;
        let scenario = Scenario::from_str_at(&text, path.as_deref()).map_err(scenario_err)?;
        // A scenario is valid when every stage builds, not only when it parses.
        slider_sim::sim::check(&scenario).map_err(scenario_err)?;
        Ok(Self {
            table,
            path,
            scenario,
        })
    }
}

/// A Python value as a TOML value; `key` names it in errors.
fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use toml::Value as V;
    if let Ok(b) = v.extract::<bool>() {
        return Ok(V::Boolean(b));
    }
    if v.is_instance_of::<pyo3::types::PyInt>() {
        return Ok(V::Integer(v.extract::<i64>()?));
    }
    if let Ok(x) = v.extract::<f64>() {
        if !x.is_finite() {
            return Err(ScenarioError::new_err(format!(
                "`{key}` = {x}: a scenario value must be finite"
            )));
        }
        return Ok(V::Float(x));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(V::String(s));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k.extract()?;
            let sub = format!("{key}.{k}");
            t.insert(k, to_toml(&sub, &x)?);
        }
        return Ok(V::Table(t));
    }
    if let Ok(items) = v.try_iter() {
        let mut a = Vec::new();
        for (i, x) in items.enumerate() {
            a.push(to_toml(&format!("{key}[{i}]"), &x?)?);
        }
        return Ok(V::Array(a));
    }
    Err(ScenarioError::new_err(format!(
        "`{key}`: cannot write a {} into a scenario (bool, int, float, str, list or dict)",
        v.get_type().name()?
    )))
}

/// A TOML value as a Python object.
fn from_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    use toml::Value as V;
    Ok(match v {
        V::String(s) => s.into_pyobject(py)?.into_any(),
        V::Integer(i) => i.into_pyobject(py)?.into_any(),
        V::Float(x) => x.into_pyobject(py)?.into_any(),
        V::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        V::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        V::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(from_toml(py, x)?)?;
            }
            l.into_any()
        }
        V::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, from_toml(py, x)?)?;
            }
            d.into_any()
        }
    })
}

#[pymethods]
impl PyScenario {
    /// Loads and validates a scenario file (every stage is built once).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ScenarioError::new_err(format!("cannot read {}: {e}", path.display())))?;
        let table: toml::Table = toml::from_str(&text)
            .map_err(|e| ScenarioError::new_err(format!("{}: {e}", path.display())))?;
        Self::from_table(table, Some(path))
    }

    /// A scenario shipped with the package: `hold_noload`, `hold_box`, `hold_disk`,
    /// `tracking` (the repository's `assets/scenarios/`, platform inline).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        let text = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                ScenarioError::new_err(format!(
                    "no built-in scenario `{name}` (one of {})",
                    names.join(", ")
                ))
            })?;
        let mut table: toml::Table = toml::from_str(text).map_err(scenario_err)?;
        let platform: toml::Table = toml::from_str(BUILTIN_PLATFORM).map_err(scenario_err)?;
        table.insert("platform".into(), toml::Value::Table(platform));
        Self::from_table(table, None)
    }

    /// A new scenario with `edits` applied: `{dotted key: value}`, e.g.
    /// `{"pd.damping_ratio": [0.7, 0.7, 1.0], "payloads[0].mass_kg": 2.0}`, as sweeps
    /// write them. An unknown key or a refused value raises `ScenarioError` naming it;
    /// `self` is unchanged.
    fn edit(&self, edits: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut table = self.table.clone();
        for (k, v) in edits.iter() {
            let key: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err("edit keys are dotted key strings"))?;
            let path = KeyPath::parse(&key).map_err(scenario_err)?;
            path.set(&mut table, to_toml(&key, &v)?)
                .map_err(scenario_err)?;
        }
        Self::from_table(table, self.path.clone())
    }

    /// The value at a dotted key of the resolved scenario (the platform inline), e.g.
    /// `get("platform.mass_kg")`, `get("pd.natural_frequency_radps")`.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        use slider_core::scenario::edit::Seg;
        let path = KeyPath::parse(key).map_err(scenario_err)?;
        let root: toml::Value = toml::Value::Table(
            toml::from_str(&self.scenario.resolved_toml()).map_err(scenario_err)?,
        );
        let mut at = &root;
        for seg in &path.segs {
            let next = match (seg, at) {
                (Seg::Key(k), toml::Value::Table(t)) => t.get(k),
                (Seg::Index(i), toml::Value::Array(a)) => a.get(*i),
                _ => None,
            };
            at = next.ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "`{key}` is not a key of scenario `{}`",
                    self.scenario.file.name
                ))
            })?;
        }
        from_toml(py, at)
    }

    /// The scenario as the run directory's `scenario.toml` holds it.
    #[getter]
    fn toml(&self) -> String {
        self.scenario.resolved_toml()
    }
    /// `name`.
    #[getter]
    fn name(&self) -> String {
        self.scenario.file.name.clone()
    }
    /// `controller` (`blf`, `asmc` or `pd`).
    #[getter]
    fn controller(&self) -> &'static str {
        self.scenario.file.controller.as_str()
    }
    /// `duration_s`.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.scenario.file.duration_s
    }
    /// `timing.control_period_s`.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.scenario.file.timing.control_period_s
    }
    /// Control ticks in a run.
    #[getter]
    fn n_ticks(&self) -> usize {
        self.scenario.n_ticks()
    }
    /// `seed`.
    #[getter]
    fn seed(&self) -> u64 {
        self.scenario.file.seed
    }
    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, controller={:?}, duration_s={})",
            self.scenario.file.name,
            self.scenario.file.controller.as_str(),
            self.scenario.file.duration_s
        )
    }
}

// ---------------------------------------------------------------------------------------
// Controllers from outside the pipeline
// ---------------------------------------------------------------------------------------

/// What a commanded twin holds before its first action: no wrench, or zero duties.
fn initial_command(duties: bool) -> Command {
    if duties {
        Command::Duties([0.0; N_THRUSTERS])
    } else {
        Command::WrenchInWorld(Vec3::zeros())
    }
}

/// A Python callable as the controller: `f(e, ed, bounds, measured, t) -> tau`, with
/// `e`, `ed` of shape (3,) (world frame: m, m, rad; m/s, m/s, rad/s), `bounds` of shape
/// (2, 3) (`b` then `bd`), `measured` of shape (6,) (pose then velocity, world frame),
/// `t` in s; `tau` the world wrench (3,) in N, N, N m. An exception, a wrong shape or a
/// non-finite value is kept in `error` for the twin to raise.
pub struct PyController {
    func: Py<PyAny>,
    error: Arc<Mutex<Option<PyErr>>>,
}

impl PyController {
    fn call(&self, py: Python<'_>, input: &ControlInput) -> PyResult<Vec3> {
        let e = &input.error;
        let b = &input.bounds;
        let m = &input.measurement;
        let arr = |v: &[f64]| PyArray1::from_slice(py, v);
        let bounds = PyArray1::from_slice(py, &[b.b.x, b.b.y, b.b.z, b.bd.x, b.bd.y, b.bd.z])
            .reshape([2, 3])?;
        let measured = arr(&[
            m.pose_in_world.x,
            m.pose_in_world.y,
            m.pose_in_world.z,
            m.vel_in_world.x,
            m.vel_in_world.y,
            m.vel_in_world.z,
        ]);
        let out = self.func.bind(py).call1((
            arr(e.e.as_slice()),
            arr(e.ed.as_slice()),
            bounds,
            measured,
            input.t_s,
        ))?;
        let v = vector_of(py, &out, 3, "the controller's return value")?;
        Ok(Vec3::new(v[0], v[1], v[2]))
    }
}

impl Controller for PyController {
    fn name(&self) -> &'static str {
        "python"
    }
    fn reset(&mut self) {}
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        // The pipeline calls try_update; this path only serves other callers.
        self.try_update(input).unwrap_or(ControlOutput {
            tau_in_world: Vec3::zeros(),
            gains: [None; N_GAINS],
            barrier_clamped: bound_violations(&input.error, &input.bounds),
        })
    }
    fn try_update(&mut self, input: &ControlInput) -> Result<ControlOutput, ControllerError> {
        match Python::attach(|py| self.call(py, input)) {
            Ok(tau_in_world) => Ok(ControlOutput {
                tau_in_world,
                gains: [None; N_GAINS],
                barrier_clamped: bound_violations(&input.error, &input.bounds),
            }),
            Err(e) => {
                let message = e.to_string();
                *self.error.lock().expect("not poisoned") = Some(e);
                Err(ControllerError {
                    controller: "python".into(),
                    message,
                })
            }
        }
    }
    fn invalid_input_count(&self) -> u64 {
        0
    }
}

/// `obj` as `n` finite float64 values of shape `(n,)`; the error names `what` and the
/// shape or the value.
fn vector_of(py: Python<'_>, obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let arr = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a.clone(),
        Err(_) => {
            let np = py.import("numpy")?;
            let a = np
                .getattr("asarray")?
                .call1((obj, "float64"))
                .map_err(|e| {
                    PyValueError::new_err(format!("{what} is not an array of numbers: {e}"))
                })?;
            a.cast_into::<PyArrayDyn<f64>>()?
        }
    };
    if arr.shape() != [n] {
        return Err(PyValueError::new_err(format!(
            "{what} has shape {}, expected ({n},)",
            shape_text(arr.shape())
        )));
    }
    let v = arr.to_vec()?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}[{i}] is {} (must be finite)",
            v[i]
        )));
    }
    Ok(v)
}

fn shape_text(s: &[usize]) -> String {
    match s {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

// ---------------------------------------------------------------------------------------
// Twin
// ---------------------------------------------------------------------------------------

/// How a twin is controlled.
enum Mode {
    /// A built-in law or a Python callable (its error slot).
    Pipeline(Option<Arc<Mutex<Option<PyErr>>>>),
    /// A wrench or duties commanded before each tick.
    Commanded(CommandSlot, bool),
}

/// Builds the pipeline of `scenario` with the controller `controller` names: `"blf"`,
/// `"asmc"`, `"pd"`, `"wrench"`, `"duties"`, or a callable.
fn pipeline_for(
    scenario: &Scenario,
    controller: &Bound<'_, PyAny>,
) -> PyResult<(Scenario, Pipeline, Mode)> {
    if let Ok(name) = controller.extract::<String>() {
        let commanded = |duties: bool| -> PyResult<(Scenario, Pipeline, Mode)> {
            let slot = CommandSlot::new(initial_command(duties));
            let p = Pipeline::build(scenario)
                .map_err(scenario_err)?
                .commanded(&slot, &scenario.platform);
            Ok((scenario.clone(), p, Mode::Commanded(slot, duties)))
        };
        return match name.as_str() {
            "wrench" => commanded(false),
            "duties" => commanded(true),
            other => {
                let kind: ControllerKind = other.parse().map_err(|e| {
                    PyValueError::new_err(format!(
                        "controller: {e}, \"wrench\", \"duties\" or a callable"
                    ))
                })?;
                let s = slider_sim::run::with_controller(scenario, kind);
                let p = Pipeline::build(&s).map_err(scenario_err)?;
                Ok((s, p, Mode::Pipeline(None)))
            }
        };
    }
    if controller.is_callable() {
        let slot = Arc::new(Mutex::new(None));
        let p = Pipeline::build(scenario)
            .map_err(scenario_err)?
            .with_controller(Box::new(PyController {
                func: controller.clone().unbind(),
                error: slot.clone(),
            }));
        return Ok((scenario.clone(), p, Mode::Pipeline(Some(slot))));
    }
    Err(PyTypeError::new_err(
        "controller must be \"blf\", \"asmc\", \"pd\", \"wrench\", \"duties\" or a callable",
    ))
}

/// The row as `{column: value}` (numbers as float, `payloads` and `barrier_clamped` as
/// text, an empty gain as NaN).
fn row_values(row: &LogRow) -> Vec<(&'static str, Result<f64, String>)> {
    COLUMNS
        .iter()
        .zip(row.record())
        .map(|(c, v)| {
            let x = match *c {
                "payloads" | "barrier_clamped" => Err(v),
                _ if v.is_empty() => Ok(f64::NAN),
                _ => Ok(v.parse::<f64>().expect("the log writes numbers")),
            };
            (*c, x)
        })
        .collect()
}

fn py_session_err(e: SessionError) -> PyErr {
    match e {
        SessionError::Sim(SimError::Scenario(s)) => scenario_err(s),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// One run of a scenario.
#[pyclass(module = "slider_twin", unsendable)]
pub struct Twin {
    session: RunSession<'static>,
    mode: Mode,
}

impl Twin {
    fn set_command(&self, action: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        match (&self.mode, action) {
            (Mode::Pipeline(_), None) => Ok(()),
            (Mode::Pipeline(_), Some(_)) => Err(PyValueError::new_err(
                "this twin's controller is in the pipeline: step() takes no action",
            )),
            (Mode::Commanded(..), None) => Err(PyValueError::new_err(
                "this twin is commanded: step(action) needs the action",
            )),
            (Mode::Commanded(cmd, duties), Some(a)) => {
                let py = a.py();
                if *duties {
                    let v = vector_of(py, a, N_THRUSTERS, "the action (eight duties)")?;
                    if let Some(i) = v.iter().position(|d| !(0.0..=1.0).contains(d)) {
                        return Err(PyValueError::new_err(format!(
                            "the action (eight duties)[{i}] is {} (a duty is in [0, 1])",
                            v[i]
                        )));
                    }
                    cmd.set(Command::Duties(std::array::from_fn(|l| v[l])));
                } else {
                    let v = vector_of(py, a, 3, "the action (world wrench)")?;
                    cmd.set(Command::WrenchInWorld(Vec3::new(v[0], v[1], v[2])));
                }
                Ok(())
            }
        }
    }
}

#[pymethods]
impl Twin {
    /// A twin of `scenario` controlled by `controller`: `"blf"`, `"asmc"`, `"pd"` (the
    /// scenario's gains), a callable `f(e, ed, bounds, measured, t) -> tau`, `"wrench"`
    /// (`step(tau)` commands the world wrench) or `"duties"` (`step(d)` commands eight
    /// duties in [0, 1], allocation bypassed).
    #[new]
    fn new(scenario: &PyScenario, controller: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (s, pipeline, mode) = pipeline_for(&scenario.scenario, controller)?;
        Ok(Twin {
            session: RunSession::from_pipeline(&s, pipeline),
            mode,
        })
    }

    /// One control tick; returns its log row as a dict, or None once the run is done.
    /// An error (the callable raised, returned a wrong shape or a NaN; a bad action)
    /// leaves the twin at the same tick: the next call retries it.
    #[pyo3(signature = (action=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.set_command(action)?;
        if self.session.ended() {
            return Ok(None);
        }
        match self.session.step() {
            Ok(_) => {}
            Err(SessionError::Sim(SimError::Controller { tick, source })) => {
                let slot = match &self.mode {
                    Mode::Pipeline(Some(s)) => s.lock().expect("not poisoned").take(),
                    _ => None,
                };
                let note = format!(
                    "in the Python controller at tick {tick}; the twin is unchanged and \
                     step() retries the tick"
                );
                return Err(match slot {
                    Some(e) => {
                        e.value(py).call_method1("add_note", (note,))?;
                        e
                    }
                    None => PyRuntimeError::new_err(source.to_string()),
                });
            }
            Err(e) => return Err(py_session_err(e)),
        }
        if let Some(stop) = self.session.stopped() {
            return Err(PyRuntimeError::new_err(format!("the run stopped: {stop}")));
        }
        let row = self.session.rows().last().expect("a row was produced");
        let d = PyDict::new(py);
        for (c, v) in row_values(row) {
            match v {
                Ok(x) => d.set_item(c, x)?,
                Err(s) => d.set_item(c, s)?,
            }
        }
        Ok(Some(d))
    }

    /// Runs every remaining tick (pipeline controllers only).
    fn run(&mut self, py: Python<'_>) -> PyResult<()> {
        if matches!(self.mode, Mode::Commanded(..)) {
            return Err(PyValueError::new_err(
                "run() needs a controller in the pipeline; a commanded twin steps with step(action)",
            ));
        }
        while self.step(py, None)?.is_some() {}
        Ok(())
    }

    /// Whether every tick is done.
    #[getter]
    fn done(&self) -> bool {
        self.session.ended()
    }

    /// Ticks done so far.
    #[getter]
    fn ticks(&self) -> usize {
        self.session.rows().len()
    }

    /// Opens the docking latch on the free payload `name` (`[[free_payloads]]`) before
    /// the next tick, as the viewer's `l` key and a `[[releases]]` entry do; recorded in
    /// the run directory's `inputs.csv` and `events.csv`. Returns whether it was held
    /// (False: it was free, nothing happened). An unknown name raises KeyError naming the
    /// scenario's free payloads.
    fn release(&mut self, name: &str) -> PyResult<bool> {
        let names: Vec<String> = self
            .session
            .scenario()
            .file
            .free_payloads
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let k = names.iter().position(|n| n == name).ok_or_else(|| {
            pyo3::exceptions::PyKeyError::new_err(format!(
                "no free payload {name:?}; the scenario declares {names:?}"
            ))
        })?;
        let tick = self.session.rows().len();
        let t_s = tick as f64 * self.session.scenario().file.timing.control_period_s;
        let held = self.session.sim_mut().release(k);
        if held {
            self.session.record_input(ManualInput {
                tick,
                t_s,
                kind: ManualKind::Release(k),
            });
        }
        Ok(held)
    }

    /// The true state now: `{"t_s", "pose_in_world" (3,), "vel_in_world" (3,),
    /// "mass_kg", "izz_com_kgm2", "com_in_body_m" (2,)}`.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.session.sim().plant_state();
        let d = PyDict::new(py);
        d.set_item("t_s", s.t_s)?;
        d.set_item(
            "pose_in_world",
            PyArray1::from_slice(py, s.pose_in_world.as_slice()),
        )?;
        d.set_item(
            "vel_in_world",
            PyArray1::from_slice(py, s.vel_in_world.as_slice()),
        )?;
        d.set_item("mass_kg", s.mass_kg)?;
        d.set_item("izz_com_kgm2", s.izz_com_kgm2)?;
        d.set_item("com_in_body_m", PyArray1::from_slice(py, &s.com_in_body_m))?;
        Ok(d)
    }

    /// The rows so far as columns: `(names, numeric (rows, columns) float64 array with
    /// NaN in the text columns and the empty gains, {text column: [str]})`.
    fn _columns<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Vec<&'static str>, Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let rows = self.session.rows();
        let mut num = Vec::with_capacity(rows.len() * COLUMNS.len());
        let mut payloads = Vec::with_capacity(rows.len());
        let mut clamped = Vec::with_capacity(rows.len());
        for r in rows {
            for (c, v) in row_values(r) {
                match v {
                    Ok(x) => num.push(x),
                    Err(s) => {
                        num.push(f64::NAN);
                        if c == "payloads" {
                            payloads.push(s)
                        } else {
                            clamped.push(s)
                        }
                    }
                }
            }
        }
        let arr = PyArray1::from_vec(py, num).reshape([rows.len(), COLUMNS.len()])?;
        let text = PyDict::new(py);
        text.set_item("payloads", payloads)?;
        text.set_item("barrier_clamped", clamped)?;
        Ok((COLUMNS.to_vec(), arr.into_any(), text))
    }

    /// The metrics of the rows so far, as `metrics.json` holds them (JSON text).
    fn _metrics_json(&self) -> String {
        self.session.metrics().to_json()
    }

    /// Writes the run directory as the binary does: `scenario.toml`, `log.csv`,
    /// `metrics.json`.
    fn write(&self, dir: PathBuf) -> PyResult<()> {
        self.session.write_dir(&dir).map_err(py_session_err)
    }
}

// ---------------------------------------------------------------------------------------
// Environments
// ---------------------------------------------------------------------------------------

/// Length of an observation: `e` (3), `ed` (3), `b` (3), `bd` (3).
pub const OBS_LEN: usize = 12;

/// The reward's weights (see the Python `SliderEnv` docstring).
#[derive(Debug, Clone, Copy)]
struct Reward {
    delta_v_weight: f64,
    violation_penalty: f64,
    terminate_on_violation: bool,
}

/// One environment: a commanded twin and its last observation.
struct EnvCore {
    sim: Sim,
    cmd: CommandSlot,
    duties: bool,
    obs: [f64; OBS_LEN],
    /// Total mass now (kg), for the delta-V.
    done: bool,
}

fn obs_of(input: &ControlInput) -> [f64; OBS_LEN] {
    let e = &input.error;
    let b = &input.bounds;
    let mut o = [0.0; OBS_LEN];
    for i in 0..3 {
        o[i] = e.e[i];
        o[3 + i] = e.ed[i];
        o[6 + i] = b.b[i];
        o[9 + i] = b.bd[i];
    }
    o
}

/// Pose errors at or beyond their bound in an observation.
fn violations(o: &[f64; OBS_LEN]) -> usize {
    (0..3).filter(|&i| o[i].abs() >= o[6 + i]).count()
}

impl EnvCore {
    fn new(scenario: &Scenario, duties: bool) -> Result<Self, String> {
        let cmd = CommandSlot::new(initial_command(duties));
        let p = Pipeline::build(scenario)
            .map_err(|e| e.to_string())?
            .commanded(&cmd, &scenario.platform);
        let mut sim = Sim::with(scenario, p);
        let obs = obs_of(&sim.observe());
        Ok(EnvCore {
            sim,
            cmd,
            duties,
            obs,
            done: false,
        })
    }

    /// One tick with `action` (already checked): `(reward, terminated, truncated)`.
    fn step(&mut self, action: &[f64], r: &Reward) -> Result<(f64, bool, bool), String> {
        self.cmd.set(if self.duties {
            Command::Duties(std::array::from_fn(|l| action[l]))
        } else {
            Command::WrenchInWorld(Vec3::new(action[0], action[1], action[2]))
        });
        let row = self.sim.tick().map_err(|e| e.to_string())?;
        self.obs = obs_of(&self.sim.observe());
        let tc = self.sim.scenario().file.timing.control_period_s;
        let delta_v = row.delivered.thrust_n.iter().sum::<f64>() * tc / row.state.mass_kg;
        let o = &self.obs;
        let err = (0..3).map(|i| (o[i] / o[6 + i]).powi(2)).sum::<f64>() / 3.0;
        let n_viol = violations(o);
        let reward = -err - r.delta_v_weight * delta_v - r.violation_penalty * n_viol as f64;
        let terminated = r.terminate_on_violation && n_viol > 0;
        let truncated = self.sim.done();
        self.done = terminated || truncated;
        Ok((reward, terminated, truncated))
    }
}

/// N commanded twins of one scenario stepped together: the core of `SliderEnv` (N = 1)
/// and `SliderVecEnv`.
#[pyclass(module = "slider_twin")]
pub struct VecEnv {
    scenario: Scenario,
    envs: Mutex<Vec<EnvCore>>,
    duties: bool,
    reward: Reward,
    pool: rayon::ThreadPool,
}

impl VecEnv {
    fn check_actions(
        &self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        n: usize,
    ) -> PyResult<Vec<f64>> {
        let k = if self.duties { N_THRUSTERS } else { 3 };
        let what = if self.duties {
            "the action (eight duties)"
        } else {
            "the action (world wrench)"
        };
        let arr = match actions.cast::<PyArrayDyn<f64>>() {
            Ok(a) => a.clone(),
            Err(_) => py
                .import("numpy")?
                .getattr("asarray")?
                .call1((actions, "float64"))
                .map_err(|e| PyValueError::new_err(format!("{what} is not numbers: {e}")))?
                .cast_into::<PyArrayDyn<f64>>()?,
        };
        let shape = arr.shape();
        let ok = (n == 1 && shape == [k]) || shape == [n, k];
        if !ok {
            return Err(PyValueError::new_err(format!(
                "{what} has shape {}, expected {}",
                shape_text(shape),
                if n == 1 {
                    format!("({k},)")
                } else {
                    format!("({n}, {k})")
                }
            )));
        }
        let ro = arr.readonly();
        let v = ro
            .as_slice()
            .map(<[f64]>::to_vec)
            .or_else(|_| arr.to_vec())?;
        for (j, x) in v.iter().enumerate() {
            let bad = !x.is_finite() || (self.duties && !(0.0..=1.0).contains(x));
            if bad {
                let at = if n == 1 {
                    format!("[{}]", j % k)
                } else {
                    format!("[{}, {}]", j / k, j % k)
                };
                let rule = if self.duties {
                    "a duty is in [0, 1]"
                } else {
                    "must be finite"
                };
                return Err(PyValueError::new_err(format!("{what}{at} is {x} ({rule})")));
            }
        }
        Ok(v)
    }
}

#[pymethods]
impl VecEnv {
    /// `n` twins of `scenario`, commanded by a world wrench (`action="wrench"`) or eight
    /// duties (`"duties"`), stepped on `threads` threads (all cores when None).
    #[new]
    #[pyo3(signature = (scenario, n, action="wrench", delta_v_weight=1.0, violation_penalty=1.0, terminate_on_violation=false, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &PyScenario,
        n: usize,
        action: &str,
        delta_v_weight: f64,
        violation_penalty: f64,
        terminate_on_violation: bool,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let duties = match action {
            "wrench" => false,
            "duties" => true,
            other => {
                return Err(PyValueError::new_err(format!(
                    "action must be \"wrench\" or \"duties\", not {other:?}"
                )));
            }
        };
        if n == 0 {
            return Err(PyValueError::new_err("n must be at least 1"));
        }
        for (name, w) in [
            ("delta_v_weight", delta_v_weight),
            ("violation_penalty", violation_penalty),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(PyValueError::new_err(format!(
                    "{name} = {w}: must be finite and >= 0"
                )));
            }
        }
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(t) = threads {
            b = b.num_threads(t.max(1));
        }
        let pool = b
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("thread pool: {e}")))?;
        let s = scenario.scenario.clone();
        let envs = (0..n)
            .map(|_| EnvCore::new(&s, duties))
            .collect::<Result<Vec<_>, _>>()
            .map_err(ScenarioError::new_err)?;
        Ok(VecEnv {
            scenario: s,
            envs: Mutex::new(envs),
            duties,
            reward: Reward {
                delta_v_weight,
                violation_penalty,
                terminate_on_violation,
            },
            pool,
        })
    }

    /// Number of twins.
    #[getter]
    fn n(&self) -> usize {
        self.envs.lock().expect("not poisoned").len()
    }

    /// The bounds of the action space: `(low, high)` (the allocator's wrench capacity
    /// per world axis, the same on x and y; or duties in [0, 1]).
    fn action_bounds(&self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        if self.duties {
            return Ok((vec![0.0; N_THRUSTERS], vec![1.0; N_THRUSTERS]));
        }
        let a = Allocator::new(&self.scenario.platform, &self.scenario.file.allocation)
            .map_err(scenario_err)?;
        let c = a.wrench_capacity_in_body();
        // The world x/y axes take any heading: the smaller body capacity bounds both.
        let f = c.x.min(c.y);
        Ok((vec![-f, -f, -c.z], vec![f, f, c.z]))
    }

    /// Rebuilds twins (all when `indices` is None) with `seeds[i]` as their scenario's
    /// `seed` (the scenario's own when None); returns the observations (n, 12).
    #[pyo3(signature = (seeds=None, indices=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seeds: Option<Vec<Option<u64>>>,
        indices: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut envs = self.envs.lock().expect("not poisoned");
        let n = envs.len();
        let idx = indices.unwrap_or_else(|| (0..n).collect());
        if let Some(s) = &seeds
            && s.len() != idx.len()
        {
            return Err(PyValueError::new_err(format!(
                "seeds has {} entries for {} twins",
                s.len(),
                idx.len()
            )));
        }
        for (j, &i) in idx.iter().enumerate() {
            if i >= n {
                return Err(PyValueError::new_err(format!(
                    "index {i} is beyond the {n} twins"
                )));
            }
            let mut s = self.scenario.clone();
            if let Some(seed) = seeds.as_ref().and_then(|v| v[j]) {
                s.file.seed = seed;
            }
            envs[i] = EnvCore::new(&s, self.duties).map_err(ScenarioError::new_err)?;
        }
        let obs: Vec<f64> = envs.iter().flat_map(|e| e.obs).collect();
        Ok(PyArray1::from_vec(py, obs)
            .reshape([n, OBS_LEN])?
            .into_any())
    }

    /// Steps every twin once with its row of `actions` ((n, 3) wrenches or (n, 8) duties;
    /// (3,) or (8,) when n = 1), in Rust on the pool with the GIL released. Returns
    /// `(obs (n, 12), reward (n,), terminated (n,), truncated (n,))`. A bad action (shape,
    /// NaN) raises ValueError naming it before any twin moves; a finished twin must be
    /// reset first.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let mut envs = self.envs.lock().expect("not poisoned");
        let n = envs.len();
        let a = self.check_actions(py, actions, n)?;
        if let Some(i) = envs.iter().position(|e| e.done) {
            return Err(PyRuntimeError::new_err(format!(
                "twin {i} is done (terminated or truncated): reset it first"
            )));
        }
        let k = if self.duties { N_THRUSTERS } else { 3 };
        let reward = self.reward;
        let envs_ref: &mut Vec<EnvCore> = &mut envs;
        let out: Vec<Result<(f64, bool, bool), String>> = if n == 1 {
            vec![envs_ref[0].step(&a, &reward)]
        } else {
            let pool = &self.pool;
            py.detach(|| {
                pool.install(|| {
                    envs_ref
                        .par_iter_mut()
                        .zip(a.par_chunks(k))
                        .map(|(e, act)| e.step(act, &reward))
                        .collect()
                })
            })
        };
        let mut rew = Vec::with_capacity(n);
        let mut term = Vec::with_capacity(n);
        let mut trunc = Vec::with_capacity(n);
        for (i, r) in out.into_iter().enumerate() {
            let (r, te, tr) = r.map_err(|e| PyRuntimeError::new_err(format!("twin {i}: {e}")))?;
            rew.push(r);
            term.push(te);
            trunc.push(tr);
        }
        let obs: Vec<f64> = envs.iter().flat_map(|e| e.obs).collect();
        Ok((
            PyArray1::from_vec(py, obs)
                .reshape([n, OBS_LEN])?
                .into_any(),
            PyArray1::from_vec(py, rew),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
        ))
    }
}

/// Steps one commanded twin of `scenario` for `ticks` ticks with a zero wrench, in Rust
/// only, and returns the wall time per tick (s): the pipeline's own cost, against which
/// the Python step overhead is measured (`python/bench/step_overhead.py`).
#[pyfunction]
fn _rust_ticks_per_s(py: Python<'_>, scenario: &PyScenario, ticks: usize) -> PyResult<f64> {
    let s = scenario.scenario.clone();
    py.detach(|| {
        let reward = Reward {
            delta_v_weight: 1.0,
            violation_penalty: 1.0,
            terminate_on_violation: false,
        };
        let mut env = EnvCore::new(&s, false)?;
        let t0 = std::time::Instant::now();
        let mut done = 0;
        while done < ticks {
            if env.done {
                env = EnvCore::new(&s, false)?;
            }
            env.step(&[0.0, 0.0, 0.0], &reward)?;
            done += 1;
        }
        Ok::<f64, String>(t0.elapsed().as_secs_f64() / ticks.max(1) as f64)
    })
    .map_err(PyRuntimeError::new_err)
}

// ---------------------------------------------------------------------------------------
// Sweeps
// ---------------------------------------------------------------------------------------

/// Runs the sweep file `path` on `threads` threads (all cores when None); writes its
/// directory to `out` when given (as `slider-twin sweep --out`); returns `sweep.csv`'s
/// text (the Python side turns it into columns).
#[pyfunction]
#[pyo3(signature = (path, threads=None, out=None))]
fn _sweep_csv(
    py: Python<'_>,
    path: PathBuf,
    threads: Option<usize>,
    out: Option<PathBuf>,
) -> PyResult<String> {
    use slider_sweep::{Sweep, default_runner, report, run_cases, write_outputs};
    let sweep = Sweep::load(&path).map_err(scenario_err)?;
    let cases = sweep.case_indices(None);
    let rows = py
        .detach(|| run_cases(&sweep, &cases, threads, &default_runner, &|_| {}))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(dir) = out {
        write_outputs(&dir, &sweep.meta(None), &sweep.spec, &rows)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    }
    Ok(report::csv_text(&sweep.spec, &rows))
}

/// The log's column names, in order.
#[pyfunction]
fn columns() -> Vec<&'static str> {
    COLUMNS.to_vec()
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<Twin>()?;
    m.add_class::<VecEnv>()?;
    m.add_function(wrap_pyfunction!(_sweep_csv, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_ticks_per_s, m)?)?;
    m.add_function(wrap_pyfunction!(columns, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("OBS_LEN", OBS_LEN)?;
    Ok(())
}
