//! Training data from the built-in scenario families: each (family, seed)
//! is generated, replayed to its current time index and turned into scene
//! tensors, so any batch is a pure function of the seeds it names.

use std::sync::Arc;

use mdgsim_env::builtin::{Family, generate};
use mdgsim_env::sim::{SimConfig, Simulator};

use crate::config::MdgConfig;
use crate::error::Result;
use crate::scene::{SceneBuilder, SceneTensors};

/// Scene `k` of a built-in set: family `families[k % len]`, seed
/// `first_seed + k / len`.
#[derive(Clone, Debug)]
pub struct BuiltinScenes {
    /// Families cycled through.
    pub families: Vec<Family>,
    /// Seed of scene 0.
    pub first_seed: u64,
}

impl Default for BuiltinScenes {
    fn default() -> Self {
        Self {
            families: Family::ALL.to_vec(),
            first_seed: 0,
        }
    }
}

impl BuiltinScenes {
    /// The tensors of scene `k` for `config`.
    pub fn scene(&self, k: u64, config: &MdgConfig) -> Result<SceneTensors> {
        let f = self.families[(k % self.families.len() as u64) as usize];
        let seed = self.first_seed + k / self.families.len() as u64;
        let s = Arc::new(generate(f, seed));
        let sim = Simulator::new(s.clone(), SimConfig::replay())
            .map_err(|e| crate::Error::Config(format!("built-in {f:?} seed {seed}: {e}")))?;
        Ok(SceneBuilder::new(&s, config).build(&sim))
    }

    /// Scenes `from .. from + count`.
    pub fn batch(&self, from: u64, count: usize, config: &MdgConfig) -> Result<Vec<SceneTensors>> {
        (from..from + count as u64)
            .map(|k| self.scene(k, config))
            .collect()
    }
}
