//! Recorded experiments: the twin's ROS 2 interface ([`ros`], its CDR form in [`cdr`]),
//! reading rosbag2 recordings ([`bag`]: MCAP and SQLite storage) and CSV/TSV exports
//! ([`csv_in`]) into run directories ([`import`](mod@import), steered by a [`map`] file), and writing
//! runs as MCAP ([`export`]). Depends on slider-core only: the log, the scenario, the
//! metrics and the platform are slider-core's.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays (x, y, theta; eight thrusters).
#![allow(clippy::needless_range_loop)]

pub mod bag;
pub mod cdr;
pub mod csv_in;
pub mod export;
pub mod import;
pub mod map;
pub mod ros;

pub use export::{ExportError, export_mcap};
pub use import::{ImportError, ImportWarning, Imported, import, write_run_dir};
pub use map::ImportMap;
