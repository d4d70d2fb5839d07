//! `sweep.progress`: the rows of a running sweep, appended as cases complete, each with
//! a checksum, so a rerun (after a pre-emption, a kill, a node failure) skips the cases
//! that are already done and runs only the rest.
//!
//! Input: the sweep's identity (hash, case count, shard) and rows as they complete;
//! output: the file, and on reading it back the complete rows. The file is
//!
//! ```text
//! slider-twin sweep progress 1 <sweep hash, 16 hex> <cases> <I>/<N>|all\n
//! <checksum, 16 hex> <length in bytes> <the row's sweep.csv record>\n
//! ...
//! ```
//!
//! The checksum is FNV-1a 64 ([`crate::spec::fnv1a64`]) of the record's bytes; the length
//! frames the record (a CSV cell may hold a newline). An entry is complete when its
//! checksum, length and final newline are all there and match and its record reads as a
//! row of this shard that no earlier entry holds. Each entry is written with one `write`
//! under a lock, so a process killed mid-write leaves at most one torn entry, at the end:
//! reading stops at the first entry that is not complete, and that case and every later
//! one runs again. On resume the file is first rewritten (to a temporary file, then
//! renamed) with only its complete entries, so new entries never follow a torn one; when
//! the sweep ends it is rewritten in case order, so a finished directory has the same
//! bytes whatever the thread count or the interruptions. Limits: entries are not
//! `fsync`ed one by one (a killed process loses nothing the kernel received; a machine
//! that loses power may lose the last entries, which then run again); a progress file of
//! another sweep, version or shard is refused, never mixed in.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::report::{self, CaseRow};
use super::spec::{SweepSpec, fnv1a64};
use super::{Shard, Sweep, SweepError};

/// The file's name in a sweep directory.
pub const FILE: &str = "sweep.progress";

/// Why a progress file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ProgressError {
    /// The file belongs to another sweep, version or shard.
    #[error(
        "{path} is the progress of another sweep, version or shard ({found:?}, expected {expected:?}): remove it or write to another --out"
    )]
    Other {
        /// The progress file.
        path: String,
        /// Its first line (what it is the progress of).
        found: String,
        /// The first line this sweep and shard write.
        expected: String,
    },
    /// Reading, writing or renaming the file failed.
    #[error("cannot {what} {path}: {reason}")]
    Io {
        /// What was being done (`read`, `write`, `rename`, `open`, `append to`).
        what: &'static str,
        /// The file.
        path: String,
        /// The I/O error.
        reason: String,
    },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl Fn(std::io::Error) -> ProgressError + 'a {
    move |e| ProgressError::Io {
        what,
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// The first line for a sweep's shard (or the whole sweep).
pub fn header_line(sweep: &Sweep, shard: Option<Shard>) -> String {
    let part = match shard {
        Some(s) => format!("{}/{}", s.index, s.count),
        None => "all".into(),
    };
    format!(
        "slider-twin sweep progress 1 {} {} {part}\n",
        sweep.hash_hex(),
        sweep.n_cases()
    )
}

/// The entry of a row: checksum, length, record, newline.
pub fn entry(spec: &SweepSpec, row: &CaseRow) -> Vec<u8> {
    let text = report::csv_text(spec, std::slice::from_ref(row));
    // the record is what follows the header line (the header has no quoted newline:
    // column names are keys and names, checked when the spec was parsed)
    let record = text.split_once('\n').map_or("", |(_, r)| r);
    let record = record.strip_suffix('\n').unwrap_or(record).as_bytes();
    let mut e = format!("{:016x} {} ", fnv1a64(&[record]), record.len()).into_bytes();
    e.extend_from_slice(record);
    e.push(b'\n');
    e
}

/// What a progress file held: the complete rows (in file order) and how many bytes of
/// torn or foreign entries followed them.
#[derive(Debug, Clone, Default)]
pub struct Loaded {
    /// The complete rows, in file order.
    pub rows: Vec<CaseRow>,
    /// Bytes of torn or foreign entries after them, ignored.
    pub dropped_bytes: usize,
}

/// Parses one entry at the start of `b`: the row and the entry's length in bytes.
fn parse_entry(spec: &SweepSpec, b: &[u8]) -> Option<(CaseRow, usize)> {
    let sp1 = b.iter().position(|&c| c == b' ')?;
    let sum = u64::from_str_radix(std::str::from_utf8(&b[..sp1]).ok()?, 16).ok()?;
    if sp1 != 16 {
        return None;
    }
    let rest = &b[sp1 + 1..];
    let sp2 = rest.iter().position(|&c| c == b' ')?;
    let len: usize = std::str::from_utf8(&rest[..sp2]).ok()?.parse().ok()?;
    let record = rest.get(sp2 + 1..sp2 + 1 + len)?;
    if rest.get(sp2 + 1 + len) != Some(&b'\n') || fnv1a64(&[record]) != sum {
        return None;
    }
    let mut text = csv_header(spec);
    text.push_str(std::str::from_utf8(record).ok()?);
    text.push('\n');
    let mut rows = report::read_csv_text(spec, &text, FILE).ok()?;
    if rows.len() != 1 {
        return None;
    }
    Some((rows.remove(0), sp1 + 1 + sp2 + 1 + len + 1))
}

fn csv_header(spec: &SweepSpec) -> String {
    report::csv_text(spec, &[])
}

/// Reads the progress file at `path` if there is one: the complete rows of the cases in
/// `cases` (sorted), each once.
pub fn load(
    path: &Path,
    sweep: &Sweep,
    shard: Option<Shard>,
    cases: &[usize],
) -> Result<Loaded, ProgressError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Loaded::default()),
        Err(e) => return Err(io("read", path)(e)),
    };
    let want = header_line(sweep, shard);
    let Some(nl) = bytes.iter().position(|&c| c == b'\n') else {
        // killed while writing the first line: nothing is complete
        return Ok(Loaded {
            rows: Vec::new(),
            dropped_bytes: bytes.len(),
        });
    };
    let found = String::from_utf8_lossy(&bytes[..=nl]).into_owned();
    if found != want {
        return Err(ProgressError::Other {
            path: path.display().to_string(),
            found: found.trim_end().to_string(),
            expected: want.trim_end().to_string(),
        });
    }
    let mut seen = vec![false; sweep.n_cases()];
    let mut rows = Vec::new();
    let mut at = nl + 1;
    while at < bytes.len() {
        let Some((row, n)) = parse_entry(&sweep.spec, &bytes[at..]) else {
            break;
        };
        if cases.binary_search(&row.case).is_err() || seen[row.case] {
            break;
        }
        seen[row.case] = true;
        rows.push(row);
        at += n;
    }
    Ok(Loaded {
        rows,
        dropped_bytes: bytes.len() - at,
    })
}

/// Writes `rows` as a whole progress file (to `<path>.partial`, then renamed).
pub fn rewrite(
    path: &Path,
    sweep: &Sweep,
    shard: Option<Shard>,
    rows: &[CaseRow],
) -> Result<(), ProgressError> {
    let mut b = header_line(sweep, shard).into_bytes();
    for r in rows {
        b.extend(entry(&sweep.spec, r));
    }
    let tmp = PathBuf::from(format!("{}.partial", path.display()));
    std::fs::write(&tmp, &b).map_err(io("write", &tmp))?;
    std::fs::rename(&tmp, path).map_err(io("rename", &tmp))
}

/// An open progress file that rows are appended to as their cases complete.
pub struct Appender {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    spec: SweepSpec,
    error: Mutex<Option<ProgressError>>,
}

impl Appender {
    /// Opens `path` (which [`rewrite`] has just written) for appending.
    pub fn open(path: &Path, spec: &SweepSpec) -> Result<Self, ProgressError> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io("open", path))?;
        Ok(Appender {
            path: path.to_path_buf(),
            file: Mutex::new(file),
            spec: spec.clone(),
            error: Mutex::new(None),
        })
    }

    /// Appends a row's entry with one write; the first failure is kept for [`Self::finish`].
    pub fn append(&self, row: &CaseRow) {
        let e = entry(&self.spec, row);
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        if let Err(err) = f.write_all(&e) {
            let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
            slot.get_or_insert(io("append to", &self.path)(err));
        }
    }

    /// The first append that failed, if any.
    pub fn finish(self) -> Result<(), ProgressError> {
        match self.error.into_inner().unwrap_or_else(|p| p.into_inner()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl From<ProgressError> for SweepError {
    fn from(e: ProgressError) -> Self {
        SweepError::Progress(e)
    }
}
