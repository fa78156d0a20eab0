//! The histogram estimator (`estimators.py`, independent time steps, per
//! object): the simulated sample of one object (every rollout's value at
//! every scored step, NaN included) is binned after clipping to the
//! histogram's range; NaN and the upper bound fall in the last bin; each
//! bin's probability is `(count + pc) / (n + bins pc)`; each logged value
//! scores the log of its bin's probability.

use super::config::{Estimator, FeatureConfig};

/// The bin of `x` for `edges` (`bins + 1` of them):
/// `clamp(searchsorted_right(edges, clip(x)) - 1, 0, bins - 1)`, NaN last.
pub fn bin_of(x: f32, edges: &[f32]) -> usize {
    let bins = edges.len() - 1;
    if x.is_nan() {
        return bins - 1;
    }
    let x = x.clamp(edges[0], edges[bins]);
    let right = edges.partition_point(|&e| e <= x);
    right.saturating_sub(1).min(bins - 1)
}

/// Log-likelihoods (natural log, `f32`) of `log` values under the
/// histogram of `sim` values for a histogram feature.
pub fn histogram_log_likelihoods(config: &FeatureConfig, sim: &[f32], log: &[f32]) -> Vec<f32> {
    let Estimator::Histogram { bins, .. } = config.estimator else {
        return vec![0.0; log.len()];
    };
    let edges = config.edges();
    let mut counts = vec![0.0f32; bins];
    for &x in sim {
        counts[bin_of(x, &edges)] += 1.0;
    }
    let total = sim.len() as f32 + bins as f32 * config.pseudocount;
    let p: Vec<f32> = counts
        .iter()
        .map(|c| (c + config.pseudocount) / total)
        .collect();
    log.iter().map(|&x| p[bin_of(x, &edges)].ln()).collect()
}

/// Log-likelihood of the logged flag under the Bernoulli of the simulated
/// flags (one per rollout): a two-bin histogram with edges (-0.5, 0.5,
/// 1.5) and pseudocount `pc`.
pub fn bernoulli_log_likelihood(pc: f32, sim: &[bool], log: bool) -> f32 {
    let ones = sim.iter().filter(|b| **b).count() as f32;
    let count = if log { ones } else { sim.len() as f32 - ones };
    ((count + pc) / (sim.len() as f32 + 2.0 * pc)).ln()
}
