//! Test helpers: bags written with the `mcap` crate's writer and the project's CDR
//! encoder, and SQLite bags in rosbag2's schema.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use slider_record::cdr::Cdr;
use slider_record::ros::{
    Float64MultiArray, Header, MultiArrayLayout, Pose, PoseStamped, StringMsg, Time,
    UInt8MultiArray, schema_text, type_name as ty,
};

/// One message to write: topic, type, log time (ns), CDR bytes.
pub type Msg = (String, String, u64, Vec<u8>);

/// An MCAP file of `msgs` (channels in order of first appearance).
pub fn mcap_bytes(msgs: &[Msg], chunked: bool) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .use_chunks(chunked)
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut ch: BTreeMap<String, u16> = BTreeMap::new();
    for (seq, (topic, type_name, t, data)) in msgs.iter().enumerate() {
        let id = match ch.get(topic) {
            Some(id) => *id,
            None => {
                let text = schema_text(type_name).unwrap_or_default();
                let s = w.add_schema(type_name, "ros2msg", text.as_bytes()).unwrap();
                let id = w.add_channel(s, topic, "cdr", &BTreeMap::new()).unwrap();
                ch.insert(topic.clone(), id);
                id
            }
        };
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: seq as u32,
                log_time: *t,
                publish_time: *t,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

/// A rosbag2 SQLite file of `msgs`.
pub fn write_db3(path: &Path, msgs: &[Msg]) {
    let c = rusqlite::Connection::open(path).unwrap();
    c.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);",
    )
    .unwrap();
    let mut ids: BTreeMap<String, i64> = BTreeMap::new();
    for (topic, type_name, t, data) in msgs {
        let n = ids.len() as i64 + 1;
        let id = *ids.entry(topic.clone()).or_insert_with(|| {
            c.execute(
                "INSERT INTO topics(id, name, type, serialization_format, offered_qos_profiles) VALUES (?1, ?2, ?3, 'cdr', '')",
                rusqlite::params![n, topic, type_name],
            )
            .unwrap();
            n
        });
        c.execute(
            "INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
            rusqlite::params![id, *t as i64, data],
        )
        .unwrap();
    }
}

pub fn stamp(ns: i64) -> Time {
    Time::from_ns(ns).unwrap()
}

pub fn pose_msg(ns: i64, p: [f64; 3]) -> Vec<u8> {
    PoseStamped {
        header: Header {
            stamp: stamp(ns),
            frame_id: "world".into(),
        },
        pose: Pose::planar(p),
    }
    .to_cdr()
}

pub fn f64s(d: &[f64]) -> Vec<u8> {
    Float64MultiArray {
        layout: MultiArrayLayout::one("", d.len()),
        data: d.to_vec(),
    }
    .to_cdr()
}

pub fn u8s(d: &[u8]) -> Vec<u8> {
    UInt8MultiArray {
        layout: MultiArrayLayout::default(),
        data: d.to_vec(),
    }
    .to_cdr()
}

pub fn text(s: &str) -> Vec<u8> {
    StringMsg { data: s.into() }.to_cdr()
}

/// A simple recording: `n` poses at 100 Hz on `/slider/pose` (stamp = log time, from
/// 1e9 ns on, x = 0.01 k m, y = -0.5 m, heading 0.1 rad), thrust commands at 10 Hz.
pub fn simple(n: usize) -> Vec<Msg> {
    let mut v = Vec::new();
    for k in 0..n {
        let ns = 1_000_000_000 + k as i64 * 10_000_000;
        v.push((
            "/slider/pose".into(),
            ty::POSE_STAMPED.into(),
            ns as u64,
            pose_msg(ns, [0.01 * k as f64, -0.5, 0.1]),
        ));
        if k % 10 == 0 {
            v.push((
                "/slider/thrust_cmd".into(),
                ty::FLOAT64_ARRAY.into(),
                ns as u64,
                f64s(&[0.1, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.7]),
            ));
        }
    }
    v
}

/// The shipped tracking scenario (platform, the payloads `box` and `disk`, bounds).
pub fn base() -> slider_core::scenario::Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenarios/tracking.toml");
    slider_core::scenario::Scenario::load(&p).unwrap()
}

pub fn topic_type(topic: &str, type_name: &str) -> (String, String) {
    (topic.into(), type_name.into())
}
