//! The run log: one CSV row per control tick, columns documented in the README.
//!
//! A row is every message of one tick: the true state at the start of the tick, the
//! reference, the errors and bounds the controller used, its world-frame command and
//! gains, and what the thrusters delivered over the tick (impulse / tick length).
//! Numbers are written in Rust's shortest round-trip form, so a log is byte-for-byte
//! reproducible and reads back to the same f64 values.

use std::io::Write;
use std::path::Path;

use crate::msg::{
    BoundsNow, ControlOutput, Delivered, Measurement, N_GAINS, N_THRUSTERS, PlantState, Reference,
    ThrustCmd, TrackingError,
};

/// The log columns, in order. The first block is the documented interface that replay
/// and later tools rely on; the extra columns after `payloads` may grow.
pub const COLUMNS: &[&str] = &[
    "t_s",
    "x_m",
    "y_m",
    "theta_rad",
    "vx_mps",
    "vy_mps",
    "omega_radps",
    "x_des_m",
    "y_des_m",
    "theta_des_rad",
    "e_x_m",
    "e_y_m",
    "e_theta_rad",
    "ed_x_mps",
    "ed_y_mps",
    "ed_theta_radps",
    "b_x_m",
    "b_y_m",
    "b_theta_rad",
    "bd_x_mps",
    "bd_y_mps",
    "bd_theta_radps",
    "tau_x_n",
    "tau_y_n",
    "tau_theta_nm",
    "fx_body_n",
    "fy_body_n",
    "tz_body_nm",
    "thr1",
    "thr2",
    "thr3",
    "thr4",
    "thr5",
    "thr6",
    "thr7",
    "thr8",
    "gain1",
    "gain2",
    "gain3",
    "gain4",
    "gain5",
    "gain6",
    "mass_kg",
    "payloads",
    // extras
    "izz_com_kgm2",
    "com_x_body_m",
    "com_y_body_m",
    "cmd_fx_body_n",
    "cmd_fy_body_n",
    "cmd_tz_body_nm",
    "alloc_saturated",
    "alloc_failures",
    "barrier_clamped",
    "meas_t_s",
    "meas_x_m",
    "meas_y_m",
    "meas_theta_rad",
    "meas_vx_mps",
    "meas_vy_mps",
    "meas_omega_radps",
];

/// One control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    pub t_s: f64,
    /// True state at the start of the tick.
    pub state: PlantState,
    pub reference: Reference,
    /// What the controller was told (the motion capture's sample; the true state at the
    /// tick without a measurement model).
    pub measurement: Measurement,
    /// Errors the controller used.
    pub error: TrackingError,
    /// Bounds at this tick.
    pub bounds: BoundsNow,
    pub control: ControlOutput,
    /// Allocation result (its wrench is the body-frame command before PWM).
    pub cmd: ThrustCmd,
    /// What the thrusters delivered over the tick.
    pub delivered: Delivered,
    /// Attached payload names joined by `+`, or `none`.
    pub payloads: String,
}

impl LogRow {
    /// The numeric fields of the row with their column names (gains that are `None`
    /// are left out).
    fn numbers(&self) -> Vec<(&'static str, f64)> {
        let mut v = Vec::with_capacity(COLUMNS.len());
        let s = &self.state;
        v.push(("t_s", self.t_s));
        for (n, x) in ["x_m", "y_m", "theta_rad"]
            .iter()
            .zip(s.pose_in_world.iter())
        {
            v.push((n, *x));
        }
        for (n, x) in ["vx_mps", "vy_mps", "omega_radps"]
            .iter()
            .zip(s.vel_in_world.iter())
        {
            v.push((n, *x));
        }
        let r = &self.reference.pose_in_world;
        v.extend([("x_des_m", r.x), ("y_des_m", r.y), ("theta_des_rad", r.z)]);
        let e = &self.error;
        v.extend([("e_x_m", e.e.x), ("e_y_m", e.e.y), ("e_theta_rad", e.e.z)]);
        v.extend([
            ("ed_x_mps", e.ed.x),
            ("ed_y_mps", e.ed.y),
            ("ed_theta_radps", e.ed.z),
        ]);
        let b = &self.bounds;
        v.extend([("b_x_m", b.b.x), ("b_y_m", b.b.y), ("b_theta_rad", b.b.z)]);
        v.extend([
            ("bd_x_mps", b.bd.x),
            ("bd_y_mps", b.bd.y),
            ("bd_theta_radps", b.bd.z),
        ]);
        let t = &self.control.tau_in_world;
        v.extend([("tau_x_n", t.x), ("tau_y_n", t.y), ("tau_theta_nm", t.z)]);
        let d = &self.delivered.wrench_in_body;
        v.extend([("fx_body_n", d.x), ("fy_body_n", d.y), ("tz_body_nm", d.z)]);
        const THR: [&str; N_THRUSTERS] = [
            "thr1", "thr2", "thr3", "thr4", "thr5", "thr6", "thr7", "thr8",
        ];
        for l in 0..N_THRUSTERS {
            v.push((THR[l], self.delivered.thrust_n[l]));
        }
        const GAIN: [&str; N_GAINS] = ["gain1", "gain2", "gain3", "gain4", "gain5", "gain6"];
        for j in 0..N_GAINS {
            if let Some(g) = self.control.gains[j] {
                v.push((GAIN[j], g));
            }
        }
        v.push(("mass_kg", s.mass_kg));
        v.push(("izz_com_kgm2", s.izz_com_kgm2));
        v.push(("com_x_body_m", s.com_in_body_m[0]));
        v.push(("com_y_body_m", s.com_in_body_m[1]));
        let w = &self.cmd.wrench_achieved_in_body;
        v.extend([
            ("cmd_fx_body_n", w.x),
            ("cmd_fy_body_n", w.y),
            ("cmd_tz_body_nm", w.z),
        ]);
        let m = &self.measurement;
        v.push(("meas_t_s", m.t_s));
        for (n, x) in ["meas_x_m", "meas_y_m", "meas_theta_rad"]
            .iter()
            .zip(m.pose_in_world.iter())
        {
            v.push((n, *x));
        }
        for (n, x) in ["meas_vx_mps", "meas_vy_mps", "meas_omega_radps"]
            .iter()
            .zip(m.vel_in_world.iter())
        {
            v.push((n, *x));
        }
        v
    }

    /// The first column holding NaN or an infinity, if any (checked on every tick, so it
    /// allocates nothing unless a value is bad).
    pub fn first_non_finite(&self) -> Option<&'static str> {
        let all_finite = [self.t_s, self.state.mass_kg, self.state.izz_com_kgm2]
            .iter()
            .chain(&self.state.com_in_body_m)
            .chain(self.state.pose_in_world.iter())
            .chain(self.state.vel_in_world.iter())
            .chain(self.reference.pose_in_world.iter())
            .chain(self.error.e.iter())
            .chain(self.error.ed.iter())
            .chain(self.bounds.b.iter())
            .chain(self.bounds.bd.iter())
            .chain(self.control.tau_in_world.iter())
            .chain(self.delivered.wrench_in_body.iter())
            .chain(&self.delivered.thrust_n)
            .chain(self.control.gains.iter().flatten())
            .chain(self.cmd.wrench_achieved_in_body.iter())
            .chain([self.measurement.t_s].iter())
            .chain(self.measurement.pose_in_world.iter())
            .chain(self.measurement.vel_in_world.iter())
            .all(|x| x.is_finite());
        if all_finite {
            return None;
        }
        self.numbers()
            .into_iter()
            .find(|(_, x)| !x.is_finite())
            .map(|(n, _)| n)
    }

    /// The row as CSV fields, in [`COLUMNS`] order.
    pub fn record(&self) -> Vec<String> {
        let f = |x: f64| format!("{x}");
        let s = &self.state;
        let mut r: Vec<String> = Vec::with_capacity(COLUMNS.len());
        r.push(f(self.t_s));
        r.extend(s.pose_in_world.iter().map(|x| f(*x)));
        r.extend(s.vel_in_world.iter().map(|x| f(*x)));
        r.extend(self.reference.pose_in_world.iter().map(|x| f(*x)));
        r.extend(self.error.e.iter().map(|x| f(*x)));
        r.extend(self.error.ed.iter().map(|x| f(*x)));
        r.extend(self.bounds.b.iter().map(|x| f(*x)));
        r.extend(self.bounds.bd.iter().map(|x| f(*x)));
        r.extend(self.control.tau_in_world.iter().map(|x| f(*x)));
        r.extend(self.delivered.wrench_in_body.iter().map(|x| f(*x)));
        r.extend(self.delivered.thrust_n.iter().map(|x| f(*x)));
        r.extend(
            self.control
                .gains
                .iter()
                .map(|g| g.map(f).unwrap_or_default()),
        );
        r.push(f(s.mass_kg));
        r.push(self.payloads.clone());
        r.push(f(s.izz_com_kgm2));
        r.push(f(s.com_in_body_m[0]));
        r.push(f(s.com_in_body_m[1]));
        r.extend(self.cmd.wrench_achieved_in_body.iter().map(|x| f(*x)));
        r.push(if self.cmd.saturated {
            "1".into()
        } else {
            "0".into()
        });
        r.push(self.cmd.solver_failures.to_string());
        let clamped: String = self
            .control
            .barrier_clamped
            .iter()
            .map(|c| if *c { '1' } else { '0' })
            .collect();
        r.push(clamped);
        let m = &self.measurement;
        r.push(f(m.t_s));
        r.extend(m.pose_in_world.iter().map(|x| f(*x)));
        r.extend(m.vel_in_world.iter().map(|x| f(*x)));
        debug_assert_eq!(r.len(), COLUMNS.len());
        r
    }
}

/// Errors writing a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
}

/// Writes rows as CSV with a header to any writer.
pub fn write_csv<W: Write>(out: W, rows: &[LogRow]) -> Result<(), csv::Error> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(out);
    w.write_record(COLUMNS)?;
    for row in rows {
        w.write_record(row.record())?;
    }
    w.flush()?;
    Ok(())
}

/// Writes `log.csv` at `path`, through a temporary file so a failure leaves no half file.
pub fn write_log(path: &Path, rows: &[LogRow]) -> Result<(), LogError> {
    let err = |e: &dyn std::fmt::Display| LogError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let tmp = path.with_extension("csv.partial");
    let file = std::fs::File::create(&tmp).map_err(|e| err(&e))?;
    write_csv(std::io::BufWriter::new(file), rows).map_err(|e| err(&e))?;
    std::fs::rename(&tmp, path).map_err(|e| err(&e))?;
    Ok(())
}

/// One row of a log read back: the documented columns, by name, so that any CSV with
/// these columns (a recorded real experiment converted to it, say) replays the same way.
/// Extra columns are ignored; `gain*`, `mass_kg` and `payloads` may be empty or absent.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    pub t_s: f64,
    /// `[x_m, y_m, theta_rad]`
    pub pose: [f64; 3],
    /// `[vx_mps, vy_mps, omega_radps]`
    pub vel: [f64; 3],
    /// `[x_des_m, y_des_m, theta_des_rad]`
    pub pose_des: [f64; 3],
    /// `[e_x_m, e_y_m, e_theta_rad]`
    pub e: [f64; 3],
    /// `[ed_x_mps, ed_y_mps, ed_theta_radps]`
    pub ed: [f64; 3],
    /// `[b_x_m, b_y_m, b_theta_rad]`
    pub b: [f64; 3],
    /// `[bd_x_mps, bd_y_mps, bd_theta_radps]`
    pub bd: [f64; 3],
    /// `[tau_x_n, tau_y_n, tau_theta_nm]`
    pub tau: [f64; 3],
    /// `[fx_body_n, fy_body_n, tz_body_nm]`
    pub wrench_body: [f64; 3],
    /// `thr1` .. `thr8` (N)
    pub thrust_n: [f64; N_THRUSTERS],
    /// `gain1` .. `gain6`, empty cells as `None`
    pub gains: [Option<f64>; N_GAINS],
    pub mass_kg: Option<f64>,
    /// Attached payload names (`none` or empty: no payload).
    pub payloads: Vec<String>,
}

/// What is wrong with a log file.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LogReadError {
    #[error("cannot read log {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("log {path}: missing column `{column}`")]
    MissingColumn { path: String, column: String },
    #[error("log {path}, line {line}: column `{column}` = {value:?} must be {what}")]
    BadValue {
        path: String,
        line: u64,
        column: String,
        value: String,
        what: String,
    },
    #[error("log {path}: no rows")]
    Empty { path: String },
    #[error("log {path}, line {line}: t_s = {t_s} is not after the previous row's {previous}")]
    TimeOrder {
        path: String,
        line: u64,
        t_s: f64,
        previous: f64,
    },
}

/// Smallest mass a log may report (kg): delta-V divides by it.
pub const MIN_LOG_MASS_KG: f64 = 1e-6;

/// Reads a log from CSV text. `path` is only used in messages.
pub fn read_csv(text: &str, path: &str) -> Result<Vec<LogRecord>, LogReadError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| LogReadError::Read {
            path: path.into(),
            reason: e.to_string(),
        })?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h.trim() == name);
    let need = |name: &str| {
        col(name).ok_or_else(|| LogReadError::MissingColumn {
            path: path.into(),
            column: name.into(),
        })
    };
    let tri = |a: &str, b: &str, c: &str| -> Result<[usize; 3], LogReadError> {
        Ok([need(a)?, need(b)?, need(c)?])
    };
    let t_col = need("t_s")?;
    let pose = tri("x_m", "y_m", "theta_rad")?;
    let vel = tri("vx_mps", "vy_mps", "omega_radps")?;
    let pose_des = tri("x_des_m", "y_des_m", "theta_des_rad")?;
    let e = tri("e_x_m", "e_y_m", "e_theta_rad")?;
    let ed = tri("ed_x_mps", "ed_y_mps", "ed_theta_radps")?;
    let b = tri("b_x_m", "b_y_m", "b_theta_rad")?;
    let bd = tri("bd_x_mps", "bd_y_mps", "bd_theta_radps")?;
    let tau = tri("tau_x_n", "tau_y_n", "tau_theta_nm")?;
    let wb = tri("fx_body_n", "fy_body_n", "tz_body_nm")?;
    let mut thr = [0usize; N_THRUSTERS];
    for l in 0..N_THRUSTERS {
        thr[l] = need(&format!("thr{}", l + 1))?;
    }
    let gain_cols: Vec<Option<usize>> = (1..=N_GAINS).map(|j| col(&format!("gain{j}"))).collect();
    let mass_col = col("mass_kg");
    let payload_col = col("payloads");

    let mut out = Vec::new();
    let mut previous: Option<f64> = None;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| LogReadError::Read {
            path: path.into(),
            reason: e.to_string(),
        })?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let cell = |i: usize| rec.get(i).unwrap_or("").trim();
        let num = |i: usize| -> Result<f64, LogReadError> {
            let s = cell(i);
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(LogReadError::BadValue {
                    path: path.into(),
                    line,
                    column: headers.get(i).unwrap_or("?").into(),
                    value: s.into(),
                    what: "a finite number".into(),
                }),
            }
        };
        let opt = |i: Option<usize>| -> Result<Option<f64>, LogReadError> {
            match i {
                Some(i) if !cell(i).is_empty() => num(i).map(Some),
                _ => Ok(None),
            }
        };
        let three = |c: [usize; 3]| -> Result<[f64; 3], LogReadError> {
            Ok([num(c[0])?, num(c[1])?, num(c[2])?])
        };
        let t_s = num(t_col)?;
        if let Some(p) = previous.filter(|p| t_s <= *p) {
            return Err(LogReadError::TimeOrder {
                path: path.into(),
                line,
                t_s,
                previous: p,
            });
        }
        previous = Some(t_s);
        let mut thrust_n = [0.0; N_THRUSTERS];
        for l in 0..N_THRUSTERS {
            thrust_n[l] = num(thr[l])?;
            if thrust_n[l] < 0.0 {
                return Err(LogReadError::BadValue {
                    path: path.into(),
                    line,
                    column: format!("thr{}", l + 1),
                    value: cell(thr[l]).into(),
                    what: "zero or more".into(),
                });
            }
        }
        let (b_vals, bd_vals) = (three(b)?, three(bd)?);
        for (name, v) in [("b", b_vals), ("bd", bd_vals)] {
            if let Some(i) = v.iter().position(|x| *x < 0.0) {
                let col = if name == "b" { b[i] } else { bd[i] };
                return Err(LogReadError::BadValue {
                    path: path.into(),
                    line,
                    column: headers.get(col).unwrap_or("?").into(),
                    value: cell(col).into(),
                    what: "zero or more (a bound)".into(),
                });
            }
        }
        let mass_kg = opt(mass_col)?;
        if let Some((m, col)) = mass_kg.zip(mass_col).filter(|(m, _)| *m < MIN_LOG_MASS_KG) {
            return Err(LogReadError::BadValue {
                path: path.into(),
                line,
                column: "mass_kg".into(),
                value: cell(col).into(),
                what: format!("at least {MIN_LOG_MASS_KG} kg (found {m})"),
            });
        }
        let mut gains = [None; N_GAINS];
        for j in 0..N_GAINS {
            gains[j] = opt(gain_cols[j])?;
        }
        let payloads = payload_col
            .map(cell)
            .filter(|s| !s.is_empty() && *s != "none")
            .map(|s| s.split('+').map(|n| n.trim().to_string()).collect())
            .unwrap_or_default();
        out.push(LogRecord {
            t_s,
            pose: three(pose)?,
            vel: three(vel)?,
            pose_des: three(pose_des)?,
            e: three(e)?,
            ed: three(ed)?,
            b: b_vals,
            bd: bd_vals,
            tau: three(tau)?,
            wrench_body: three(wb)?,
            thrust_n,
            gains,
            mass_kg,
            payloads,
        });
    }
    if out.is_empty() {
        return Err(LogReadError::Empty { path: path.into() });
    }
    Ok(out)
}

/// Reads `log.csv` (or any CSV with the documented columns).
pub fn read_log(path: &Path) -> Result<Vec<LogRecord>, LogReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| LogReadError::Read {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    read_csv(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_columns_and_bad_values_are_named() {
        let header = COLUMNS.join(",");
        let good_row = |t: &str| {
            COLUMNS
                .iter()
                .map(|c| match *c {
                    "t_s" => t.to_string(),
                    "payloads" => "box".to_string(),
                    "gain4" | "gain5" | "gain6" => String::new(),
                    _ => "0.5".to_string(),
                })
                .collect::<Vec<_>>()
                .join(",")
        };
        let text = format!("{header}\n{}\n{}\n", good_row("0"), good_row("0.1"));
        let rows = read_csv(&text, "t.csv").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].t_s, 0.1);
        assert_eq!(rows[0].gains[0], Some(0.5));
        assert_eq!(rows[0].gains[5], None);
        assert_eq!(rows[0].payloads, vec!["box".to_string()]);

        let no_thr3 = text.replace("thr3", "thrust3");
        assert_eq!(
            read_csv(&no_thr3, "t.csv").unwrap_err(),
            LogReadError::MissingColumn {
                path: "t.csv".into(),
                column: "thr3".into()
            }
        );
        let nan = format!("{header}\n{}\n", good_row("NaN"));
        let err = read_csv(&nan, "t.csv").unwrap_err().to_string();
        assert!(
            err.contains("t_s") && err.contains("NaN") && err.contains("line 2"),
            "{err}"
        );
        let backwards = format!("{header}\n{}\n{}\n", good_row("1"), good_row("0.5"));
        assert!(matches!(
            read_csv(&backwards, "t.csv"),
            Err(LogReadError::TimeOrder { .. })
        ));
        assert!(matches!(
            read_csv(&format!("{header}\n"), "t.csv"),
            Err(LogReadError::Empty { .. })
        ));
    }
}
