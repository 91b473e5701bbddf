//! Scenario errors: every error names the file and the key.

use crate::rig::error::RigError;

/// A scenario could not be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// File.
        file: String,
        /// OS message.
        message: String,
    },
    /// Malformed TOML, unknown key, wrong type (the message names the key and line).
    #[error("{file}: {message}")]
    Toml {
        /// File.
        file: String,
        /// Parser message.
        message: String,
    },
    /// A value that parses but is not acceptable.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        /// File.
        file: String,
        /// Dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The rig failed to load.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// The circuit, after the scenario's parameter overrides, breaks a consistency rule or a
    /// parameter's bound (the dotted parameter name is in the source error).
    #[error("{file}: key `parameters`: {source}")]
    Circuit {
        /// File.
        file: String,
        /// The circuit's own error.
        #[source]
        source: Box<crate::pneumatics::CircuitError>,
    },
    /// The Rapier-free reference could not be built for this scenario.
    #[error("{file}: reference: {source}")]
    Reference {
        /// File.
        file: String,
        /// The reference's own error.
        #[source]
        source: Box<crate::reference::ReferenceError>,
    },
    /// The run's trace could not be written (the sink's error names the output).
    #[error("{file}: writing the trace: {source}")]
    Trace {
        /// Scenario file.
        file: String,
        /// The sink's error.
        #[source]
        source: std::io::Error,
    },
}

impl ScenarioError {
    /// Shorthand for [`ScenarioError::Invalid`].
    pub fn invalid(file: &str, key: &str, message: String) -> Self {
        Self::Invalid {
            file: file.to_string(),
            key: key.to_string(),
            message,
        }
    }
}
