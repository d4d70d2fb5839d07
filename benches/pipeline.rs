//! Speed of the pipeline (criterion): a whole 180 s tracking run headless, the same run
//! writing its run directory (`log.csv`, the real `run_to_dir`), one allocation solve
//! (fast path and clarabel), one controller update, and bare rapier stepping of the
//! same body for the same simulated time (the floor the pipeline is compared against),
//! and the pick-up experiment stretched to 180 s with two free payloads and the table's
//! walls (`contacts_180s`, which prints its real-time factor). After the run group it prints the medians of its own samples: the real-time factor of
//! the run with its log and its ratio to bare rapier stepping.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use slider_twin::actuation::allocation::{Allocator, ClarabelAllocator};
use slider_twin::control::Controller;
use slider_twin::control::asmc::Asmc;
use slider_twin::control::blf::Blf;
use slider_twin::msg::{ControlInput, Measurement, Vec3};
use slider_twin::plant::Plant;
use slider_twin::scenario::Scenario;
use slider_twin::session::RunSession;

/// The allocator of the `slider-twin` binary (src/main.rs), so that the run measured here
/// is the run the command makes.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn tracking() -> Scenario {
    Scenario::load(Path::new("assets/scenarios/tracking.toml")).unwrap()
}

/// Median time of one iteration over the samples criterion took (`iter_custom`).
fn median_per_iter(samples: &[(u64, Duration)]) -> f64 {
    let mut v: Vec<f64> = samples
        .iter()
        .map(|(n, d)| d.as_secs_f64() / *n as f64)
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_run(c: &mut Criterion) {
    let s = tracking();
    let mut g = c.benchmark_group("tracking_180s");
    g.sample_size(20);
    g.bench_function("pipeline_blf", |b| {
        b.iter(|| {
            let mut session = RunSession::new(&s).unwrap();
            session.run_to_end().unwrap();
            black_box(session.rows().len())
        })
    });
    // the whole run as `slider-twin run` does it: log.csv, scenario.toml, metrics.json
    let dir = tempfile::tempdir().unwrap();
    let mut with_log: Vec<(u64, Duration)> = Vec::new();
    g.bench_function("pipeline_blf_writing_run_dir", |b| {
        b.iter_custom(|n| {
            let t0 = Instant::now();
            for _ in 0..n {
                let r = slider_twin::run::run_to_dir(&s, dir.path(), |_, _| {}).unwrap();
                black_box(r.rows.len());
            }
            let d = t0.elapsed();
            with_log.push((n, d));
            d
        })
    });
    let steps = s.n_ticks() * s.steps_per_tick();
    // a `Plant` stepped as many physics steps with zero thrust (valves closed)
    let mut bare: Vec<(u64, Duration)> = Vec::new();
    g.bench_function("bare_rapier_steps", |b| {
        b.iter_custom(|n| {
            let t0 = Instant::now();
            for _ in 0..n {
                let f = &s.file;
                let mut plant =
                    Plant::new(&s.platform, &f.payloads, &f.initial, f.timing.physics_dt_s)
                        .unwrap();
                for _ in 0..steps {
                    plant.step_free();
                }
                black_box(plant.state());
            }
            let d = t0.elapsed();
            bare.push((n, d));
            d
        })
    });
    // (`--profile-time` takes no samples: nothing to print)
    if with_log.is_empty() || bare.is_empty() {
        g.finish();
        return;
    }
    let (run_s, bare_s) = (median_per_iter(&with_log), median_per_iter(&bare));
    let sim_s = s.n_ticks() as f64 * s.file.timing.control_period_s;
    println!(
        "tracking {sim_s} s with its run directory: median {:.1} ms = {:.0}x real time; bare rapier ({steps} steps, zero thrust): median {:.1} ms; ratio run / bare rapier = {:.2}",
        run_s * 1e3,
        sim_s / run_s,
        bare_s * 1e3,
        run_s / bare_s
    );
    // The same body with the same colliders over the run: payloads attached and detached
    // at the scenario's times, nothing else applied.
    g.bench_function("bare_rapier_steps_with_payload_schedule", |b| {
        let f = &s.file;
        let dt = f.timing.physics_dt_s;
        let mut events: Vec<(usize, usize, bool)> = Vec::new();
        for ev in &f.events {
            let p = f
                .payloads
                .iter()
                .position(|p| p.name == ev.payload)
                .unwrap();
            events.push(((ev.attach_s / dt).round() as usize, p, true));
            if let Some(d) = ev.detach_s {
                events.push(((d / dt).round() as usize, p, false));
            }
        }
        events.sort();
        b.iter(|| {
            let mut plant = Plant::new(&s.platform, &f.payloads, &f.initial, dt).unwrap();
            let mut next = 0;
            for k in 0..steps {
                while next < events.len() && events[next].0 == k {
                    let (_, p, on) = events[next];
                    if on {
                        plant.attach(p)
                    } else {
                        plant.detach(p)
                    }
                    next += 1;
                }
                plant.step_free();
            }
            black_box(plant.state())
        })
    });
    // The same body with the same thruster impulses: the valve sequence of a pipeline run,
    // rebuilt from its log (PWM period = control period, valves open from the start of the
    // period), replayed on a fresh plant with the same payload schedule. Rapier's own cost
    // of being actuated (any mutable access to a body resets its solver caches) is in here.
    g.bench_function("rapier_steps_replaying_the_runs_valves", |b| {
        let f = &s.file;
        let dt = f.timing.physics_dt_s;
        let spt = s.steps_per_tick();
        assert_eq!(f.pwm.period_s, f.timing.control_period_s);
        let rows = slider_twin::run::run(&s, |_, _| {}).unwrap().rows;
        let tmax = s.platform.thrust_max_n;
        let on_steps: Vec<[usize; 8]> = rows
            .iter()
            .map(|r| {
                r.delivered
                    .thrust_n
                    .map(|t| (t * f.timing.control_period_s / (tmax * dt)).round() as usize)
            })
            .collect();
        let payload_masks: Vec<Vec<bool>> = rows
            .iter()
            .map(|r| {
                f.payloads
                    .iter()
                    .map(|p| r.payloads.split('+').any(|n| n == p.name))
                    .collect()
            })
            .collect();
        b.iter(|| {
            let mut plant = Plant::new(&s.platform, &f.payloads, &f.initial, dt).unwrap();
            for (k, n) in on_steps.iter().enumerate() {
                for (p, on) in payload_masks[k].iter().enumerate() {
                    if *on != plant.attached()[p] {
                        if *on {
                            plant.attach(p)
                        } else {
                            plant.detach(p)
                        }
                    }
                }
                for j in 0..spt {
                    let valves = n.map(|steps| j < steps);
                    plant.step(&valves);
                }
            }
            black_box(plant.state())
        })
    });
    g.finish();
}

/// The pick-up experiment (`assets/contact/dock_carry.toml`) stretched to 180 s, with a
/// second free payload (a 5 kg disk resting in a corner of the table): two free bodies,
/// four walls, the capture, the latch and the release.
fn dock_carry_two_payloads() -> Scenario {
    let text = std::fs::read_to_string("assets/contact/dock_carry.toml")
        .unwrap()
        .replacen("duration_s = 100.0", "duration_s = 180.0", 1)
        + "\n[[free_payloads]]\nname = \"disk\"\nmass_kg = 5.0\nshape = { kind = \"disk\", radius_m = 0.15 }\npose = [-1.0, -1.0, 0.0]\n";
    let s =
        Scenario::from_str_at(&text, Some(Path::new("assets/contact/dock_carry.toml"))).unwrap();
    assert_eq!(s.file.free_payloads.len(), 2);
    s
}

fn bench_contacts(c: &mut Criterion) {
    let s = dock_carry_two_payloads();
    let mut g = c.benchmark_group("contacts_180s");
    g.sample_size(10);
    let dir = tempfile::tempdir().unwrap();
    let mut samples: Vec<(u64, Duration)> = Vec::new();
    g.bench_function("two_free_payloads_writing_run_dir", |b| {
        b.iter_custom(|n| {
            let t0 = Instant::now();
            for _ in 0..n {
                let r = slider_twin::run::run_to_dir(&s, dir.path(), |_, _| {}).unwrap();
                black_box(r.rows.len());
            }
            let d = t0.elapsed();
            samples.push((n, d));
            d
        })
    });
    g.finish();
    if samples.is_empty() {
        return;
    }
    let run_s = median_per_iter(&samples);
    let sim_s = s.file.duration_s;
    println!(
        "dock-carry {sim_s} s with two free payloads, walls and its run directory: median {:.1} ms = {:.0}x real time",
        run_s * 1e3,
        sim_s / run_s
    );
}

fn wrenches() -> Vec<Vec3> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..256)
        .map(|k| {
            // half inside the achievable set, half beyond it
            let scale = if k % 2 == 0 { 1.0 } else { 4.0 };
            Vec3::new(
                scale * rng.random_range(-1.0..1.0),
                scale * rng.random_range(-1.0..1.0),
                scale * rng.random_range(-0.25..0.25),
            )
        })
        .collect()
}

fn bench_allocation(c: &mut Criterion) {
    let s = tracking();
    let ws = wrenches();
    let mut g = c.benchmark_group("allocation");
    let mut fast = Allocator::new(&s.platform, &s.file.allocation).unwrap();
    let mut k = 0;
    g.bench_function("active_set_solve", |b| {
        b.iter(|| {
            k = (k + 1) % ws.len();
            black_box(fast.allocate(&ws[k]))
        })
    });
    let mut reference = ClarabelAllocator::new(&s.platform, &s.file.allocation).unwrap();
    g.bench_function("clarabel_solve", |b| {
        b.iter(|| {
            k = (k + 1) % ws.len();
            black_box(reference.allocate(&ws[k]))
        })
    });
    g.finish();
}

fn bench_controllers(c: &mut Criterion) {
    let s = tracking();
    let f = &s.file;
    let t_s = 20.0;
    let reference = f.reference.at(t_s);
    let measurement = Measurement {
        t_s,
        pose_in_world: reference.pose_in_world + Vec3::new(0.02, -0.01, 0.05),
        vel_in_world: reference.vel_in_world + Vec3::new(0.01, 0.0, -0.02),
    };
    let input = ControlInput {
        t_s,
        dt_s: f.timing.control_period_s,
        measurement,
        reference,
        error: slider_twin::control::tracking_error(&measurement, &reference),
        bounds: f.bounds.at(t_s),
    };
    let mut g = c.benchmark_group("controller_update");
    let mut blf = Blf::new(f.blf.clone());
    g.bench_function("blf", |b| {
        b.iter(|| {
            blf.reset();
            black_box(blf.update(black_box(&input)))
        })
    });
    let mut asmc = Asmc::new(f.asmc.clone());
    g.bench_function("asmc", |b| {
        b.iter(|| {
            asmc.reset();
            black_box(asmc.update(black_box(&input)))
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_run,
    bench_contacts,
    bench_allocation,
    bench_controllers
);
criterion_main!(benches);
