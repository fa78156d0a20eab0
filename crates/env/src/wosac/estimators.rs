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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wosac::config::MetricsConfig;

    /// The official estimator tests' cases: a Bernoulli likelihood is close
    /// to 1 when every rollout agrees with the log, to 0 when none does, to
    /// the share of agreeing rollouts otherwise (atol 1e-2); a histogram
    /// of the log itself gives every logged value its bin's share.
    #[test]
    fn estimators_as_the_official_tests() {
        let pc = 0.001;
        let l = |sim: &[bool], log: bool| bernoulli_log_likelihood(pc, sim, log).exp();
        assert!((l(&[true; 32], true) - 1.0).abs() < 1e-2);
        assert!(l(&[false; 32], true) < 1e-2);
        let quarter: Vec<bool> = (0..32).map(|k| k % 4 == 0).collect();
        assert!((l(&quarter, true) - 0.25).abs() < 1e-2);
        let c = MetricsConfig::challenge_2025().linear_speed;
        let log = [1.0f32, 1.2, 7.0, 24.0];
        let sim: Vec<f32> = log.iter().cycle().take(4 * 32).copied().collect();
        // Bins of 2.5 m/s: 1.0 and 1.2 share one (half the sample), 7.0 and
        // 24.0 have a quarter each; with the pseudocount of 0.1 per bin,
        // p = (count + 0.1) / (128 + 10 x 0.1).
        let p: Vec<f32> = histogram_log_likelihoods(&c, &sim, &log)
            .iter()
            .map(|x| x.exp())
            .collect();
        for (got, count) in p.iter().zip([64.0f32, 64.0, 32.0, 32.0]) {
            let want = (count + 0.1) / 129.0;
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        // NaN and the upper bound fall in the last bin, below the range in the first.
        let edges = c.edges();
        assert_eq!(bin_of(f32::NAN, &edges), 9);
        assert_eq!(bin_of(25.0, &edges), 9);
        assert_eq!(bin_of(-3.0, &edges), 0);
    }
}
