//! The realism metrics of one scenario's rollouts, field by field as the
//! official `SimAgentMetrics` (`metrics.py`), the meta-metric and its
//! buckets, and the dataset aggregate.
//!
//! Features are computed on the 91 steps of each joint scene and scored on
//! the 80 simulated ones: time series with one histogram per evaluated
//! object over its 32 x 80 simulated values, scored at the log's steps and
//! averaged over the masked cells; collisions, off-road and red-light
//! violations as one Bernoulli per object over the 32 rollouts.

use serde::Serialize;

use super::config::{FeatureConfig, MetricsConfig};
use super::estimators::{bernoulli_log_likelihood, histogram_log_likelihoods};
use super::features::{ObjectFeatures, PreparedMap, sample_features};
use super::kinematics::kinematic_validity;
use super::proto::ScenarioRollouts;
use super::scene::{HISTORY_STEPS, LogScene, STEPS, Sample, VEHICLE};
use super::submission::ROLLOUTS;
use crate::error::{Error, Result};

/// A scenario's metrics, with the official field names.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct SimAgentMetrics {
    /// The scenario's id ("" for a dataset aggregate).
    pub scenario_id: String,
    /// The realism meta-metric: the weighted sum of the likelihoods.
    pub metametric: f32,
    /// Mean over rollouts and evaluated objects of the mean 3-D distance
    /// to the log over the log's valid steps (m).
    pub average_displacement_error: f32,
    /// Linear-speed likelihood.
    pub linear_speed_likelihood: f32,
    /// Linear-acceleration likelihood.
    pub linear_acceleration_likelihood: f32,
    /// Angular-speed likelihood.
    pub angular_speed_likelihood: f32,
    /// Angular-acceleration likelihood.
    pub angular_acceleration_likelihood: f32,
    /// Distance-to-nearest-object likelihood.
    pub distance_to_nearest_object_likelihood: f32,
    /// Collision-indication likelihood.
    pub collision_indication_likelihood: f32,
    /// Time-to-collision likelihood.
    pub time_to_collision_likelihood: f32,
    /// Distance-to-road-edge likelihood.
    pub distance_to_road_edge_likelihood: f32,
    /// Off-road-indication likelihood.
    pub offroad_indication_likelihood: f32,
    /// The smallest over rollouts of the mean over objects of the ADE (m).
    pub min_average_displacement_error: f32,
    /// Share of (rollout, evaluated object) with a collision.
    pub simulated_collision_rate: f32,
    /// Share of (rollout, evaluated object) off the road.
    pub simulated_offroad_rate: f32,
    /// Traffic-light-violation likelihood.
    pub traffic_light_violation_likelihood: f32,
    /// Share of (rollout, evaluated object) that ran a red light.
    pub simulated_traffic_light_violation_rate: f32,
}

/// The meta-metric's buckets, with the official field names.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BucketedMetrics {
    /// The meta-metric.
    pub realism_meta_metric: f32,
    /// Weighted mean of the four kinematic likelihoods.
    pub kinematic_metrics: f32,
    /// Weighted mean of distance to objects, collisions and TTC.
    pub interactive_metrics: f32,
    /// Weighted mean of road-edge distance, off-road and traffic lights.
    pub map_based_metrics: f32,
    /// minADE (m).
    pub min_ade: f32,
    /// Collision rate.
    pub simulated_collision_rate: f32,
    /// Off-road rate.
    pub simulated_offroad_rate: f32,
    /// Red-light violation rate.
    pub simulated_traffic_light_violation_rate: f32,
}

/// `exp` of the mean log-likelihood over the masked cells (1 when none).
fn likelihood(ll: &[f32], mask: &[bool]) -> f32 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (l, &m) in ll.iter().zip(mask) {
        if m {
            sum += f64::from(*l);
            n += 1;
        }
    }
    if n == 0 {
        1.0
    } else {
        ((sum / n as f64) as f32).exp()
    }
}

/// A time-series feature's log-likelihood cells and mask, built object by
/// object.
#[derive(Default)]
struct Series {
    ll: Vec<f32>,
    mask: Vec<bool>,
}

impl Series {
    fn add(&mut self, config: &FeatureConfig, sim: &[f32], log: &[f32], mask: &[bool]) {
        self.ll.extend(histogram_log_likelihoods(config, sim, log));
        self.mask.extend_from_slice(mask);
    }

    fn value(&self) -> f32 {
        likelihood(&self.ll, &self.mask)
    }
}

/// Whether `flags` hold at any step where `mask` does.
fn any_masked(flags: impl IntoIterator<Item = bool>, mask: &[bool]) -> bool {
    flags.into_iter().zip(mask).any(|(f, m)| f && *m)
}

/// Scores `rollouts` (validated against `scene` with
/// [`super::validate_rollouts`]) under `config`.
pub fn scenario_metrics(
    scene: &LogScene,
    rollouts: &ScenarioRollouts,
    config: &MetricsConfig,
) -> Result<SimAgentMetrics> {
    let samples = scene.samples(rollouts)?;
    score_samples(scene, &samples, config)
}

/// Scores 32 joint scenes of `scene` (see [`LogScene::samples`]).
pub fn score_samples(
    scene: &LogScene,
    samples: &[Sample],
    config: &MetricsConfig,
) -> Result<SimAgentMetrics> {
    if samples.len() != ROLLOUTS {
        return Err(Error::Config(format!(
            "scenario {}: expected {ROLLOUTS} rollouts, got {}",
            scene.scenario_id,
            samples.len()
        )));
    }
    if scene.road_edges.is_empty() {
        return Err(Error::Config(format!(
            "scenario {} has no road edges: the off-road metrics are undefined (the official code refuses it too)",
            scene.scenario_id
        )));
    }
    let map = PreparedMap::new(scene);
    let log = sample_features(scene, &map, &scene.log_sample());
    let sims: Vec<Vec<ObjectFeatures>> = samples
        .iter()
        .map(|s| sample_features(scene, &map, s))
        .collect();

    let mut series: [Series; 7] = Default::default();
    let (mut coll_ll, mut off_ll, mut tl_ll) = (Vec::new(), Vec::new(), Vec::new());
    let (mut collisions, mut offroads, mut violations) = (0usize, 0usize, 0usize);
    let mut ade_per_rollout = vec![0.0f64; ROLLOUTS];
    let mut ade_all = 0.0f64;
    for (e, &row) in scene.eval.iter().enumerate() {
        let agent = &scene.agents[row];
        let valid = &agent.valid[HISTORY_STEPS..];
        let (speed_valid, accel_valid) = kinematic_validity(valid);
        let vehicle = agent.object_type == VEHICLE;
        let ttc_mask: Vec<bool> = valid.iter().map(|v| *v && vehicle).collect();
        let gather = |f: fn(&ObjectFeatures) -> &Vec<f32>| -> Vec<f32> {
            sims.iter().flat_map(|s| f(&s[e]).iter().copied()).collect()
        };
        let l = &log[e];
        let c = config;
        series[0].add(
            &c.linear_speed,
            &gather(|f| &f.linear_speed),
            &l.linear_speed,
            &speed_valid,
        );
        series[1].add(
            &c.linear_acceleration,
            &gather(|f| &f.linear_acceleration),
            &l.linear_acceleration,
            &accel_valid,
        );
        series[2].add(
            &c.angular_speed,
            &gather(|f| &f.angular_speed),
            &l.angular_speed,
            &speed_valid,
        );
        series[3].add(
            &c.angular_acceleration,
            &gather(|f| &f.angular_acceleration),
            &l.angular_acceleration,
            &accel_valid,
        );
        series[4].add(
            &c.distance_to_nearest_object,
            &gather(|f| &f.distance_to_nearest_object),
            &l.distance_to_nearest_object,
            valid,
        );
        series[5].add(
            &c.time_to_collision,
            &gather(|f| &f.time_to_collision),
            &l.time_to_collision,
            &ttc_mask,
        );
        series[6].add(
            &c.distance_to_road_edge,
            &gather(|f| &f.distance_to_road_edge),
            &l.distance_to_road_edge,
            valid,
        );

        let collided = |f: &ObjectFeatures| {
            any_masked(f.distance_to_nearest_object.iter().map(|d| *d < 0.0), valid)
        };
        let offroad = |f: &ObjectFeatures| {
            any_masked(f.distance_to_road_edge.iter().map(|d| *d > 0.0), valid)
        };
        let ran_red = |f: &ObjectFeatures, mask: &[bool]| {
            any_masked(f.traffic_light_violation.iter().copied(), mask)
        };
        let sim_coll: Vec<bool> = sims.iter().map(|s| collided(&s[e])).collect();
        let sim_off: Vec<bool> = sims.iter().map(|s| offroad(&s[e])).collect();
        let sim_tl: Vec<bool> = sims.iter().map(|s| ran_red(&s[e], &ttc_mask)).collect();
        coll_ll.push(bernoulli_log_likelihood(
            c.collision_indication.pseudocount,
            &sim_coll,
            collided(l),
        ));
        off_ll.push(bernoulli_log_likelihood(
            c.offroad_indication.pseudocount,
            &sim_off,
            offroad(l),
        ));
        tl_ll.push(bernoulli_log_likelihood(
            c.traffic_light_violation.pseudocount,
            &sim_tl,
            ran_red(l, &ttc_mask),
        ));
        collisions += sim_coll.iter().filter(|b| **b).count();
        offroads += sim_off.iter().filter(|b| **b).count();
        violations += sims.iter().filter(|s| ran_red(&s[e], valid)).count();

        // ADE over all 91 steps: history steps add 0 but count.
        let n_valid = agent.valid.iter().filter(|v| **v).count().max(1) as f64;
        for (r, s) in samples.iter().enumerate() {
            let t = &s.traj[row];
            let mut d = 0.0f64;
            for k in (0..STEPS).filter(|&k| agent.valid[k]) {
                let (dx, dy, dz) = (
                    t.x[k] - agent.log.x[k],
                    t.y[k] - agent.log.y[k],
                    t.z[k] - agent.log.z[k],
                );
                d += f64::from((dx * dx + dy * dy + dz * dz).sqrt());
            }
            ade_per_rollout[r] += d / n_valid;
            ade_all += d / n_valid;
        }
    }
    let all = vec![true; scene.eval.len()];
    let n = scene.eval.len().max(1) as f64;
    let cells = (ROLLOUTS * scene.eval.len()).max(1) as f32;
    let mut m = SimAgentMetrics {
        scenario_id: scene.scenario_id.clone(),
        metametric: 0.0,
        average_displacement_error: (ade_all / (n * ROLLOUTS as f64)) as f32,
        linear_speed_likelihood: series[0].value(),
        linear_acceleration_likelihood: series[1].value(),
        angular_speed_likelihood: series[2].value(),
        angular_acceleration_likelihood: series[3].value(),
        distance_to_nearest_object_likelihood: series[4].value(),
        collision_indication_likelihood: likelihood(&coll_ll, &all),
        time_to_collision_likelihood: series[5].value(),
        distance_to_road_edge_likelihood: series[6].value(),
        offroad_indication_likelihood: likelihood(&off_ll, &all),
        min_average_displacement_error: ade_per_rollout
            .iter()
            .map(|s| s / n)
            .fold(f64::INFINITY, f64::min) as f32,
        simulated_collision_rate: collisions as f32 / cells,
        simulated_offroad_rate: offroads as f32 / cells,
        traffic_light_violation_likelihood: likelihood(&tl_ll, &all),
        simulated_traffic_light_violation_rate: violations as f32 / cells,
    };
    m.metametric = metametric(&m, config);
    Ok(m)
}

/// `(weight, likelihood)` of the ten features, in config order, grouped
/// as kinematic (4), interactive (3), map-based (3).
fn weighted(m: &SimAgentMetrics, c: &MetricsConfig) -> [(f32, f32); 10] {
    [
        (c.linear_speed.weight, m.linear_speed_likelihood),
        (
            c.linear_acceleration.weight,
            m.linear_acceleration_likelihood,
        ),
        (c.angular_speed.weight, m.angular_speed_likelihood),
        (
            c.angular_acceleration.weight,
            m.angular_acceleration_likelihood,
        ),
        (
            c.distance_to_nearest_object.weight,
            m.distance_to_nearest_object_likelihood,
        ),
        (
            c.collision_indication.weight,
            m.collision_indication_likelihood,
        ),
        (c.time_to_collision.weight, m.time_to_collision_likelihood),
        (
            c.distance_to_road_edge.weight,
            m.distance_to_road_edge_likelihood,
        ),
        (c.offroad_indication.weight, m.offroad_indication_likelihood),
        (
            c.traffic_light_violation.weight,
            m.traffic_light_violation_likelihood,
        ),
    ]
}

/// The meta-metric: `sum w_f L_f` (summed in `f64`, stored `f32`).
pub fn metametric(m: &SimAgentMetrics, config: &MetricsConfig) -> f32 {
    weighted(m, config)
        .iter()
        .map(|(w, l)| f64::from(*w) * f64::from(*l))
        .sum::<f64>() as f32
}

/// The buckets of `m`: each the weighted mean of its likelihoods (0 where
/// a bucket's weights are all zero).
pub fn bucketed(m: &SimAgentMetrics, config: &MetricsConfig) -> BucketedMetrics {
    let w = weighted(m, config);
    let bucket = |part: &[(f32, f32)]| {
        let total: f64 = part.iter().map(|(w, _)| f64::from(*w)).sum();
        if total == 0.0 {
            return 0.0;
        }
        (part
            .iter()
            .map(|(w, l)| f64::from(*w) * f64::from(*l))
            .sum::<f64>()
            / total) as f32
    };
    BucketedMetrics {
        realism_meta_metric: m.metametric,
        kinematic_metrics: bucket(&w[0..4]),
        interactive_metrics: bucket(&w[4..7]),
        map_based_metrics: bucket(&w[7..10]),
        min_ade: m.min_average_displacement_error,
        simulated_collision_rate: m.simulated_collision_rate,
        simulated_offroad_rate: m.simulated_offroad_rate,
        simulated_traffic_light_violation_rate: m.simulated_traffic_light_violation_rate,
    }
}

/// The dataset aggregate (`aggregate_scenario_metrics`): the plain mean of
/// every field over `scenarios` (scenario id empty).
pub fn aggregate(scenarios: &[SimAgentMetrics]) -> SimAgentMetrics {
    let n = scenarios.len().max(1) as f64;
    let mean = |f: fn(&SimAgentMetrics) -> f32| {
        (scenarios.iter().map(|m| f64::from(f(m))).sum::<f64>() / n) as f32
    };
    SimAgentMetrics {
        scenario_id: String::new(),
        metametric: mean(|m| m.metametric),
        average_displacement_error: mean(|m| m.average_displacement_error),
        linear_speed_likelihood: mean(|m| m.linear_speed_likelihood),
        linear_acceleration_likelihood: mean(|m| m.linear_acceleration_likelihood),
        angular_speed_likelihood: mean(|m| m.angular_speed_likelihood),
        angular_acceleration_likelihood: mean(|m| m.angular_acceleration_likelihood),
        distance_to_nearest_object_likelihood: mean(|m| m.distance_to_nearest_object_likelihood),
        collision_indication_likelihood: mean(|m| m.collision_indication_likelihood),
        time_to_collision_likelihood: mean(|m| m.time_to_collision_likelihood),
        distance_to_road_edge_likelihood: mean(|m| m.distance_to_road_edge_likelihood),
        offroad_indication_likelihood: mean(|m| m.offroad_indication_likelihood),
        min_average_displacement_error: mean(|m| m.min_average_displacement_error),
        simulated_collision_rate: mean(|m| m.simulated_collision_rate),
        simulated_offroad_rate: mean(|m| m.simulated_offroad_rate),
        traffic_light_violation_likelihood: mean(|m| m.traffic_light_violation_likelihood),
        simulated_traffic_light_violation_rate: mean(|m| m.simulated_traffic_light_violation_rate),
    }
}

/// Scores every scenario of `submission` against `scenes` (matched by
/// scenario id; each checked with [`super::validate_rollouts`]), in
/// parallel on the current rayon pool, in the submission's order. A
/// scenario of the submission that no scene holds, a scene without
/// rollouts, or a scenario submitted twice is an error naming it; `file`
/// names the submission.
pub fn score_submission(
    scenes: &[LogScene],
    submission: &super::Submission,
    config: &MetricsConfig,
    file: &str,
) -> Result<Vec<SimAgentMetrics>> {
    use rayon::prelude::*;
    let mut seen = std::collections::HashSet::new();
    let mut pairs = Vec::with_capacity(submission.scenario_rollouts.len());
    for (k, r) in submission.scenario_rollouts.iter().enumerate() {
        if !seen.insert(r.scenario_id.as_str()) {
            return Err(Error::Schema {
                file: file.to_string(),
                record: k,
                field: "scenario_rollouts".into(),
                detail: format!("scenario {} is submitted twice", r.scenario_id),
            });
        }
        let scene = scenes
            .iter()
            .find(|s| s.scenario_id == r.scenario_id)
            .ok_or_else(|| Error::Schema {
                file: file.to_string(),
                record: k,
                field: "scenario_id".into(),
                detail: format!(
                    "scenario {} is in the submission but in none of the {} scenarios given",
                    r.scenario_id,
                    scenes.len()
                ),
            })?;
        super::validate_rollouts(r, scene, file, k)?;
        pairs.push((scene, r));
    }
    if let Some(s) = scenes
        .iter()
        .find(|s| !seen.contains(s.scenario_id.as_str()))
    {
        return Err(Error::Format {
            file: file.to_string(),
            detail: format!(
                "the submission has no rollouts of scenario {}",
                s.scenario_id
            ),
        });
    }
    pairs
        .into_par_iter()
        .map(|(scene, r)| scenario_metrics(scene, r, config))
        .collect()
}
