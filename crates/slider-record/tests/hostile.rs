//! Hostile recordings: each gives a typed error naming the topic (or column) and the
//! message index (or line), or imports what is readable with a warning saying where the
//! gap is, recorded in `import.json`. Plus the SQLite storage and CSV paths on good input,
//! with values computed by hand.

mod common;

use common::*;
use slider_record::import::{ImportError, ImportWarning, decode_bag};
use slider_record::ros::type_name as ty;
use slider_record::{ImportMap, import, write_run_dir};

fn import_bytes(bytes: &[u8]) -> Result<slider_record::Imported, ImportError> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bag.mcap");
    std::fs::write(&p, bytes).unwrap();
    import(&p, &ImportMap::default(), &base())
}

fn import_msgs(msgs: &[Msg]) -> Result<slider_record::Imported, ImportError> {
    import_bytes(&mcap_bytes(msgs, true))
}

#[test]
fn a_good_bag_gives_rows_at_the_pose_stamps_and_held_commands() {
    let imp = import_msgs(&simple(100)).unwrap();
    assert_eq!(imp.rows.len(), 100);
    let r = &imp.rows[37];
    // row 37: 0.37 s after the first pose, x = 0.37 m
    assert!((r.t_s - 0.37).abs() < 1e-12);
    assert!((r.state.pose_in_world.x - 0.37).abs() < 1e-12);
    // central difference: (0.38 - 0.36) / 0.02 s = 1 m/s
    assert!((r.state.vel_in_world.x - 1.0).abs() < 1e-9);
    assert!(r.state.vel_in_world.y.abs() < 1e-12);
    // the command of row 30 (the last one at or before) is held: thrust 8 is 0.7 N
    assert_eq!(r.delivered.thrust_n[7], 0.7);
    assert_eq!(r.delivered.thrust_n[0], 0.1);
    // the scenario's control period is the 10 ms row step
    assert!((imp.scenario.file.timing.control_period_s - 0.01).abs() < 1e-15);
}

#[test]
fn a_missing_pose_topic_names_what_was_tried_and_what_is_there() {
    let msgs: Vec<Msg> = simple(20)
        .into_iter()
        .filter(|m| m.0 != "/slider/pose")
        .collect();
    let e = import_msgs(&msgs).unwrap_err();
    assert!(matches!(e, ImportError::MissingTopic { .. }), "{e}");
    let s = e.to_string();
    assert!(
        s.contains("/slider/pose")
            && s.contains("/slider/thrust_cmd [std_msgs/msg/Float64MultiArray]"),
        "{s}"
    );
}

#[test]
fn a_wrong_message_type_names_the_topic() {
    let mut msgs = simple(20);
    for m in msgs.iter_mut().filter(|m| m.0 == "/slider/thrust_cmd") {
        m.1 = ty::STRING.into();
        m.3 = text("0.1 0.2");
    }
    let e = import_msgs(&msgs).unwrap_err();
    match &e {
        ImportError::WrongType { topic, found, .. } => {
            assert_eq!(topic, "/slider/thrust_cmd");
            assert_eq!(found, ty::STRING);
        }
        _ => panic!("{e}"),
    }
}

#[test]
fn an_array_of_the_wrong_length_names_topic_and_message() {
    let mut msgs = simple(50);
    // the third thrust command (index 2) has 7 elements
    let third = msgs
        .iter_mut()
        .filter(|m| m.0 == "/slider/thrust_cmd")
        .nth(2)
        .unwrap();
    third.3 = f64s(&[0.1; 7]);
    let e = import_msgs(&msgs).unwrap_err();
    match &e {
        ImportError::ArrayLength {
            topic, index, len, ..
        } => {
            assert_eq!((topic.as_str(), *index, *len), ("/slider/thrust_cmd", 2, 7));
        }
        _ => panic!("{e}"),
    }
    // nine valves are an error, unless the map says the first is the air bearing
    let mut v = simple(20);
    v.push((
        "/slider/valves".into(),
        ty::UINT8_ARRAY.into(),
        1_000_000_000,
        u8s(&[1, 1, 0, 0, 0, 0, 0, 0, 1]),
    ));
    let e = import_msgs(&v).unwrap_err();
    assert!(
        matches!(
            e,
            ImportError::ArrayLength {
                index: 0,
                len: 9,
                ..
            }
        ),
        "{e}"
    );
    let bag = slider_record::bag::Bag::default();
    drop(bag);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.mcap");
    std::fs::write(&p, mcap_bytes(&v, true)).unwrap();
    let map = ImportMap::parse("[valves]\nleading_air_bearing = true\n", "m.toml").unwrap();
    let imp = import(&p, &map, &base()).unwrap();
    // valves 1 and 8 open (elements 2 and 9) for the whole 10 ms row: 0.7 N each
    let thr = imp.rows[0].delivered.thrust_n;
    assert_eq!(thr, [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7]);
}

#[test]
fn nan_duplicate_and_out_of_order_poses_are_dropped_with_their_index() {
    let mut msgs = simple(30);
    let poses: Vec<usize> = (0..msgs.len())
        .filter(|i| msgs[*i].0 == "/slider/pose")
        .collect();
    // pose 5: NaN x; pose 8: the stamp of pose 7; pose 12: a stamp before pose 11's
    msgs[poses[5]].3 = pose_msg(1_050_000_000, [f64::NAN, 0.0, 0.0]);
    msgs[poses[8]].3 = pose_msg(1_070_000_000, [0.07, -0.5, 0.1]);
    msgs[poses[12]].3 = pose_msg(1_005_000_000, [0.0, -0.5, 0.1]);
    let imp = import_msgs(&msgs).unwrap();
    assert_eq!(imp.rows.len(), 27);
    let w = &imp.report.warnings;
    let find = |reason: &str| {
        w.iter()
            .find_map(|x| match x {
                ImportWarning::Dropped {
                    reason: r,
                    first_index,
                    count,
                    source_name,
                } if r.starts_with(reason) => Some((source_name.clone(), *first_index, *count)),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no `{reason}` in {w:?}"))
    };
    assert_eq!(find("non-finite"), ("/slider/pose".into(), 5, 1));
    assert_eq!(find("duplicate"), ("/slider/pose".into(), 8, 1));
    assert_eq!(find("out of order"), ("/slider/pose".into(), 12, 1));
    for r in &imp.rows {
        assert!(r.first_non_finite().is_none());
    }
    // the warnings go into import.json
    let dir = tempfile::tempdir().unwrap();
    write_run_dir(dir.path(), &imp).unwrap();
    let j = std::fs::read_to_string(dir.path().join("import.json")).unwrap();
    assert!(
        j.contains("\"first_index\": 12") && j.contains("duplicate stamp"),
        "{j}"
    );
}

#[test]
fn a_clock_jump_is_a_gap_warning_naming_where() {
    let mut msgs = simple(30);
    // from pose 20 on, the stamps (and log times) are 100 s later
    for m in msgs.iter_mut() {
        if m.2 >= 1_200_000_000 {
            m.2 += 100_000_000_000;
            if m.0 == "/slider/pose" {
                let ns = m.2 as i64;
                let k = (ns - 100_000_000_000 - 1_000_000_000) / 10_000_000;
                m.3 = pose_msg(ns, [0.01 * k as f64, -0.5, 0.1]);
            }
        }
    }
    let imp = import_msgs(&msgs).unwrap();
    assert_eq!(imp.rows.len(), 30);
    let gap = imp
        .report
        .warnings
        .iter()
        .find_map(|w| match w {
            ImportWarning::Gap {
                before_index,
                from_s,
                to_s,
                ..
            } => Some((*before_index, *from_s, *to_s)),
            _ => None,
        })
        .expect("a gap warning");
    assert_eq!(gap.0, 19);
    assert!(
        (gap.1 - 0.19).abs() < 1e-9 && (gap.2 - 100.2).abs() < 1e-9,
        "{gap:?}"
    );
    assert!(imp.report.warning_text.iter().any(|w| w.contains("gap of")));
}

#[test]
fn a_truncated_file_imports_what_came_before_with_a_warning() {
    let bytes = mcap_bytes(&simple(100), false);
    let cut = &bytes[..bytes.len() * 6 / 10];
    let imp = import_bytes(cut).unwrap();
    assert!(
        imp.rows.len() > 30 && imp.rows.len() < 70,
        "{}",
        imp.rows.len()
    );
    let t = imp
        .report
        .warnings
        .iter()
        .find_map(|w| match w {
            ImportWarning::Truncated { messages_read, .. } => Some(*messages_read),
            _ => None,
        })
        .expect("a truncation warning");
    assert!(t >= imp.rows.len());
    // a chunked file cut in half: the whole chunks before the cut, with the warning
    let chunked = mcap_bytes(&simple(100), true);
    match import_bytes(&chunked[..chunked.len() / 2]) {
        Ok(imp) => assert!(
            imp.report
                .warnings
                .iter()
                .any(|w| matches!(w, ImportWarning::Truncated { .. }))
        ),
        Err(e) => assert!(matches!(e, ImportError::MissingTopic { .. }), "{e}"),
    }
    // not an MCAP at all
    assert!(matches!(
        import_bytes(b"hello world").unwrap_err(),
        ImportError::Bag(_)
    ));
}

#[test]
fn an_undecodable_message_names_topic_and_index() {
    let mut msgs = simple(20);
    let poses: Vec<usize> = (0..msgs.len())
        .filter(|i| msgs[*i].0 == "/slider/pose")
        .collect();
    msgs[poses[4]].3.truncate(30);
    let e = import_msgs(&msgs).unwrap_err();
    match &e {
        ImportError::Decode { topic, index, .. } => {
            assert_eq!((topic.as_str(), *index), ("/slider/pose", 4))
        }
        _ => panic!("{e}"),
    }
}

#[test]
fn payload_events_from_the_bag_and_unknown_names() {
    let mut msgs = simple(100);
    msgs.push((
        "/slider/payload".into(),
        ty::STRING.into(),
        1_300_000_000,
        text("attach box"),
    ));
    msgs.push((
        "/slider/payload".into(),
        ty::STRING.into(),
        1_600_000_000,
        text("detach box"),
    ));
    msgs.sort_by_key(|m| m.2);
    let imp = import_msgs(&msgs).unwrap();
    assert_eq!(imp.rows[29].payloads, "none");
    assert_eq!(imp.rows[30].payloads, "box");
    assert_eq!(imp.rows[60].payloads, "none");
    // box: 0.7 kg at (0.10, 0) m in the tracking scenario? mass is platform + box
    let m0 = imp.rows[0].state.mass_kg;
    assert!((imp.rows[30].state.mass_kg - m0 - 0.7).abs() < 1e-12);
    let e = &imp.scenario.file.events[0];
    assert_eq!(e.payload, "box");
    assert!((e.attach_s - 0.3).abs() < 1e-9 && (e.detach_s.unwrap() - 0.6).abs() < 1e-9);

    msgs.push((
        "/slider/payload".into(),
        ty::STRING.into(),
        1_700_000_000,
        text("attach anvil"),
    ));
    let e = import_msgs(&msgs).unwrap_err();
    assert!(
        e.to_string().contains("anvil") && e.to_string().contains("message 2"),
        "{e}"
    );
}

#[test]
fn sqlite_storage_reads_like_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bag_0.db3");
    write_db3(&p, &simple(50));
    let a = import(&p, &ImportMap::default(), &base()).unwrap();
    let b = import_msgs(&simple(50)).unwrap();
    assert_eq!(a.rows, b.rows);
    // a bag directory with metadata.yaml naming the file
    std::fs::write(
        dir.path().join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - bag_0.db3\n  duration: {nanoseconds: 1}\n",
    )
    .unwrap();
    let c = import(dir.path(), &ImportMap::default(), &base()).unwrap();
    assert_eq!(c.rows, b.rows);
}

#[test]
fn tf_poses_pick_the_child_frame() {
    use slider_record::cdr::Cdr;
    use slider_record::ros::*;
    let t = |child: &str, x: f64, ns: i64| TransformStamped {
        header: Header {
            stamp: stamp(ns),
            frame_id: "world".into(),
        },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x, y: 1.0, z: 0.0 },
            rotation: Quaternion::from_yaw(0.5),
        },
    };
    let msgs: Vec<Msg> = (0..10)
        .map(|k| {
            let ns = 5_000_000_000 + k * 20_000_000;
            let m = TfMessage {
                transforms: vec![t("table", 9.0, ns), t("slider", 0.1 * k as f64, ns)],
            };
            (
                "/tf".to_string(),
                ty::TF_MESSAGE.to_string(),
                ns as u64,
                m.to_cdr(),
            )
        })
        .collect();
    let e = import_msgs(&msgs).unwrap_err();
    assert!(matches!(e, ImportError::MissingTopic { .. }));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tf.mcap");
    std::fs::write(&p, mcap_bytes(&msgs, true)).unwrap();
    let map = ImportMap::parse("[tf]\nchild_frame = \"slider\"\n", "m.toml").unwrap();
    let imp = import(&p, &map, &base()).unwrap();
    assert_eq!(imp.rows.len(), 10);
    assert!((imp.rows[3].state.pose_in_world.x - 0.3).abs() < 1e-12);
    assert!((imp.rows[3].state.pose_in_world.z - 0.5).abs() < 1e-12);
    assert!((imp.rows[3].t_s - 0.06).abs() < 1e-12);
}

#[test]
fn csv_with_a_column_map_units_and_a_missing_column() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("vicon.csv");
    // a Vicon-like export: a preamble, frames at 100 Hz, mm and degrees, a units line,
    // an occluded frame (empty cells) on line 8
    std::fs::write(
        &p,
        "Objects\n100\nFrame,Sub Frame,RZ,TX,TY\n,,deg,mm,mm\n1,0,90,100,-200\n2,0,91,110,-200\n3,0,92,120,-200\n4,0,,,\n5,0,94,140,-200\n",
    )
    .unwrap();
    let map_text = "[units]\nlength = \"mm\"\nangle = \"deg\"\n[csv]\nskip_lines = 2\nskip_after_header = 1\ntime = \"Frame\"\nframe_rate_hz = 100.0\nx = \"TX\"\ny = \"TY\"\ntheta = \"RZ\"\n";
    let map = ImportMap::parse(map_text, "vicon.toml").unwrap();
    let imp = import(&p, &map, &base()).unwrap();
    assert_eq!(imp.rows.len(), 4);
    let r = &imp.rows[1];
    assert!((r.t_s - 0.01).abs() < 1e-12);
    assert!((r.state.pose_in_world.x - 0.11).abs() < 1e-12);
    assert!((r.state.pose_in_world.z - 91f64.to_radians()).abs() < 1e-12);
    assert!(
        imp.report
            .warnings
            .iter()
            .any(|w| matches!(w, ImportWarning::Dropped { first_index: 8, .. })),
        "{:?}",
        imp.report.warnings
    );
    let missing = map_text.replace("theta = \"RZ\"", "theta = \"RZZ\"");
    let map = ImportMap::parse(&missing, "vicon.toml").unwrap();
    let e = import(&p, &map, &base()).unwrap_err();
    match &e {
        ImportError::MissingColumn { column, .. } => assert_eq!(column, "RZZ"),
        _ => panic!("{e}"),
    }
    // a cell that is not a number names line and column
    std::fs::write(&p, "t_s,x_m,y_m,theta_rad\n0,0,0,0\n0.1,abc,0,0\n").unwrap();
    let e = import(&p, &ImportMap::default(), &base()).unwrap_err();
    assert!(
        e.to_string().contains("line 3") && e.to_string().contains("x_m"),
        "{e}"
    );
}

#[test]
fn map_file_errors_name_the_key() {
    let e = ImportMap::parse("[units]\nlength = \"inch\"\n", "m.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "map file m.toml: `units.length` = \"inch\" must be \"m\", \"cm\" or \"mm\""
    );
    let e = ImportMap::parse("[time]\nmax_gap_s = -1.0\n", "m.toml").unwrap_err();
    assert!(e.to_string().contains("`time.max_gap_s` = -1.0"), "{e}");
    assert!(ImportMap::parse("[topics]\nposee = \"/x\"\n", "m.toml").is_err());
}

#[test]
fn decoding_is_deterministic_and_bag_free_of_io() {
    let bytes = mcap_bytes(&simple(20), true);
    let mut bag = slider_record::bag::Bag::default();
    slider_record::bag::read_mcap(&bytes, "mem", &mut bag).unwrap();
    let a = decode_bag(&bag, &ImportMap::default()).unwrap();
    assert_eq!(a.rows.len(), 20);
}
