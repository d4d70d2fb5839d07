//! Identification recovers perturbations it is not told, from twin recordings with
//! measurement noise (tests/common). Expected values are the perturbations applied.

mod common;

use common::{Truth, make_recording};
use slider_ident::fit::{Options, tracking_residuals};
use slider_ident::params::{Param, Values};
use slider_ident::{Recording, identify, parse_list};

const NOMINAL_MASS_KG: f64 = 4.528;
const DURATION_S: f64 = 40.0;

fn truth() -> Truth {
    Truth {
        mass_scale: 1.0,
        thrust_factors: [1.0; 8],
        latency_s: 0.025,
        torque_bias_nm: 0.012,
        noise_std: [0.0005, 0.0005, 0.001],
        seed: 7,
    }
}

fn fit(dir: &std::path::Path, params: &str) -> (Recording, slider_ident::Identification) {
    let rec = Recording::load(dir).unwrap();
    let opts = Options {
        params: parse_list(params).unwrap(),
        window_s: 3.0,
    };
    let id = identify(&rec, &opts, &mut |_| {}).unwrap();
    (rec, id)
}

fn value(id: &slider_ident::Identification, p: Param) -> f64 {
    id.estimates
        .iter()
        .find(|e| e.param == p)
        .unwrap_or_else(|| panic!("{p:?} not fitted"))
        .value
}

/// RMS position error (m) of the twin following the recording with the fitted
/// scenario's values over that with the nominal ones (window starts fitted for both,
/// `tracking_residuals`).
fn replay_ratio(rec: &Recording, out: &std::path::Path) -> f64 {
    let fitted = slider_core::scenario::Scenario::load(&out.join("scenario.toml")).unwrap();
    let pos = |v: &Values| {
        let r = slider_ident::fit::rms(&tracking_residuals(rec, v, 3.0).unwrap());
        (r[0] * r[0] + r[1] * r[1]).sqrt()
    };
    let (nom, fit) = (
        pos(&Values::nominal(&rec.scenario)),
        pos(&Values::nominal(&fitted)),
    );
    eprintln!("tracking position RMS nominal {nom} m, fitted {fit} m");
    // The noise floor of the position error: sqrt(2) x 0.5 mm of pose noise.
    let floor = 2f64.sqrt() * 0.0005;
    assert!(
        fit < 1.1 * floor,
        "fitted RMS {fit} m vs the noise floor {floor} m"
    );
    fit / nom
}

#[test]
fn mass_latency_and_torque_bias_are_recovered() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    let t = Truth {
        mass_scale: 1.08,
        ..truth()
    };
    make_recording(&dir, DURATION_S, &t);
    let (rec, id) = fit(&dir, "mass_kg,latency_s,torque_bias_nm");
    eprintln!("{:#?}", id.estimates);
    assert!(id.unidentifiable.is_empty());
    let m = value(&id, Param::MassKg);
    let want = NOMINAL_MASS_KG * 1.08;
    assert!((m / want - 1.0).abs() < 0.03, "mass {m} vs {want}");
    let lat = value(&id, Param::LatencyS);
    assert!((lat - 0.025).abs() < 0.005, "latency {lat}");
    let b = value(&id, Param::TorqueBiasNm);
    assert!((b / 0.012 - 1.0).abs() < 0.2, "torque bias {b}");
    for e in &id.estimates {
        assert!(e.std_error.is_finite() && e.std_error > 0.0, "{e:?}");
    }
    let out = tmp.path().join("ident");
    slider_ident::output::write_outputs(&id, &rec, &out).unwrap();
    let ratio = replay_ratio(&rec, &out);
    assert!(ratio < 0.85, "fitted / nominal replay RMS = {ratio}");
}

#[test]
fn scattered_thrust_factors_are_recovered() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    // Scattered by 7 % (standard deviation of these eight: 0.070), nominal mass.
    let factors = [1.07, 0.93, 1.10, 0.95, 0.90, 1.04, 0.96, 1.05];
    let t = Truth {
        thrust_factors: factors,
        ..truth()
    };
    make_recording(&dir, DURATION_S, &t);
    let (rec, id) = fit(&dir, "thrust_factors,latency_s,torque_bias_nm");
    eprintln!("{:#?}", id.estimates);
    assert!(id.unidentifiable.is_empty());
    for (l, want) in factors.iter().enumerate() {
        let f = value(&id, Param::ThrustFactor(l));
        assert!((f / want - 1.0).abs() < 0.05, "T{}: {f} vs {want}", l + 1);
    }
    let lat = value(&id, Param::LatencyS);
    assert!((lat - 0.025).abs() < 0.005, "latency {lat}");
    let b = value(&id, Param::TorqueBiasNm);
    assert!((b / 0.012 - 1.0).abs() < 0.2, "torque bias {b}");
    let out = tmp.path().join("ident");
    slider_ident::output::write_outputs(&id, &rec, &out).unwrap();
    let ratio = replay_ratio(&rec, &out);
    assert!(ratio < 0.85, "fitted / nominal replay RMS = {ratio}");
}

#[test]
fn mass_inertia_and_all_factors_are_reported_unidentifiable() {
    // Scaling mass, inertia and the eight thrust factors alike leaves every acceleration
    // unchanged: the recording cannot tell them apart, whatever it holds.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    make_recording(
        &dir,
        20.0,
        &Truth {
            mass_scale: 1.08,
            ..truth()
        },
    );
    let (rec, id) = fit(&dir, "mass_kg,izz_kgm2,thrust_factors");
    assert_eq!(id.null_directions.len(), 1, "{:?}", id.singular_values);
    let mut held: Vec<Param> = id.unidentifiable.iter().map(|(p, _)| *p).collect();
    held.sort();
    assert_eq!(held, parse_list("mass_kg,izz_kgm2,thrust_factors").unwrap());
    // Held at the nominal values, not fitted.
    assert!(id.estimates.is_empty());
    assert_eq!(id.fitted, Values::nominal(&rec.scenario));
    let out = tmp.path().join("ident");
    slider_ident::output::write_outputs(&id, &rec, &out).unwrap();
    let text = std::fs::read_to_string(out.join("identified.toml")).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    assert!(t["parameters"].as_table().unwrap().is_empty());
    assert_eq!(t["unidentifiable"].as_table().unwrap().len(), 10);
    assert_eq!(
        t["unidentifiable"]["mass_kg"]["held_at"].as_float(),
        Some(NOMINAL_MASS_KG)
    );
}

#[test]
fn mass_with_the_factors_is_identifiable_when_the_inertia_is_known() {
    // With the inertia fixed, scaling the thrust factors changes the angular acceleration,
    // so mass and factors separate (the "mass with all eight factors" needs the
    // inertia in the set to be degenerate).
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    make_recording(
        &dir,
        DURATION_S,
        &Truth {
            mass_scale: 1.08,
            ..truth()
        },
    );
    let (_, id) = fit(&dir, "mass_kg,thrust_factors,latency_s,torque_bias_nm");
    eprintln!("{:?}", id.singular_values);
    assert!(id.unidentifiable.is_empty(), "{:?}", id.null_directions);
    let m = value(&id, Param::MassKg);
    assert!(
        (m / (NOMINAL_MASS_KG * 1.08) - 1.0).abs() < 0.03,
        "mass {m}"
    );
}
