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
    BoundsNow, ControlOutput, Delivered, N_GAINS, N_THRUSTERS, PlantState, Reference, ThrustCmd,
    TrackingError,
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
];

/// One control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    pub t_s: f64,
    /// True state at the start of the tick.
    pub state: PlantState,
    pub reference: Reference,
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
