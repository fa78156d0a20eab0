//! Mapping `mdgsim_env::Error` and `mdgsim_policy::Error` onto the Python
//! exception tree defined in `python/mdgsim/errors.py` (one base class,
//! `MdgsimError`).

use mdgsim_env::Error;
use mdgsim_policy::Error as PolicyError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

/// Builds an instance of `mdgsim.errors.<class>` with `message`; `attrs`
/// become keyword arguments, which the classes store as attributes.
pub fn raise(class: &str, message: String, attrs: &[(&str, Py<PyAny>)]) -> PyErr {
    Python::attach(|py| {
        let build = || -> PyResult<PyErr> {
            let cls = py
                .import("mdgsim.errors")?
                .getattr(class)?
                .cast_into::<PyType>()?;
            let kwargs = PyDict::new(py);
            for (k, v) in attrs {
                kwargs.set_item(*k, v.bind(py))?;
            }
            Ok(PyErr::from_value(
                cls.call((message.clone(),), Some(&kwargs))?,
            ))
        };
        build().unwrap_or_else(|e| {
            PyRuntimeError::new_err(format!(
                "{message} (mdgsim.errors.{class} could not be raised: {e})"
            ))
        })
    })
}

/// A `ConfigError` with `message`.
pub fn config_error(message: String) -> PyErr {
    raise("ConfigError", message, &[])
}

/// Converts a core error into the matching Python exception.
pub fn to_py(err: Error) -> PyErr {
    let message = err.to_string();
    Python::attach(|py| {
        let s = |v: &str| v.into_pyobject(py).unwrap().into_any().unbind();
        let n = |v: usize| v.into_pyobject(py).unwrap().into_any().unbind();
        match &err {
            Error::FileNotFound { path } => raise(
                "ScenarioFileNotFoundError",
                message,
                &[("filename", s(&path.display().to_string()))],
            ),
            Error::Io { path, .. } => raise(
                "MdgsimIOError",
                message,
                &[("filename", s(&path.display().to_string()))],
            ),
            Error::Format { file, .. } => raise("FormatError", message, &[("file", s(file))]),
            Error::CorruptRecord {
                file,
                record,
                which,
                ..
            } => raise(
                "CorruptRecordError",
                message,
                &[
                    ("file", s(file)),
                    ("record", n(*record)),
                    ("crc", s(&which.to_string())),
                ],
            ),
            Error::Truncated { file, record, .. } => raise(
                "TruncatedFileError",
                message,
                &[("file", s(file)), ("record", n(*record))],
            ),
            Error::Decode { file, record, .. } => raise(
                "DecodeError",
                message,
                &[("file", s(file)), ("record", n(*record))],
            ),
            Error::Schema {
                file,
                record,
                field,
                ..
            } => raise(
                "SchemaError",
                message,
                &[
                    ("file", s(file)),
                    ("record", n(*record)),
                    ("field", s(field)),
                ],
            ),
            Error::Selection { selector, .. } => {
                raise("ConfigError", message, &[("selector", s(selector))])
            }
            Error::Config(_) => raise("ConfigError", message, &[]),
            Error::InvalidAction { agent, .. } => raise(
                "ActionError",
                message,
                &[(
                    "agent",
                    agent.into_pyobject(py).unwrap().into_any().unbind(),
                )],
            ),
            Error::CannotRoute { scenario, .. } => {
                raise("RoutingError", message, &[("scenario", s(scenario))])
            }
            Error::State(_) => raise("StateError", message, &[]),
            Error::Policy(_) => raise("PolicyError", message, &[]),
            Error::IndexOutOfRange {
                file,
                index,
                available,
            } => raise(
                "ScenarioIndexError",
                message,
                &[
                    ("file", s(file)),
                    ("index", n(*index)),
                    ("available", n(*available)),
                ],
            ),
        }
    })
}

/// Maps a policy-crate error onto `mdgsim.errors`.
pub fn policy_err(err: PolicyError) -> PyErr {
    // candle appends a backtrace to its errors where RUST_BACKTRACE is set:
    // the message keeps only what precedes it.
    let full = err.to_string();
    let message = match full
        .find("\nstack backtrace:")
        .or_else(|| full.find("\n   0: "))
    {
        Some(k) => full[..k].to_string(),
        None => full,
    };
    match err {
        PolicyError::Env(e) => to_py(e),
        PolicyError::Config(_) | PolicyError::Shape { .. } | PolicyError::Schedule(_) => {
            raise("ConfigError", message, &[])
        }
        PolicyError::Checkpoint { file, .. } => Python::attach(|py| {
            let f = file.into_pyobject(py).expect("str").into_any().unbind();
            raise("CheckpointError", message, &[("file", f)])
        }),
        PolicyError::Io { path, .. } => Python::attach(|py| {
            let p = path.into_pyobject(py).expect("str").into_any().unbind();
            raise("MdgsimIOError", message, &[("filename", p)])
        }),
        PolicyError::Candle(_) => raise("PolicyError", message, &[]),
    }
}
