//! Software versions for the report: this crate's, the key dependencies' from the
//! `Cargo.lock` compiled in, the git commit and rustc found at report time (both optional).

use std::process::Command;

/// `Cargo.lock` as it was when the binary was built.
const CARGO_LOCK: &str = include_str!("../../../Cargo.lock");

/// The dependencies the report names.
pub const KEY_CRATES: [&str; 7] = [
    "rapier2d-f64",
    "parry2d-f64",
    "nalgebra",
    "clarabel",
    "wgpu",
    "plotters",
    "rayon",
];

/// `(name, version)` of each key crate in the compiled-in `Cargo.lock` (every version of
/// it, joined with `, `, should there be several).
pub fn locked_versions() -> Vec<(String, String)> {
    let lock: toml::Table = match toml::from_str(CARGO_LOCK) {
        Ok(t) => t,
        Err(_) => return Vec::new(),
    };
    let packages = lock
        .get("package")
        .and_then(|p| p.as_array())
        .cloned()
        .unwrap_or_default();
    KEY_CRATES
        .iter()
        .map(|name| {
            let versions: Vec<String> = packages
                .iter()
                .filter(|p| p.get("name").and_then(|n| n.as_str()) == Some(name))
                .filter_map(|p| p.get("version").and_then(|v| v.as_str()).map(String::from))
                .collect();
            let v = if versions.is_empty() {
                "not in Cargo.lock".to_string()
            } else {
                versions.join(", ")
            };
            (name.to_string(), v)
        })
        .collect()
}

fn output_of(cmd: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(cmd).args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// The git commit of the working directory, with `(modified)` when the tree has changes;
/// None without git or outside a repository.
pub fn git_commit() -> Option<String> {
    let head = output_of("git", &["rev-parse", "HEAD"])?;
    let dirty = output_of("git", &["status", "--porcelain", "--untracked-files=no"]).is_some();
    Some(if dirty {
        format!("{head} (with uncommitted changes)")
    } else {
        head
    })
}

/// `rustc --version` of the rustc on PATH at report time (not necessarily the compiler
/// of this binary).
pub fn rustc_on_path() -> Option<String> {
    output_of("rustc", &["--version"])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lock_file_names_the_key_crates() {
        let v = locked_versions();
        let plotters = v.iter().find(|(n, _)| n == "plotters").unwrap();
        assert_eq!(plotters.1, "0.3.7");
        let rapier = v.iter().find(|(n, _)| n == "rapier2d-f64").unwrap();
        assert_eq!(rapier.1, "0.36.1");
    }
}
