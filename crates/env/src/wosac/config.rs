//! The metrics configs of the 2024 and 2025 Sim Agents challenges
//! (`challenge_2024_config.textproto`, `challenge_2025_sim_agents_config.textproto`)
//! and the official test config:
//! per feature its estimator, bounds, bins, pseudocount and meta-metric
//! weight, all `f32` as the official code reads them.

/// How a feature's likelihood is estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimator {
    /// A histogram of `bins` equal bins over `[min, max]` (values clipped).
    Histogram {
        /// Lower bound.
        min: f32,
        /// Upper bound.
        max: f32,
        /// Number of bins.
        bins: usize,
    },
    /// A Bernoulli of a per-rollout flag.
    Bernoulli,
}

/// One feature's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureConfig {
    /// The estimator.
    pub estimator: Estimator,
    /// Pseudocount added to every bin.
    pub pseudocount: f32,
    /// Weight in the meta-metric.
    pub weight: f32,
}

impl FeatureConfig {
    /// The histogram's bin edges as the official code computes them in
    /// `f32` (`tf.linspace`: `min + k * ((max - min) / bins)`, the last one
    /// `max`); empty for a Bernoulli.
    pub fn edges(&self) -> Vec<f32> {
        match self.estimator {
            Estimator::Histogram { min, max, bins } => {
                let delta = (max - min) / bins as f32;
                let mut e: Vec<f32> = (0..bins).map(|k| min + k as f32 * delta).collect();
                e.push(max);
                e
            }
            Estimator::Bernoulli => Vec::new(),
        }
    }
}

/// The ten features of the realism meta-metric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsConfig {
    /// Linear speed (m/s).
    pub linear_speed: FeatureConfig,
    /// Linear acceleration (m/s^2).
    pub linear_acceleration: FeatureConfig,
    /// Angular speed (rad/s).
    pub angular_speed: FeatureConfig,
    /// Angular acceleration (rad/s^2).
    pub angular_acceleration: FeatureConfig,
    /// Distance to the nearest object (m).
    pub distance_to_nearest_object: FeatureConfig,
    /// Collision indication.
    pub collision_indication: FeatureConfig,
    /// Time to collision (s).
    pub time_to_collision: FeatureConfig,
    /// Signed distance to the road edge (m).
    pub distance_to_road_edge: FeatureConfig,
    /// Off-road indication.
    pub offroad_indication: FeatureConfig,
    /// Traffic-light violation.
    pub traffic_light_violation: FeatureConfig,
}

const fn hist(min: f32, max: f32, bins: usize, weight: f32) -> FeatureConfig {
    FeatureConfig {
        estimator: Estimator::Histogram { min, max, bins },
        pseudocount: 0.1,
        weight,
    }
}

const fn bernoulli(weight: f32) -> FeatureConfig {
    FeatureConfig {
        estimator: Estimator::Bernoulli,
        pseudocount: 0.001,
        weight,
    }
}

impl MetricsConfig {
    /// The 2024 challenge's config.
    // The config's angular-acceleration bound is 3.14, not pi.
    #[allow(clippy::approx_constant)]
    pub const fn challenge_2024() -> Self {
        Self {
            linear_speed: hist(0.0, 25.0, 10, 0.05),
            linear_acceleration: hist(-12.0, 12.0, 11, 0.05),
            angular_speed: hist(-0.628, 0.628, 11, 0.05),
            angular_acceleration: hist(-3.14, 3.14, 11, 0.05),
            distance_to_nearest_object: hist(-5.0, 40.0, 10, 0.1),
            collision_indication: bernoulli(0.25),
            time_to_collision: hist(0.0, 5.0, 10, 0.1),
            distance_to_road_edge: hist(-20.0, 40.0, 10, 0.1),
            offroad_indication: bernoulli(0.25),
            traffic_light_violation: bernoulli(0.0),
        }
    }

    /// The official test config (`utils/sim_agents/testdata/test_config.textproto`):
    /// every weight 1, other bounds, traffic lights scored.
    pub const fn testdata() -> Self {
        Self {
            linear_speed: hist(0.0, 30.0, 10, 1.0),
            linear_acceleration: hist(0.0, 5.0, 10, 1.0),
            angular_speed: hist(0.0, 1.0, 10, 1.0),
            angular_acceleration: hist(0.0, 0.3, 10, 1.0),
            distance_to_nearest_object: hist(-5.0, 100.0, 10, 1.0),
            collision_indication: bernoulli(1.0),
            time_to_collision: hist(0.0, 5.0, 10, 1.0),
            distance_to_road_edge: hist(-5.0, 15.0, 10, 1.0),
            offroad_indication: bernoulli(1.0),
            traffic_light_violation: bernoulli(1.0),
        }
    }

    /// The configs' names, as [`MetricsConfig::from_name`] takes them.
    pub const NAMES: [&'static str; 3] = ["2024", "2025", "testdata"];

    /// A config by name: `2024`, `2025` or `testdata` (also
    /// `challenge_2024`, `challenge_2025`, `testdata_test_config`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "2024" | "challenge_2024" => Some(Self::challenge_2024()),
            "2025" | "challenge_2025" => Some(Self::challenge_2025()),
            "testdata" | "testdata_test_config" => Some(Self::testdata()),
            _ => None,
        }
    }

    /// The 2025 challenge's config: the 2024 one with the road-edge weight
    /// halved and traffic-light violations weighted 0.05.
    pub const fn challenge_2025() -> Self {
        let mut c = Self::challenge_2024();
        c.distance_to_road_edge.weight = 0.05;
        c.traffic_light_violation.weight = 0.05;
        c
    }
}
