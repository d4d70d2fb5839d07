//! CSV/TSV recordings (MATLAB or Simulink exports, motion-capture exports) into the same
//! [`Recording`] a bag gives: one row per data line, every column of a line belonging to
//! that row. Columns are named by the map's `[csv]` table; lengths and angles are scaled
//! by `[units]`. A missing column is an error naming it; a line with an empty or
//! non-finite pose cell (a marker occluded) is dropped with a warning naming its line; a
//! cell that is not a number is an error naming line and column.

use std::path::Path;

use slider_core::msg::N_THRUSTERS;

use crate::import::{ImportError, ImportWarning, PoseSample, Recording, Sample};
use crate::map::{ImportMap, MapError};

/// Reads a CSV/TSV recording.
pub fn decode_csv(path: &Path, map: &ImportMap) -> Result<Recording, ImportError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| ImportError::Csv {
        path: shown.clone(),
        line: 0,
        reason: e.to_string(),
    })?;
    decode_csv_bytes(&bytes, &shown, map.delimiter(path), map)
}

/// Reads CSV text (`shown` names it in messages).
pub fn decode_csv_bytes(
    bytes: &[u8],
    shown: &str,
    delimiter: u8,
    map: &ImportMap,
) -> Result<Recording, ImportError> {
    let c = &map.csv;
    let inv = |error| MapError::Invalid {
        path: "<map>".into(),
        error,
    };
    let length_m = map.units.length_m().map_err(inv)?;
    let angle_rad = map.units.angle_rad().map_err(inv)?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .from_reader(bytes);
    let mut records = rdr.records();
    let bad = |line: u64, reason: String| ImportError::Csv {
        path: shown.into(),
        line,
        reason,
    };
    let mut next = || -> Result<Option<csv::StringRecord>, ImportError> {
        match records.next() {
            None => Ok(None),
            Some(Ok(r)) => Ok(Some(r)),
            Some(Err(e)) => {
                let line = e.position().map(|p| p.line()).unwrap_or(0);
                Err(bad(line, e.to_string()))
            }
        }
    };
    for _ in 0..c.skip_lines {
        next()?;
    }
    let Some(header) = next()? else {
        return Err(bad(1, "no header line".into()));
    };
    let names: Vec<String> = header.iter().map(|h| h.trim().to_string()).collect();
    let col = |name: &str| -> Result<usize, ImportError> {
        names
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| ImportError::MissingColumn {
                path: shown.into(),
                column: name.into(),
                header: names.join(","),
            })
    };
    let opt_cols = |v: &Option<Vec<String>>| -> Result<Option<Vec<usize>>, ImportError> {
        v.as_ref()
            .map(|v| v.iter().map(|n| col(n)).collect())
            .transpose()
    };
    let t_col = col(&c.time)?;
    let pose_cols = [col(&c.x)?, col(&c.y)?, col(&c.theta)?];
    let ref_cols = match (&c.x_des, &c.y_des, &c.theta_des) {
        (Some(x), Some(y), Some(t)) => Some([col(x)?, col(y)?, col(t)?]),
        _ => None,
    };
    let thrust_cols = opt_cols(&c.thrust_cmd)?;
    let valve_cols = opt_cols(&c.valves)?;
    let wrench_cols = opt_cols(&c.wrench_cmd)?;
    for _ in 0..c.skip_after_header {
        next()?;
    }
    let mut rec = Recording {
        row_source: shown.into(),
        ..Recording::default()
    };
    rec.sources.insert(
        "measured",
        format!("{shown} columns {}, {}, {}", c.x, c.y, c.theta),
    );
    let mut reference = Vec::new();
    let mut thrust = Vec::new();
    let mut valves = Vec::new();
    let mut wrench = Vec::new();
    let mut dropped = (0usize, 0usize);
    while let Some(r) = next()? {
        let line = r.position().map(|p| p.line()).unwrap_or(0);
        if r.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        // a number, `None` for an empty or non-finite cell, an error for text
        let num = |i: usize| -> Result<Option<f64>, ImportError> {
            let s = r.get(i).unwrap_or("").trim();
            if s.is_empty() {
                return Ok(None);
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                Ok(_) => Ok(None),
                Err(_) => Err(bad(
                    line,
                    format!("column `{}` = {s:?} is not a number", names[i]),
                )),
            }
        };
        let t = num(t_col)?;
        let p = [num(pose_cols[0])?, num(pose_cols[1])?, num(pose_cols[2])?];
        let (Some(t), [Some(x), Some(y), Some(th)]) = (t, p) else {
            if dropped.0 == 0 {
                dropped.1 = line as usize;
            }
            dropped.0 += 1;
            continue;
        };
        let t_s = match c.frame_rate_hz {
            Some(hz) => t / hz,
            None => t,
        };
        if t_s.abs() > 1e9 {
            return Err(bad(line, format!("time {t_s} s is beyond 1e9 s")));
        }
        let t_ns = (t_s * 1e9).round() as i64;
        let key = line as i64;
        let index = line as usize;
        let pose = PoseSample {
            pose: [x * length_m, y * length_m, th * angle_rad],
            vel: None,
        };
        if pose.pose[0].abs() > 1000.0 || pose.pose[1].abs() > 1000.0 {
            return Err(bad(
                line,
                format!(
                    "position ({}, {}) m is beyond 1000 m; a length unit? see [units]",
                    pose.pose[0], pose.pose[1]
                ),
            ));
        }
        rec.rows.push(Sample {
            t_ns,
            key,
            index,
            v: pose,
        });
        let sample = |v| Sample {
            t_ns,
            key,
            index,
            v,
        };
        if let Some(rc) = ref_cols
            && let [Some(a), Some(b), Some(d)] = [num(rc[0])?, num(rc[1])?, num(rc[2])?]
        {
            reference.push(sample([a * length_m, b * length_m, d * angle_rad]));
        }
        if let Some(tc) = &thrust_cols {
            let mut v = [0.0; N_THRUSTERS];
            let mut ok = true;
            for l in 0..N_THRUSTERS {
                match num(tc[l])? {
                    Some(x) if (0.0..=1000.0).contains(&x) => v[l] = x,
                    Some(x) => {
                        return Err(bad(
                            line,
                            format!(
                                "column `{}` = {x} must be a thrust in [0, 1000] N",
                                names[tc[l]]
                            ),
                        ));
                    }
                    None => ok = false,
                }
            }
            if ok {
                thrust.push(Sample {
                    t_ns,
                    key,
                    index,
                    v,
                });
            }
        }
        if let Some(vc) = &valve_cols {
            let mut v = [false; N_THRUSTERS];
            for l in 0..N_THRUSTERS {
                v[l] = num(vc[l])?.unwrap_or(0.0) != 0.0;
            }
            valves.push(Sample {
                t_ns,
                key,
                index,
                v,
            });
        }
        if let Some(wc) = &wrench_cols
            && let [Some(a), Some(b), Some(d)] = [num(wc[0])?, num(wc[1])?, num(wc[2])?]
        {
            wrench.push(Sample {
                t_ns,
                key,
                index,
                v: [a, b, d],
            });
        }
    }
    if dropped.0 > 0 {
        rec.warnings.push(ImportWarning::Dropped {
            source_name: shown.into(),
            reason: "empty or non-finite time or pose cell (line number)",
            count: dropped.0,
            first_index: dropped.1,
        });
    }
    if ref_cols.is_some() {
        rec.sources.insert("reference", format!("{shown} columns"));
        rec.reference = Some(reference);
    }
    if thrust_cols.is_some() {
        rec.sources.insert("thrust_cmd", format!("{shown} columns"));
        rec.thrust_cmd = Some(thrust);
    }
    if valve_cols.is_some() {
        rec.sources.insert("valves", format!("{shown} columns"));
        rec.valves = Some(valves);
    }
    if wrench_cols.is_some() {
        rec.sources.insert("wrench_cmd", format!("{shown} columns"));
        rec.wrench_cmd = Some(wrench);
    }
    Ok(rec)
}
