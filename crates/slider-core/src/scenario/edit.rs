//! Editing a scenario as a TOML table by key path (`blf.eps`, `payloads[1].mass_kg`):
//! what sweeps, the calibration and the report use to derive one scenario from another.

/// A key path that does not parse, or a value it cannot be set at (the message names the
/// path).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyPathError {
    /// The path is not `key(.key | [index])*`.
    #[error("key path `{path}`: {problem}")]
    Syntax {
        /// The path as given.
        path: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The path cannot be set in this table.
    #[error("cannot set `{path}`: {problem}")]
    Set {
        /// The path as given.
        path: String,
        /// Where walking it failed.
        problem: SetProblem,
    },
}

impl From<KeyPathError> for String {
    fn from(e: KeyPathError) -> String {
        e.to_string()
    }
}

/// Why a key path cannot be set: `at` is the part of the path already walked, shown as
/// `` `payloads[1]` `` or "the scenario".
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetProblem {
    /// A key is asked of `at`, which is not a table.
    #[error("{at} is not a table")]
    NotATable {
        /// The part of the path walked so far.
        at: String,
    },
    /// An index is asked of `at`, which is not an array.
    #[error("{at} is not an array")]
    NotAnArray {
        /// The part of the path walked so far.
        at: String,
    },
    /// `index` lies beyond `len`, the length of the array `at`, by more than one.
    #[error(
        "index [{index}] is beyond the {len} element(s) of {at} (an index may append one element, not leave a gap)"
    )]
    IndexGap {
        /// The array, as the path names it.
        at: String,
        /// The index asked (from 0).
        index: usize,
        /// The array's length.
        len: usize,
    },
}

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// An array index (from 0).
    Index(usize),
}

/// A dotted path into the scenario's TOML, e.g. `payloads[1].position_in_body_m[0]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyPath {
    /// As written.
    pub text: String,
    /// Its steps, in order.
    pub segs: Vec<Seg>,
}

impl KeyPath {
    /// Parses `key(.key | [index])*`; keys are bare TOML keys (letters, digits, `_`, `-`).
    pub fn parse(s: &str) -> Result<Self, KeyPathError> {
        let bad = |problem: &'static str| {
            Err(KeyPathError::Syntax {
                path: s.to_string(),
                problem,
            })
        };
        let b = s.as_bytes();
        let mut segs = Vec::new();
        let mut i = 0;
        let is_key = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'-';
        let mut expect_key = true;
        while i < b.len() {
            if expect_key {
                let start = i;
                while i < b.len() && is_key(b[i]) {
                    i += 1;
                }
                if i == start {
                    return bad("expected a key (letters, digits, `_`, `-`)");
                }
                segs.push(Seg::Key(s[start..i].to_string()));
                expect_key = false;
            } else if b[i] == b'.' {
                i += 1;
                expect_key = true;
                if i == b.len() {
                    return bad("ends with `.`");
                }
            } else if b[i] == b'[' {
                let start = i + 1;
                i = start;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                if i == start || i >= b.len() || b[i] != b']' {
                    return bad("expected `[index]` with a whole number");
                }
                let Ok(n) = s[start..i].parse::<usize>() else {
                    return bad("index too large");
                };
                segs.push(Seg::Index(n));
                i += 1;
            } else {
                return bad("expected `.` or `[` after a key or index");
            }
        }
        if segs.is_empty() {
            return bad("empty");
        }
        Ok(KeyPath {
            text: s.to_string(),
            segs,
        })
    }

    /// Sets the value at this path in `root`, creating missing tables (and arrays, for
    /// an index 0) on the way; an index may replace an element or append one (index
    /// equal to the length), never leave a gap.
    pub fn set(&self, root: &mut toml::Table, value: toml::Value) -> Result<(), KeyPathError> {
        let mut v = toml::Value::Table(std::mem::take(root));
        let r = set_in(&mut v, &self.segs, value, "");
        if let toml::Value::Table(t) = v {
            *root = t;
        }
        r.map_err(|problem| KeyPathError::Set {
            path: self.text.clone(),
            problem,
        })
    }
}

fn empty_for(next: &Seg) -> toml::Value {
    match next {
        Seg::Key(_) => toml::Value::Table(toml::Table::new()),
        Seg::Index(_) => toml::Value::Array(Vec::new()),
    }
}

fn set_in(
    cur: &mut toml::Value,
    segs: &[Seg],
    value: toml::Value,
    done: &str,
) -> Result<(), SetProblem> {
    let (first, rest) = segs.split_first().expect("a path has a segment");
    let shown = |d: &str| {
        if d.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{d}`")
        }
    };
    match first {
        Seg::Key(k) => {
            let toml::Value::Table(t) = cur else {
                return Err(SetProblem::NotATable { at: shown(done) });
            };
            let here = if done.is_empty() {
                k.clone()
            } else {
                format!("{done}.{k}")
            };
            match rest.first() {
                None => {
                    t.insert(k.clone(), value);
                    Ok(())
                }
                Some(next) => {
                    let child = t.entry(k.clone()).or_insert_with(|| empty_for(next));
                    set_in(child, rest, value, &here)
                }
            }
        }
        Seg::Index(i) => {
            let toml::Value::Array(a) = cur else {
                return Err(SetProblem::NotAnArray { at: shown(done) });
            };
            let n = a.len();
            if *i > n {
                return Err(SetProblem::IndexGap {
                    at: shown(done),
                    index: *i,
                    len: n,
                });
            }
            let here = format!("{done}[{i}]");
            match rest.first() {
                None => {
                    if *i == n {
                        a.push(value);
                    } else {
                        a[*i] = value;
                    }
                    Ok(())
                }
                Some(next) => {
                    if *i == n {
                        a.push(empty_for(next));
                    }
                    set_in(&mut a[*i], rest, value, &here)
                }
            }
        }
    }
}

/// A value as a CSV cell and a label: strings bare, numbers in Rust's shortest
/// round-trip form, arrays and tables as inline TOML.
pub fn label_of(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(_) | toml::Value::Table(_) => inline_toml(v),
    }
}

/// Inline TOML text of a value (keys in the table's order).
pub fn inline_toml(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) if f.is_nan() => "nan".into(),
        toml::Value::Float(f) if f.is_infinite() => if *f > 0.0 { "inf" } else { "-inf" }.into(),
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Datetime(d) => d.to_string(),
        toml::Value::Array(a) => {
            let items: Vec<String> = a.iter().map(inline_toml).collect();
            format!("[{}]", items.join(", "))
        }
        toml::Value::Table(t) => {
            let items: Vec<String> = t
                .iter()
                .map(|(k, v)| {
                    let bare = !k.is_empty()
                        && k.bytes()
                            .all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'-');
                    let key = if bare { k.clone() } else { format!("{k:?}") };
                    format!("{key} = {}", inline_toml(v))
                })
                .collect();
            format!("{{{}}}", items.join(", "))
        }
    }
}
