//! What `identify` writes: `identified.toml` (the `[parameters]` table, the
//! unidentifiable ones, the correlation matrix, residual RMS before and after, the fit's
//! facts), `residuals.png`/`.svg` (per state, measured minus replayed before and after,
//! in slider-doc's figure style) and `scenario.toml`, the recording's scenario with the
//! fitted values written into its keys (platform mass and inertia,
//! `[actuators] thrust_factors` and delays, `[measurement] latency_s`,
//! `[disturbances]` biases and tilt, a centre-of-mass offset as the ballast payload
//! attached from t = 0), checked to build before it is written. Limits: the twin rounds
//! valve delays to physics steps when it runs the file.

use std::path::Path;

use slider_core::scenario::Scenario;
use slider_doc::plot::{Figure, Item, Panel, padded, write_figure};
use toml::Value as V;

use crate::IdentError;
use crate::fit::Identification;
use crate::params::{Param, Values};
use crate::recording::{COM_BALLAST, Recording};
use crate::replay::mass_model;
use crate::write_file;

/// A float for TOML: finite by construction here (non-finite values become 0 with the
/// caller having refused them earlier).
fn fv(x: f64) -> V {
    V::Float(if x.is_finite() { x } else { 0.0 })
}

fn inline(t: toml::Table) -> String {
    let mut s = String::from("{ ");
    let parts: Vec<String> = t.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    s.push_str(&parts.join(", "));
    s.push_str(" }");
    s
}

/// The text of `identified.toml`.
pub fn identified_toml(id: &Identification, rec: &Recording) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "# slider-twin identify {}: multiple shooting over {} windows of {} s, Levenberg-Marquardt\n",
        rec.dir.display(),
        id.windows.len(),
        id.window_s
    ));
    out.push_str("# value = fitted value; std_error = sqrt of the diagonal of sigma^2 (J^T J)^-1 (window states eliminated)\n\n[parameters]\n");
    for e in &id.estimates {
        let mut t = toml::Table::new();
        t.insert("value".into(), fv(e.value));
        t.insert("std_error".into(), fv(e.std_error));
        t.insert("nominal".into(), fv(e.nominal));
        out.push_str(&format!("{} = {}\n", e.param.name(), inline(t)));
    }
    if !id.unidentifiable.is_empty() {
        out.push_str("\n# Not identifiable from this recording: held at their nominal values, not fitted.\n[unidentifiable]\n");
        for (p, nom) in &id.unidentifiable {
            let mut t = toml::Table::new();
            t.insert("held_at".into(), fv(*nom));
            out.push_str(&format!("{} = {}\n", p.name(), inline(t)));
        }
        out.push_str("\n# Directions of the normalised parameters the recording cannot see (singular value / largest, components)\n");
        for nd in &id.null_directions {
            out.push_str("[[unidentifiable_directions]]\n");
            out.push_str(&format!(
                "singular_value_ratio = {}\n",
                fv(nd.singular_value_ratio)
            ));
            let comps: Vec<String> = nd
                .components
                .iter()
                .map(|(p, c)| format!("{} = {}", p.name(), fv(*c)))
                .collect();
            out.push_str(&format!("components = {{ {} }}\n", comps.join(", ")));
        }
    }
    out.push_str("\n[correlation]\n");
    let names: Vec<V> = id
        .estimates
        .iter()
        .map(|e| V::String(e.param.name()))
        .collect();
    out.push_str(&format!("names = {}\n", V::Array(names)));
    out.push_str("matrix = [\n");
    for row in &id.correlation {
        out.push_str(&format!(
            "  {},\n",
            V::Array(row.iter().map(|c| fv(*c)).collect())
        ));
    }
    out.push_str(
        "]\n\n[residual]\n# RMS of measured minus replayed pose over every row (m, m, rad)\n",
    );
    for (name, r) in [("rms_before", id.rms_before), ("rms_after", id.rms_after)] {
        let mut t = toml::Table::new();
        t.insert("x_m".into(), fv(r[0]));
        t.insert("y_m".into(), fv(r[1]));
        t.insert("theta_rad".into(), fv(r[2]));
        out.push_str(&format!("{name} = {}\n", inline(t)));
    }
    out.push_str("\n[fit]\n");
    out.push_str(&format!(
        "rows = {}\nwindows = {}\nwindow_s = {}\n",
        rec.len(),
        id.windows.len(),
        fv(id.window_s)
    ));
    out.push_str(&format!(
        "termination = {:?}\nevaluations = {}\n",
        id.termination, id.evaluations
    ));
    let asked: Vec<V> = id.asked.iter().map(|p| V::String(p.name())).collect();
    out.push_str(&format!("asked = {}\n", V::Array(asked)));
    out.push_str(&format!(
        "singular_values = {}\n",
        V::Array(id.singular_values.iter().map(|s| fv(*s)).collect())
    ));
    out
}

/// The residual figure (before and after, per state).
pub fn residual_figure(id: &Identification, rec: &Recording) -> Figure {
    let t = &rec.t_s;
    let (t0, t1) = (t[0], *t.last().unwrap_or(&t[0]));
    let x_range = if t1 > t0 { (t0, t1) } else { (t0, t0 + 1.0) };
    let titles = [
        ("x residual", "x (mm)", 1e3),
        ("y residual", "y (mm)", 1e3),
        ("heading residual", "theta (mrad)", 1e3),
    ];
    let panels = titles
        .iter()
        .enumerate()
        .map(|(i, (title, unit, k))| {
            let pts = |rows: &[[f64; 3]]| -> Vec<(f64, f64)> {
                rows.iter().zip(t).map(|(r, t)| (*t, r[i] * k)).collect()
            };
            let before = pts(&id.residual_before);
            let after = pts(&id.residual_after);
            let (mut lo, mut hi) = (0.0f64, 0.0f64);
            for (_, y) in before.iter().chain(&after) {
                lo = lo.min(*y);
                hi = hi.max(*y);
            }
            if hi - lo < 1e-9 {
                hi = lo + 1.0;
            }
            Panel::time_series(
                (*title).into(),
                (*unit).into(),
                x_range,
                padded(lo, hi, 0.05),
                false,
                vec![
                    Item::Line {
                        points: before,
                        colour: (150, 150, 150),
                        width: 1,
                        dashed: false,
                        label: Some("nominal".into()),
                    },
                    Item::Line {
                        points: after,
                        colour: (31, 119, 180),
                        width: 1,
                        dashed: false,
                        label: Some("fitted".into()),
                    },
                ],
            )
        })
        .collect();
    Figure {
        title: "Measured minus replayed pose, nominal and fitted parameters".into(),
        width: 1200,
        height: 900,
        cols: 1,
        panels,
    }
}

fn table_mut<'a>(root: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    if !matches!(root.get(key), Some(V::Table(_))) {
        root.insert(key.into(), V::Table(toml::Table::new()));
    }
    match root.get_mut(key) {
        Some(V::Table(t)) => t,
        _ => unreachable!("inserted above"),
    }
}

/// The recording's scenario with `values` written in (module doc), as TOML text.
pub fn fitted_scenario_toml(
    s: &Scenario,
    values: &Values,
    asked: &[Param],
) -> Result<String, IdentError> {
    let mut root: toml::Table =
        toml::from_str(&s.resolved_toml()).map_err(|e| IdentError::Model {
            what: e.to_string(),
        })?;
    let touched = |p: &dyn Fn(&Param) -> bool| asked.iter().any(p);
    let (platform, payloads) = mass_model(s, values)?;
    {
        let pt = table_mut(&mut root, "platform");
        pt.insert("mass_kg".into(), fv(platform.mass_kg));
        pt.insert("izz_kgm2".into(), fv(platform.izz_kgm2));
    }
    if values.with_com {
        let arr: Vec<V> = payloads
            .iter()
            .map(|p| V::try_from(p_table(p)).unwrap_or(V::Table(toml::Table::new())))
            .collect();
        root.insert("payloads".into(), V::Array(arr));
        let mut events: Vec<V> = match root.remove("events") {
            Some(V::Array(a)) => a,
            _ => Vec::new(),
        };
        let mut ev = toml::Table::new();
        ev.insert("payload".into(), V::String(COM_BALLAST.into()));
        ev.insert("attach_s".into(), fv(0.0));
        if !events
            .iter()
            .any(|e| e.get("payload").and_then(|p| p.as_str()) == Some(COM_BALLAST))
        {
            events.push(V::Table(ev));
        }
        root.insert("events".into(), V::Array(events));
    }
    if touched(&|p| {
        matches!(
            p,
            Param::ThrustFactor(_) | Param::OpenDelayS | Param::CloseDelayS
        )
    }) {
        let at = table_mut(&mut root, "actuators");
        at.insert(
            "thrust_factors".into(),
            V::Array(values.thrust_factors.iter().map(|f| fv(*f)).collect()),
        );
        at.remove("thrust_scatter_rel_std");
        at.insert("open_delay_s".into(), fv(values.open_delay_s));
        at.insert("close_delay_s".into(), fv(values.close_delay_s));
    }
    if touched(&|p| *p == Param::LatencyS) {
        table_mut(&mut root, "measurement").insert("latency_s".into(), fv(values.latency_s));
    }
    if touched(&|p| {
        matches!(
            p,
            Param::ForceBiasXN
                | Param::ForceBiasYN
                | Param::TorqueBiasNm
                | Param::TiltXRad
                | Param::TiltYRad
        )
    }) {
        let dt = table_mut(&mut root, "disturbances");
        dt.insert(
            "force_bias_in_body_n".into(),
            V::Array(values.force_bias_in_body_n.iter().map(|f| fv(*f)).collect()),
        );
        dt.insert("torque_bias_nm".into(), fv(values.torque_bias_nm));
        dt.insert(
            "tilt_rad".into(),
            V::Array(values.tilt_rad.iter().map(|f| fv(*f)).collect()),
        );
    }
    toml::to_string(&root).map_err(|e| IdentError::Model {
        what: e.to_string(),
    })
}

fn p_table(p: &slider_core::payload::PayloadSpec) -> toml::Table {
    use slider_core::payload::PayloadShape;
    let mut t = toml::Table::new();
    t.insert("name".into(), V::String(p.name.clone()));
    t.insert("mass_kg".into(), fv(p.mass_kg));
    let mut shape = toml::Table::new();
    match p.shape {
        PayloadShape::Box { size_m } => {
            shape.insert("kind".into(), V::String("box".into()));
            shape.insert(
                "size_m".into(),
                V::Array(vec![fv(size_m[0]), fv(size_m[1])]),
            );
        }
        PayloadShape::Disk { radius_m } => {
            shape.insert("kind".into(), V::String("disk".into()));
            shape.insert("radius_m".into(), fv(radius_m));
        }
    }
    t.insert("shape".into(), V::Table(shape));
    t.insert(
        "position_in_body_m".into(),
        V::Array(vec![
            fv(p.position_in_body_m[0]),
            fv(p.position_in_body_m[1]),
        ]),
    );
    t.insert("angle_rad".into(), fv(p.angle_rad));
    t
}

/// Writes `identified.toml`, the residual figure and `scenario.toml` into `out`; the
/// scenario is built (every stage) before it is written.
pub fn write_outputs(id: &Identification, rec: &Recording, out: &Path) -> Result<(), IdentError> {
    std::fs::create_dir_all(out).map_err(|source| IdentError::Write {
        path: out.display().to_string(),
        source,
    })?;
    let text = fitted_scenario_toml(&rec.scenario, &id.fitted, &id.asked)?;
    let path = out.join("scenario.toml");
    let s = Scenario::from_str_at(&text, Some(&path)).map_err(IdentError::Fitted)?;
    slider_sim::sim::check(&s).map_err(IdentError::Fitted)?;
    write_file(&path, &text)?;
    write_file(&out.join("identified.toml"), &identified_toml(id, rec))?;
    write_figure(&residual_figure(id, rec), out, "residuals")?;
    Ok(())
}
