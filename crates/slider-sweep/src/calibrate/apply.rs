//! Writes the calibration's values into scenario files in place (`calibrate --apply`),
//! keeping every comment and the layout (toml_edit): a value that replaces another keeps
//! the old one's surrounding comment; a table that does not exist yet is added at the end.
//!
//! Input: a scenario file's text and the overrides (dotted key, value) in order. Output:
//! the new text; applying the same overrides to it again changes nothing.

use std::path::Path;

use toml_edit::{DocumentMut, Item, Table, Value};

use crate::spec::{KeyPath, Seg, inline_toml};

/// Why an override cannot be written into a scenario's text.
#[derive(Debug, thiserror::Error)]
pub enum ApplyError {
    /// The file's text is not TOML.
    #[error("{0}")]
    Parse(#[from] toml_edit::TomlError),
    /// A value that does not print as a TOML value.
    #[error("cannot write {text}: {source}")]
    Value {
        /// The value, as text.
        text: String,
        /// The TOML error.
        #[source]
        source: toml_edit::TomlError,
    },
    /// A key is under a value that is not a table.
    #[error("`{path}`: `{key}` is under something that is not a table")]
    NotATable {
        /// The key path being written.
        path: String,
        /// The key whose parent is not a table.
        key: String,
    },
    /// An index is into a value that is not an array.
    #[error("`{path}`: [{index}] of something that is not an array")]
    NotAnArray {
        /// The key path being written.
        path: String,
        /// The index.
        index: usize,
    },
    /// An index is beyond the array's end.
    #[error("`{path}`: index {index} beyond the array's {len} elements")]
    Index {
        /// The key path being written.
        path: String,
        /// The index.
        index: usize,
        /// The array's length.
        len: usize,
    },
    /// A table value cannot be written as an array element.
    #[error("`{path}`: cannot write a table into an array")]
    TableInArray {
        /// The key path being written.
        path: String,
    },
}

/// Why a scenario file was not updated.
#[derive(Debug, thiserror::Error)]
pub enum ApplyFileError {
    /// The scenario file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A value cannot be written into the file's TOML.
    #[error("{}: {source}", path.display())]
    Apply {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: Box<ApplyError>,
    },
    /// The updated file cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

fn edit_value(v: &toml::Value) -> Result<Value, ApplyError> {
    let text = inline_toml(v);
    text.parse::<Value>()
        .map_err(|source| ApplyError::Value { text, source })
}

fn set_in(item: &mut Item, segs: &[Seg], value: &Value, path: &str) -> Result<(), ApplyError> {
    let (first, rest) = segs.split_first().expect("a key path has a segment");
    match first {
        Seg::Key(k) => {
            if item.is_none() {
                *item = Item::Table(Table::new());
            }
            let inline = matches!(item, Item::Value(Value::InlineTable(_)));
            let tl = item
                .as_table_like_mut()
                .ok_or_else(|| ApplyError::NotATable {
                    path: path.to_string(),
                    key: k.clone(),
                })?;
            if rest.is_empty() {
                let mut v = value.clone();
                if let Some(old) = tl.get(k).and_then(Item::as_value) {
                    *v.decor_mut() = old.decor().clone();
                }
                tl.insert(k, Item::Value(v));
                return Ok(());
            }
            if tl.get(k).is_none() {
                let empty = if inline {
                    Item::Value(Value::InlineTable(toml_edit::InlineTable::new()))
                } else {
                    Item::Table(Table::new())
                };
                tl.insert(k, empty);
            }
            set_in(tl.get_mut(k).expect("just inserted"), rest, value, path)
        }
        Seg::Index(i) => {
            let arr = item.as_array_mut().ok_or_else(|| ApplyError::NotAnArray {
                path: path.to_string(),
                index: *i,
            })?;
            if *i >= arr.len() {
                return Err(ApplyError::Index {
                    path: path.to_string(),
                    index: *i,
                    len: arr.len(),
                });
            }
            if rest.is_empty() {
                let mut v = value.clone();
                *v.decor_mut() = arr.get(*i).expect("checked").decor().clone();
                arr.replace(*i, v);
                return Ok(());
            }
            let mut inner = Item::Value(arr.get(*i).expect("checked").clone());
            set_in(&mut inner, rest, value, path)?;
            let v = inner.into_value().map_err(|_| ApplyError::TableInArray {
                path: path.to_string(),
            })?;
            arr.replace(*i, v);
            Ok(())
        }
    }
}

/// `text` with every override applied (module doc).
pub fn apply_to_text(text: &str, sets: &[(KeyPath, toml::Value)]) -> Result<String, ApplyError> {
    let mut doc: DocumentMut = text.parse()?;
    for (k, v) in sets {
        let value = edit_value(v)?;
        set_in(doc.as_item_mut(), &k.segs, &value, &k.text)?;
    }
    Ok(doc.to_string())
}

/// Applies the overrides to a file; returns whether its text changed.
pub fn apply_to_file(path: &Path, sets: &[(KeyPath, toml::Value)]) -> Result<bool, ApplyFileError> {
    let p = || path.to_path_buf();
    let text = std::fs::read_to_string(path)
        .map_err(|source| ApplyFileError::Read { path: p(), source })?;
    let new = apply_to_text(&text, sets).map_err(|e| ApplyFileError::Apply {
        path: p(),
        source: Box::new(e),
    })?;
    if new == text {
        return Ok(false);
    }
    std::fs::write(path, &new).map_err(|source| ApplyFileError::Write { path: p(), source })?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets(v: &[(&str, toml::Value)]) -> Vec<(KeyPath, toml::Value)> {
        v.iter()
            .map(|(k, v)| (KeyPath::parse(k).unwrap(), v.clone()))
            .collect()
    }

    #[test]
    fn keeps_comments_creates_tables_and_is_idempotent() {
        let text = "# head\n[blf]\neps = 1e8   # why\nphi = [1.2, 1.2, 1.5]\n\n[pd]\nnatural_frequency_radps = [1.5, 1.5, 2.0]\n";
        let s = sets(&[
            ("blf.eps", toml::Value::Float(3.0e5)),
            ("pd.natural_frequency_radps[2]", toml::Value::Float(0.5)),
            (
                "disturbances.torque_ou",
                toml::Value::Table({
                    let mut t = toml::Table::new();
                    t.insert("std_nm".into(), toml::Value::Float(0.01));
                    t.insert("correlation_time_s".into(), toml::Value::Float(2.0));
                    t
                }),
            ),
            ("disturbances.torque_ou.std_nm", toml::Value::Float(0.02)),
        ]);
        let out = apply_to_text(text, &s).unwrap();
        assert!(out.contains("# head"), "{out}");
        assert!(out.contains("eps = 300000.0   # why"), "{out}");
        assert!(
            out.contains("natural_frequency_radps = [1.5, 1.5, 0.5]"),
            "{out}"
        );
        let t: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(
            t["disturbances"]["torque_ou"]["std_nm"].as_float(),
            Some(0.02)
        );
        assert_eq!(
            t["disturbances"]["torque_ou"]["correlation_time_s"].as_float(),
            Some(2.0)
        );
        assert_eq!(
            apply_to_text(&out, &s).unwrap(),
            out,
            "applying twice changes nothing"
        );
        let e = apply_to_text(
            text,
            &sets(&[("pd.natural_frequency_radps[5]", toml::Value::Float(1.0))]),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("index 5"), "{e}");
    }
}
