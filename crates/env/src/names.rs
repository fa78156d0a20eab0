//! The names that configs, the command line and the Python layer spell
//! settings with. Each type owns its names ([`Named::NAMES`]); parsing one
//! ([`parse`]) is the only place a name is matched, and an unknown name is
//! an [`Error::Config`] listing every accepted one. The Python layer reads
//! the same lists (`mdgsim._core.names()`), so the two cannot drift.

use crate::error::{Error, Result};

/// A setting chosen by name.
pub trait Named: Sized + Copy + 'static {
    /// What the name chooses, for errors (`"background"`).
    const WHAT: &'static str;
    /// Every name with its value, in the order documentation lists them.
    const NAMES: &'static [(&'static str, Self)];

    /// The names alone.
    fn names() -> Vec<&'static str> {
        Self::NAMES.iter().map(|(n, _)| *n).collect()
    }
}

/// The value `name` stands for; an error lists the accepted names.
pub fn parse<T: Named>(name: &str) -> Result<T> {
    T::NAMES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .ok_or_else(|| unknown(T::WHAT, name, &T::names()))
}

/// The error for an unknown `name` of `what`, listing `accepted`.
pub fn unknown(what: &str, name: &str, accepted: &[&str]) -> Error {
    let list = accepted
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    Error::Config(format!("unknown {what} {name:?}: expected one of {list}"))
}

/// The name of `value` among `T::NAMES`.
pub fn name_of<T: Named + PartialEq>(value: T) -> &'static str {
    T::NAMES
        .iter()
        .find(|(_, v)| *v == value)
        .map_or("?", |(n, _)| n)
}
