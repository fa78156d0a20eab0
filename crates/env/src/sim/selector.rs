//! [`Selector`]: which agents a config controls, by name (`"sdc"`,
//! `"vehicles"`, ...) or with a value (`("ids", [..])`, `("within_m", r)`),
//! parsed from strings and from serde (configs, the Python layer).

use crate::names::{Named, parse};

/// Which agents a config controls. Several selectors combine by union.
#[derive(Clone, Debug, PartialEq)]
pub enum Selector {
    /// The self-driving car.
    Sdc,
    /// The scenario's tracks to predict.
    TracksToPredict,
    /// The scenario's objects of interest.
    ObjectsOfInterest,
    /// Every track valid at the current time index.
    AllValid,
    /// Every vehicle valid at the current time index.
    Vehicles,
    /// Tracks with these ids.
    TrackIds(Vec<i64>),
    /// Tracks valid at the current time index within this distance (m) of the SDC.
    WithinRadiusOfSdc(f32),
}

/// The selectors that take no value, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NamedSelector {
    /// [`Selector::Sdc`].
    Sdc,
    /// [`Selector::TracksToPredict`].
    TracksToPredict,
    /// [`Selector::ObjectsOfInterest`].
    ObjectsOfInterest,
    /// [`Selector::AllValid`].
    AllValid,
    /// [`Selector::Vehicles`].
    Vehicles,
}

impl Named for NamedSelector {
    const WHAT: &'static str = "selector";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("sdc", NamedSelector::Sdc),
        ("tracks_to_predict", NamedSelector::TracksToPredict),
        ("objects_of_interest", NamedSelector::ObjectsOfInterest),
        ("all_valid", NamedSelector::AllValid),
        ("vehicles", NamedSelector::Vehicles),
    ];
}

impl From<NamedSelector> for Selector {
    fn from(n: NamedSelector) -> Self {
        match n {
            NamedSelector::Sdc => Selector::Sdc,
            NamedSelector::TracksToPredict => Selector::TracksToPredict,
            NamedSelector::ObjectsOfInterest => Selector::ObjectsOfInterest,
            NamedSelector::AllValid => Selector::AllValid,
            NamedSelector::Vehicles => Selector::Vehicles,
        }
    }
}

impl Selector {
    /// The selector as configs spell it: its name, `("ids", [..])` or
    /// `("within_m", r)`.
    pub fn describe(&self) -> String {
        match self {
            Selector::TrackIds(ids) => format!("(\"ids\", {ids:?})"),
            Selector::WithinRadiusOfSdc(r) => format!("(\"within_m\", {r})"),
            named => NamedSelector::NAMES
                .iter()
                .find(|(_, v)| Selector::from(*v) == *named)
                .map_or_else(|| format!("{named:?}"), |(n, _)| (*n).to_string()),
        }
    }

    /// The kinds of selector that take a value: `("ids", [track ids])`
    /// and `("within_m", radius)`.
    pub const VALUE_KINDS: [&'static str; 2] = ["ids", "within_m"];

    /// A selector that takes a value: `ids` with a list of track ids, or
    /// `within_m` with a positive finite radius (m).
    pub fn with_value(kind: &str, value: &serde_json::Value) -> crate::Result<Self> {
        let bad = |what: &str| {
            crate::Error::Config(format!(
                "selector ({kind:?}, ...) takes {what}, got {value}"
            ))
        };
        match kind {
            "ids" => {
                let ids = value
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .and_then(|a| {
                        a.iter()
                            .map(serde_json::Value::as_i64)
                            .collect::<Option<Vec<_>>>()
                    })
                    .ok_or_else(|| bad("a non-empty list of integer track ids"))?;
                Ok(Selector::TrackIds(ids))
            }
            "within_m" => {
                let r = value
                    .as_f64()
                    .filter(|r| r.is_finite() && *r > 0.0 && *r <= f64::from(f32::MAX))
                    .ok_or_else(|| bad("a positive finite radius in metres"))?;
                Ok(Selector::WithinRadiusOfSdc(r as f32))
            }
            other => Err(crate::names::unknown(
                "selector kind",
                other,
                &Self::VALUE_KINDS,
            )),
        }
    }
}

impl std::str::FromStr for Selector {
    type Err = crate::Error;
    fn from_str(name: &str) -> crate::Result<Self> {
        parse::<NamedSelector>(name).map(Selector::from).map_err(|_| {
            crate::Error::Config(format!(
                "unknown selector {name:?}: expected one of {}, (\"ids\", [track ids]) or (\"within_m\", radius)",
                NamedSelector::names().iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
            ))
        })
    }
}

/// A selector as configs spell it: a name, or `[kind, value]`.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum SelectorSpec {
    Name(String),
    // Before the general pair, so that a NaN or infinite radius reaches the
    // error as itself (JSON values have no NaN).
    Number(String, f64),
    Pair(String, serde_json::Value),
}

impl<'de> serde::Deserialize<'de> for Selector {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let spec = SelectorSpec::deserialize(d).map_err(|_| {
            serde::de::Error::custom("a selector is a name or a (kind, value) pair")
        })?;
        match spec {
            SelectorSpec::Name(n) => n.parse(),
            SelectorSpec::Number(kind, r) => {
                let value = serde_json::Number::from_f64(r).map_or_else(
                    || serde_json::Value::String(r.to_string()),
                    serde_json::Value::Number,
                );
                Selector::with_value(&kind, &value)
            }
            SelectorSpec::Pair(kind, value) => Selector::with_value(&kind, &value),
        }
        .map_err(serde::de::Error::custom)
    }
}
