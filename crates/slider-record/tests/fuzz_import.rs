//! Fuzz target of the importer: a small valid bag (poses, commands, valves, payload
//! events, an exported twin run's topics) mutated by seeded random edits (bit flips,
//! byte overwrites, cuts, inserted and deleted runs). Every input must give a typed
//! error or an import whose rows are all finite and read back as a log; nothing may
//! panic. `cargo test` runs 400 inputs; `FUZZ_CASES=100000 cargo test --release -p
//! slider-record --test fuzz_import -- --ignored` the long run (`FUZZ_SEED` picks another
//! seed).

mod common;

use common::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_record::ros::type_name as ty;
use slider_record::{ImportMap, import};

fn seed_bag() -> Vec<u8> {
    let mut msgs = simple(60);
    msgs.push((
        "/slider/valves".into(),
        ty::UINT8_ARRAY.into(),
        1_100_000_000,
        u8s(&[1, 0, 0, 0, 0, 0, 0, 1]),
    ));
    msgs.push((
        "/slider/payload".into(),
        ty::STRING.into(),
        1_200_000_000,
        text("attach box"),
    ));
    msgs.push((
        "/slider/reference".into(),
        ty::POSE_STAMPED.into(),
        1_000_000_000,
        pose_msg(1_000_000_000, [0.5, 0.0, 0.0]),
    ));
    msgs.sort_by_key(|m| m.2);
    mcap_bytes(&msgs, false)
}

fn mutate(rng: &mut ChaCha8Rng, base: &[u8]) -> Vec<u8> {
    let mut b = base.to_vec();
    for _ in 0..rng.random_range(1..6) {
        if b.is_empty() {
            break;
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..5) {
            0 => b[i] ^= 1 << rng.random_range(0..8),
            1 => b[i] = rng.random(),
            2 => b.truncate(i),
            3 => {
                let n = rng.random_range(1..16);
                for _ in 0..n {
                    b.insert(i, rng.random());
                }
            }
            _ => {
                let n = rng.random_range(1..16).min(b.len() - i);
                b.drain(i..i + n);
            }
        }
    }
    b
}

fn run(cases: usize, seed: u64) {
    let base = seed_bag();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fuzz.mcap");
    let scenario = common::base();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut ok, mut refused) = (0usize, 0usize);
    for case in 0..cases {
        let bytes = mutate(&mut rng, &base);
        std::fs::write(&path, &bytes).unwrap();
        let r = std::panic::catch_unwind(|| import(&path, &ImportMap::default(), &scenario));
        match r {
            Err(_) => {
                let keep = dir.path().join(format!("panic-{seed}-{case}.mcap"));
                std::fs::copy(&path, &keep).unwrap();
                panic!(
                    "case {case} (seed {seed}) panicked; input kept at {}",
                    keep.display()
                );
            }
            Ok(Err(e)) => {
                assert!(!e.to_string().is_empty());
                refused += 1;
            }
            Ok(Ok(imp)) => {
                for r in &imp.rows {
                    assert!(
                        r.first_non_finite().is_none(),
                        "case {case}: non-finite row"
                    );
                }
                let mut buf = Vec::new();
                slider_core::log::write_csv(&mut buf, &imp.rows).unwrap();
                slider_core::log::read_csv(std::str::from_utf8(&buf).unwrap(), "fuzz").unwrap();
                ok += 1;
            }
        }
    }
    eprintln!("fuzz_import: {cases} inputs, {ok} imported, {refused} refused");
}

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn fuzz_import_short() {
    run(400, env("FUZZ_SEED", 13));
}

#[test]
#[ignore]
fn fuzz_import_long() {
    run(env("FUZZ_CASES", 100_000) as usize, env("FUZZ_SEED", 13));
}

/// Found by `fuzz_import_long` (seed 13, case 2733): a reference topic whose only message
/// was non-finite left an empty series, and a row before any reference indexed its first
/// element. A topic with no usable message is now treated as absent.
#[test]
fn regression_reference_topic_with_only_a_nan_message() {
    let mut msgs = simple(20);
    msgs.push((
        "/slider/reference".into(),
        ty::POSE_STAMPED.into(),
        1_000_000_000,
        pose_msg(1_000_000_000, [f64::NAN, 0.0, 0.0]),
    ));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.mcap");
    std::fs::write(&p, mcap_bytes(&msgs, true)).unwrap();
    let imp = import(&p, &ImportMap::default(), &common::base()).unwrap();
    assert_eq!(imp.rows.len(), 20);
    assert!(
        imp.report
            .warning_text
            .iter()
            .any(|w| w.contains("/slider/reference") && w.contains("non-finite"))
    );
}
