//! `identify` on a 180 s recording with eight parameters (mass, inertia, latency, torque
//! bias, two force biases, two tilts), the speed target (at most 60 s on a
//! 2-core machine). The recording is made once, as in the tests (tests/common).

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    let truth = common::Truth {
        mass_scale: 1.08,
        thrust_factors: [1.0; 8],
        latency_s: 0.025,
        torque_bias_nm: 0.012,
        noise_std: [0.0005, 0.0005, 0.001],
        seed: 7,
    };
    common::make_recording(&dir, 180.0, &truth);
    let rec = slider_ident::Recording::load(&dir).unwrap();
    let opts = slider_ident::Options {
        params: slider_ident::parse_list(
            "mass_kg,izz_kgm2,latency_s,torque_bias_nm,force_bias,tilt",
        )
        .unwrap(),
        window_s: 3.0,
    };
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("180s_8_params", |b| {
        b.iter(|| slider_ident::identify(&rec, &opts, &mut |_| {}).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
