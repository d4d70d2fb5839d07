//! The DDS side shared by the bridge and the control node: one participant (domain ID,
//! optionally advertising loopback only), the QoS written down once, topics named and
//! typed from [`slider_record::ros`] (the interface's one definition), and waiting for
//! the single message or the peer.
//!
//! QoS: poses, odometry, reference, bounds and `/clock` are best effort, keep last 1,
//! volatile (sensor data: a late sample is worth less than the next one); commands
//! (thrusts, valves, wrench) and payload events are reliable, keep last 10, volatile.

use std::time::{Duration, Instant};

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::dds::rustdds::{DomainParticipantBuilder, Topic};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Why the DDS side could not be set up or used.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    /// The participant, node, topic, reader or writer could not be created.
    #[error("cannot create the DDS {what}: {reason}")]
    Create {
        /// `participant`, `node`, `topic /slider/pose`, ...
        what: String,
        /// The middleware's message.
        reason: String,
    },
    /// A message could not be sent.
    #[error("cannot publish on {topic}: {reason}")]
    Publish {
        /// The topic.
        topic: &'static str,
        /// The middleware's message.
        reason: String,
    },
    /// No peer showed up in time.
    #[error(
        "no ROS 2 peer on domain {domain_id} within {waited_s} s: nobody subscribes to {wanted}"
    )]
    NoPeer {
        /// The domain ID.
        domain_id: u16,
        /// How long it waited (s).
        waited_s: f64,
        /// What was missing.
        wanted: String,
    },
}

fn create(what: impl Into<String>, e: impl std::fmt::Debug) -> DdsError {
    DdsError::Create {
        what: what.into(),
        reason: format!("{e:?}"),
    }
}

/// The QoS of sensor-like topics: best effort, keep last 1, volatile.
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 1 })
        .durability(Durability::Volatile)
}

/// The QoS of commands and events: reliable, keep last 10, volatile.
pub fn command_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
        .history(History::KeepLast { depth: 10 })
        .durability(Durability::Volatile)
}

/// Where and how the participant talks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsConfig {
    /// The DDS domain ID (`ROS_DOMAIN_ID`), 0 to 232.
    pub domain_id: u16,
    /// Advertise and use 127.0.0.1 only (tests; a peer on this machine).
    pub loopback: bool,
}

/// One ROS 2 node on its own participant.
pub struct Dds {
    node: Node,
    domain_id: u16,
}

/// `pkg/msg/Name` (as [`slider_record::ros::type_name`] spells it) to ros2-client's name.
fn message_type(type_name: &str) -> MessageTypeName {
    let mut parts = type_name.split('/');
    let pkg = parts.next().unwrap_or_default();
    let name = parts.next_back().unwrap_or_default();
    MessageTypeName::new(pkg, name)
}

impl Dds {
    /// A participant on `cfg.domain_id` with a node `/slider/<node_name>` (no rosout, no
    /// parameter services).
    pub fn new(cfg: DdsConfig, node_name: &str) -> Result<Self, DdsError> {
        let mut b = DomainParticipantBuilder::new(cfg.domain_id);
        if cfg.loopback {
            b = b
                .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
                .same_host_loopback(true);
        }
        let dp = b.build().map_err(|e| create("participant", e))?;
        let ctx = Context::from_domain_participant(dp).map_err(|e| create("context", e))?;
        let name = NodeName::new("/slider", node_name).map_err(|e| create("node name", e))?;
        let node = ctx
            .new_node(
                name,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| create("node", e))?;
        Ok(Self {
            node,
            domain_id: cfg.domain_id,
        })
    }

    /// The DDS topic of ROS 2 topic `topic` (`rt/...`) and type `type_name`.
    fn topic(&self, topic: &str, type_name: &str, qos: &QosProfile) -> Result<Topic, DdsError> {
        let name = Name::parse(topic).map_err(|e| create(format!("topic name {topic}"), e))?;
        self.node
            .create_topic(&name, message_type(type_name), qos)
            .map_err(|e| create(format!("topic {topic}"), e))
    }

    /// A publisher on `topic` of ROS 2 type `type_name` (`pkg/msg/Name`).
    pub fn publisher<M: Serialize>(
        &mut self,
        topic: &'static str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<Pub<M>, DdsError> {
        let t = self.topic(topic, type_name, &qos)?;
        let p = self
            .node
            .create_publisher(&t, Some(qos))
            .map_err(|e| create(format!("writer {topic}"), e))?;
        Ok(Pub { topic, p })
    }

    /// A subscription to `topic` of ROS 2 type `type_name`.
    pub fn subscription<M: DeserializeOwned + 'static>(
        &mut self,
        topic: &'static str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<Sub<M>, DdsError> {
        let t = self.topic(topic, type_name, &qos)?;
        let s = self
            .node
            .create_subscription(&t, Some(qos))
            .map_err(|e| create(format!("reader {topic}"), e))?;
        Ok(Sub { topic, s })
    }

    /// Waits until another participant subscribes to one of `readers_of` and publishes
    /// on one of `writers_of` (either list may be empty), then `settle` more (for the
    /// peer's side of the match); [`DdsError::NoPeer`] after `timeout`.
    pub fn wait_for_peer(
        &self,
        readers_of: &[&str],
        writers_of: &[&str],
        timeout: Duration,
        settle: Duration,
    ) -> Result<(), DdsError> {
        let started = Instant::now();
        loop {
            let readers = readers_of.is_empty()
                || readers_of
                    .iter()
                    .any(|t| self.node.subscription_count(t) > 0);
            let writers = writers_of.is_empty()
                || writers_of.iter().any(|t| self.node.publisher_count(t) > 0);
            if readers && writers {
                std::thread::sleep(settle);
                return Ok(());
            }
            if started.elapsed() >= timeout {
                let mut wanted = Vec::new();
                if !readers {
                    wanted.push(format!("any of {readers_of:?}"));
                }
                if !writers {
                    wanted.push(format!("(publishing) any of {writers_of:?}"));
                }
                return Err(DdsError::NoPeer {
                    domain_id: self.domain_id,
                    waited_s: timeout.as_secs_f64(),
                    wanted: wanted.join(" and "),
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// A typed writer and its topic name.
pub struct Pub<M: Serialize> {
    topic: &'static str,
    p: Publisher<M>,
}

impl<M: Serialize> Pub<M> {
    /// Sends one message.
    pub fn send(&self, m: M) -> Result<(), DdsError> {
        self.p.publish(m).map_err(|e| DdsError::Publish {
            topic: self.topic,
            reason: e.to_string(),
        })
    }
}

/// A typed reader and its topic name.
pub struct Sub<M> {
    topic: &'static str,
    s: Subscription<M>,
}

impl<M: DeserializeOwned + 'static> Sub<M> {
    /// The topic name.
    pub fn topic(&self) -> &'static str {
        self.topic
    }
    /// The next message if one is there; `Some(Err(reason))` for one that could not be
    /// decoded (it is consumed).
    pub fn take(&self) -> Option<Result<M, String>> {
        match self.s.take() {
            Ok(Some((m, _info))) => Some(Ok(m)),
            Ok(None) => None,
            Err(e) => Some(Err(e.to_string())),
        }
    }
    /// Registers the reader with `polls` (readable), to wake a [`PollSet::wait`].
    pub fn register(&mut self, polls: &PollSet, token: usize) -> Result<(), DdsError> {
        polls
            .poll
            .registry()
            .register(&mut self.s, Token(token), Interest::READABLE)
            .map_err(|e| create(format!("poll registration of {}", self.topic), e))
    }
}

/// A poll over registered readers, to sleep until one has data.
pub struct PollSet {
    poll: Poll,
    events: Events,
}

impl PollSet {
    /// A new poll.
    pub fn new() -> Result<Self, DdsError> {
        Ok(Self {
            poll: Poll::new().map_err(|e| create("poll", e))?,
            events: Events::with_capacity(16),
        })
    }

    /// Sleeps until a registered reader has data or `deadline` passes.
    pub fn wait(&mut self, deadline: Instant) {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        // An interrupted or failed poll only shortens the wait: the caller takes again.
        let _ = self.poll.poll(&mut self.events, Some(left));
    }
}

#[cfg(test)]
mod tests {
    use ros2_client::dds::rustdds::RepresentationIdentifier;
    use ros2_client::dds::rustdds::serialization::{
        deserialize_from_cdr_with_rep_id, to_writer_with_rep_id,
    };
    use serde::de::DeserializeOwned;
    use slider_record::cdr::Cdr;
    use slider_record::ros::{
        Clock, Float64MultiArray, Header, MultiArrayLayout, Odometry, Pose, PoseStamped, StringMsg,
        Time, UInt8MultiArray, Vector3, Wrench, WrenchStamped,
    };

    /// What RustDDS puts on the wire for `m` (serde) is the project's CDR (the hand-checked
    /// encoder of slider-record) after its 4-byte encapsulation header, and reads back.
    fn same_wire<M: serde::Serialize + DeserializeOwned + Cdr + PartialEq + std::fmt::Debug>(
        m: &M,
    ) {
        let mut dds = Vec::new();
        to_writer_with_rep_id(&mut dds, m, RepresentationIdentifier::CDR_LE).unwrap();
        let ours = m.to_cdr();
        assert_eq!(&ours[..4], &[0, 1, 0, 0]);
        assert_eq!(dds, ours[4..], "{m:?}");
        let (back, _) =
            deserialize_from_cdr_with_rep_id::<M>(&dds, RepresentationIdentifier::CDR_LE).unwrap();
        assert_eq!(&back, m);
    }

    #[test]
    fn the_dds_wire_form_of_every_bridged_message_is_the_interfaces_cdr() {
        let stamp = Time {
            sec: 12,
            nanosec: 345_000_001,
        };
        // a float64[36] covariance is a fixed array: no count on the wire
        let mut odom = Odometry::planar(stamp, [0.25, -0.5, 0.3], [0.1, 0.2, -0.05]);
        odom.pose.covariance[7] = 1e-6;
        same_wire(&odom);
        same_wire(&PoseStamped {
            header: Header {
                stamp,
                frame_id: "world".into(),
            },
            pose: Pose::planar([1.0, 2.0, -0.7]),
        });
        same_wire(&Float64MultiArray {
            layout: MultiArrayLayout::one("thrusters", 8),
            data: vec![0.0, 0.7, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        });
        same_wire(&UInt8MultiArray {
            layout: MultiArrayLayout::one("valves", 8),
            data: vec![1, 0, 1, 0, 0, 0, 0, 1],
        });
        same_wire(&WrenchStamped {
            header: Header {
                stamp,
                frame_id: "body".into(),
            },
            wrench: Wrench {
                force: Vector3 {
                    x: 0.5,
                    y: -0.25,
                    z: 0.0,
                },
                torque: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.125,
                },
            },
        });
        same_wire(&StringMsg {
            data: "attach box".into(),
        });
        same_wire(&Clock { clock: stamp });
    }
}
