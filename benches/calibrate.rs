//! Speed of the calibration and of the report (criterion): one evaluation of the tuning
//! objective (the three 60 s holding runs of the training set, one core), one Table 2 fit
//! evaluation (the same three runs with the BLF on a disturbed platform), and the whole
//! `report` of the shipped scenarios (every controller, sensitivity, ablations, sweeps,
//! figures, HTML; all cores). `slider-twin calibrate` makes about 3000-6000 such runs;
//! it prints its own wall time.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};

use slider_twin::control::ControllerKind;
use slider_twin::run::{run, with_controller};
use slider_twin::scenario::Scenario;

const HOLDS: [&str; 3] = [
    "assets/scenarios/hold_noload.toml",
    "assets/scenarios/hold_box.toml",
    "assets/scenarios/hold_disk.toml",
];

fn bench_calibration(c: &mut Criterion) {
    let holds: Vec<Scenario> = HOLDS
        .iter()
        .map(|p| Scenario::load(Path::new(p)).unwrap())
        .collect();
    let mut g = c.benchmark_group("calibration");
    g.sample_size(20);
    for kind in [
        ControllerKind::Blf,
        ControllerKind::Asmc,
        ControllerKind::Pd,
    ] {
        let runs: Vec<Scenario> = holds.iter().map(|s| with_controller(s, kind)).collect();
        g.bench_function(format!("one_tuning_evaluation_{}", kind.as_str()), |b| {
            b.iter(|| {
                let mut dv = 0.0;
                for s in &runs {
                    dv += run(s, |_, _| {}).unwrap().metrics.delta_v_mps;
                }
                black_box(dv)
            })
        });
    }
    g.finish();
}

fn bench_report(c: &mut Criterion) {
    use slider_twin::report::{
        CalibrationSource, DEFAULT_CALIBRATION, ReportConfig, default_scenarios, generate,
    };
    let out: PathBuf = std::env::temp_dir().join("slider-twin-bench-report");
    let cfg = ReportConfig {
        scenarios: default_scenarios().unwrap(),
        out: out.clone(),
        calibration: CalibrationSource::Given(PathBuf::from(DEFAULT_CALIBRATION)),
        sensitivity: true,
        fidelity: true,
    };
    let mut g = c.benchmark_group("report");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(120));
    g.bench_function("shipped_scenarios_whole_report", |b| {
        b.iter(|| black_box(generate(&cfg, &|_, _| {}).unwrap().runs))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(out);
}

criterion_group!(benches, bench_calibration, bench_report);
criterion_main!(benches);
