//! The bridge's speed targets (median 2 ms, p99 10 ms, 200 lockstep ticks/s), against
//! the independent Python peer of the tests (`tests/ros_peer.py`, Cyclone DDS: `pip
//! install cyclonedds`) on loopback:
//!
//! - lockstep: at least 200 control ticks per second. Criterion measures the time of 100
//!   lockstep ticks (`iter_custom`: each call is one bridged run of the shipped
//!   `assets/scenarios/hold_noload.toml` cut to whole hundreds of ticks, and the time
//!   returned is the bridge's own wall time from its first pose to its last tick, without
//!   the peer discovery before it); its throughput line is ticks per second.
//! - pose published to command received and applied: median at most 2 ms, 99th
//!   percentile at most 10 ms. Printed from the bridge's own per-tick measurements:
//!   lockstep over every run criterion made (published to received and the tick run), and
//!   one realtime run of 20 s (200 ticks; published to received, the tick runs at the
//!   next period by design).
//!
//! `cargo bench -p slider-ros --bench bridge`. The bench calls the library's
//! [`run_bridge`] rather than the binary: it needs nothing of the CLI, and the peer is
//! the only other process. One peer serves every run (the bridge's participant is new
//! each run). Without python3 or cyclonedds it panics naming the install.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use criterion::{Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use slider_core::scenario::Scenario;
use slider_ros::bridge::{BridgeConfig, BridgeOutcome, ClockMode, Latency, run_bridge};
use slider_ros::dds::DdsConfig;
use slider_sim::session::Interrupt;

#[path = "../../../tests/system_tools/mod.rs"]
mod system_tools;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
/// The DDS domain of the bench (the tests use 61 to 70).
const DOMAIN: u16 = 91;
/// Lockstep ticks per criterion iteration.
const TICKS_PER_ITER: u64 = 100;

/// The Python peer, killed when dropped.
struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn peer() -> Peer {
    Peer(
        Command::new("python3")
            .arg(format!("{ROOT}/tests/ros_peer.py"))
            .args(["--domain", &DOMAIN.to_string(), "--mode", "pd"])
            // it serves every run: never idle long enough to exit on its own
            .args(["--idle-exit-s", "600", "--timeout-s", "3600"])
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python3 starts"),
    )
}

/// The shipped hold scenario cut to `ticks` ticks (metrics from the start).
fn scenario(ticks: u64) -> Scenario {
    let mut s = Scenario::load(Path::new(&format!(
        "{ROOT}/assets/scenarios/hold_noload.toml"
    )))
    .expect("the shipped scenario loads");
    s.file.duration_s = ticks as f64 * s.file.timing.control_period_s;
    s.file.metrics.peak_after_s = 0.0;
    assert_eq!(s.n_ticks() as u64, ticks);
    s
}

/// One bridged run of `ticks` ticks against the running peer.
fn bridged(ticks: u64, clock: ClockMode) -> BridgeOutcome {
    let s = scenario(ticks);
    let dir = tempfile::tempdir().expect("a temporary directory");
    let cfg = BridgeConfig {
        clock,
        dds: DdsConfig {
            domain_id: DOMAIN,
            loopback: true,
        },
        command_timeout_s: 0.5,
        wait_peer_s: 30.0,
    };
    let out = run_bridge(&s, dir.path(), &cfg, Interrupt::new()).expect("the bridge runs");
    let st = &out.stats;
    assert_eq!(st.ticks as u64, ticks, "{st:?}");
    assert_eq!(
        (st.commanded_ticks, st.timeout_ticks),
        (st.ticks, 0),
        "every tick on the peer's answer: {st:?}"
    );
    out
}

fn print_latency(what: &str, samples_ms: &[f64]) {
    let l = Latency::of(samples_ms).expect("latency samples");
    println!(
        "bridge {what}: pose published to command applied: median {:.3} ms, p99 {:.3} ms, \
         max {:.3} ms over {} ticks (targets: median <= 2 ms, p99 <= 10 ms)",
        l.median, l.p99, l.max, l.n
    );
}

fn bench(c: &mut Criterion) {
    assert!(
        system_tools::require_python_module("bench bridge", "cyclonedds", "pip install cyclonedds"),
        "the bench needs the Python peer"
    );
    let _peer = peer();

    let rt = bridged(200, ClockMode::Realtime);
    assert_eq!(rt.stats.late_ticks, 0, "{:?}", rt.stats);

    let mut lock_ms = Vec::new();
    let (mut runs, mut ticks, mut wall_s) = (0usize, 0u64, 0.0f64);
    let mut g = c.benchmark_group("bridge");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        // one short run is enough to warm up; each run's peer discovery (about a second)
        // is outside the measured time but not outside criterion's wall clock
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(40))
        .throughput(Throughput::Elements(TICKS_PER_ITER));
    g.bench_function("lockstep_100_ticks_with_python_peer", |b| {
        b.iter_custom(|iters| {
            let n = iters * TICKS_PER_ITER;
            let out = bridged(n, ClockMode::Lockstep);
            lock_ms.extend_from_slice(&out.latencies_ms);
            runs += 1;
            ticks += n;
            wall_s += out.ticks_wall_s;
            Duration::from_secs_f64(out.ticks_wall_s)
        })
    });
    g.finish();

    print_latency("lockstep", &lock_ms);
    print_latency(
        "realtime (20 s, pose to command received)",
        &rt.latencies_ms,
    );
    println!(
        "bridge lockstep: {:.0} ticks/s over {ticks} ticks in {} runs (target: 200)",
        ticks as f64 / wall_s,
        runs
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
