//! Where an env's episodes come from: an indexable set of scenarios,
//! held in memory or decoded on demand from files.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// An indexable set of scenarios. [`ScenarioSource::get`] returns the same
/// scenario for the same index every time, whatever was read before, so a
/// run's results do not depend on caching or prefetching.
pub trait ScenarioSource: Send + Sync {
    /// Number of scenarios.
    fn len(&self) -> usize;

    /// Whether there is no scenario.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The scenario at `index`; a scenario that cannot be read or decoded
    /// is an error naming its file and record.
    fn get(&self, index: usize) -> Result<Arc<Scenario>>;

    /// A hint that `indices` will be asked for soon (a source that decodes
    /// on demand may start decoding them on a background thread).
    fn prefetch(&self, _indices: &[usize]) {}

    /// Whether scenarios are decoded on demand (then a consumer checks each
    /// one when it first uses it rather than all of them up front).
    fn is_lazy(&self) -> bool {
        false
    }
}

impl ScenarioSource for Vec<Arc<Scenario>> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }

    fn get(&self, index: usize) -> Result<Arc<Scenario>> {
        self.as_slice().get(index).cloned().ok_or_else(|| {
            Error::Config(format!(
                "scenario index {index} out of range for {} scenarios",
                self.as_slice().len()
            ))
        })
    }
}
