//! Many independent simulations stepped in parallel (rayon).
//!
//! Each simulation is stepped exactly as [`Simulator::step`] would step it
//! alone; simulations share nothing mutable, so results are identical to
//! stepping them one by one, on any number of threads.

use rayon::prelude::*;

use super::simulator::Simulator;
use crate::error::Result;

/// A batch of simulators.
pub struct BatchSimulator {
    sims: Vec<Simulator>,
    pool: Option<rayon::ThreadPool>,
}

impl BatchSimulator {
    /// Wraps simulators; `threads` `None` uses rayon's global pool, `Some(n)`
    /// a private pool of `n` threads.
    pub fn new(sims: Vec<Simulator>, threads: Option<usize>) -> Result<Self> {
        let pool = match threads {
            Some(n) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n.max(1))
                    .build()
                    .map_err(|e| {
                        crate::error::Error::Config(format!("cannot start {n} threads: {e}"))
                    })?,
            ),
            None => None,
        };
        Ok(Self { sims, pool })
    }

    /// The simulators.
    pub fn sims(&self) -> &[Simulator] {
        &self.sims
    }

    /// Mutable access to the simulators.
    pub fn sims_mut(&mut self) -> &mut [Simulator] {
        &mut self.sims
    }

    fn run<T: Send>(&mut self, f: impl Fn(&mut Simulator) -> T + Sync + Send) -> Vec<T> {
        let sims = &mut self.sims;
        match &self.pool {
            Some(pool) => pool.install(|| sims.par_iter_mut().map(&f).collect()),
            None => sims.par_iter_mut().map(&f).collect(),
        }
    }

    /// Steps every simulation that is not done, with no external actions
    /// (IDM, log and other built-in controllers); a simulation that is done
    /// is reset first when `auto_reset`. Returns per simulation whether it
    /// finished its episode at this step.
    pub fn step_all(&mut self, auto_reset: bool) -> Result<Vec<bool>> {
        self.run(|sim| -> Result<bool> {
            if sim.done() {
                if !auto_reset {
                    return Ok(false);
                }
                sim.reset()?;
            }
            sim.step(&[], &[], None)?;
            Ok(sim.done())
        })
        .into_iter()
        .collect()
    }

    /// Steps simulation `k` with its external actions: `actions[k]` is
    /// `(agents, values)` as for [`Simulator::step`]. All actions are checked
    /// before any simulation moves; on error nothing changes.
    pub fn step_with(&mut self, actions: &[(Vec<usize>, Vec<f32>)]) -> Result<Vec<bool>> {
        if actions.len() != self.sims.len() {
            return Err(crate::error::Error::Config(format!(
                "{} action sets for {} simulations",
                actions.len(),
                self.sims.len()
            )));
        }
        for (sim, (agents, values)) in self.sims.iter().zip(actions) {
            sim.check_step(agents, values)?;
        }
        let sims = &mut self.sims;
        let go =
            |(sim, (agents, values)): (&mut Simulator, &(Vec<usize>, Vec<f32>))| -> Result<bool> {
                sim.advance(agents, values, None)?;
                Ok(sim.done())
            };
        let out: Vec<Result<bool>> = match &self.pool {
            Some(pool) => pool.install(|| {
                sims.par_iter_mut()
                    .zip(actions.par_iter())
                    .map(go)
                    .collect()
            }),
            None => sims
                .par_iter_mut()
                .zip(actions.par_iter())
                .map(go)
                .collect(),
        };
        out.into_iter().collect()
    }
}
