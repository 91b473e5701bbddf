//! Errors of the rig loader.
//!
//! Every error names the file (or the label given to [`super::load_rig_str`]); the
//! [`RigError::Invalid`] variant also names the element kind (`joint`, `link`, `valve`, …), the
//! element's `name` attribute and the attribute (or missing sub-element) at fault, so that a
//! typo in a rig file is found without reading the loader.

/// A rig file that cannot be read, parsed or validated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// Path or label of the file.
        file: String,
        /// The operating system's message.
        message: String,
    },
    /// The text is not well-formed XML.
    #[error("{file}:{line}:{column}: malformed XML: {message}")]
    Xml {
        /// Path or label of the file.
        file: String,
        /// 1-based line of the problem.
        line: u32,
        /// 1-based column of the problem.
        column: u32,
        /// What the XML parser reported.
        message: String,
    },
    /// Elements nest deeper than [`super::urdf::MAX_DEPTH`] levels (checked before parsing, so
    /// that no parser recurses on hostile input).
    #[error("{file}:{line}:{column}: <{element}> nests deeper than {limit} levels")]
    TooDeep {
        /// Path or label of the file.
        file: String,
        /// 1-based line of the first element beyond the limit.
        line: u32,
        /// 1-based column of the first element beyond the limit.
        column: u32,
        /// Tag of the first element beyond the limit.
        element: String,
        /// The nesting limit.
        limit: usize,
    },
    /// A well-formed document that is not a valid rig.
    #[error("{file}: <{element}> `{name}`: attribute `{attribute}`: {message}")]
    Invalid {
        /// Path or label of the file.
        file: String,
        /// Element kind: `robot`, `link`, `joint`, `pneumatic_circuit`, `cylinder`, `valve`, …
        element: String,
        /// The element's `name` attribute (empty where the element has none).
        name: String,
        /// The attribute, or the missing/duplicated sub-element, at fault.
        attribute: String,
        /// What is wrong.
        message: String,
    },
    /// The rig's `<pneumatic_circuit>` does not compile into a network.
    #[error("{file}: <pneumatic_circuit>: {source}")]
    Circuit {
        /// Path or label of the file.
        file: String,
        /// The circuit's own error.
        #[source]
        source: Box<crate::pneumatics::CircuitError>,
    },
}

impl RigError {
    /// The file path or label the error refers to.
    pub fn file(&self) -> &str {
        match self {
            RigError::Io { file, .. }
            | RigError::Xml { file, .. }
            | RigError::TooDeep { file, .. }
            | RigError::Invalid { file, .. }
            | RigError::Circuit { file, .. } => file,
        }
    }

    /// The element kind at fault, where the error names one.
    pub fn element(&self) -> Option<&str> {
        match self {
            RigError::Invalid { element, .. } | RigError::TooDeep { element, .. } => Some(element),
            RigError::Circuit { .. } => Some("pneumatic_circuit"),
            RigError::Io { .. } | RigError::Xml { .. } => None,
        }
    }

    /// The `name` of the element at fault ([`RigError::Invalid`] only).
    pub fn name(&self) -> Option<&str> {
        match self {
            RigError::Invalid { name, .. } => Some(name),
            _ => None,
        }
    }

    /// The attribute (or sub-element) at fault ([`RigError::Invalid`] only).
    pub fn attribute(&self) -> Option<&str> {
        match self {
            RigError::Invalid { attribute, .. } => Some(attribute),
            _ => None,
        }
    }
}
