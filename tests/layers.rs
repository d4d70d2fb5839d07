//! The workspace's layering, read from the crates' manifests: the physics engine, the
//! GPU and the window system each stay in their own crate, and no crate depends on one
//! above it. The compiler enforces whatever the manifests allow; this test keeps the
//! manifests from allowing more.

use std::collections::BTreeMap;

fn manifests() -> BTreeMap<String, Vec<String>> {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(format!("{root}/crates")).unwrap() {
        let path = e.unwrap().path().join("Cargo.toml");
        let t: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let name = t["package"]["name"].as_str().unwrap().to_string();
        let deps = t
            .get("dependencies")
            .and_then(|d| d.as_table())
            .map(|d| d.keys().cloned().collect())
            .unwrap_or_default();
        out.insert(name, deps);
    }
    out
}

#[test]
fn heavy_dependencies_stay_in_their_layer() {
    let m = manifests();
    assert_eq!(m.len(), 13, "{:?}", m.keys());
    // The feature-unification crate has no code and no crate of ours below it.
    assert!(
        m["workspace-hack"]
            .iter()
            .all(|d| !d.starts_with("slider-"))
    );
    let users = |dep: &str| -> Vec<&str> {
        m.iter()
            .filter(|(_, d)| d.iter().any(|x| x == dep))
            .map(|(n, _)| n.as_str())
            .collect()
    };
    assert_eq!(users("rapier2d"), ["slider-plant"]);
    assert_eq!(users("winit"), ["slider-viewer"]);
    assert_eq!(users("wgpu"), ["slider-render", "slider-viewer"]);
    assert_eq!(users("plotters"), ["slider-doc"]);
    // The scope panels: egui lays them out and egui-wgpu draws them, in the renderer
    // (off-screen, no window); the window glue of egui (egui-winit) may only be the
    // viewer's.
    assert_eq!(users("egui"), ["slider-render"]);
    assert_eq!(users("egui-wgpu"), ["slider-render"]);
    assert!(users("egui-winit").iter().all(|c| *c == "slider-viewer"));
    // Python bindings only in the extension crate, Parquet only in the sweeps.
    assert_eq!(users("pyo3"), ["slider-py"]);
    assert_eq!(users("numpy"), ["slider-py"]);
    assert_eq!(users("parquet"), ["slider-sweep"]);
    assert_eq!(users("arrow-array"), ["slider-sweep"]);
    // DDS (ros2-client on RustDDS) only in the ROS 2 front ends.
    assert_eq!(users("ros2-client"), ["slider-ros"]);
}

#[test]
fn each_crate_uses_only_the_layers_below_it() {
    // Rank of each layer; a crate may depend only on crates of lower rank.
    let rank: BTreeMap<&str, u8> = [
        ("slider-core", 0),
        ("slider-doc", 0),
        ("slider-plant", 1),
        ("slider-render", 1),
        ("slider-sim", 2),
        ("slider-viewer", 3),
        ("slider-sweep", 3),
        ("slider-report", 4),
        ("slider-record", 1),
        ("slider-ident", 3),
        ("slider-py", 4),
        ("slider-ros", 3),
    ]
    .into();
    for (name, deps) in manifests() {
        for d in deps.iter().filter(|d| d.starts_with("slider-")) {
            assert!(
                rank[d.as_str()] < rank[name.as_str()],
                "{name} depends on {d}, which is not below it"
            );
        }
    }
    let m = manifests();
    // The renderer knows log rows and frames, not the loop, the plant or the scenario runs.
    let ours = |c: &str| -> Vec<String> {
        m[c].iter()
            .filter(|d| d.starts_with("slider-"))
            .cloned()
            .collect()
    };
    assert_eq!(ours("slider-render"), ["slider-core"]);
    assert_eq!(ours("slider-plant"), ["slider-core"]);
    // Recordings speak slider-core's log, scenario and metrics, nothing of the loop.
    assert_eq!(ours("slider-record"), ["slider-core"]);
    // Identification replays through the plant and the loop, never rapier itself.
    assert_eq!(
        ours("slider-ident"),
        ["slider-core", "slider-doc", "slider-plant", "slider-sim"]
    );
    assert!(m["slider-core"].iter().all(|d| !d.starts_with("slider-")));
    // The Python package is a front end over the loop and the sweeps: no renderer or window.
    assert_eq!(
        ours("slider-py"),
        ["slider-core", "slider-plant", "slider-sim", "slider-sweep"]
    );
    // The ROS 2 front ends run the loop through the run session and speak the
    // interface of slider-record; no renderer, no plant of their own.
    assert_eq!(
        ours("slider-ros"),
        ["slider-core", "slider-record", "slider-sim"]
    );
}

/// `cargo tree -e features` of one build: each package (`name vX.Y.Z`) with the feature
/// sets it is compiled with (one per target and host use).
fn features_of(args: &[&str]) -> BTreeMap<String, std::collections::BTreeSet<String>> {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "--locked",
            "--offline",
            "--prefix",
            "none",
            "-f",
            "{p} [{f}]",
        ])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut m: BTreeMap<String, std::collections::BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let line = line.trim_end_matches(" (*)");
        let (Some(open), true) = (line.rfind(" ["), line.ends_with(']')) else {
            continue;
        };
        let mut words = line[..open].split_whitespace();
        let key = format!("{} {}", words.next().unwrap(), words.next().unwrap_or(""));
        m.entry(key)
            .or_default()
            .insert(line[open + 2..line.len() - 1].to_string());
    }
    m
}

#[test]
fn the_test_build_and_the_python_build_enable_the_same_features() {
    // `cargo test` builds the default members with their dev-dependencies; maturin builds
    // crates/slider-py alone. A dependency both use must be compiled with the same
    // features in both, or `pip install ./python` compiles it (and all above it: rapier,
    // nalgebra, our crates) a second time. crates/workspace-hack asks for the union.
    let tests = features_of(&["-e", "normal,build,dev"]);
    let python = features_of(&["-p", "slider-py", "-e", "normal,build"]);
    let differ: Vec<String> = python
        .iter()
        .filter_map(|(k, f)| {
            // a package used both for the target and by build scripts or proc macros has
            // two feature sets; `cargo tree` does not say which is which, so each of the
            // Python build's sets must be one of the test build's
            let t = tests.get(k)?;
            (!f.is_subset(t)).then(|| format!("{k}: tests {t:?}, python {f:?}"))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "add these features to crates/workspace-hack/Cargo.toml:\n{}",
        differ.join("\n")
    );
}

/// The per-crate optimisation levels of one profile in the root manifest.
fn opt_levels(manifest: &toml::Table, profile: &str) -> BTreeMap<String, i64> {
    manifest["profile"][profile]["package"]
        .as_table()
        .unwrap_or_else(|| panic!("[profile.{profile}.package] is missing"))
        .iter()
        .map(|(name, t)| {
            let level = t["opt-level"]
                .as_integer()
                .unwrap_or_else(|| panic!("[profile.{profile}.package.{name}] has no opt-level"));
            (name.clone(), level)
        })
        .collect()
}

#[test]
fn the_test_build_and_the_release_build_optimise_the_same_crates() {
    // Dependencies are compiled unoptimised except the ones on a measured hot path (3);
    // the front ends' own code is unoptimised too (0). The two profiles keep one list,
    // each name is a package of the lock file (a renamed or dropped crate would silently
    // fall back to the default), and the crates the benchmarks time are on it.
    let root = env!("CARGO_MANIFEST_DIR");
    let manifest: toml::Table = std::fs::read_to_string(format!("{root}/Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let dev = opt_levels(&manifest, "dev");
    let release = opt_levels(&manifest, "release");
    assert_eq!(
        dev, release,
        "[profile.dev.package] and [profile.release.package] differ"
    );
    assert_eq!(dev["*"], 0);
    let lock: toml::Table = std::fs::read_to_string(format!("{root}/Cargo.lock"))
        .unwrap()
        .parse()
        .unwrap();
    let locked: std::collections::BTreeSet<&str> = lock["package"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    for (name, level) in &dev {
        if name != "*" {
            assert!(
                locked.contains(name.as_str()),
                "{name} is not in Cargo.lock"
            );
            assert!(matches!(level, 0 | 3), "{name}: opt-level {level}");
        }
    }
    for hot in [
        "rapier2d-f64",
        "parry2d-f64",
        "nalgebra",
        "clarabel",
        "zmij",
        "mimalloc",
        "rand_chacha",
        "png",
        "fdeflate",
        "epaint",
        "rayon",
    ] {
        assert_eq!(dev.get(hot), Some(&3), "{hot} is not fully optimised");
    }
}
