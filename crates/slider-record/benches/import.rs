//! Importing a 10-minute bag with 100 Hz poses and 10 Hz thrust commands and valve
//! states (60,000 poses, 6,000 commands, 6,000 valve messages; MCAP, chunked, no
//! compression): the budget is 2 s. `cargo bench -p slider-record --bench import`.

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/common/mod.rs"]
mod common;

use slider_record::ros::type_name as ty;
use slider_record::{ImportMap, import};

fn ten_minutes() -> Vec<u8> {
    let mut msgs = Vec::with_capacity(72_000);
    for k in 0..60_000usize {
        let ns = 1_000_000_000 + k as i64 * 10_000_000;
        let t = k as f64 * 0.01;
        msgs.push((
            "/slider/pose".to_string(),
            ty::POSE_STAMPED.to_string(),
            ns as u64,
            common::pose_msg(
                ns,
                [0.6 * (t / 60.0).cos(), 0.6 * (t / 60.0).sin(), 0.01 * t],
            ),
        ));
        if k % 10 == 0 {
            msgs.push((
                "/slider/thrust_cmd".to_string(),
                ty::FLOAT64_ARRAY.to_string(),
                ns as u64,
                common::f64s(&[0.1, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.7]),
            ));
            msgs.push((
                "/slider/valves".to_string(),
                ty::UINT8_ARRAY.to_string(),
                ns as u64,
                common::u8s(&[1, 0, 0, 1, 0, 0, 0, 1]),
            ));
        }
    }
    common::mcap_bytes(&msgs, true)
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ten_minutes.mcap");
    std::fs::write(&path, ten_minutes()).unwrap();
    let base = common::base();
    let map = ImportMap::default();
    let mut g = c.benchmark_group("import");
    g.sample_size(10);
    g.bench_function("ten_minute_bag_100hz_poses_10hz_commands", |b| {
        b.iter(|| {
            let imp = import(&path, &map, &base).unwrap();
            assert_eq!(imp.rows.len(), 60_000);
            imp
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
