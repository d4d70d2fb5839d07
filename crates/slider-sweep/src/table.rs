//! `sweep.parquet`: the rows of `sweep.csv` as a typed Parquet table, for pandas
//! (`pd.read_parquet`), polars (`pl.read_parquet`) and pyarrow in one call.
//!
//! Input: the spec and the rows (in case order); output: Parquet bytes. The columns are
//! those of `sweep.csv`, in the same order, typed: `case`, `ticks`, `violation_ticks*`,
//! `saturated_ticks`, `solver_failures` are Int64; the float metrics are Float64;
//! `controller`, `status` and `reason` are Utf8 (`reason` is `""` when ok, as in the CSV);
//! `seed` is Int64 (Utf8 if `[set]` or a parameter sets it to other values); a parameter
//! column is typed by its TOML values ([`ValueType`]: Int64, Float64, Boolean, or Utf8
//! with the CSV cell for strings, tables, mixed types and variant labels). The metric
//! columns are null for a case that did not run, and a failed case's non-finite metric
//! is null (the CSV's empty cells); no other column
//! is ever null. Written without compression, with a fixed `created_by`
//! (`slider-twin <version>`) and nothing time-stamped, so the same rows give the same
//! bytes. Reading back turns every typed value into its CSV cell (floats in Rust's
//! shortest round-trip form, as `sweep.csv` has them), so `sweep.parquet` and `sweep.csv`
//! hold the same rows exactly ([`read_parquet`]).

use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;

use super::report::{self, CaseRow};
use super::spec::{SweepSpec, TAIL_COLUMNS, ValueType};

/// Why a Parquet table cannot be written or read back as rows of a sweep.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The Parquet file cannot be written or read.
    #[error("{shown}: {reason}")]
    Parquet {
        /// The file.
        shown: String,
        /// The Parquet or Arrow error.
        reason: String,
    },
    /// The file's columns are not the sweep's.
    #[error("{shown}: the columns are {found:?}, not those of sweep `{sweep}` ({expected:?})")]
    Columns {
        /// The file.
        shown: String,
        /// The sweep's name.
        sweep: String,
        /// The file's column names.
        found: Vec<String>,
        /// The sweep's column names.
        expected: Vec<String>,
    },
    /// A column has another Arrow type than the sweep gives it.
    #[error("{shown}: column `{column}` is {found}, not {expected}")]
    ColumnType {
        /// The file.
        shown: String,
        /// The column.
        column: String,
        /// Its type in the file.
        found: String,
        /// The type it must have.
        expected: &'static str,
    },
    /// A row's cell does not fit its column's type (writing).
    #[error("case {case}: `{column}` = {value:?} is not {expected} (the column's type)")]
    Cell {
        /// The case.
        case: usize,
        /// The column.
        column: String,
        /// The cell as text.
        value: String,
        /// The column's type.
        expected: &'static str,
    },
    /// A row read back fails the checks of a `sweep.csv` row.
    #[error("{shown}, row {row}: {what}")]
    Row {
        /// The file.
        shown: String,
        /// The row (from 0).
        row: usize,
        /// What is wrong with its cells.
        what: String,
    },
}

/// The Parquet type of every column of `spec`'s table, in header order.
pub fn column_types(spec: &SweepSpec) -> Vec<(String, ValueType)> {
    let mut v = vec![
        ("case".to_string(), ValueType::Int),
        ("seed".to_string(), spec.seed_type()),
    ];
    for p in &spec.params {
        if let Some(c) = &p.column {
            v.push((c.clone(), p.value_type));
        }
    }
    for name in TAIL_COLUMNS {
        let t = match name {
            "controller" | "status" | "reason" => ValueType::Text,
            "ticks" | "saturated_ticks" | "solver_failures" => ValueType::Int,
            n if n.starts_with("violation_ticks") => ValueType::Int,
            _ => ValueType::Float,
        };
        v.push((name.to_string(), t));
    }
    v
}

fn data_type(t: ValueType) -> DataType {
    match t {
        ValueType::Int => DataType::Int64,
        ValueType::Float => DataType::Float64,
        ValueType::Bool => DataType::Boolean,
        ValueType::Text => DataType::Utf8,
    }
}

fn type_name(t: ValueType) -> &'static str {
    match t {
        ValueType::Int => "an integer (Int64)",
        ValueType::Float => "a number (Float64)",
        ValueType::Bool => "a boolean",
        ValueType::Text => "text (Utf8)",
    }
}

/// The table's Arrow schema: metric columns (from `ticks` on) nullable, the rest not.
pub fn schema(spec: &SweepSpec) -> Schema {
    let first_metric = 2 + spec.columns().len() + 3;
    Schema::new(
        column_types(spec)
            .into_iter()
            .enumerate()
            .map(|(i, (name, t))| Field::new(name, data_type(t), i >= first_metric))
            .collect::<Vec<_>>(),
    )
}

/// The rows as one Arrow record batch.
pub fn record_batch(spec: &SweepSpec, rows: &[CaseRow]) -> Result<RecordBatch, TableError> {
    let types = column_types(spec);
    let records: Vec<Vec<String>> = rows.iter().map(CaseRow::record).collect();
    let mut columns: Vec<ArrayRef> = Vec::with_capacity(types.len());
    for (j, (name, t)) in types.iter().enumerate() {
        let cells = records.iter().zip(rows).map(|(r, row)| (row.case, &r[j]));
        let bad = |case: usize, value: &str| TableError::Cell {
            case,
            column: name.clone(),
            value: value.to_string(),
            expected: type_name(*t),
        };
        // empty cells are the metrics of a case that did not run: null
        let col: ArrayRef = match t {
            ValueType::Int => Arc::new(
                cells
                    .map(|(k, c)| match c.as_str() {
                        "" => Ok(None),
                        s => s.parse::<i64>().map(Some).map_err(|_| bad(k, s)),
                    })
                    .collect::<Result<Int64Array, _>>()?,
            ),
            ValueType::Float => Arc::new(
                cells
                    .map(|(k, c)| match c.as_str() {
                        "" => Ok(None),
                        s => s.parse::<f64>().map(Some).map_err(|_| bad(k, s)),
                    })
                    .collect::<Result<Float64Array, _>>()?,
            ),
            ValueType::Bool => Arc::new(
                cells
                    .map(|(k, c)| match c.as_str() {
                        "true" => Ok(Some(true)),
                        "false" => Ok(Some(false)),
                        s => Err(bad(k, s)),
                    })
                    .collect::<Result<BooleanArray, _>>()?,
            ),
            ValueType::Text => Arc::new(
                cells
                    .map(|(_, c)| Some(c.as_str()))
                    .collect::<StringArray>(),
            ),
        };
        columns.push(col);
    }
    RecordBatch::try_new(Arc::new(schema(spec)), columns).map_err(|e| TableError::Parquet {
        shown: "sweep table".into(),
        reason: e.to_string(),
    })
}

/// `sweep.parquet` bytes of the rows (deterministic: see the module docs).
pub fn parquet_bytes(spec: &SweepSpec, rows: &[CaseRow]) -> Result<Vec<u8>, TableError> {
    let batch = record_batch(spec, rows)?;
    let err = |e: parquet::errors::ParquetError| TableError::Parquet {
        shown: "sweep.parquet".into(),
        reason: e.to_string(),
    };
    let props = WriterProperties::builder()
        .set_created_by(crate::program())
        .set_compression(Compression::UNCOMPRESSED)
        .build();
    let mut buf = Vec::new();
    let mut w = ArrowWriter::try_new(&mut buf, batch.schema(), Some(props)).map_err(err)?;
    if batch.num_rows() > 0 {
        w.write(&batch).map_err(err)?;
    }
    w.close().map_err(err)?;
    Ok(buf)
}

/// The CSV cell of value `i` of a column.
fn cell(col: &dyn Array, i: usize) -> Option<String> {
    if col.is_null(i) {
        return Some(String::new());
    }
    let any = col.as_any();
    if let Some(a) = any.downcast_ref::<Int64Array>() {
        Some(a.value(i).to_string())
    } else if let Some(a) = any.downcast_ref::<Float64Array>() {
        Some(format!("{}", a.value(i)))
    } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
        Some(a.value(i).to_string())
    } else {
        any.downcast_ref::<StringArray>()
            .map(|a| a.value(i).to_string())
    }
}

/// Reads a `sweep.parquet` file written for `spec` back into rows (checked like
/// `sweep.csv` rows: [`report::row_from_cells`]); `shown` names it in messages.
pub fn read_parquet(
    spec: &SweepSpec,
    path: &std::path::Path,
    shown: &str,
) -> Result<Vec<CaseRow>, TableError> {
    let perr = |reason: String| TableError::Parquet {
        shown: shown.to_string(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| perr(e.to_string()))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| perr(e.to_string()))?
        .build()
        .map_err(|e| perr(e.to_string()))?;
    let types = column_types(spec);
    let names: Vec<String> = types.iter().map(|(n, _)| n.clone()).collect();
    let np = spec.columns().len();
    let mut rows = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| perr(e.to_string()))?;
        let schema = batch.schema();
        let found: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
        if found != names {
            return Err(TableError::Columns {
                shown: shown.to_string(),
                sweep: spec.name.clone(),
                found,
                expected: names,
            });
        }
        for (j, (name, t)) in types.iter().enumerate() {
            let dt = batch.column(j).data_type();
            if *dt != data_type(*t) {
                return Err(TableError::ColumnType {
                    shown: shown.to_string(),
                    column: name.clone(),
                    found: dt.to_string(),
                    expected: type_name(*t),
                });
            }
        }
        for i in 0..batch.num_rows() {
            let cells: Vec<String> = (0..types.len())
                .map(|j| cell(batch.column(j).as_ref(), i).unwrap_or_default())
                .collect();
            let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
            let row = report::row_from_cells(np, &refs).map_err(|e| TableError::Row {
                shown: shown.to_string(),
                row: rows.len(),
                what: e.0,
            })?;
            rows.push(row);
        }
    }
    Ok(rows)
}
