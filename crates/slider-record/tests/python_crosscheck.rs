//! Cross-check with independent implementations from Python: `rosbags` writes rosbag2
//! bags (MCAP and SQLite storage, its own CDR serializer) that the importer must read,
//! and `mcap-ros2-support` reads an exported file (its own MCAP reader and CDR decoder,
//! driven by the schema text in the file). Needs `python3` with
//! `pip install rosbags mcap mcap-ros2-support` (`scripts/test` installs them); without
//! them the test fails naming what to install, unless `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1`.

mod common;

#[path = "../../../tests/system_tools/mod.rs"]
mod system_tools;

use std::path::Path;
use std::process::Command;

use slider_record::{ImportMap, export_mcap, import, write_run_dir};

const PIP: &str = "pip install rosbags mcap mcap-ros2-support";

/// True when python3 and the modules are there; else fails naming them (or skips).
fn python_ready(test: &str) -> bool {
    if !system_tools::require(test, &["python3"]) {
        return false;
    }
    let ok = Command::new("python3")
        .args(["-c", "import rosbags, mcap_ros2, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return true;
    }
    if system_tools::skips_allowed() {
        println!("SKIPPED: {test}: python modules rosbags, mcap-ros2-support missing");
        return false;
    }
    panic!("{test}: the python modules rosbags and mcap-ros2-support are missing: {PIP}");
}

fn script(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(name)
        .display()
        .to_string()
}

fn py(args: &[&str]) -> String {
    let o = Command::new("python3").args(args).output().unwrap();
    assert!(
        o.status.success(),
        "python3 {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn bags_written_by_rosbags_import() {
    if !python_ready("bags_written_by_rosbags_import") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let map = ImportMap::parse(
        "[topics]\npose = \"/vrpn_mocap/slider/pose\"\n",
        "vrpn.toml",
    )
    .unwrap();
    for storage in ["mcap", "sqlite"] {
        let bag = dir.path().join(storage);
        py(&[&script("rosbags_write.py"), bag.to_str().unwrap(), storage]);
        let imp = import(&bag, &map, &common::base()).unwrap();
        assert_eq!(imp.rows.len(), 50, "{storage}");
        for (k, r) in imp.rows.iter().enumerate() {
            // rosbags wrote pose k at stamp 1.7e9 s + 10 ms k (log time 3 ms later on
            // odd k: the stamp is what counts), x = 0.5 + 0.001 k, yaw 0.02 k
            assert!(
                (r.t_s - 0.01 * k as f64).abs() < 1e-9,
                "{storage} row {k}: {}",
                r.t_s
            );
            assert!((r.state.pose_in_world.x - (0.5 + 0.001 * k as f64)).abs() < 1e-12);
            assert!((r.state.pose_in_world.z - 0.02 * k as f64).abs() < 1e-12);
            // commands every tenth pose, received 3 ms after it, held by receive time:
            // row 0 (received before the first command) has none
            let expect = if k == 0 { [0.0, 0.0] } else { [0.7, 0.35] };
            assert_eq!(
                [r.delivered.thrust_n[0], r.delivered.thrust_n[7]],
                expect,
                "row {k}"
            );
        }
    }
}

#[test]
fn an_exported_file_reads_in_mcap_ros2() {
    if !python_ready("an_exported_file_reads_in_mcap_ros2") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("in.mcap");
    let mut msgs = common::simple(30);
    msgs.push((
        "/slider/payload".into(),
        slider_record::ros::type_name::STRING.into(),
        1_100_000_000,
        common::text("attach box"),
    ));
    msgs.sort_by_key(|m| m.2);
    std::fs::write(&bag, common::mcap_bytes(&msgs, true)).unwrap();
    let imp = import(&bag, &ImportMap::default(), &common::base()).unwrap();
    let run = dir.path().join("run");
    write_run_dir(&run, &imp).unwrap();
    let out = dir.path().join("out.mcap");
    export_mcap(&run, &out).unwrap();
    let j: serde_json::Value =
        serde_json::from_str(&py(&[&script("mcap_read.py"), out.to_str().unwrap()])).unwrap();
    let rows = &imp.rows;
    let last = rows.last().unwrap();
    for (topic, _) in slider_record::export::EXPORTED {
        let n = if *topic == "/slider/payload" { 1 } else { 30 };
        assert_eq!(j[topic]["count"], n, "{topic}: {j}");
    }
    assert_eq!(
        j["/slider/true_pose"]["schema"],
        "geometry_msgs/msg/PoseStamped"
    );
    // last true pose: x, and the yaw quaternion's z = sin(theta/2)
    let tp = &j["/slider/true_pose"]["last"];
    assert_eq!(tp[0].as_f64().unwrap(), last.state.pose_in_world.x);
    assert!((tp[2].as_f64().unwrap() - (last.state.pose_in_world.z / 2.0).sin()).abs() < 1e-15);
    // stamp of the last row: 0.29 s
    assert_eq!(tp[4], 0);
    assert_eq!(tp[5], 290_000_000);
    let thr: Vec<f64> = j["/slider/thrust"]["last"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(thr, last.delivered.thrust_n.to_vec());
    let e: Vec<f64> = j["/slider/errors"]["last"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(e[0], last.error.e.x);
    assert_eq!(e[4], last.error.ed.y);
    assert_eq!(j["/slider/payload"]["first"][0], "attach box");
    let w = &j["/slider/wrench"]["last"];
    assert_eq!(w[0].as_f64().unwrap(), last.delivered.wrench_in_body.x);
    assert_eq!(w[3], "body");
}
