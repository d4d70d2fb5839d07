//! System identification of the Slider twin from a recording, and real against twin.
//!
//! - [`recording`]: a run directory (from `slider-twin import`, or any twin run) read as
//!   measured poses, valve commands and payload states.
//! - [`params`]: the parameters that can be fitted, their names, nominal values, scales.
//! - [`replay`]: the recorded commands replayed open loop through the twin's plant, in
//!   windows re-initialised from a state.
//! - [`fit`]: multiple shooting with Levenberg-Marquardt, identifiability from the
//!   Jacobian, standard errors and correlations.
//! - [`output`]: `identified.toml`, residual figures, the fitted scenario file.
//! - [`compare`]: `compare-real`: the twin closed loop on the recording's reference and
//!   open loop on its commands, overlaid with the recording.
//!
//! The library prints nothing; the command line shows [`fit::Progress`] as a bar.

#![warn(missing_docs)]

pub mod compare;
pub mod fit;
pub mod output;
pub mod params;
pub mod recording;
pub mod replay;

pub use fit::{Identification, Options, identify};
pub use params::{Param, parse_list};
pub use recording::Recording;

/// Why identification or a comparison could not be done.
#[derive(Debug, thiserror::Error)]
pub enum IdentError {
    /// The directory `dir` has no file `what` (`log.csv` or `scenario.toml`).
    #[error(
        "{dir}: no {what} (a run directory holds log.csv and scenario.toml, as `slider-twin import` or `run` write them)"
    )]
    Missing {
        /// The directory.
        dir: String,
        /// The missing file (`log.csv` or `scenario.toml`).
        what: &'static str,
    },
    /// The recording's `scenario.toml` is refused.
    #[error(transparent)]
    Scenario(#[from] slider_core::scenario::ScenarioError),
    /// The recording's `log.csv` cannot be read.
    #[error(transparent)]
    Log(#[from] slider_core::log::LogReadError),
    /// A `--params` name is not a parameter or group, or the list names none.
    #[error("unknown parameter `{name}`; known: {known}")]
    UnknownParam {
        /// The name given (the whole list when it names none).
        name: String,
        /// The parameter and group names there are.
        known: String,
    },
    /// The recording has too few rows for the fit (at least 10, and enough for the unknowns).
    #[error("the recording has {rows} rows; this needs at least {need}")]
    TooShort {
        /// Rows of the recording.
        rows: usize,
        /// Rows needed.
        need: usize,
    },
    /// A row's `payloads` names a payload the scenario does not declare.
    #[error("log row {row}: payload `{name}` is not one of the scenario's payloads")]
    UnknownPayload {
        /// The payload named.
        name: String,
        /// The row (from 0).
        row: usize,
    },
    /// The replay model cannot be built for these values (a plant, disturbance or scenario
    /// TOML error).
    #[error("replay model: {what}")]
    Model {
        /// What is wrong.
        what: String,
    },
    /// An option is out of its range (`--window`); the message says which and why.
    #[error("{what}")]
    BadOption {
        /// The option, its value and its range.
        what: String,
    },
    /// Levenberg-Marquardt ended on a usage issue; its termination status.
    #[error("the optimiser stopped: {what}")]
    Optimiser {
        /// The termination status.
        what: String,
    },
    /// An output file cannot be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A residual figure cannot be drawn or written.
    #[error(transparent)]
    Plot(#[from] slider_doc::plot::PlotError),
    /// The fitted scenario file is refused by the loader or a stage.
    #[error("the fitted scenario does not run: {0}")]
    Fitted(slider_core::scenario::ScenarioError),
    /// A twin run of the comparison could not be built or written.
    #[error(transparent)]
    Run(#[from] slider_sim::run::RunError),
}

/// Writes `text` to `path`, naming the path on failure.
pub(crate) fn write_file(path: &std::path::Path, text: &str) -> Result<(), IdentError> {
    std::fs::write(path, text).map_err(|source| IdentError::Write {
        path: path.display().to_string(),
        source,
    })
}
