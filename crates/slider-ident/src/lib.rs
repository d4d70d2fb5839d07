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
    #[error(
        "{dir}: no {what} (a run directory holds log.csv and scenario.toml, as `slider-twin import` or `run` write them)"
    )]
    Missing { dir: String, what: &'static str },
    #[error(transparent)]
    Scenario(#[from] slider_core::scenario::ScenarioError),
    #[error(transparent)]
    Log(#[from] slider_core::log::LogReadError),
    #[error("unknown parameter `{name}`; known: {known}")]
    UnknownParam { name: String, known: String },
    #[error("the recording has {rows} rows; this needs at least {need}")]
    TooShort { rows: usize, need: usize },
    #[error("log row {row}: payload `{name}` is not one of the scenario's payloads")]
    UnknownPayload { name: String, row: usize },
    #[error("replay model: {what}")]
    Model { what: String },
    #[error("{what}")]
    BadOption { what: String },
    #[error("the optimiser stopped: {what}")]
    Optimiser { what: String },
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Plot(#[from] slider_doc::plot::PlotError),
    #[error("the fitted scenario does not run: {0}")]
    Fitted(slider_core::scenario::ScenarioError),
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
