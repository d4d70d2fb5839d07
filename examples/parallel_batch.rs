//! A batch of runs in parallel: one scenario, several seeds of its motion-capture noise,
//! each run in memory on a rayon pool (all cores), metrics printed in seed order.
//!
//! `cargo run --example parallel_batch [scenario.toml] [runs]`

use std::path::PathBuf;

use rayon::prelude::*;
use slider_twin::run::run;
use slider_twin::scenario::Scenario;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hold_noload.toml")
    });
    let runs: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(8);
    let mut base = Scenario::load(&path)?;
    base.file.duration_s = 20.0;
    let results: Vec<_> = (1..=runs)
        .into_par_iter()
        .map(|seed| {
            let mut s = base.clone();
            s.file.seed = seed;
            run(&s, |_, _| {}).map(|r| (seed, r.metrics))
        })
        .collect();
    for r in results {
        let (seed, m) = r?;
        println!(
            "seed {seed:3}: rms x {:.5} m, y {:.5} m, theta {:.5} rad, delta-V {:.4} m/s",
            m.rms.x, m.rms.y, m.rms.theta, m.delta_v_mps
        );
    }
    Ok(())
}
