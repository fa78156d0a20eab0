//! Training masks: per sample, temporal or agent masking with a masking
//! rate `delta`, the rates spread evenly over the batch and reaching 1
//! (stratified with the top stratum pinned: sample `b < B - 1` of `B` draws
//! `delta` in `[b / B, (b + 1) / B)`, the last sample has `delta = 1`, the
//! fully noised mask that one-step inference starts from; so at least 1 / B
//! of every batch is fully masked). i.i.d. random levels train badly (the
//! paper's ablation), so neither kind is i.i.d.
//!
//! - Temporal: the last `ceil(delta T_a)` action steps of every agent get
//!   level K; the earlier steps of each agent get random levels below K that
//!   never decrease with time.
//! - Agent: `round(delta N)` agents (chosen at random) get level K at every
//!   step; every other agent gets one random level below K for all its steps.

use mdgsim_env::rng::Rng;

/// Which way a training mask was drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskKind {
    /// Along time.
    Temporal,
    /// Along agents.
    Agent,
}

/// A noise-level mask `[agents, steps]`, row-major, levels in `0..=K`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    /// Agents (N).
    pub agents: usize,
    /// Action steps (T_a).
    pub steps: usize,
    /// `[agents * steps]`.
    pub levels: Vec<u8>,
}

impl Mask {
    /// Every entry at `level`.
    pub fn filled(agents: usize, steps: usize, level: u8) -> Self {
        Self {
            agents,
            steps,
            levels: vec![level; agents * steps],
        }
    }

    /// Whether every entry is at `level` (with K: fully masked).
    pub fn all_at(&self, level: u8) -> bool {
        self.levels.iter().all(|&l| l == level)
    }

    /// Level of agent `i` at step `t`.
    pub fn get(&self, i: usize, t: usize) -> u8 {
        self.levels[i * self.steps + t]
    }

    fn set(&mut self, i: usize, t: usize, level: u8) {
        self.levels[i * self.steps + t] = level;
    }
}

/// One drawn training mask with how it was drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingMask {
    /// The mask.
    pub mask: Mask,
    /// Temporal or agent masking.
    pub kind: MaskKind,
    /// The masking rate `delta` in `[0, 1]`.
    pub rate: f32,
}

/// `batch` training masks for `agents` x `steps` with highest level `levels`
/// (K), deterministic for `rng`'s state.
pub fn training_masks(
    batch: usize,
    agents: usize,
    steps: usize,
    levels: u8,
    rng: &mut Rng,
) -> Vec<TrainingMask> {
    (0..batch)
        .map(|b| {
            let rate = if b + 1 == batch {
                1.0
            } else {
                (b as f32 + rng.unit()) / batch as f32
            };
            let kind = if rng.chance(0.5) {
                MaskKind::Temporal
            } else {
                MaskKind::Agent
            };
            let mut mask = Mask::filled(agents, steps, 0);
            // A random level below K (0..K-1).
            let below = |rng: &mut Rng| (rng.next_u64() % levels as u64) as u8;
            match kind {
                MaskKind::Temporal => {
                    let masked = ((rate * steps as f32).ceil() as usize).min(steps);
                    let first = steps - masked;
                    for i in 0..agents {
                        let mut early: Vec<u8> = (0..first).map(|_| below(rng)).collect();
                        early.sort_unstable();
                        for (t, l) in early.into_iter().enumerate() {
                            mask.set(i, t, l);
                        }
                        for t in first..steps {
                            mask.set(i, t, levels);
                        }
                    }
                }
                MaskKind::Agent => {
                    let masked = ((rate * agents as f32).round() as usize).min(agents);
                    // A random subset of `masked` agents (partial Fisher-Yates).
                    let mut order: Vec<usize> = (0..agents).collect();
                    for k in 0..masked {
                        let j = k + (rng.next_u64() % (agents - k) as u64) as usize;
                        order.swap(k, j);
                    }
                    for (pos, &i) in order.iter().enumerate() {
                        let level = if pos < masked { levels } else { below(rng) };
                        for t in 0..steps {
                            mask.set(i, t, level);
                        }
                    }
                }
            }
            TrainingMask { mask, kind, rate }
        })
        .collect()
}
