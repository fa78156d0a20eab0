//! The Python layer's flat config dict (`mdgsim.EnvConfig.to_core()`) as
//! an `EnvConfig`: read with serde into `mdgsim_env::rl::EnvSpec`, whose
//! errors name the key; the background policy object rides beside it.

use mdgsim_env::rl::{EnvConfig, EnvSpec};
use mdgsim_env::sim::{Policy, Selector};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{config_error, raise, to_py};
use crate::traffic::MdgTraffic;

/// Keys of the dict that the bindings read themselves: the background
/// policy (a Python object) and how infos show measures that do not apply.
const BINDING_KEYS: [&str; 2] = ["background_policy", "info_fill"];

/// The `EnvConfig` of the flat config dict `d`.
pub fn env_config(d: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    let spec = d.copy()?;
    for key in BINDING_KEYS {
        if spec.contains(key)? {
            spec.del_item(key)?;
        }
    }
    let spec = EnvSpec::from_deserializer(&mut pythonize::Depythonizer::from_object(spec.as_any()))
        .map_err(to_py)?;
    spec.into_config().map_err(to_py)
}

/// The background policy of a config dict's `background_policy` (an
/// `MdgTraffic`), if any.
pub fn background_policy(config: &Bound<'_, PyDict>) -> PyResult<Option<Box<dyn Policy>>> {
    match config.get_item("background_policy")? {
        Some(v) if !v.is_none() => {
            let t = v.cast::<MdgTraffic>().map_err(|_| {
                raise(
                    "ConfigError",
                    "background_policy must be an MDGTraffic".into(),
                    &[],
                )
            })?;
            Ok(Some(Box::new(t.get().controller())))
        }
        _ => Ok(None),
    }
}

/// Checks selectors in the core's form (names, `(kind, value)` pairs) with
/// Rust's parser; an error names the selector's place in `argument`.
#[pyfunction]
pub fn check_selectors(items: &Bound<'_, PyList>, argument: &str) -> PyResult<()> {
    for (k, item) in items.iter().enumerate() {
        let mut d = pythonize::Depythonizer::from_object(&item);
        if let Err(e) = <Selector as serde::Deserialize>::deserialize(&mut d) {
            return Err(config_error(format!("{e} (in {argument}[{k}])")));
        }
    }
    Ok(())
}
