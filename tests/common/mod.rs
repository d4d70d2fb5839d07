//! Helpers shared by integration tests.

/// `text` without its `[measurement]` table (from its header line to the next table
/// header), so that a test can add a measurement model of its own to a shipped scenario,
/// which since the calibration carries the realistic default.
pub fn without_measurement(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut skipping = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            skipping = t.starts_with("[measurement]");
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(
        !out.contains("[measurement]") && !out.contains("velocity_cutoff_hz"),
        "the [measurement] table is not removed cleanly"
    );
    out
}
