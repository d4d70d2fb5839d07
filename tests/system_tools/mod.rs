//! System programs some tests need beyond the Rust toolchain (Xvfb for the window
//! viewer, ffmpeg and ffprobe for MP4): shared by every test that runs one, so that a
//! missing program fails the test, naming the program and the install command, instead
//! of passing without having checked anything. `scripts/test` installs them.
//!
//! Only `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1` turns that failure into a printed skip
//! (`SKIPPED: <test>: <tool> missing`), for a machine where the programs cannot be
//! installed; no other variable or value does.
#![allow(dead_code)]

/// The one variable that turns a missing program into a skip, with the value `1`.
pub const ALLOW_MISSING_VAR: &str = "SLIDER_TWIN_ALLOW_MISSING_TOOLS";

/// What installs every program these tests run (Debian/Ubuntu package names).
pub const INSTALL: &str = "apt-get install xvfb x11-apps imagemagick ffmpeg slurm-wlm munge";

/// Whether `program` is an executable file in a directory of `PATH`.
pub fn on_path(program: &str) -> bool {
    let Some(path) = std::env::var_os("PATH") else {
        return false;
    };
    std::env::split_paths(&path).any(|d| {
        let f = d.join(program);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::metadata(&f).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        }
        #[cfg(not(unix))]
        {
            f.is_file()
        }
    })
}

/// Whether the environment allows a skip: `SLIDER_TWIN_ALLOW_MISSING_TOOLS` is exactly `1`.
pub fn skips_allowed() -> bool {
    allows_skip(std::env::var(ALLOW_MISSING_VAR).ok().as_deref())
}

/// Whether a value of `SLIDER_TWIN_ALLOW_MISSING_TOOLS` allows a skip: only `1`.
pub fn allows_skip(value: Option<&str>) -> bool {
    value == Some("1")
}

/// True when every one of `programs` is on `PATH`. When one is missing, panics naming it
/// and [`INSTALL`], or, with `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1`, prints
/// `SKIPPED: <test>: <tool> missing` and returns false (the caller then returns).
#[must_use]
pub fn require(test: &str, programs: &[&str]) -> bool {
    require_with(test, programs, skips_allowed(), on_path)
}

/// [`require`] with the skip permission and the `PATH` look-up given (for its own test).
pub fn require_with(
    test: &str,
    programs: &[&str],
    allow_missing: bool,
    found: impl Fn(&str) -> bool,
) -> bool {
    let Some(missing) = programs.iter().find(|p| !found(p)) else {
        return true;
    };
    if allow_missing {
        // Straight to stderr, not through `eprintln!`, which the test harness captures
        // and hides for a passing test: the skip is seen in every run.
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "SKIPPED: {test}: {missing} missing");
        return false;
    }
    panic!(
        "{test}: `{missing}` is not on PATH; install it with `{INSTALL}` (as scripts/test does), \
         or set {ALLOW_MISSING_VAR}=1 to skip this test on purpose"
    );
}

/// A virtual X display (Xvfb, 1600x900, no TCP), killed on drop: for the window viewer's
/// tests and its frame-rate benchmark.
pub struct Xvfb {
    child: std::process::Child,
    /// The display's name for `DISPLAY` (`:N`).
    pub display: String,
}

impl Xvfb {
    /// A new display for `test`. Without Xvfb on PATH the test fails ([`require`]);
    /// `None` only when `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1` made that a skip.
    pub fn start(test: &str) -> Option<Self> {
        use std::io::BufRead;
        use std::process::{Command, Stdio};
        if !require(test, &["Xvfb"]) {
            return None;
        }
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1600x900x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut line = String::new();
        std::io::BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let n: u32 = line.trim().parse().expect("Xvfb prints its display number");
        Some(Self {
            child,
            display: format!(":{n}"),
        })
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// True when `python3` is on `PATH` and imports `module`. When either is missing, panics
/// naming it and `install` (for the module) or [`INSTALL`], or, with
/// `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1`, prints `SKIPPED: <test>: ...` and returns false.
/// The ROS 2 bridge tests and the bridge benchmark use it for `cyclonedds`.
#[must_use]
pub fn require_python_module(test: &str, module: &str, install: &str) -> bool {
    if !require(test, &["python3"]) {
        return false;
    }
    let imports = std::process::Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if imports {
        return true;
    }
    if skips_allowed() {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: {test}: python module {module} missing"
        );
        return false;
    }
    panic!(
        "{test}: the python module {module} is missing: {install} (as scripts/test does), \
         or set {ALLOW_MISSING_VAR}=1 to skip this test on purpose"
    );
}
