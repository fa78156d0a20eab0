//! The scenarios of a batch with what every env of them shares (the map
//! index and the map's observation pieces): all prepared and checked up
//! front for an in-memory source, prepared on first use (the most recent
//! kept) for one that decodes on demand.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::config::EnvConfig;
use super::map_chunks::MapChunks;
use super::multi_agent::MultiAgentEnv;
use crate::error::Result;
use crate::io::ScenarioSource;
use crate::scenario::Scenario;
use crate::sim::MapIndex;

/// A scenario with its map index and map pieces.
pub(crate) type Prepared = (Arc<Scenario>, Arc<MapIndex>, Arc<MapChunks>);

pub(crate) struct PreparedScenes {
    source: Arc<dyn ScenarioSource>,
    /// Every scenario of an in-memory source, in order.
    all: Option<Vec<Prepared>>,
    /// A lazy source's most recently prepared, oldest first.
    recent: Mutex<VecDeque<(usize, Prepared)>>,
    capacity: usize,
}

fn prepare(s: Arc<Scenario>, config: &EnvConfig) -> Prepared {
    let map = Arc::new(MapIndex::new(&s));
    let chunks = Arc::new(MapChunks::new(&s.map, &config.obs));
    (s, map, chunks)
}

impl PreparedScenes {
    /// Prepares (on the current rayon pool) and checks every scenario of an
    /// in-memory source (a scenario whose selectors match nothing is an
    /// error naming it); a lazy source's are prepared when first asked
    /// for, `capacity` of them kept.
    pub(crate) fn new(
        source: Arc<dyn ScenarioSource>,
        config: &EnvConfig,
        capacity: usize,
    ) -> Result<Self> {
        let all = if source.is_lazy() {
            None
        } else {
            let all: Vec<Prepared> = (0..source.len())
                .into_par_iter()
                .map(|k| source.get(k).map(|s| prepare(s, config)))
                .collect::<Result<_>>()?;
            all.par_iter()
                .map(|(s, m, c)| {
                    MultiAgentEnv::new(s.clone(), m.clone(), c.clone(), config.clone()).map(|_| ())
                })
                .collect::<Result<Vec<()>>>()?;
            Some(all)
        };
        Ok(Self {
            source,
            all,
            recent: Mutex::new(VecDeque::new()),
            capacity: capacity.max(1),
        })
    }

    pub(crate) fn len(&self) -> usize {
        self.source.len()
    }

    /// Scenario `k`, prepared.
    pub(crate) fn get(&self, k: usize, config: &EnvConfig) -> Result<Prepared> {
        if let Some(all) = &self.all {
            return Ok(all[k].clone());
        }
        let lock = || self.recent.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, p)) = lock().iter().find(|(j, _)| *j == k) {
            return Ok(p.clone());
        }
        let p = prepare(self.source.get(k)?, config);
        let mut recent = lock();
        if !recent.iter().any(|(j, _)| *j == k) {
            if recent.len() >= self.capacity {
                recent.pop_front();
            }
            recent.push_back((k, p.clone()));
        }
        Ok(p)
    }

    /// Hints the source that `ks` come next.
    pub(crate) fn prefetch(&self, ks: &[usize]) {
        if self.all.is_none() {
            self.source.prefetch(ks);
        }
    }

    /// A copy sharing the source and the prepared scenarios.
    pub(crate) fn share(&self) -> Self {
        let recent = self
            .recent
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        Self {
            source: self.source.clone(),
            all: self.all.clone(),
            recent: Mutex::new(recent),
            capacity: self.capacity,
        }
    }
}
