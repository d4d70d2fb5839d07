//! Incoming messages checked before anything is applied: a thrust array, valve states, a
//! body wrench, a payload event. Each either becomes what the pipeline takes (a
//! [`Command`] for one tick, a payload change) or a [`Refusal`] naming what was wrong and
//! with which value; a refused message is counted and logged, never applied.
//!
//! Rules: eight thrusts, each finite and in `[0, T_max]`; eight valve states, each 0 or 1
//! (`UInt8MultiArray`); a wrench with finite force x, y and torque z in frame `body` (or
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
        /// 0-based valve.
        index: usize,
        /// The value.
        value: u8,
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

/// Eight valve states (0 closed, 1 open for the whole tick: thrust `T_max`).
pub fn valves(
    topic: &'static str,
    msg: &UInt8MultiArray,
    thrust_max_n: f64,
) -> Result<Command, Refusal> {
    let v: [u8; N_THRUSTERS] = msg
        .data
        .as_slice()
        .try_into()
        .map_err(|_| Refusal::Length {
            topic,
            len: msg.data.len(),
        })?;
    if let Some(index) = v.iter().position(|x| *x > 1) {
        return Err(Refusal::Valve {
            topic,
            index,
            value: v[index],
        });
    }
    Ok(Command::ThrustN(v.map(|x| f64::from(x) * thrust_max_n)))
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

/// A payload event: `(payload index in scenario order, attach?)`.
pub fn payload(topic: &'static str, text: &str, names: &[&str]) -> Result<(usize, bool), Refusal> {
    let refuse = |why: String| Refusal::Payload {
        topic,
        text: text.to_string(),
        why,
    };
    let mut words = text.split_whitespace();
    let attach = match words.next() {
        Some("attach") => true,
        Some("detach") => false,
        _ => return Err(refuse("`attach NAME` or `detach NAME`".into())),
    };
    let (Some(name), None) = (words.next(), words.next()) else {
        return Err(refuse("`attach NAME` or `detach NAME`".into()));
    };
    let k = names.iter().position(|n| *n == name).ok_or_else(|| {
        refuse(format!(
            "no payload {name:?}; the scenario declares {:?}",
            names
        ))
    })?;
    Ok((k, attach))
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

    #[test]
    fn valve_states_become_full_or_no_thrust() {
        let m = |data: Vec<u8>| UInt8MultiArray {
            layout: MultiArrayLayout::one("valves", data.len()),
            data,
        };
        assert_eq!(
            valves("v", &m(vec![1, 0, 0, 1, 0, 0, 0, 1]), 0.7),
            Ok(Command::ThrustN([0.7, 0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.7]))
        );
        assert_eq!(
            valves("v", &m(vec![0, 0, 2, 0, 0, 0, 0, 0]), 0.7),
            Err(Refusal::Valve {
                topic: "v",
                index: 2,
                value: 2
            })
        );
        assert!(matches!(
            valves("v", &m(vec![1; 9]), 0.7),
            Err(Refusal::Length { len: 9, .. })
        ));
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
        let names = ["box", "disk"];
        assert_eq!(payload("p", "attach disk", &names), Ok((1, true)));
        assert_eq!(payload("p", " detach  box ", &names), Ok((0, false)));
        for bad in ["attach", "attach box now", "drop box", "", "attach no_such"] {
            let e = payload("p", bad, &names).unwrap_err();
            assert!(matches!(e, Refusal::Payload { .. }), "{bad}: {e}");
        }
    }
}
