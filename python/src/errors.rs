//! The exception hierarchy: every typed error of the crate becomes a Python exception whose
//! message is the error's `Display` (as the CLI prints it) and whose attributes carry its
//! fields. Every exception has the attributes `file`, `element`, `field`, `line`, `column` and
//! `message` (`None` where the error has no such field), and its own where it has more
//! (`RigInvalidError.name`, `RigTooDeepError.limit`, `OutputError.path`, …).

use pneumatic_teleop::analysis::calibrate::CalibrationError;
use pneumatic_teleop::analysis::AnalysisError;
use pneumatic_teleop::output::OutputError;
use pneumatic_teleop::report::optimize::spec::SpecError;
use pneumatic_teleop::report::optimize::OptimizeError;
use pneumatic_teleop::report::ReportError;
use pneumatic_teleop::rig::RigError;
use pneumatic_teleop::scenario::ScenarioError;
use pyo3::prelude::*;
use pyo3::types::PyModule;

/// The exception classes (module `pneumatic_teleop`).
#[allow(missing_docs)]
pub mod exc {
    use pyo3::create_exception;
    use pyo3::exceptions::PyException;

    create_exception!(
        pneumatic_teleop,
        PneumaticTeleopError,
        PyException,
        "Base of every error of pneumatic_teleop (attributes file, element, field, line, column, message)."
    );
    create_exception!(
        pneumatic_teleop,
        RigError,
        PneumaticTeleopError,
        "A rig file could not be read, parsed or validated."
    );
    create_exception!(
        pneumatic_teleop,
        RigIoError,
        RigError,
        "The rig file could not be read (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        RigXmlError,
        RigError,
        "The rig is not well-formed XML (file, line, column: 1-based; message)."
    );
    create_exception!(
        pneumatic_teleop,
        RigTooDeepError,
        RigError,
        "Elements nest deeper than the loader's limit (file, line, column, element = tag, limit)."
    );
    create_exception!(
        pneumatic_teleop,
        RigInvalidError,
        RigError,
        "A well-formed document that is not a valid rig (file, element = kind, name, attribute = field, message)."
    );
    create_exception!(
        pneumatic_teleop,
        RigCircuitError,
        RigError,
        "The rig's <pneumatic_circuit> does not compile (file, element = 'pneumatic_circuit', message)."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioError,
        PneumaticTeleopError,
        "A scenario could not be loaded or run."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioIoError,
        ScenarioError,
        "The scenario file could not be read (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioTomlError,
        ScenarioError,
        "Malformed TOML, an unknown key or a wrong type (file, line, column where the parser gives them, message)."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioKeyError,
        ScenarioError,
        "A value that parses but is not acceptable (file, key = field = the dotted key, message)."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioCircuitError,
        ScenarioError,
        "The circuit after the scenario's parameter overrides breaks a rule or a bound (file, key = 'parameters', message names the parameter)."
    );
    create_exception!(
        pneumatic_teleop,
        ScenarioReferenceError,
        ScenarioError,
        "The Rapier-free reference cannot be built for this scenario (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        TraceError,
        ScenarioError,
        "The run's trace could not be written (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        OutputError,
        PneumaticTeleopError,
        "An output file or folder could not be written (path = file, op, message)."
    );
    create_exception!(
        pneumatic_teleop,
        AnalysisError,
        PneumaticTeleopError,
        "The linear analysis cannot be done for this rig (file, element, message)."
    );
    create_exception!(
        pneumatic_teleop,
        CalibrationError,
        PneumaticTeleopError,
        "The calibration's inputs are not usable (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        ReportError,
        PneumaticTeleopError,
        "A report (the suite) could not be made (file, message)."
    );
    create_exception!(
        pneumatic_teleop,
        OptimizeError,
        PneumaticTeleopError,
        "A design-optimisation spec or run refused (file, field = the spec key, message)."
    );
    create_exception!(
        pneumatic_teleop,
        ParameterError,
        PneumaticTeleopError,
        "A dotted parameter name matches nothing, or a value is refused (field = the name, message)."
    );
}

/// Adds every exception class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add(
        "PneumaticTeleopError",
        py.get_type::<exc::PneumaticTeleopError>(),
    )?;
    m.add("RigError", py.get_type::<exc::RigError>())?;
    m.add("RigIoError", py.get_type::<exc::RigIoError>())?;
    m.add("RigXmlError", py.get_type::<exc::RigXmlError>())?;
    m.add("RigTooDeepError", py.get_type::<exc::RigTooDeepError>())?;
    m.add("RigInvalidError", py.get_type::<exc::RigInvalidError>())?;
    m.add("RigCircuitError", py.get_type::<exc::RigCircuitError>())?;
    m.add("ScenarioError", py.get_type::<exc::ScenarioError>())?;
    m.add("ScenarioIoError", py.get_type::<exc::ScenarioIoError>())?;
    m.add("ScenarioTomlError", py.get_type::<exc::ScenarioTomlError>())?;
    m.add("ScenarioKeyError", py.get_type::<exc::ScenarioKeyError>())?;
    m.add(
        "ScenarioCircuitError",
        py.get_type::<exc::ScenarioCircuitError>(),
    )?;
    m.add(
        "ScenarioReferenceError",
        py.get_type::<exc::ScenarioReferenceError>(),
    )?;
    m.add("TraceError", py.get_type::<exc::TraceError>())?;
    m.add("OutputError", py.get_type::<exc::OutputError>())?;
    m.add("AnalysisError", py.get_type::<exc::AnalysisError>())?;
    m.add("CalibrationError", py.get_type::<exc::CalibrationError>())?;
    m.add("ReportError", py.get_type::<exc::ReportError>())?;
    m.add("ParameterError", py.get_type::<exc::ParameterError>())?;
    m.add("OptimizeError", py.get_type::<exc::OptimizeError>())?;
    Ok(())
}

/// The fields an exception carries (`None` = the error has no such field).
#[derive(Default)]
struct Fields {
    file: Option<String>,
    element: Option<String>,
    field: Option<String>,
    line: Option<u32>,
    column: Option<u32>,
    message: Option<String>,
    /// Further attributes of one class.
    extra: Vec<(&'static str, String)>,
}

/// A `PyErr` of class `T` with `shown` as its message and `f` as attributes.
fn raise<T: pyo3::PyTypeInfo>(shown: String, f: Fields) -> PyErr {
    Python::with_gil(|py| {
        let err = PyErr::new::<T, _>(shown);
        let v = err.value(py);
        let set = |k: &str, val: PyObject| {
            // An attribute that cannot be set on an exception instance would be a bug of the
            // interpreter; the exception is raised all the same.
            let _ = v.setattr(k, val);
        };
        set(
            "file",
            f.file.into_pyobject(py).map_or(py.None(), |o| o.unbind()),
        );
        set(
            "element",
            f.element
                .into_pyobject(py)
                .map_or(py.None(), |o| o.unbind()),
        );
        set(
            "field",
            f.field.into_pyobject(py).map_or(py.None(), |o| o.unbind()),
        );
        set(
            "line",
            f.line.into_pyobject(py).map_or(py.None(), |o| o.unbind()),
        );
        set(
            "column",
            f.column.into_pyobject(py).map_or(py.None(), |o| o.unbind()),
        );
        set(
            "message",
            f.message
                .into_pyobject(py)
                .map_or(py.None(), |o| o.unbind()),
        );
        for (k, val) in f.extra {
            set(
                k,
                val.into_pyobject(py)
                    .map_or(py.None(), |o| o.into_any().unbind()),
            );
        }
        err
    })
}

/// `line N, column M` in a TOML parser message (`TOML parse error at line 3, column 12`).
fn toml_position(message: &str) -> (Option<u32>, Option<u32>) {
    let after = |tag: &str| {
        message.find(tag).and_then(|i| {
            let digits: String = message[i + tag.len()..]
                .chars()
                .take_while(char::is_ascii_digit)
                .collect();
            digits.parse().ok()
        })
    };
    (after("at line "), after(", column "))
}

/// A rig error as its Python exception.
pub fn rig(e: &RigError) -> PyErr {
    let shown = e.to_string();
    match e {
        RigError::Io { file, message } => raise::<exc::RigIoError>(
            shown,
            Fields {
                file: Some(file.clone()),
                message: Some(message.clone()),
                ..Fields::default()
            },
        ),
        RigError::Xml {
            file,
            line,
            column,
            message,
        } => raise::<exc::RigXmlError>(
            shown,
            Fields {
                file: Some(file.clone()),
                line: Some(*line),
                column: Some(*column),
                message: Some(message.clone()),
                ..Fields::default()
            },
        ),
        RigError::TooDeep {
            file,
            line,
            column,
            element,
            limit,
        } => raise::<exc::RigTooDeepError>(
            shown,
            Fields {
                file: Some(file.clone()),
                element: Some(element.clone()),
                line: Some(*line),
                column: Some(*column),
                extra: vec![("limit", limit.to_string())],
                ..Fields::default()
            },
        ),
        RigError::Invalid {
            file,
            element,
            name,
            attribute,
            message,
        } => raise::<exc::RigInvalidError>(
            shown,
            Fields {
                file: Some(file.clone()),
                element: Some(element.clone()),
                field: Some(attribute.clone()),
                message: Some(message.clone()),
                extra: vec![("name", name.clone()), ("attribute", attribute.clone())],
                ..Fields::default()
            },
        ),
        RigError::Circuit { file, source } => raise::<exc::RigCircuitError>(
            shown,
            Fields {
                file: Some(file.clone()),
                element: Some("pneumatic_circuit".into()),
                message: Some(source.to_string()),
                ..Fields::default()
            },
        ),
    }
}

/// A scenario error as its Python exception (a rig error as the rig's).
pub fn scenario(e: &ScenarioError) -> PyErr {
    let shown = e.to_string();
    let with = |file: &str, message: String| Fields {
        file: Some(file.to_string()),
        message: Some(message),
        ..Fields::default()
    };
    match e {
        ScenarioError::Rig(r) => rig(r),
        ScenarioError::Io { file, message } => {
            raise::<exc::ScenarioIoError>(shown, with(file, message.clone()))
        }
        ScenarioError::Toml { file, message } => {
            let (line, column) = toml_position(message);
            raise::<exc::ScenarioTomlError>(
                shown,
                Fields {
                    line,
                    column,
                    ..with(file, message.clone())
                },
            )
        }
        ScenarioError::Invalid { file, key, message } => raise::<exc::ScenarioKeyError>(
            shown,
            Fields {
                element: Some(key.clone()),
                field: Some(key.clone()),
                extra: vec![("key", key.clone())],
                ..with(file, message.clone())
            },
        ),
        ScenarioError::Circuit { file, source } => raise::<exc::ScenarioCircuitError>(
            shown,
            Fields {
                element: Some("parameters".into()),
                field: Some("parameters".into()),
                extra: vec![("key", "parameters".into())],
                ..with(file, source.to_string())
            },
        ),
        ScenarioError::Reference { file, source } => {
            raise::<exc::ScenarioReferenceError>(shown, with(file, source.to_string()))
        }
        ScenarioError::Trace { file, source } => {
            raise::<exc::TraceError>(shown, with(file, source.to_string()))
        }
    }
}

/// An output error as `OutputError` (its `path` also as `file`).
pub fn output(e: &OutputError) -> PyErr {
    let path = e.path.display().to_string();
    raise::<exc::OutputError>(
        e.to_string(),
        Fields {
            file: Some(path.clone()),
            message: Some(e.source.to_string()),
            extra: vec![("path", path), ("op", format!("{:?}", e.op))],
            ..Fields::default()
        },
    )
}

/// An analysis error as `AnalysisError`.
pub fn analysis(e: &AnalysisError) -> PyErr {
    let shown = e.to_string();
    match e {
        AnalysisError::Circuit { file, message } => raise::<exc::AnalysisError>(
            shown,
            Fields {
                file: Some(file.clone()),
                element: Some("circuit".into()),
                message: Some(message.clone()),
                ..Fields::default()
            },
        ),
        AnalysisError::Unsupported {
            file,
            element,
            message,
        } => raise::<exc::AnalysisError>(
            shown,
            Fields {
                file: Some(file.clone()),
                element: Some(element.clone()),
                message: Some(message.clone()),
                ..Fields::default()
            },
        ),
    }
}

/// A calibration error as `CalibrationError` (the message names file and parameter or metric).
pub fn calibration(e: &CalibrationError) -> PyErr {
    raise::<exc::CalibrationError>(
        e.to_string(),
        Fields {
            message: Some(e.to_string()),
            ..Fields::default()
        },
    )
}

/// A report error: the scenario's, analysis', calibration's or output's own exception where it
/// wraps one, else `ReportError`.
pub fn report(e: &ReportError) -> PyErr {
    match e {
        ReportError::Scenario(s) => scenario(s),
        ReportError::Analysis(a) => analysis(a),
        ReportError::Calibration(c) => calibration(c),
        ReportError::Output(o) => output(o),
        ReportError::Input { file, message } => raise::<exc::ReportError>(
            e.to_string(),
            Fields {
                file: Some(file.clone()),
                message: Some(message.clone()),
                ..Fields::default()
            },
        ),
        ReportError::File { path, source } => raise::<exc::OutputError>(
            e.to_string(),
            Fields {
                file: Some(path.display().to_string()),
                message: Some(source.to_string()),
                extra: vec![("path", path.display().to_string())],
                ..Fields::default()
            },
        ),
        _ => raise::<exc::ReportError>(
            e.to_string(),
            Fields {
                message: Some(e.to_string()),
                ..Fields::default()
            },
        ),
    }
}

/// A refused argument or dotted name (`field`: the argument or name).
pub fn parameter(field: &str, message: String) -> PyErr {
    raise::<exc::ParameterError>(
        format!("`{field}`: {message}"),
        Fields {
            field: Some(field.to_string()),
            message: Some(message),
            ..Fields::default()
        },
    )
}

/// An optimisation error: the scenario's, analysis', calibration's or output's own exception
/// where it wraps one, else `OptimizeError` with the spec file and key where the spec names
/// them.
pub fn optimize(e: &OptimizeError) -> PyErr {
    let shown = e.to_string();
    let spec = |file: &str, key: Option<&str>| {
        raise::<exc::OptimizeError>(
            shown.clone(),
            Fields {
                file: Some(file.to_string()),
                field: key.map(String::from),
                message: Some(shown.clone()),
                ..Fields::default()
            },
        )
    };
    match e {
        OptimizeError::Spec(s) => match s {
            SpecError::Read { file, .. } => spec(file, None),
            SpecError::UnknownParameter { file, key, .. }
            | SpecError::UnknownMetric { file, key, .. }
            | SpecError::Bounds { file, key, .. }
            | SpecError::Value { file, key, .. }
            | SpecError::Scenario { file, key, .. } => spec(file, Some(key)),
        },
        OptimizeError::Calibration(c) => calibration(c),
        OptimizeError::Analysis(a) => analysis(a),
        OptimizeError::Scenario(s) => scenario(s),
        OptimizeError::Output(o) => output(o),
        _ => raise::<exc::OptimizeError>(
            shown.clone(),
            Fields {
                message: Some(shown.clone()),
                ..Fields::default()
            },
        ),
    }
}
