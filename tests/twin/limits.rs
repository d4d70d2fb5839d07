//! The physical ranges of README "Limits": for each key, a value just inside its range is
//! accepted (the scenario loads and every stage builds) and one just outside is refused
//! with an error naming the key and the value.

use std::path::Path;

use slider_twin::scenario::Scenario;
use slider_twin::scenario::edit::KeyPath;

const BASE: &str = "tests/fixtures/base/hold_noload.toml";

/// A TOML value written as text (`1.5`, `[0.1, 0.0]`, `{ kind = "hold" }`).
fn value(text: &str) -> toml::Value {
    let t: toml::Table = toml::from_str(&format!("v = {text}")).unwrap();
    t["v"].clone()
}

/// The base fixture with the platform written inline (so its keys can be set) and `sets`
/// applied, loaded and its stages built.
fn outcome(sets: &[(&str, String)]) -> Result<(), String> {
    let mut t: toml::Table = toml::from_str(&std::fs::read_to_string(BASE).unwrap()).unwrap();
    let platform: toml::Table =
        toml::from_str(&std::fs::read_to_string("assets/platform/slider.toml").unwrap()).unwrap();
    t.insert("platform".into(), toml::Value::Table(platform));
    for (k, v) in sets {
        KeyPath::parse(k).unwrap().set(&mut t, value(v)).unwrap();
    }
    let text = toml::to_string(&t).unwrap();
    let s = Scenario::from_str_at(&text, Some(Path::new(BASE))).map_err(|e| e.to_string())?;
    slider_twin::sim::check(&s).map_err(|e| e.to_string())
}

/// `key` = `inside` is accepted and `key` = `outside` refused naming `key` and `shown`
/// (the refused number as the error prints it), both with `extra` set first.
struct Case {
    key: &'static str,
    inside: &'static str,
    outside: &'static str,
    shown: &'static str,
    extra: &'static [(&'static str, &'static str)],
}

const fn case(
    key: &'static str,
    inside: &'static str,
    outside: &'static str,
    shown: &'static str,
) -> Case {
    Case {
        key,
        inside,
        outside,
        shown,
        extra: &[],
    }
}

fn check_cases(cases: &[Case]) {
    for c in cases {
        let with = |v: &str| -> Vec<(&str, String)> {
            let mut sets: Vec<(&str, String)> =
                c.extra.iter().map(|(k, v)| (*k, v.to_string())).collect();
            // `key[i]` set as a whole array when the value is one (leakage_n = [...]).
            let key = if v.starts_with('[') {
                c.key.rsplit_once('[').map_or(c.key, |(k, _)| k)
            } else {
                c.key
            };
            sets.push((key, v.to_string()));
            sets
        };
        if let Err(e) = outcome(&with(c.inside)) {
            panic!("`{}` = {} should be accepted: {e}", c.key, c.inside);
        }
        match outcome(&with(c.outside)) {
            Ok(()) => panic!("`{}` = {} should be refused", c.key, c.outside),
            Err(e) => assert!(
                e.contains(&format!("`{}` = {}", c.key, c.shown)) && e.contains("must be"),
                "`{}` = {}: {e}",
                c.key,
                c.outside
            ),
        }
    }
}

#[test]
fn base_fixture_is_accepted() {
    outcome(&[]).unwrap();
}

#[test]
fn times_and_rates_have_physical_ranges() {
    check_cases(&[
        Case {
            extra: &[("measurement.rate_hz", "10.0")],
            ..case("timing.physics_dt_s", "0.1", "0.1000001", "0.1000001")
        },
        case("timing.physics_dt_s", "1e-6", "9e-7", "9e-7"),
        case("timing.control_period_s", "1.0", "1.005", "1.005"),
        case("duration_s", "3600.0", "3600.1", "3600.1"),
        case("pwm.period_s", "1.0", "1.005", "1.005"),
        case("pwm.min_on_time_s", "0.1", "0.105", "0.105"),
        case("metrics.peak_after_s", "59.9", "60.0", "60.0"),
    ]);
}

#[test]
fn platform_has_physical_ranges() {
    check_cases(&[
        case("platform.mass_kg", "1000.0", "1000.5", "1000.5"),
        case("platform.izz_kgm2", "1000.0", "1000.5", "1000.5"),
        case("platform.thrust_max_n", "1000.0", "1000.5", "1000.5"),
        case("platform.footprint_m[1]", "10.0", "10.5", "10.5"),
        case(
            "platform.thrusters[3].position_in_body_m[0]",
            "-10.0",
            "-10.5",
            "-10.5",
        ),
        case(
            "platform.thrusters[0].direction_deg",
            "360.0",
            "360.5",
            "360.5",
        ),
    ]);
}

#[test]
fn positions_and_speeds_have_physical_ranges() {
    check_cases(&[
        Case {
            extra: &[("reference.pose", "[100.0, -0.4, 0.5]")],
            ..case("initial.pose[0]", "100.0", "100.5", "100.5")
        },
        Case {
            extra: &[("reference.pose", "[0.45, -0.4, -1000.0]")],
            ..case("initial.pose[2]", "-1000.0", "-1000.5", "-1000.5")
        },
        Case {
            extra: &[("initial.pose", "[0.45, -100.0, 0.5]")],
            ..case("reference.pose[1]", "-100.0", "-100.5", "-100.5")
        },
        Case {
            extra: &[("bounds.rho0_d", "[10.0, 10.0, 10.0]")],
            ..case("initial.velocity[0]", "9.9", "10.5", "10.5")
        },
        Case {
            extra: &[("bounds.rho0_d", "[10.0, 10.0, 10.0]")],
            ..case("initial.velocity[2]", "-9.9", "-10.5", "-10.5")
        },
    ]);
}

/// A circle through the base fixture's initial position region (centre `(0.45 - r, 0)`).
const CIRCLE: &str = r#"{ kind = "circle", center_m = [-0.15, 0.0], radius_m = 0.6, period_s = 60.0, phase_rad = 0.0, direction = "ccw", heading = { kind = "constant", theta_rad = 0.0 } }"#;

#[test]
fn references_have_physical_ranges() {
    check_cases(&[
        Case {
            extra: &[
                ("reference", CIRCLE),
                ("reference.center_m", "[-99.55, 0.0]"),
                ("reference.period_s", "360000.0"),
            ],
            ..case("reference.radius_m", "100.0", "100.5", "100.5")
        },
        Case {
            extra: &[
                ("reference", CIRCLE),
                ("bounds.rho0_d", "[10.0, 10.0, 10.0]"),
            ],
            ..case("reference.period_s", "1.0", "0.99", "0.99")
        },
        Case {
            extra: &[("reference", CIRCLE)],
            ..case("reference.period_s", "360000.0", "360001.0", "360001.0")
        },
        Case {
            extra: &[
                (
                    "reference",
                    r#"{ kind = "waypoints", points = [[0.0, 0.45, -0.4, 0.5]] }"#,
                ),
                ("reference.points[1]", "[1.0, 0.0, 0.0, 0.0]"),
            ],
            ..case("reference.points[1][0]", "3600.0", "3600.5", "3600.5")
        },
    ]);
}

#[test]
fn bounds_have_physical_ranges() {
    check_cases(&[
        case("bounds.rho0[0]", "100.0", "100.5", "100.5"),
        Case {
            extra: &[("bounds.rho0", "[100.0, 0.7, 1.2]")],
            ..case("bounds.rho_ss[0]", "100.0", "100.5", "100.5")
        },
        case("bounds.rho0[2]", "6.283", "6.3", "6.3"),
        case("bounds.rho0_d[1]", "10.0", "10.5", "10.5"),
        case("bounds.alpha[0]", "100.0", "100.5", "100.5"),
        case("bounds.alpha_d[2]", "100.0", "100.5", "100.5"),
    ]);
}

#[test]
fn controller_gains_have_physical_ranges() {
    check_cases(&[
        case("blf.phi[0]", "100.0", "100.5", "100.5"),
        case("blf.eta[5]", "100.0", "100.5", "100.5"),
        case("blf.lambda[2]", "1e12", "1.1e12", "1100000000000.0"),
        case("blf.eps", "1e12", "1.1e12", "1100000000000.0"),
        case("asmc.phi[1]", "100.0", "100.5", "100.5"),
        case("asmc.alpha[2]", "100.0", "100.5", "100.5"),
        case("asmc.eps", "1e12", "1.1e12", "1100000000000.0"),
        case("pd.natural_frequency_radps[0]", "100.0", "100.5", "100.5"),
        case("pd.damping_ratio[2]", "100.0", "100.5", "100.5"),
        case("allocation.thrust_weights[0]", "1e6", "1.1e6", "1100000.0"),
        case("allocation.wrench_weights[2]", "1e-6", "9e-7", "9e-7"),
        case("allocation.max_torque_nm", "10.0", "10.5", "10.5"),
    ]);
}

#[test]
fn realism_tables_have_physical_ranges() {
    check_cases(&[
        case("measurement.noise_std[0]", "1.0", "1.5", "1.5"),
        case("measurement.latency_s", "10.0", "10.5", "10.5"),
        case("measurement.rate_hz", "200.0", "201.0", "201.0"),
        case("measurement.drop_probability", "1.0", "1.01", "1.01"),
        case("actuators.thrust_scatter_rel_std", "0.5", "0.55", "0.55"),
        case("actuators.close_delay_s", "10.0", "10.5", "10.5"),
        case(
            "actuators.leakage_n[0]",
            "[0.35, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "[0.36, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
            "0.36",
        ),
        case("actuators.misalignment_std_rad", "0.5", "0.55", "0.55"),
        case(
            "disturbances.tilt_rad[0]",
            "[0.1, 0.0]",
            "[0.105, 0.0]",
            "0.105",
        ),
        case("disturbances.torque_bias_nm", "-1.0", "-1.05", "-1.05"),
        case(
            "disturbances.force_bias_in_body_n[1]",
            "[0.0, 10.0]",
            "[0.0, 10.5]",
            "10.5",
        ),
        case(
            "disturbances.linear_drag_n_s_per_m",
            "1000.0",
            "1000.5",
            "1000.5",
        ),
    ]);
}
