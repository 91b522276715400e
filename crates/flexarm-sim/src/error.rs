//! Why a scenario cannot be loaded or run: typed errors naming the file, line, field or cause.

use flexarm_control::ControlError;
use flexarm_model::ModelError;
use std::path::PathBuf;

/// Why a scenario cannot run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The scenario RON does not parse.
    #[error("{file}:{line}:{col}: malformed scenario: {msg}")]
    Ron {
        /// File.
        file: String,
        /// Line.
        line: usize,
        /// Column.
        col: usize,
        /// Message.
        msg: String,
    },
    /// The model failed to load.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// `T` is not a whole multiple of `h`, or either is not positive.
    #[error("sampling period T = {T} s and RK4 step h = {h} s: {reason}")]
    BadTiming {
        /// Sampling period.
        T: f64,
        /// Step.
        h: f64,
        /// Why.
        reason: String,
    },
    /// A field of the scenario is inconsistent with itself or the model.
    #[error("scenario field {field}: {reason}")]
    BadField {
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
    /// The controller cannot be built for this model (a parameter out of range, `m > n`, an unstable pole).
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The controller was designed for another sampling period than the scenario's.
    #[error(
        "controller `{controller}` was designed for T = {controller_T} s, the scenario samples at T = {scenario_T} s"
    )]
    PeriodMismatch {
        /// The controller's name.
        controller: String,
        /// Its period.
        controller_T: f64,
        /// The scenario's.
        scenario_T: f64,
    },
    /// The trajectory's start cannot be reached, or the equilibrium not found.
    #[error("initial state: {0}")]
    Initial(String),
}
