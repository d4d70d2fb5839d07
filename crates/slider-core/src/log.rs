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
    "cmd_thr1",
    "cmd_thr2",
    "cmd_thr3",
    "cmd_thr4",
    "cmd_thr5",
    "cmd_thr6",
    "cmd_thr7",
    "cmd_thr8",
];

/// The allocator's continuous thrusts per thruster (N, before PWM): the last columns,
/// added after the first exported logs, so a reader takes them as optional.
pub const CMD_THRUST_COLUMNS: [&str; N_THRUSTERS] = [
    "cmd_thr1", "cmd_thr2", "cmd_thr3", "cmd_thr4", "cmd_thr5", "cmd_thr6", "cmd_thr7", "cmd_thr8",
];

/// One control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    /// Time of the tick's start (s).
    pub t_s: f64,
    /// True state at the start of the tick.
    pub state: PlantState,
    /// The desired trajectory at `t_s`.
    pub reference: Reference,
    /// What the controller was told (the motion capture's sample; the true state at the
    /// tick without a measurement model).
    pub measurement: Measurement,
    /// Errors the controller used.
    pub error: TrackingError,
    /// Bounds at this tick.
    pub bounds: BoundsNow,
    /// The controller's world wrench, its gains and which errors reached their bounds.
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
        for l in 0..N_THRUSTERS {
            v.push((CMD_THRUST_COLUMNS[l], self.cmd.thrust_n[l]));
        }
        v
    }

    /// The first column holding NaN or an infinity, if any (checked on every tick, so it
    /// allocates nothing unless a value is bad).
    pub fn first_non_finite(&self) -> Option<&'static str> {
        // `x * 0.0` is NaN exactly when `x` is NaN or infinite (and +-0 otherwise), and a
        // NaN survives the sum: one branch-free pass instead of a chain of iterators.
        let mut acc = 0.0f64;
        let mut add = |xs: &[f64]| {
            for x in xs {
                acc += *x * 0.0;
            }
        };
        let s = &self.state;
        add(&[self.t_s, s.mass_kg, s.izz_com_kgm2]);
        add(&s.com_in_body_m);
        for v in [
            &s.pose_in_world,
            &s.vel_in_world,
            &self.reference.pose_in_world,
            &self.error.e,
            &self.error.ed,
            &self.bounds.b,
            &self.bounds.bd,
            &self.control.tau_in_world,
            &self.delivered.wrench_in_body,
            &self.cmd.wrench_achieved_in_body,
            &self.measurement.pose_in_world,
            &self.measurement.vel_in_world,
        ] {
            add(v.as_slice());
        }
        add(&self.delivered.thrust_n);
        add(&self.cmd.thrust_n);
        add(&[self.measurement.t_s]);
        for g in self.control.gains.iter().flatten() {
            add(&[*g]);
        }
        let all_finite = acc == 0.0;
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
        r.extend(self.cmd.thrust_n.iter().map(|x| f(*x)));
        debug_assert_eq!(r.len(), COLUMNS.len());
        r
    }
}

/// Errors writing a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// Creating or writing the file failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The log file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// A row holding NaN or an infinity was offered to a [`LogWriter`] (the log holds
    /// finite numbers only; the run loop refuses such a tick before it is logged).
    #[error("{path}: row {row} (t_s = {t_s}) has a non-finite `{column}`; not written")]
    NonFinite {
        /// The log file.
        path: String,
        /// 0-based index of the row among the rows written so far.
        row: u64,
        /// The row's time (s).
        t_s: f64,
        /// The first column holding a non-finite number.
        column: &'static str,
    },
}

/// The header line, `\n`-terminated.
fn push_header(out: &mut Vec<u8>) {
    for (i, c) in COLUMNS.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(c.as_bytes());
    }
    out.push(b'\n');
}

/// Appends `x` exactly as `format!("{x}")` writes it (Rust's `Display` for `f64`: the
/// shortest digits that read back to `x`, laid out in plain positional notation, never
/// with an exponent: `1` for 1.0, `-0` for -0.0, `0.0000001` for 1e-7, `1` followed by
/// 300 zeros for 1e300; `NaN`, `inf`, `-inf` for the non-finite values).
///
/// The digits come from `zmij` (Schubfach: shortest, the closest to `x` among the
/// shortest); only their layout is done here, and the one case where zmij and `{}` choose
/// differently, an exact tie between two shortest candidates, which zmij breaks to even and
/// `{}` upwards (`2^-25`: `{}` writes `...695313`, zmij `...695312`), is corrected
/// (`exact_tie_rounded_down`).
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        out.extend_from_slice(if x.is_nan() {
            b"NaN"
        } else if x == f64::INFINITY {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if x.is_sign_negative() {
        out.push(b'-');
    }
    let x = x.abs();
    if x == 0.0 {
        out.push(b'0');
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x).as_bytes();
    // The common case, `ddd.ddd` with no exponent: already the layout of `{}` (zmij's
    // fraction has no trailing zeros), unless it is an exact tie, which needs the last
    // digit's unit `10^-len` to be `2^(e + 1)` of `x = m 2^e`, `m` odd
    // (`exact_tie_rounded_down`), or an integer, written `ddd.0`.
    if let Some(dot) = s.iter().position(|b| *b == b'.')
        && !s.contains(&b'e')
    {
        let frac = &s[dot + 1..];
        if frac == b"0" {
            out.extend_from_slice(&s[..dot]);
            return;
        }
        if -(frac.len() as i32) != odd_mantissa(x).1 + 1 {
            out.extend_from_slice(s);
            return;
        }
    }
    // zmij writes `ddd.ddd`, `0.000ddd`, `ddd0.0`, `de-xx` or `d.ddde+xx` (at most 24
    // bytes): the integer and fraction digits, and the exponent.
    let (mantissa, exp) = match s.iter().position(|b| *b == b'e') {
        Some(i) => (&s[..i], parse_exp(&s[i + 1..])),
        None => (s, 0),
    };
    let (int_part, frac_part) = match mantissa.iter().position(|b| *b == b'.') {
        Some(i) => (&mantissa[..i], &mantissa[i + 1..]),
        None => (mantissa, &mantissa[mantissa.len()..]),
    };
    // value = 0.<significant digits> x 10^point: the digits without leading and trailing
    // zeros (only `0.000ddd` has leading ones; each moves the point left by one)
    let mut all = [0u8; 32];
    let total = int_part.len() + frac_part.len();
    all[..int_part.len()].copy_from_slice(int_part);
    all[int_part.len()..total].copy_from_slice(frac_part);
    let lead = all[..total].iter().take_while(|b| **b == b'0').count();
    let end = lead
        + all[lead..total]
            .iter()
            .rposition(|b| *b != b'0')
            .map_or(0, |i| i + 1);
    let point = int_part.len() as i32 - lead as i32 + exp;
    let digits = &mut all[lead..end];
    let n = digits.len();
    if exact_tie_rounded_down(x, digits, point) {
        // `{}` takes the upper of two equally near shortest candidates; zmij the even one.
        // The even one ends in 2, 4, 6 or 8 here, so adding one carries nowhere.
        digits[n - 1] += 1;
    }
    let digits = &*digits;
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-point) as usize, b'0');
        out.extend_from_slice(digits);
    } else if (point as usize) < n {
        let p = point as usize;
        out.extend_from_slice(&digits[..p]);
        out.push(b'.');
        out.extend_from_slice(&digits[p..]);
    } else {
        out.extend_from_slice(digits);
        out.resize(out.len() + point as usize - n, b'0');
    }
}

/// Whether finite `x > 0` lies exactly halfway between two shortest candidates `D` and
/// `D + 1` (in units of the last digit) and `digits` (with the decimal point at `point`,
/// value `0.digits x 10^point`) is the lower one `D`: zmij breaks such ties to even,
/// `core::fmt` upwards (`2^-25` is `2.98023223876953125e-8`: `{}` writes
/// `...695313`, zmij `...695312`).
///
/// With `x = m 2^e`, `m` odd, `x = (D + 1/2) 10^k` holds iff `k = e + 1` and
/// `2D + 1 = m 5^-k`: an exact test in integers, needed only when the last digit's unit
/// is `10^k`. Only `k < 0` can tie: both candidates lie `10^k / 2 = 5^k 2^e` from `x`,
/// and a shortest candidate must lie within half an ulp of `x`, at most `2^(e - 1)`; so
/// `5^k <= 1/2`. In fact the last unit is never `10^(e + 1)` with `k >= 0`: a multiple
/// of `10^k` is one of `2^(e + 1)`, at least `2^e` from the odd multiple `x` of `2^e`,
/// farther than half an ulp. Nor with `-k > 24`: the digits from `x >= 2^e` down to
/// `10^(e + 1)` would be more than 17. (`exact_ties_round_up_like_display` tries `k` from
/// -27 to 22; `2^-25`, `m = 1`, `k = -24`, ties.)
fn exact_tie_rounded_down(x: f64, digits: &[u8], point: i32) -> bool {
    // the shortest digits of an f64 are 1 to 17, so D < 10^17
    let n = digits.len();
    let (m, e) = odd_mantissa(x);
    let k = e + 1;
    if point - n as i32 != k {
        return false;
    }
    // Reached only with -24 <= k < 0 (below); the checked arithmetic answers false instead
    // of overflowing for any other k, so no guard is needed.
    let Some(odd) = u32::try_from(-k)
        .ok()
        .and_then(|p| 5u128.checked_pow(p))
        .and_then(|p| p.checked_mul(u128::from(m)))
    else {
        return false;
    };
    let d = digits
        .iter()
        .fold(0u128, |a, c| a * 10 + u128::from(c - b'0'));
    odd == 2 * d + 1
}

/// `(m, e)` with `x = m 2^e` and `m` odd, for finite `x > 0`.
fn odd_mantissa(x: f64) -> (u64, i32) {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac + (1u64 << 52), biased - 1075)
    };
    let tz = m.trailing_zeros();
    (m >> tz, e + tz as i32)
}

fn parse_exp(s: &[u8]) -> i32 {
    let (neg, digits) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let v = digits
        .iter()
        .fold(0i32, |a, d| a * 10 + i32::from(d - b'0'));
    if neg { -v } else { v }
}

/// Appends an unsigned integer in decimal (as `to_string` writes it).
fn push_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut tmp = [0u8; 20];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&tmp[i..]);
}

/// Appends a text cell as the `csv` crate writes it with its default settings: quoted
/// (inner quotes doubled) if it holds a comma, a quote, `\r` or `\n`, as is otherwise.
fn push_text(out: &mut Vec<u8>, s: &str) {
    let b = s.as_bytes();
    if b.iter().any(|c| matches!(c, b',' | b'"' | b'\r' | b'\n')) {
        out.push(b'"');
        for c in b {
            if *c == b'"' {
                out.push(b'"');
            }
            out.push(*c);
        }
        out.push(b'"');
    } else {
        out.extend_from_slice(b);
    }
}

impl LogRow {
    /// Appends the row as one CSV line (`\n`-terminated), byte for byte what the `csv`
    /// crate writes for [`LogRow::record`]. Allocates nothing beyond `out`'s growth.
    pub fn push_csv_line(&self, out: &mut Vec<u8>) {
        let num = |out: &mut Vec<u8>, x: f64| {
            push_f64(out, x);
            out.push(b',');
        };
        let s = &self.state;
        num(out, self.t_s);
        for v in [
            &s.pose_in_world,
            &s.vel_in_world,
            &self.reference.pose_in_world,
            &self.error.e,
            &self.error.ed,
            &self.bounds.b,
            &self.bounds.bd,
            &self.control.tau_in_world,
            &self.delivered.wrench_in_body,
        ] {
            for x in v.iter() {
                num(out, *x);
            }
        }
        for x in &self.delivered.thrust_n {
            num(out, *x);
        }
        for g in &self.control.gains {
            match g {
                Some(g) => num(out, *g),
                None => out.push(b','),
            }
        }
        num(out, s.mass_kg);
        push_text(out, &self.payloads);
        out.push(b',');
        num(out, s.izz_com_kgm2);
        num(out, s.com_in_body_m[0]);
        num(out, s.com_in_body_m[1]);
        for x in self.cmd.wrench_achieved_in_body.iter() {
            num(out, *x);
        }
        out.extend_from_slice(if self.cmd.saturated { b"1," } else { b"0," });
        push_u64(out, u64::from(self.cmd.solver_failures));
        out.push(b',');
        for c in &self.control.barrier_clamped {
            out.push(if *c { b'1' } else { b'0' });
        }
        out.push(b',');
        let m = &self.measurement;
        num(out, m.t_s);
        for v in [&m.pose_in_world, &m.vel_in_world] {
            for x in v.iter() {
                num(out, *x);
            }
        }
        for x in &self.cmd.thrust_n {
            num(out, *x);
        }
        // the last cell ends the line, not a field
        let last = out.len() - 1;
        out[last] = b'\n';
    }
}

/// Writes rows as CSV with a header to any writer (the same bytes as a [`LogWriter`]).
pub fn write_csv<W: Write>(out: W, rows: &[LogRow]) -> Result<(), csv::Error> {
    let mut out = std::io::BufWriter::with_capacity(64 * 1024, out);
    let mut line = Vec::with_capacity(1024);
    push_header(&mut line);
    out.write_all(&line)?;
    for row in rows {
        line.clear();
        row.push_csv_line(&mut line);
        out.write_all(&line)?;
    }
    out.flush()?;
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
    write_csv(file, rows).map_err(|e| err(&e))?;
    std::fs::rename(&tmp, path).map_err(|e| err(&e))?;
    Ok(())
}

/// Longest wall time a [`LogWriter`] keeps written rows in memory (the clock is read at
/// every row: about 25 ns against the microseconds of formatting it, and a live run at
/// 10 rows/s gets its rows to disk within the interval too).
pub const LOG_FLUSH_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

/// Streams a log to a file as its rows are produced, so that a run killed midway leaves
/// every row up to about a second before (and at worst a truncated last line, which
/// [`read_log`] drops with a warning). The bytes are those of [`write_log`].
///
/// Each row is formatted into one reused buffer and written through a `BufWriter`; the
/// writer flushes when [`LOG_FLUSH_INTERVAL`] has passed since the last flush, on
/// [`LogWriter::flush`], and on [`LogWriter::finish`].
pub struct LogWriter {
    path: String,
    out: std::io::BufWriter<std::fs::File>,
    line: Vec<u8>,
    rows: u64,
    last_flush: std::time::Instant,
}

impl LogWriter {
    /// Creates (or truncates) the file at `path` and writes the header.
    pub fn create(path: &Path) -> Result<LogWriter, LogError> {
        let shown = path.display().to_string();
        let file = std::fs::File::create(path).map_err(|e| LogError::Write {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let mut w = LogWriter {
            path: shown,
            out: std::io::BufWriter::with_capacity(64 * 1024, file),
            line: Vec::with_capacity(1024),
            rows: 0,
            last_flush: std::time::Instant::now(),
        };
        push_header(&mut w.line);
        let header = std::mem::take(&mut w.line);
        w.write_bytes(&header)?;
        w.line = header;
        Ok(w)
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Appends one row. A row with a non-finite value is refused
    /// ([`LogError::NonFinite`]) and nothing of it is written.
    pub fn write_row(&mut self, row: &LogRow) -> Result<(), LogError> {
        if let Some(column) = row.first_non_finite() {
            return Err(LogError::NonFinite {
                path: self.path.clone(),
                row: self.rows,
                t_s: row.t_s,
                column,
            });
        }
        let mut line = std::mem::take(&mut self.line);
        line.clear();
        row.push_csv_line(&mut line);
        let r = self.write_bytes(&line);
        self.line = line;
        r?;
        self.rows += 1;
        if self.last_flush.elapsed() >= LOG_FLUSH_INTERVAL {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the buffered rows to the file (no sync), for a caller that stops early.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.out.flush().map_err(|e| self.err(e))?;
        self.last_flush = std::time::Instant::now();
        Ok(())
    }

    /// Flushes the last rows to the file. No `fsync`: flushed rows survive the process
    /// (a signal, a panic, an abort) in the operating system's cache; only a machine crash
    /// could lose them, and a sync costs a run about as much as writing its whole log.
    pub fn finish(mut self) -> Result<(), LogError> {
        self.flush()
    }

    fn write_bytes(&mut self, b: &[u8]) -> Result<(), LogError> {
        self.out.write_all(b).map_err(|e| self.err(e))
    }

    fn err(&self, e: std::io::Error) -> LogError {
        LogError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }
}

/// One row of a log read back: the documented columns, by name, so that any CSV with
/// these columns (a recorded real experiment converted to it, say) replays the same way.
/// Extra columns are ignored; `gain*`, `mass_kg` and `payloads` may be empty or absent;
/// `cmd_thr*` may be absent (logs written before they were added) and are range-checked,
/// not kept, when present.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    /// `t_s`: the tick's time (s).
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
    /// `mass_kg`: total mass with payloads (kg), empty cell as `None`.
    pub mass_kg: Option<f64>,
    /// Attached payload names (`none` or empty: no payload).
    pub payloads: Vec<String>,
}

/// What is wrong with a log file.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LogReadError {
    /// The file cannot be opened or its CSV cannot be read.
    #[error("cannot read log {path}: {reason}")]
    Read {
        /// The log file.
        path: String,
        /// The I/O or CSV error.
        reason: String,
    },
    /// The header lacks a required column.
    #[error("log {path}: missing column `{column}`")]
    MissingColumn {
        /// The log file.
        path: String,
        /// The column's name.
        column: String,
    },
    /// A cell is not a number, or is outside the column's range (`MAX_LOG_*` below).
    #[error("log {path}, line {line}: column `{column}` = {value:?} must be {what}")]
    BadValue {
        /// The log file.
        path: String,
        /// The line of the file (1-based, the header is line 1).
        line: u64,
        /// The column's name.
        column: String,
        /// The cell as written.
        value: String,
        /// What the cell must be (`a finite number`, `within [-1000, 1000] m`).
        what: String,
    },
    /// The file has a header and no row.
    #[error("log {path}: no rows")]
    Empty {
        /// The log file.
        path: String,
    },
    /// A row's `t_s` is not later than the previous row's.
    #[error("log {path}, line {line}: t_s = {t_s} is not after the previous row's {previous}")]
    TimeOrder {
        /// The log file.
        path: String,
        /// The line of the file (1-based, the header is line 1).
        line: u64,
        /// The row's time (s).
        t_s: f64,
        /// The previous row's time (s).
        previous: f64,
    },
}

/// Smallest mass a log may report (kg): delta-V divides by it.
pub const MIN_LOG_MASS_KG: f64 = 1e-6;
/// Largest mass a log may report (kg): ten of the largest payloads a scenario accepts
/// ([`crate::payload::MAX_PAYLOAD_MASS_KG`], twenty Sliders each) on the table.
pub const MAX_LOG_MASS_KG: f64 = 10.0 * crate::payload::MAX_PAYLOAD_MASS_KG;
/// Longest log (s): 7 days. Far beyond any air-bearing session (the Slider's air lasts
/// minutes) or soak test, so no real log is refused, yet it keeps a video at 30 fps of
/// the whole log under 2e7 frames, and at 7 days f64 still resolves time to 1e-10 s, far
/// below a physics step. (A fuzzed log whose `t_s` ramped to 1e300 asked for 8.7e302
/// frames.)
pub const MAX_LOG_DURATION_S: f64 = 7.0 * 24.0 * 3600.0;
/// Largest `|x|`, `|y|` of a pose, reference, error or bound (m): a thousand times the
/// 4 m table.
pub const MAX_LOG_POSITION_M: f64 = 1000.0;
/// Largest `|vx|`, `|vy|` of a velocity, velocity error or bound (m/s): the Slider glides
/// at centimetres per second; 100 m/s is far past anything on a table.
pub const MAX_LOG_SPEED_MPS: f64 = 100.0;
/// Largest `|omega|` of a rate, rate error or bound (rad/s), about 160 turns a second.
pub const MAX_LOG_RATE_RADPS: f64 = 1000.0;
/// Largest `|theta|` of an (unwrapped) heading, heading error or bound (rad): spinning at
/// [`MAX_LOG_RATE_RADPS`] for [`MAX_LOG_DURATION_S`] turns 6.05e8 rad.
pub const MAX_LOG_ANGLE_RAD: f64 = 1e9;
/// Largest thrust of one thruster (N): the Slider's valves give 0.7 N; this allows for
/// any other platform a scenario may describe with a thousand times more.
pub const MAX_LOG_THRUST_N: f64 = 1000.0;
/// The wrench columns (`tau_*`, `*_body_*`) are the controller's raw command and have no
/// physical range: a BLF near its barrier asks for 1e8 N and more (the allocator scales
/// it to what the thrusters can do, and the delivered thrusts are bounded by
/// [`MAX_LOG_THRUST_N`]), so they are only required to be finite.
const ANY_FINITE: f64 = f64::MAX;

/// A log read back.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRead {
    /// The rows, in file order.
    pub records: Vec<LogRecord>,
    /// What was tolerated (a truncated last line); callers show these (the library
    /// prints nothing).
    pub warnings: Vec<LogWarning>,
}

/// Something a log reader tolerated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LogWarning {
    /// The last line has no `\n` and is incomplete (fewer fields than the header, or
    /// a last field that is not a number): the run writing it was stopped mid-line. The
    /// line was dropped; the rows before it were read.
    #[error(
        "log {path}, line {line}: the last line is truncated ({fields} of {expected} fields{detail}), probably by a run stopped mid-write; dropped it"
    )]
    TruncatedLastLine {
        /// The log file.
        path: String,
        /// The dropped line (1-based, the header is line 1).
        line: u64,
        /// Fields the line holds.
        fields: usize,
        /// Fields of the header.
        expected: usize,
        /// `, last field "..." is not a number` when that is what gave it away.
        detail: String,
    },
}

impl LogRead {
    /// The line number of the dropped truncated last line, if one was.
    pub fn dropped_last_line(&self) -> Option<u64> {
        self.warnings
            .iter()
            .map(|w| match w {
                LogWarning::TruncatedLastLine { line, .. } => *line,
            })
            .next()
    }
}

/// Reads a log from CSV text. `path` is only used in messages.
///
/// Every value must be finite and in its physical range (`MAX_LOG_*`, `MIN_LOG_MASS_KG`,
/// listed in the README), `t_s` strictly increasing; an error names the line, column and
/// value. A last line without `\n` that is incomplete is dropped with a
/// [`LogWarning::TruncatedLastLine`]; any other bad line is an error.
pub fn read_csv(text: &str, path: &str) -> Result<LogRead, LogReadError> {
    let Some(tail) = unterminated_last_line(text) else {
        return Ok(LogRead {
            records: read_rows(text, path)?,
            warnings: Vec::new(),
        });
    };
    let line = text[..tail].bytes().filter(|b| *b == b'\n').count() as u64 + 1;
    let header = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes())
        .headers()
        .cloned()
        .map_err(|e| LogReadError::Read {
            path: path.into(),
            reason: e.to_string(),
        })?;
    let expected = header.len();
    let fields: Vec<String> = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(&text.as_bytes()[tail..])
        .records()
        .next()
        .and_then(|r| r.ok())
        .map(|r| r.iter().map(str::to_string).collect())
        .unwrap_or_default();
    let dropped = |detail: String| LogWarning::TruncatedLastLine {
        path: path.into(),
        line,
        fields: fields.len(),
        expected,
        detail,
    };
    let last_cut_short = fields.len() == expected && {
        // a numeric column of the documented format whose cell is not a number (`-` of
        // `-0.5`, an empty cell of a column that is never empty); a text or unknown last
        // column cannot tell
        let name = header.get(expected - 1).unwrap_or("").trim();
        let v = fields[expected - 1].trim();
        let optional = name == "mass_kg" || name.starts_with("gain");
        COLUMNS.contains(&name)
            && name != "payloads"
            && v.parse::<f64>().is_err()
            && !(optional && v.is_empty())
    };
    if fields.len() < expected || last_cut_short {
        let detail = if last_cut_short {
            format!(", last field {:?} is not a number", fields[expected - 1])
        } else {
            String::new()
        };
        return Ok(LogRead {
            records: read_rows(&text[..tail], path)?,
            warnings: vec![dropped(detail)],
        });
    }
    Ok(LogRead {
        records: read_rows(text, path)?,
        warnings: Vec::new(),
    })
}

/// Byte offset of the last line if it is not `\n`-terminated and not the header.
fn unterminated_last_line(text: &str) -> Option<usize> {
    if text.ends_with('\n') {
        return None;
    }
    text.rfind('\n').map(|i| i + 1)
}

/// `(lo, hi, unit)` of a column.
type Range = (f64, f64, &'static str);
const POSE: [Range; 3] = [
    (-MAX_LOG_POSITION_M, MAX_LOG_POSITION_M, "m"),
    (-MAX_LOG_POSITION_M, MAX_LOG_POSITION_M, "m"),
    (-MAX_LOG_ANGLE_RAD, MAX_LOG_ANGLE_RAD, "rad"),
];
const VEL: [Range; 3] = [
    (-MAX_LOG_SPEED_MPS, MAX_LOG_SPEED_MPS, "m/s"),
    (-MAX_LOG_SPEED_MPS, MAX_LOG_SPEED_MPS, "m/s"),
    (-MAX_LOG_RATE_RADPS, MAX_LOG_RATE_RADPS, "rad/s"),
];
const WRENCH: [Range; 3] = [
    (-ANY_FINITE, ANY_FINITE, "N"),
    (-ANY_FINITE, ANY_FINITE, "N"),
    (-ANY_FINITE, ANY_FINITE, "N m"),
];

fn read_rows(text: &str, path: &str) -> Result<Vec<LogRecord>, LogReadError> {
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
    // optional (older logs have none), checked when present
    let cmd_thr: Vec<usize> = CMD_THRUST_COLUMNS.iter().filter_map(|c| col(c)).collect();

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
        // a number within [lo, hi] (its unit for the message)
        let ranged = |i: usize, (lo, hi, unit): Range| -> Result<f64, LogReadError> {
            let v = num(i)?;
            if (lo..=hi).contains(&v) {
                Ok(v)
            } else {
                Err(LogReadError::BadValue {
                    path: path.into(),
                    line,
                    column: headers.get(i).unwrap_or("?").into(),
                    value: cell(i).into(),
                    what: format!("within [{lo}, {hi}] {unit}"),
                })
            }
        };
        let three = |c: [usize; 3], r: [Range; 3]| -> Result<[f64; 3], LogReadError> {
            Ok([
                ranged(c[0], r[0])?,
                ranged(c[1], r[1])?,
                ranged(c[2], r[2])?,
            ])
        };
        let t_s = ranged(t_col, (0.0, MAX_LOG_DURATION_S, "s"))?;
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
            thrust_n[l] = ranged(thr[l], (0.0, MAX_LOG_THRUST_N, "N"))?;
        }
        for i in &cmd_thr {
            ranged(*i, (0.0, MAX_LOG_THRUST_N, "N"))?;
        }
        let pose = three(pose, POSE)?;
        let vel = three(vel, VEL)?;
        let pose_des = three(pose_des, POSE)?;
        let e = three(e, POSE)?;
        let ed = three(ed, VEL)?;
        let b_vals = three(b, POSE.map(|(_, hi, u)| (0.0, hi, u)))?;
        let bd_vals = three(bd, VEL.map(|(_, hi, u)| (0.0, hi, u)))?;
        let tau = three(tau, WRENCH)?;
        let wrench_body = three(wb, WRENCH)?;
        let mass_kg = match mass_col {
            Some(i) if !cell(i).is_empty() => {
                Some(ranged(i, (MIN_LOG_MASS_KG, MAX_LOG_MASS_KG, "kg"))?)
            }
            _ => None,
        };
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
            pose,
            vel,
            pose_des,
            e,
            ed,
            b: b_vals,
            bd: bd_vals,
            tau,
            wrench_body,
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
pub fn read_log(path: &Path) -> Result<LogRead, LogReadError> {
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
        let rows = read_csv(&text, "t.csv").unwrap().records;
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
        // a log from before the allocator's thrusts were logged reads the same
        let n_old = COLUMNS.len() - CMD_THRUST_COLUMNS.len();
        assert_eq!(&COLUMNS[n_old..], CMD_THRUST_COLUMNS);
        let old: String = text
            .lines()
            .map(|l| l.split(',').take(n_old).collect::<Vec<_>>().join(",") + "\n")
            .collect();
        assert_eq!(read_csv(&old, "t.csv").unwrap().records, rows);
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

#[cfg(test)]
mod reader_tests {
    use super::*;

    /// A log of `n` rows, every column 0.5 but `t_s` (0, 0.1, ...), `payloads`, the
    /// unset gains; `\n` after every line.
    fn log(n: usize) -> String {
        let mut s = COLUMNS.join(",") + "\n";
        for k in 0..n {
            let row: Vec<String> = COLUMNS
                .iter()
                .map(|c| match *c {
                    "t_s" => format!("{}", k as f64 / 10.0),
                    "payloads" => "box".into(),
                    "gain4" | "gain5" | "gain6" => String::new(),
                    _ => "0.5".into(),
                })
                .collect();
            s += &row.join(",");
            s.push('\n');
        }
        s
    }

    #[test]
    fn a_last_line_cut_short_is_dropped_with_its_line_number() {
        let full = log(3);
        // header is line 1, rows are lines 2..=4; cut the last one after 10 fields
        let cut_at = full.trim_end().rfind('\n').unwrap()
            + 1
            + "0.2,0.5,0.5,0.5,0.5,0.5,0.5,0.5,0.5,0.".len();
        let text = &full[..cut_at];
        let read = read_csv(text, "t.csv").unwrap();
        assert_eq!(read.records.len(), 2);
        assert_eq!(read.records[1].t_s, 0.1);
        assert_eq!(read.dropped_last_line(), Some(4));
        assert_eq!(
            read.warnings,
            vec![LogWarning::TruncatedLastLine {
                path: "t.csv".into(),
                line: 4,
                fields: 10,
                expected: COLUMNS.len(),
                detail: String::new(),
            }]
        );
        let w = read.warnings[0].to_string();
        assert!(w.contains("line 4") && w.contains("truncated"), "{w}");
    }

    #[test]
    fn a_last_field_cut_to_a_non_number_is_dropped() {
        let full = log(2);
        // all fields there but the last one, `0.5`, cut to `-`... as a run writing `-0.5`
        let text = full.trim_end().strip_suffix("0.5").unwrap().to_string() + "-";
        let read = read_csv(&text, "t.csv").unwrap();
        assert_eq!(read.records.len(), 1);
        assert_eq!(read.dropped_last_line(), Some(3));
        assert!(
            read.warnings[0]
                .to_string()
                .contains("\"-\" is not a number")
        );
        // an empty last field, cut right after the comma, too
        let text = full.trim_end().strip_suffix("0.5").unwrap();
        assert_eq!(
            read_csv(text, "t.csv").unwrap().dropped_last_line(),
            Some(3)
        );
    }

    #[test]
    fn an_empty_optional_last_cell_is_not_a_cut() {
        // A log whose columns come in another order (a converted recording, say) with a
        // gain or the mass last: an empty cell there is a valid "unset", so a complete last
        // line without `\n` is kept whole.
        for last in ["gain6", "mass_kg"] {
            let mut cols: Vec<&str> = COLUMNS.iter().copied().filter(|c| *c != last).collect();
            cols.push(last);
            let mut text = cols.join(",") + "\n";
            for k in 0..2 {
                let row: Vec<String> = cols
                    .iter()
                    .map(|c| match *c {
                        "t_s" => format!("{}", k as f64 / 10.0),
                        "payloads" => "box".into(),
                        "gain4" | "gain5" | "gain6" | "mass_kg" => String::new(),
                        _ => "0.5".into(),
                    })
                    .collect();
                text += &row.join(",");
                text.push('\n');
            }
            let read = read_csv(text.trim_end_matches('\n'), "t.csv").unwrap();
            assert_eq!(read.records.len(), 2, "last column {last}");
            assert!(read.warnings.is_empty(), "last column {last}");
        }
    }

    #[test]
    fn payload_cells_read_as_names() {
        // `none` and an empty cell are no payload; `a+b` is two
        let full = log(3);
        let mut lines: Vec<String> = full.lines().map(str::to_string).collect();
        lines[1] = lines[1].replacen(",box,", ",none,", 1);
        lines[2] = lines[2].replacen(",box,", ",,", 1);
        lines[3] = lines[3].replacen(",box,", ",a+b,", 1);
        let read = read_csv(&(lines.join("\n") + "\n"), "t.csv").unwrap();
        let names: Vec<Vec<String>> = read.records.iter().map(|r| r.payloads.clone()).collect();
        assert_eq!(
            names,
            vec![vec![], vec![], vec!["a".to_string(), "b".to_string()]]
        );
    }

    #[test]
    fn a_complete_last_line_without_newline_is_kept() {
        let full = log(2);
        let read = read_csv(full.trim_end(), "t.csv").unwrap();
        assert_eq!(read.records.len(), 2);
        assert!(read.warnings.is_empty());
        // a cut number that still reads as one cannot be told from a whole one
        let text = full.trim_end().strip_suffix("0.5").unwrap().to_string() + "0.";
        assert_eq!(read_csv(&text, "t.csv").unwrap().records.len(), 2);
    }

    #[test]
    fn other_bad_lines_stay_errors_naming_the_line() {
        let full = log(3);
        let lines: Vec<&str> = full.lines().collect();
        // a short line that is not the last
        let short = &lines[2][..20];
        let text = format!("{}\n{}\n{short}\n{}\n", lines[0], lines[1], lines[3]);
        assert!(read_csv(&text, "t.csv").is_err());
        // the short last line, but terminated: not a run cut mid-write
        let text = format!("{}\n{}\n{short}\n", lines[0], lines[1]);
        assert!(read_csv(&text, "t.csv").is_err());
        // unterminated with all fields, but garbage in an earlier one
        let text = full.trim_end().to_string();
        let text = text
            .rsplit_once('\n')
            .map(|(a, b)| format!("{}\n{}", a, b.replacen("0.5", "zz", 1)))
            .unwrap();
        let e = read_csv(&text, "t.csv").unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("zz"), "{e}");
        // the cut line is the only row: nothing left
        let text = format!("{}\n{}", lines[0], &lines[1][..15]);
        assert!(matches!(
            read_csv(&text, "t.csv"),
            Err(LogReadError::Empty { .. })
        ));
    }

    #[test]
    fn read_log_reports_the_dropped_line_of_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        let full = log(4);
        std::fs::write(&p, &full[..full.len() - 30]).unwrap();
        let read = read_log(&p).unwrap();
        assert_eq!(read.records.len(), 3);
        assert_eq!(read.dropped_last_line(), Some(5));
        assert!(
            read.warnings[0]
                .to_string()
                .contains(&p.display().to_string())
        );
    }

    /// A two-row log with one cell of the second row replaced.
    fn with(column: &str, value: &str) -> String {
        let full = log(2);
        let mut lines: Vec<String> = full.lines().map(str::to_string).collect();
        let i = COLUMNS.iter().position(|c| *c == column).unwrap();
        let mut cells: Vec<&str> = lines[2].split(',').collect();
        cells[i] = value;
        lines[2] = cells.join(",");
        lines.join("\n") + "\n"
    }

    #[test]
    fn every_physical_column_has_a_range_named_in_the_error() {
        let cases: &[(&str, &str, &str)] = &[
            ("t_s", "1e300", "within [0, 604800] s"),
            ("t_s", "604800.5", "within [0, 604800] s"),
            ("x_m", "1000.5", "within [-1000, 1000] m"),
            ("y_m", "-1e308", "within [-1000, 1000] m"),
            ("theta_rad", "2e9", "rad"),
            ("vx_mps", "101", "within [-100, 100] m/s"),
            ("vy_mps", "-101", "m/s"),
            ("omega_radps", "1001", "within [-1000, 1000] rad/s"),
            ("x_des_m", "1e4", "m"),
            ("y_des_m", "1e4", "m"),
            ("theta_des_rad", "-2e9", "rad"),
            ("e_x_m", "1e4", "m"),
            ("e_y_m", "1e4", "m"),
            ("e_theta_rad", "2e9", "rad"),
            ("ed_x_mps", "1e3", "m/s"),
            ("ed_y_mps", "1e3", "m/s"),
            ("ed_theta_radps", "1e4", "rad/s"),
            ("b_x_m", "-0.1", "within [0, 1000] m"),
            ("b_y_m", "1e4", "within [0, 1000] m"),
            ("b_theta_rad", "2e9", "rad"),
            ("bd_x_mps", "-1", "within [0, 100] m/s"),
            ("bd_y_mps", "1e3", "m/s"),
            ("bd_theta_radps", "1e4", "rad/s"),
            ("tau_x_n", "1e309", "a finite number"),
            ("tau_y_n", "NaN", "a finite number"),
            ("tau_theta_nm", "inf", "a finite number"),
            ("fx_body_n", "-inf", "a finite number"),
            ("fy_body_n", "nan", "a finite number"),
            ("tz_body_nm", "1e400", "a finite number"),
            ("thr1", "-0.1", "within [0, 1000] N"),
            ("thr8", "1000.5", "within [0, 1000] N"),
            ("cmd_thr1", "-0.1", "within [0, 1000] N"),
            ("cmd_thr8", "nan", "a finite number"),
            ("mass_kg", "1000.5", "within [0.000001, 1000] kg"),
            ("mass_kg", "0", "kg"),
        ];
        for (column, value, what) in cases {
            let e = read_csv(&with(column, value), "t.csv").unwrap_err();
            let shown = e.to_string();
            assert_eq!(
                e,
                LogReadError::BadValue {
                    path: "t.csv".into(),
                    line: 3,
                    column: column.to_string(),
                    value: value.to_string(),
                    what: e_what(&e),
                },
                "{shown}"
            );
            assert!(shown.contains(what) && shown.contains("line 3"), "{shown}");
        }
        // the ends of each range are accepted
        for (column, value) in [
            ("t_s", "604800"),
            ("x_m", "-1000"),
            ("vx_mps", "100"),
            ("omega_radps", "-1000"),
            ("theta_rad", "1000000000"),
            ("thr3", "1000"),
            ("tau_x_n", "1000000"),
            ("mass_kg", "1000"),
            ("b_x_m", "0"),
        ] {
            read_csv(&with(column, value), "t.csv").unwrap_or_else(|e| panic!("{e}"));
        }
    }

    fn e_what(e: &LogReadError) -> String {
        match e {
            LogReadError::BadValue { what, .. } => what.clone(),
            _ => String::new(),
        }
    }

    #[test]
    fn time_must_increase_strictly() {
        let e = read_csv(&with("t_s", "0"), "t.csv").unwrap_err();
        assert_eq!(
            e,
            LogReadError::TimeOrder {
                path: "t.csv".into(),
                line: 3,
                t_s: 0.0,
                previous: 0.0
            }
        );
    }
}

#[cfg(test)]
mod writer_tests {
    use super::*;
    use crate::msg::{AllocPath, Vec3};
    use proptest::prelude::*;

    /// The writer before the streaming one: `LogRow::record` (one `String` per field,
    /// `format!("{x}")`) through the `csv` crate. The reference the new bytes must match.
    fn csv_crate_bytes(rows: &[LogRow]) -> Vec<u8> {
        let mut w = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        w.write_record(COLUMNS).unwrap();
        for row in rows {
            w.write_record(row.record()).unwrap();
        }
        w.into_inner().unwrap()
    }

    fn new_bytes(rows: &[LogRow]) -> Vec<u8> {
        let mut v = Vec::new();
        write_csv(&mut v, rows).unwrap();
        v
    }

    /// A row from 63 numbers in column order (`gain*` taken from `gains`; 0..50 the
    /// columns up to `meas_omega_radps`, 50..55 unused, 55..63 `cmd_thr1..8`), the
    /// payload text and the flags.
    fn row_of(
        x: &[f64; 63],
        gains: [Option<f64>; N_GAINS],
        payloads: &str,
        saturated: bool,
        solver_failures: u32,
        barrier_clamped: [bool; 6],
    ) -> LogRow {
        let v3 = |i: usize| Vec3::new(x[i], x[i + 1], x[i + 2]);
        let mut thrust = [0.0; N_THRUSTERS];
        thrust.copy_from_slice(&x[28..36]);
        LogRow {
            t_s: x[0],
            state: PlantState {
                t_s: x[0],
                pose_in_world: v3(1),
                vel_in_world: v3(4),
                mass_kg: x[36],
                izz_com_kgm2: x[37],
                com_in_body_m: [x[38], x[39]],
            },
            reference: Reference {
                t_s: x[0],
                pose_in_world: v3(7),
                vel_in_world: Vec3::zeros(),
                acc_in_world: Vec3::zeros(),
            },
            measurement: Measurement {
                t_s: x[43],
                pose_in_world: v3(44),
                vel_in_world: v3(47),
            },
            error: TrackingError {
                e: v3(10),
                ed: v3(13),
            },
            bounds: BoundsNow {
                b: v3(16),
                b_dot: Vec3::zeros(),
                bd: v3(19),
                bd_dot: Vec3::zeros(),
            },
            control: ControlOutput {
                tau_in_world: v3(22),
                gains,
                barrier_clamped,
            },
            cmd: ThrustCmd {
                thrust_n: std::array::from_fn(|l| x[55 + l]),
                wrench_achieved_in_body: v3(40),
                saturated,
                path: AllocPath::ActiveSet,
                solver_failures,
            },
            delivered: Delivered {
                thrust_n: thrust,
                wrench_in_body: v3(25),
            },
            payloads: payloads.into(),
        }
    }

    #[test]
    fn a_row_written_out_by_hand() {
        let mut x = [0.0; 63];
        for (i, v) in x.iter_mut().enumerate() {
            *v = i as f64 + 0.5;
        }
        x[0] = 12.34;
        x[1] = 1.0; // `1`, not `1.0`
        x[2] = -0.0; // `-0`
        x[3] = 1e-7; // `0.0000001`, not `1e-7`
        x[4] = 1.5e16; // `15000000000000000`, not `1.5e16`
        x[5] = 0.1 + 0.2; // shortest round trip
        x[6] = -2.5e-5;
        x[36] = 5.2;
        let gains = [Some(3.0), None, Some(0.25), None, None, Some(1e-3)];
        let row = row_of(
            &x,
            gains,
            "box+disk",
            true,
            3,
            [true, false, false, true, false, true],
        );
        let expected = "12.34,1,-0,0.0000001,15000000000000000,0.30000000000000004,-0.000025,\
            7.5,8.5,9.5,10.5,11.5,12.5,13.5,14.5,15.5,16.5,17.5,18.5,19.5,20.5,21.5,22.5,\
            23.5,24.5,25.5,26.5,27.5,28.5,29.5,30.5,31.5,32.5,33.5,34.5,35.5,\
            3,,0.25,,,0.001,5.2,box+disk,37.5,38.5,39.5,40.5,41.5,42.5,1,3,100101,\
            43.5,44.5,45.5,46.5,47.5,48.5,49.5,55.5,56.5,57.5,58.5,59.5,60.5,61.5,62.5\n";
        let mut line = Vec::new();
        row.push_csv_line(&mut line);
        assert_eq!(String::from_utf8(line).unwrap(), expected);
        let text = String::from_utf8(new_bytes(std::slice::from_ref(&row))).unwrap();
        assert_eq!(text, format!("{}\n{expected}", COLUMNS.join(",")));
        assert_eq!(
            new_bytes(std::slice::from_ref(&row)),
            csv_crate_bytes(&[row])
        );
    }

    #[test]
    fn payload_names_needing_quotes_are_quoted_like_the_csv_crate() {
        let x = [0.5; 63];
        for name in ["a,b", "say \"hi\"", "cr\rlf\n", "none", "", "plain+x"] {
            let row = row_of(&x, [None; N_GAINS], name, false, 0, [false; 6]);
            assert_eq!(
                new_bytes(std::slice::from_ref(&row)),
                csv_crate_bytes(&[row]),
                "{name:?}"
            );
        }
        let mut line = Vec::new();
        row_of(&x, [None; N_GAINS], "a,\"b\"", false, 0, [false; 6]).push_csv_line(&mut line);
        let line = String::from_utf8(line).unwrap();
        assert!(line.contains(",0.5,\"a,\"\"b\"\"\",0.5,"), "{line}");
    }

    #[test]
    fn extreme_and_special_floats_match_display() {
        let cases = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            5e-324,
            -5e-324,
            2.2250738585072014e-308,
            1e-300,
            1e300,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            1e-7,
            1e-6,
            1e-5,
            1e15,
            1e16,
            1e17,
            1e21,
            123456789012345680.0,
            // exact ties between two shortest candidates: `{}` rounds them up
            2.9802322387695313e-8,
            17687044323202482.0,
            0.1,
            1.0 / 3.0,
            9007199254740993.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for x in cases {
            let mut b = Vec::new();
            push_f64(&mut b, x);
            assert_eq!(String::from_utf8(b).unwrap(), format!("{x}"), "{x:e}");
        }
        // the written text of a huge and a tiny value, by hand
        let mut b = Vec::new();
        push_f64(&mut b, 1e300);
        assert_eq!(b.len(), 301);
        assert!(b[0] == b'1' && b[1..].iter().all(|c| *c == b'0'));
        b.clear();
        push_f64(&mut b, 5e-324);
        assert_eq!(b.len(), 2 + 323 + 1);
        assert!(b.starts_with(b"0.000") && b.ends_with(b"05"));
    }

    #[test]
    fn every_exponent_matches_display() {
        // one value per binary exponent, plus its neighbours, deterministic
        let mut b = Vec::new();
        for e in 0..2047u64 {
            for m in [
                0u64,
                1,
                0x8_0000_0000_0000 - 1,
                0xF_FFFF_FFFF_FFFF,
                0x1234_5678_9ABC,
            ] {
                let x = f64::from_bits((e << 52) | m);
                b.clear();
                push_f64(&mut b, x);
                assert_eq!(std::str::from_utf8(&b).unwrap(), format!("{x}"));
            }
        }
    }

    #[test]
    fn first_non_finite_names_each_column() {
        let x = [0.5; 63];
        let gains = [Some(1.0); N_GAINS];
        let good = row_of(&x, gains, "box", false, 0, [false; 6]);
        assert_eq!(good.first_non_finite(), None);
        // every numeric column in turn, each non-finite kind
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (k, name) in good.numbers().iter().map(|(n, _)| *n).enumerate() {
                let mut r = good.clone();
                // set the k-th number through the same order `numbers` lists them
                set_number(&mut r, k, bad);
                assert_eq!(r.first_non_finite(), Some(name), "{name} = {bad}");
            }
        }
        // huge but finite values are finite
        let mut r = good.clone();
        r.state.pose_in_world.x = f64::MAX;
        r.delivered.thrust_n[7] = -f64::MAX;
        assert_eq!(r.first_non_finite(), None);
    }

    /// Sets the `k`-th value of `LogRow::numbers` (all gains set).
    fn set_number(r: &mut LogRow, k: usize, v: f64) {
        let s = &mut r.state;
        let mut slots: Vec<&mut f64> = vec![&mut r.t_s];
        slots.extend(s.pose_in_world.iter_mut());
        slots.extend(s.vel_in_world.iter_mut());
        slots.extend(r.reference.pose_in_world.iter_mut());
        slots.extend(r.error.e.iter_mut());
        slots.extend(r.error.ed.iter_mut());
        slots.extend(r.bounds.b.iter_mut());
        slots.extend(r.bounds.bd.iter_mut());
        slots.extend(r.control.tau_in_world.iter_mut());
        slots.extend(r.delivered.wrench_in_body.iter_mut());
        slots.extend(r.delivered.thrust_n.iter_mut());
        slots.extend(r.control.gains.iter_mut().map(|g| g.as_mut().unwrap()));
        slots.push(&mut s.mass_kg);
        slots.push(&mut s.izz_com_kgm2);
        let [cx, cy] = &mut s.com_in_body_m;
        slots.push(cx);
        slots.push(cy);
        slots.extend(r.cmd.wrench_achieved_in_body.iter_mut());
        slots.push(&mut r.measurement.t_s);
        slots.extend(r.measurement.pose_in_world.iter_mut());
        slots.extend(r.measurement.vel_in_world.iter_mut());
        slots.extend(r.cmd.thrust_n.iter_mut());
        *slots[k] = v;
    }

    #[test]
    fn exact_ties_round_up_like_display() {
        // x = (D + 1/2) 10^k for k = e + 1, x = m 2^e with m odd: every such value with a
        // 53-bit mantissa, for each k that allows one, a few m per k
        let mut b = Vec::new();
        let mut ties = 0;
        for k in -27i32..=22 {
            for j in 0..2000u64 {
                let m: u64 = if k >= 0 {
                    // an odd multiple of 5^k below 2^53
                    let p = 5u64.pow(k as u32);
                    let top = (1u64 << 53) / p;
                    if top == 0 {
                        continue;
                    }
                    let q = (top.wrapping_sub(1 + 2 * j)) | 1;
                    if q == 0 || q > top {
                        continue;
                    }
                    q * p
                } else {
                    ((1u64 << 53) - 1 - 2 * j * 7919) | 1
                };
                let x = m as f64 * 2f64.powi(k - 1);
                assert_eq!(x / 2f64.powi(k - 1), m as f64);
                b.clear();
                push_f64(&mut b, x);
                let shown = format!("{x}");
                // count the ties zmij alone breaks the other way (its digits differ from
                // those of `{:e}`)
                let sig = |t: &str| -> String {
                    let t = t.split('e').next().unwrap();
                    t.chars().filter(char::is_ascii_digit).collect::<String>()
                };
                if sig(zmij::Buffer::new().format(x)).trim_start_matches('0')
                    != sig(&format!("{x:e}")).trim_start_matches('0')
                {
                    ties += 1;
                }
                assert_eq!(std::str::from_utf8(&b).unwrap(), shown, "m = {m}, k = {k}");
            }
        }
        assert!(ties > 100, "{ties} ties where zmij differs");
    }

    /// Ties below 1, written `0.ddd` (the slow path, with one to four leading zeros):
    /// `x = m 2^e` for odd `m` has `-e` fraction digits, the last a 5, and where its
    /// shortest form has one digit fewer it is a tie between two neighbours
    /// (`0.50000762939453125 = 65537 2^-17` is `...5312` by zmij, `...5313` by `{}`). From
    /// 0.5, 0.0625, 0.001 and 0.0001 on.
    #[test]
    fn exact_ties_below_one_round_up_like_display() {
        let mut b = Vec::new();
        let mut ties = 0;
        for (e, m0) in [(-17, 65537u64), (-18, 16385), (-20, 1049), (-21, 211)] {
            let before = ties;
            for j in 0..1000 {
                let m = m0 + 2 * j;
                let x = m as f64 * 2f64.powi(e);
                assert!(x < 1.0 && x > 1e-5);
                b.clear();
                push_f64(&mut b, x);
                let shown = format!("{x}");
                assert_eq!(std::str::from_utf8(&b).unwrap(), shown, "m = {m}, e = {e}");
                ties += usize::from(zmij::Buffer::new().format(x) != shown);
            }
            // (Python's repr, another shortest-digits implementation, finds hundreds of
            // ties in each of these ranges)
            assert!(ties - before >= 50, "e = {e}: {} ties", ties - before);
        }
        b.clear();
        push_f64(&mut b, 65537.0 * 2f64.powi(-17)); // 0.50000762939453125 exactly
        assert_eq!(b, b"0.5000076293945313");
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            // any bit pattern: subnormals, huge, tiny, NaN, infinities
            any::<u64>().prop_map(f64::from_bits),
            // the sizes a run writes
            -1e3..1e3f64,
            -1.0..1.0f64,
            Just(0.0),
            Just(-0.0),
            Just(5e-324),
            Just(1e-300),
            Just(1e300),
            Just(-1e300),
            // integers and short decimals (`1`, `0.5`, `100`)
            (-100_000i64..100_000).prop_map(|i| i as f64),
            (-100_000i64..100_000).prop_map(|i| i as f64 / 100.0),
        ]
    }

    fn any_row() -> impl Strategy<Value = LogRow> {
        (
            proptest::collection::vec(any_f64(), 63),
            proptest::array::uniform6(proptest::option::of(any_f64())),
            "[a-z+, \"\r\n]{0,12}",
            any::<bool>(),
            any::<u32>(),
            proptest::array::uniform6(any::<bool>()),
        )
            .prop_map(|(x, gains, p, sat, fails, clamped)| {
                let mut a = [0.0; 63];
                a.copy_from_slice(&x);
                row_of(&a, gains, &p, sat, fails, clamped)
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        #[test]
        fn new_writer_bytes_equal_the_csv_crate_writer(
            rows in proptest::collection::vec(any_row(), 0..4)
        ) {
            let (new, old) = (new_bytes(&rows), csv_crate_bytes(&rows));
            prop_assert_eq!(String::from_utf8_lossy(&new), String::from_utf8_lossy(&old));
        }

        #[test]
        fn push_f64_equals_display(x in any_f64()) {
            let mut b = Vec::new();
            push_f64(&mut b, x);
            prop_assert_eq!(String::from_utf8(b).unwrap(), format!("{x}"));
        }
    }

    fn finite_rows(n: usize) -> Vec<LogRow> {
        (0..n)
            .map(|k| {
                let mut x = [0.0; 63];
                for (i, v) in x.iter_mut().enumerate() {
                    // in every column's range, thrusts and bounds not negative
                    *v = ((k * 63 + i) % 97) as f64 * 0.013;
                }
                x[0] = k as f64 * 0.01;
                x[36] = 4.5;
                let g = if k % 2 == 0 { Some(k as f64) } else { None };
                row_of(
                    &x,
                    [g; N_GAINS],
                    "box",
                    k % 3 == 0,
                    k as u32,
                    [k % 2 == 1; 6],
                )
            })
            .collect()
    }

    #[test]
    fn streamed_log_is_the_written_log() {
        let dir = tempfile::tempdir().unwrap();
        let rows = finite_rows(300);
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        write_log(&a, &rows).unwrap();
        let mut w = LogWriter::create(&b).unwrap();
        for r in &rows {
            w.write_row(r).unwrap();
        }
        assert_eq!(w.rows(), 300);
        w.finish().unwrap();
        let (a, b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(a, b);
        assert_eq!(a, csv_crate_bytes(&rows));
        // and it reads back
        let text = String::from_utf8(b).unwrap();
        let back = read_csv(&text, "b.csv").unwrap().records;
        assert_eq!(back.len(), 300);
        assert_eq!(back[299].t_s, 2.99);
    }

    #[test]
    fn a_write_error_at_finish_is_reported() {
        // /dev/full takes the header and the rows into the writer's buffer and refuses
        // them when they are flushed: finish must say so rather than drop the error
        let mut w = LogWriter::create(Path::new("/dev/full")).unwrap();
        w.write_row(&finite_rows(1)[0]).unwrap();
        let e = w.finish().unwrap_err();
        assert!(e.to_string().contains("/dev/full"), "{e}");
    }

    #[test]
    fn rows_reach_the_file_once_the_flush_interval_has_passed() {
        // /dev/full refuses whatever is flushed: a row written within LOG_FLUSH_INTERVAL of
        // the last flush stays in the buffer (Ok), the first row after it is flushed with
        // it (the error)
        let rows = finite_rows(2);
        let mut w = LogWriter::create(Path::new("/dev/full")).unwrap();
        w.write_row(&rows[0]).unwrap();
        std::thread::sleep(LOG_FLUSH_INTERVAL + std::time::Duration::from_millis(50));
        let e = w.write_row(&rows[1]).unwrap_err();
        assert!(e.to_string().contains("/dev/full"), "{e}");
    }

    #[test]
    fn flush_makes_the_rows_so_far_readable() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        let rows = finite_rows(5);
        let mut w = LogWriter::create(&p).unwrap();
        for r in &rows[..3] {
            w.write_row(r).unwrap();
        }
        w.flush().unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 4); // header + 3 rows
        assert_eq!(text.as_bytes(), &csv_crate_bytes(&rows[..3])[..]);
        drop(w);
    }

    #[test]
    fn non_finite_rows_never_reach_the_log() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.csv");
        let mut rows = finite_rows(3);
        rows[1].control.tau_in_world.y = f64::NAN;
        rows[2].delivered.thrust_n[4] = f64::INFINITY;
        let mut w = LogWriter::create(&p).unwrap();
        w.write_row(&rows[0]).unwrap();
        let e = w.write_row(&rows[1]).unwrap_err();
        assert!(
            matches!(
                e,
                LogError::NonFinite {
                    row: 1,
                    column: "tau_y_n",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("tau_y_n"), "{e}");
        let e = w.write_row(&rows[2]).unwrap_err();
        assert!(
            matches!(
                e,
                LogError::NonFinite {
                    row: 1,
                    column: "thr5",
                    ..
                }
            ),
            "{e}"
        );
        w.finish().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), csv_crate_bytes(&rows[..1]));
        // `write_csv` keeps writing what it is given as `{}` does (`NaN`, `inf`): the run
        // loop is what stops a non-finite tick before it is logged
        assert_eq!(new_bytes(&rows), csv_crate_bytes(&rows));
        let text = String::from_utf8(new_bytes(&rows)).unwrap();
        assert!(text.contains(",NaN,") && text.contains(",inf,"));
    }
}
