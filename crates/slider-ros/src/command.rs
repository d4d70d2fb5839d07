//! Incoming messages checked before anything is applied: a thrust array, valve states, a
//! body wrench, a payload event. Each either becomes what the pipeline takes (a
//! [`Command`] for one tick, a payload change) or a [`Refusal`] naming what was wrong and
//! with which value; a refused message is counted and logged, never applied.
//!
//! Rules: eight thrusts, each finite and in `[0, T_max]`; valve states 0 or 1
//! (`UInt8MultiArray`), either eight (held for the tick) or eight per physics step of the
//! tick (row-major, steps by valves), each valve a pulse from the start of every PWM
//! period, the same in each period of the tick (the only shape the twin's PWM stage
//! fires; it becomes the duty `n_on / period steps`, which that stage turns back into
//! the same steps); a wrench with finite force x, y and torque z in frame `body` (or
//! an empty frame id); a payload event `attach NAME` or `detach NAME` of a declared
//! payload.

use slider_core::msg::{N_THRUSTERS, Vec3};
use slider_record::ros::{Float64MultiArray, UInt8MultiArray, WrenchStamped};
use slider_sim::commanded::Command;

/// Why an incoming message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// The array does not have one element per thruster.
    #[error("{topic}: {len} elements (expected {N_THRUSTERS})")]
    Length {
        /// The topic it came on.
        topic: &'static str,
        /// Its length.
        len: usize,
    },
    /// A thrust that is not finite or outside `[0, T_max]`.
    #[error("{topic}: thrust[{index}] = {value} N (finite, in [0, {thrust_max_n}] N)")]
    Thrust {
        /// The topic it came on.
        topic: &'static str,
        /// 0-based thruster.
        index: usize,
        /// The value.
        value: f64,
        /// `T_max` (N).
        thrust_max_n: f64,
    },
    /// A valve state other than 0 or 1.
    #[error("{topic}: valve[{index}] = {value} (0 or 1)")]
    Valve {
        /// The topic it came on.
        topic: &'static str,
        /// 0-based element of the array (`step * 8 + valve` in a per-step sequence).
        index: usize,
        /// The value.
        value: u8,
    },
    /// A valve array of neither 8 nor 8 per physics step of the tick.
    #[error(
        "{topic}: {len} valve states (expected {N_THRUSTERS} for the tick, or {N_THRUSTERS} per physics step: {})",
        N_THRUSTERS * steps_per_tick
    )]
    ValveLength {
        /// The topic it came on.
        topic: &'static str,
        /// Its length.
        len: usize,
        /// Physics steps per control tick.
        steps_per_tick: usize,
    },
    /// A per-step valve sequence the twin's PWM stage cannot fire: not a pulse from the
    /// start of each PWM period, or not the same in every period of the tick, or PWM
    /// periods that do not tile the tick.
    #[error("{topic}: valve {valve} at step {step} of the tick: {why}")]
    ValvePattern {
        /// The topic it came on.
        topic: &'static str,
        /// 0-based valve.
        valve: usize,
        /// 0-based physics step within the tick.
        step: usize,
        /// What is wrong with it.
        why: String,
    },
    /// A wrench component that is not finite.
    #[error("{topic}: {component} = {value} (finite)")]
    Wrench {
        /// The topic it came on.
        topic: &'static str,
        /// `force.x`, `force.y`, `torque.z`.
        component: &'static str,
        /// The value.
        value: f64,
    },
    /// A wrench in a frame other than `body`.
    #[error("{topic}: frame_id {frame:?} (the body wrench is in frame \"body\")")]
    Frame {
        /// The topic it came on.
        topic: &'static str,
        /// The frame it named.
        frame: String,
    },
    /// A payload event that is not `attach NAME` / `detach NAME` of a declared payload.
    #[error("{topic}: {text:?} ({why})")]
    Payload {
        /// The topic it came on.
        topic: &'static str,
        /// The message.
        text: String,
        /// What is wrong with it.
        why: String,
    },
    /// The message could not be decoded at all (its CDR did not match the type).
    #[error("{topic}: undecodable: {reason}")]
    Undecodable {
        /// The topic it came on.
        topic: &'static str,
        /// The decoder's message.
        reason: String,
    },
}

impl Refusal {
    /// The topic the refused message came on.
    pub fn topic(&self) -> &'static str {
        match self {
            Refusal::Length { topic, .. }
            | Refusal::Thrust { topic, .. }
            | Refusal::Valve { topic, .. }
            | Refusal::ValveLength { topic, .. }
            | Refusal::ValvePattern { topic, .. }
            | Refusal::Wrench { topic, .. }
            | Refusal::Frame { topic, .. }
            | Refusal::Payload { topic, .. }
            | Refusal::Undecodable { topic, .. } => topic,
        }
    }
}

/// Eight thrusts (N, before PWM) from `topic`, each finite and in `[0, thrust_max_n]`.
pub fn thrusts(
    topic: &'static str,
    msg: &Float64MultiArray,
    thrust_max_n: f64,
) -> Result<Command, Refusal> {
    let t: [f64; N_THRUSTERS] = msg
        .data
        .as_slice()
        .try_into()
        .map_err(|_| Refusal::Length {
            topic,
            len: msg.data.len(),
        })?;
    if let Some(index) = t
        .iter()
        .position(|x| !(x.is_finite() && (0.0..=thrust_max_n).contains(x)))
    {
        return Err(Refusal::Thrust {
            topic,
            index,
            value: t[index],
            thrust_max_n,
        });
    }
    Ok(Command::ThrustN(t))
}

/// What turns valve states into a tick's command: `T_max` and the step counts of the
/// scenario's timing and PWM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveTiming {
    /// `T_max` (N): the thrust of an open valve.
    pub thrust_max_n: f64,
    /// Physics steps per control tick.
    pub steps_per_tick: usize,
    /// Physics steps per PWM period.
    pub pwm_period_steps: usize,
}

/// Valve states for the tick: eight (0 closed, 1 open for the whole tick: thrust `T_max`)
/// or eight per physics step (`steps_per_tick` rows of eight, row-major), which become
/// the duties `n_on / pwm_period_steps` (see the module doc for the shape required).
pub fn valves(
    topic: &'static str,
    msg: &UInt8MultiArray,
    timing: &ValveTiming,
) -> Result<Command, Refusal> {
    let v = &msg.data;
    let n = timing.steps_per_tick;
    if v.len() != N_THRUSTERS && v.len() != N_THRUSTERS * n {
        return Err(Refusal::ValveLength {
            topic,
            len: v.len(),
            steps_per_tick: n,
        });
    }
    if let Some(index) = v.iter().position(|x| *x > 1) {
        return Err(Refusal::Valve {
            topic,
            index,
            value: v[index],
        });
    }
    if v.len() == N_THRUSTERS {
        return Ok(Command::ThrustN(std::array::from_fn(|l| {
            f64::from(v[l]) * timing.thrust_max_n
        })));
    }
    let p = timing.pwm_period_steps;
    let pattern = |valve: usize, step: usize, why: String| Refusal::ValvePattern {
        topic,
        valve,
        step,
        why,
    };
    if p == 0 || !n.is_multiple_of(p) {
        return Err(pattern(
            0,
            0,
            format!("the PWM period of {p} steps does not tile the tick of {n} steps"),
        ));
    }
    let mut duty = [0.0; N_THRUSTERS];
    for (l, d) in duty.iter_mut().enumerate() {
        let open = |j: usize| v[j * N_THRUSTERS + l] == 1;
        // the first period's pulse: open from its start for n_on steps
        let n_on = (0..p).take_while(|&j| open(j)).count();
        for j in 0..n {
            if open(j) != (j % p < n_on) {
                return Err(pattern(
                    l,
                    j,
                    format!(
                        "{} where a PWM pulse of {n_on} of {p} steps from each period's start is {}",
                        if open(j) { "open" } else { "closed" },
                        if open(j) { "closed" } else { "open" }
                    ),
                ));
            }
        }
        *d = n_on as f64 / p as f64;
    }
    Ok(Command::Duties(duty))
}

/// A body wrench: force x, y (N) and torque z (N m), finite, frame `body` or empty.
pub fn wrench(topic: &'static str, msg: &WrenchStamped) -> Result<Command, Refusal> {
    let frame = msg.header.frame_id.as_str();
    if !(frame.is_empty() || frame == "body") {
        return Err(Refusal::Frame {
            topic,
            frame: frame.to_string(),
        });
    }
    let w = &msg.wrench;
    for (component, value) in [
        ("force.x", w.force.x),
        ("force.y", w.force.y),
        ("torque.z", w.torque.z),
    ] {
        if !value.is_finite() {
            return Err(Refusal::Wrench {
                topic,
                component,
                value,
            });
        }
    }
    Ok(Command::WrenchInBody(Vec3::new(
        w.force.x, w.force.y, w.torque.z,
    )))
}

/// A payload event of `/slider/payload`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PayloadEvent {
    /// `attach NAME`: scheduled payload `k` (`[[payloads]]` order) mounted.
    Attach(usize),
    /// `detach NAME`: scheduled payload `k` taken off.
    Detach(usize),
    /// `release NAME`: the docking latch on free payload `k` (`[[free_payloads]]` order)
    /// opened (nothing happens when it is not held; the plant logs `release_ignored`).
    Release(usize),
}

/// A payload event: `attach NAME` / `detach NAME` of a scheduled payload (`names`), or
/// `release NAME` of a free payload (`free_names`).
pub fn payload(
    topic: &'static str,
    text: &str,
    names: &[&str],
    free_names: &[&str],
) -> Result<PayloadEvent, Refusal> {
    let refuse = |why: String| Refusal::Payload {
        topic,
        text: text.to_string(),
        why,
    };
    const FORMS: &str = "`attach NAME`, `detach NAME` or `release NAME`";
    let mut words = text.split_whitespace();
    let verb = words.next();
    let (Some(name), None) = (words.next(), words.next()) else {
        return Err(refuse(FORMS.into()));
    };
    let find = |declared: &[&str], what: &str| {
        declared.iter().position(|n| *n == name).ok_or_else(|| {
            refuse(format!(
                "no {what} {name:?}; the scenario declares {declared:?}"
            ))
        })
    };
    match verb {
        Some("attach") => Ok(PayloadEvent::Attach(find(names, "payload")?)),
        Some("detach") => Ok(PayloadEvent::Detach(find(names, "payload")?)),
        Some("release") => Ok(PayloadEvent::Release(find(free_names, "free payload")?)),
        _ => Err(refuse(FORMS.into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slider_record::ros::{Header, MultiArrayLayout, Vector3, Wrench};

    fn f64s(data: Vec<f64>) -> Float64MultiArray {
        Float64MultiArray {
            layout: MultiArrayLayout::one("thrusters", data.len()),
            data,
        }
    }

    #[test]
    fn thrusts_in_range_pass_and_others_are_refused_naming_the_value() {
        let ok = [0.0, 0.7, 0.35, 0.0, 0.0, 0.1, 0.0, 0.7];
        assert_eq!(
            thrusts("t", &f64s(ok.to_vec()), 0.7),
            Ok(Command::ThrustN(ok))
        );
        assert_eq!(
            thrusts("t", &f64s(vec![0.0; 7]), 0.7),
            Err(Refusal::Length { topic: "t", len: 7 })
        );
        let mut nan = ok;
        nan[2] = f64::NAN;
        let e = thrusts("t", &f64s(nan.to_vec()), 0.7).unwrap_err();
        assert!(matches!(e, Refusal::Thrust { index: 2, .. }), "{e}");
        let mut big = ok;
        big[5] = 0.71;
        assert_eq!(
            thrusts("t", &f64s(big.to_vec()), 0.7)
                .unwrap_err()
                .to_string(),
            "t: thrust[5] = 0.71 N (finite, in [0, 0.7] N)"
        );
        let mut neg = ok;
        neg[0] = -1e-9;
        assert!(thrusts("t", &f64s(neg.to_vec()), 0.7).is_err());
    }

    fn u8s(data: Vec<u8>) -> UInt8MultiArray {
        UInt8MultiArray {
            layout: MultiArrayLayout::one("valves", data.len()),
            data,
        }
    }

    /// 0.1 s ticks of 5 ms steps, a PWM period of 10 steps (two per tick).
    const TIMING: ValveTiming = ValveTiming {
        thrust_max_n: 0.7,
        steps_per_tick: 20,
        pwm_period_steps: 10,
    };

    #[test]
    fn valve_states_become_full_or_no_thrust() {
        assert_eq!(
            valves("v", &u8s(vec![1, 0, 0, 1, 0, 0, 0, 1]), &TIMING),
            Ok(Command::ThrustN([0.7, 0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.7]))
        );
        assert_eq!(
            valves("v", &u8s(vec![0, 0, 2, 0, 0, 0, 0, 0]), &TIMING),
            Err(Refusal::Valve {
                topic: "v",
                index: 2,
                value: 2
            })
        );
        let e = valves("v", &u8s(vec![1; 9]), &TIMING).unwrap_err();
        assert_eq!(
            e.to_string(),
            "v: 9 valve states (expected 8 for the tick, or 8 per physics step: 160)"
        );
    }

    /// A tick's per-step sequence: valve `l` open for the first `on[l]` steps of each
    /// PWM period.
    fn sequence(on: [usize; 8]) -> Vec<u8> {
        let mut v = Vec::new();
        for j in 0..TIMING.steps_per_tick {
            for n in on {
                v.push(u8::from(j % TIMING.pwm_period_steps < n));
            }
        }
        v
    }

    #[test]
    fn a_per_step_sequence_of_pwm_pulses_becomes_their_duties() {
        let on = [0, 3, 10, 0, 1, 0, 7, 0];
        assert_eq!(
            valves("v", &u8s(sequence(on)), &TIMING),
            Ok(Command::Duties([0.0, 0.3, 1.0, 0.0, 0.1, 0.0, 0.7, 0.0]))
        );
    }

    #[test]
    fn a_sequence_the_pwm_cannot_fire_is_refused_naming_valve_and_step() {
        // valve 1 opens one step late (step 0 closed, 1-3 open)
        let mut late = sequence([0, 4, 0, 0, 0, 0, 0, 0]);
        late[1] = 0; // step 0, valve 1
        let e = valves("v", &u8s(late), &TIMING).unwrap_err();
        assert_eq!(
            e,
            Refusal::ValvePattern {
                topic: "v",
                valve: 1,
                step: 1,
                why: "open where a PWM pulse of 0 of 10 steps from each period's start is closed"
                    .into()
            }
        );
        // valve 5: 4 steps in the first period, 2 in the second
        let mut two = sequence([0, 0, 0, 0, 0, 4, 0, 0]);
        for j in 12..14 {
            two[j * N_THRUSTERS + 5] = 0;
        }
        let e = valves("v", &u8s(two), &TIMING).unwrap_err();
        assert!(
            matches!(
                e,
                Refusal::ValvePattern {
                    valve: 5,
                    step: 12,
                    ..
                }
            ),
            "{e}"
        );
        // PWM periods of 15 steps do not tile a 20-step tick
        let odd = ValveTiming {
            pwm_period_steps: 15,
            ..TIMING
        };
        let e = valves("v", &u8s(sequence([0; 8])), &odd).unwrap_err();
        assert!(e.to_string().contains("does not tile"), "{e}");
    }

    #[test]
    fn the_duties_of_a_pwm_sequence_fire_the_same_steps_in_the_twins_pwm() {
        use slider_core::actuation::pwm::{MinOnPolicy, Pwm, PwmConfig};
        use slider_core::msg::{AllocPath, ThrustCmd, ValveState};
        let cmd = |thrust_n: [f64; N_THRUSTERS]| ThrustCmd {
            thrust_n,
            wrench_achieved_in_body: Vec3::new(0.0, 0.0, 0.0),
            saturated: false,
            path: AllocPath::User,
            solver_failures: 0,
        };
        // short, rounded, stretched, full and empty pulses, two PWM periods per tick
        let thrusts = [0.0, 0.013, 0.035, 0.1, 0.3333, 0.5, 0.69, 0.7];
        for min_on_policy in [
            MinOnPolicy::Drop,
            MinOnPolicy::Stretch,
            MinOnPolicy::Nearest,
        ] {
            let cfg = PwmConfig {
                period_s: 0.05,
                min_on_time_s: 0.01,
                min_on_policy,
            };
            let mut sender = Pwm::new(&cfg, 0.005, 0.7).unwrap();
            let sent: Vec<ValveState> = (0..20).map(|_| sender.step(&cmd(thrusts))).collect();
            let data = sent.iter().flatten().map(|&o| u8::from(o)).collect();
            let Ok(Command::Duties(d)) = valves("v", &u8s(data), &TIMING) else {
                panic!("{min_on_policy:?}: a PWM's own sequence refused");
            };
            let mut twin = Pwm::new(&cfg, 0.005, 0.7).unwrap();
            let fired: Vec<ValveState> = (0..20)
                .map(|_| twin.step(&cmd(d.map(|x| x * 0.7))))
                .collect();
            assert_eq!(fired, sent, "{min_on_policy:?}: duties {d:?}");
        }
    }

    #[test]
    fn a_wrench_must_be_finite_and_in_the_body_frame() {
        let w = |frame: &str, fx: f64| WrenchStamped {
            header: Header {
                stamp: Default::default(),
                frame_id: frame.into(),
            },
            wrench: Wrench {
                force: Vector3 {
                    x: fx,
                    y: -0.5,
                    z: 3.0,
                },
                torque: Vector3 {
                    x: 9.0,
                    y: 0.0,
                    z: 0.1,
                },
            },
        };
        assert_eq!(
            wrench("w", &w("body", 0.25)),
            Ok(Command::WrenchInBody(Vec3::new(0.25, -0.5, 0.1)))
        );
        assert!(wrench("w", &w("", 0.25)).is_ok());
        assert!(matches!(
            wrench("w", &w("world", 0.25)),
            Err(Refusal::Frame { .. })
        ));
        assert!(matches!(
            wrench("w", &w("body", f64::INFINITY)),
            Err(Refusal::Wrench {
                component: "force.x",
                ..
            })
        ));
    }

    #[test]
    fn payload_events_name_a_declared_payload() {
        let (names, free) = (["box", "disk"], ["crate"]);
        let ev = |t: &str| payload("p", t, &names, &free);
        assert_eq!(ev("attach disk"), Ok(PayloadEvent::Attach(1)));
        assert_eq!(ev(" detach  box "), Ok(PayloadEvent::Detach(0)));
        assert_eq!(ev("release crate"), Ok(PayloadEvent::Release(0)));
        // a scheduled payload is not released, a free one not attached
        for bad in [
            "attach",
            "attach box now",
            "drop box",
            "",
            "attach no_such",
            "release box",
            "attach crate",
        ] {
            let e = ev(bad).unwrap_err();
            assert!(matches!(e, Refusal::Payload { .. }), "{bad}: {e}");
        }
        assert!(
            ev("release box")
                .unwrap_err()
                .to_string()
                .contains("no free payload \"box\"; the scenario declares [\"crate\"]")
        );
    }
}
