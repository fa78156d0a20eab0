//! The realism metrics of one scenario's rollouts, field by field as the
//! official `SimAgentMetrics` (so far: the four kinematic likelihoods and
//! ADE / minADE; the interactive and map-based features follow).
//!
//! Trajectories are built as `converters.joint_scene_to_trajectories`
//! does: steps 0..=10 from the log, 11..=90 from the rollout (valid), in
//! global `f32` coordinates; features are computed on the 91 steps and
//! scored on 11..=90.

use super::config::MetricsConfig;
use super::estimators::{bernoulli_log_likelihood, histogram_log_likelihoods};
use super::interaction::{RoundedBox, nearest_object_distance};
use super::kinematics::{kinematic_validity, kinematics};
use super::proto::ScenarioRollouts;
use super::submission::sim_agent_ids;
use super::submission::{ROLLOUTS, SIM_STEPS};
use crate::error::{Error, Result};
use crate::scenario::Scenario;

/// Logged steps before the simulated ones.
pub const HISTORY_STEPS: usize = 11;
/// Steps of a whole trajectory.
pub const STEPS: usize = HISTORY_STEPS + SIM_STEPS;

/// The evaluated objects: the SDC and the tracks to predict, by sorted id.
pub fn eval_object_ids(scenario: &Scenario) -> Vec<i64> {
    let mut ids: Vec<i64> = scenario
        .sdc_track_index
        .iter()
        .chain(scenario.tracks_to_predict.iter().map(|r| &r.track_index))
        .map(|&i| scenario.tracks[i].id)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// One object's 91-step trajectory in global `f32`.
#[derive(Clone, Debug, Default)]
struct Trajectory {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    heading: Vec<f32>,
}

fn logged(scenario: &Scenario, track: usize) -> (Trajectory, Vec<bool>) {
    let o = scenario.origin;
    let states = &scenario.tracks[track].states;
    let mut t = Trajectory::default();
    let mut valid = Vec::with_capacity(STEPS);
    for k in 0..STEPS {
        let s = states.get(k).copied().unwrap_or_default();
        t.x.push((f64::from(s.x) + o.x) as f32);
        t.y.push((f64::from(s.y) + o.y) as f32);
        t.z.push((f64::from(s.z) + o.z) as f32);
        t.heading.push(s.heading);
        valid.push(s.valid);
    }
    (t, valid)
}

/// The metrics computed so far, with the official field names.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SimAgentMetrics {
    /// The scenario's id.
    pub scenario_id: String,
    /// Mean over rollouts and evaluated objects of the mean 3-D distance
    /// to the log over the log's valid steps (m).
    pub average_displacement_error: f32,
    /// The smallest over rollouts of that mean (m).
    pub min_average_displacement_error: f32,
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
    /// Share of (rollout, evaluated object) with a collision.
    pub simulated_collision_rate: f32,
}

/// `exp` of the mean log-likelihood over the masked cells.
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

/// Scores `rollouts` (already validated against `scenario` with
/// [`super::validate_rollouts`]) under `config`.
pub fn scenario_metrics(
    scenario: &Scenario,
    rollouts: &ScenarioRollouts,
    config: &MetricsConfig,
) -> Result<SimAgentMetrics> {
    if rollouts.joint_scenes.len() != ROLLOUTS {
        return Err(Error::Config(format!(
            "expected {ROLLOUTS} rollouts, got {}",
            rollouts.joint_scenes.len()
        )));
    }
    let ids = eval_object_ids(scenario);
    let features = [
        (&config.linear_speed, 0usize),
        (&config.linear_acceleration, 1),
        (&config.angular_speed, 2),
        (&config.angular_acceleration, 3),
    ];
    let mut ll: [Vec<f32>; 4] = Default::default();
    let mut masks: [Vec<bool>; 4] = Default::default();
    let mut ade_sum = vec![0.0f64; ROLLOUTS];
    let mut ade_all = 0.0f64;
    for &id in &ids {
        let track = scenario
            .tracks
            .iter()
            .position(|t| t.id == id)
            .expect("an evaluated id is a track");
        let (log, valid) = logged(scenario, track);
        let lk = kinematics(&log.x, &log.y, &log.z, &log.heading);
        let log_feats = [
            &lk.linear_speed,
            &lk.linear_acceleration,
            &lk.angular_speed,
            &lk.angular_acceleration,
        ];
        let (speed_valid, accel_valid) = kinematic_validity(&valid[HISTORY_STEPS..]);
        let mut sim: [Vec<f32>; 4] = Default::default();
        let n_valid = valid.iter().filter(|v| **v).count().max(1);
        for (r, scene) in rollouts.joint_scenes.iter().enumerate() {
            let st = scene
                .simulated_trajectories
                .iter()
                .find(|t| i64::from(t.object_id) == id)
                .ok_or_else(|| Error::Config(format!("rollout {r} has no object {id}")))?;
            let mut t = log.clone();
            for k in 0..SIM_STEPS {
                t.x[HISTORY_STEPS + k] = st.center_x[k];
                t.y[HISTORY_STEPS + k] = st.center_y[k];
                t.z[HISTORY_STEPS + k] = st.center_z[k];
                t.heading[HISTORY_STEPS + k] = st.heading[k];
            }
            let k = kinematics(&t.x, &t.y, &t.z, &t.heading);
            for (s, f) in sim.iter_mut().zip([
                &k.linear_speed,
                &k.linear_acceleration,
                &k.angular_speed,
                &k.angular_acceleration,
            ]) {
                s.extend_from_slice(&f[HISTORY_STEPS..]);
            }
            let mut d = 0.0f64;
            for (step, _) in valid.iter().enumerate().filter(|(_, v)| **v) {
                let (dx, dy, dz) = (
                    t.x[step] - log.x[step],
                    t.y[step] - log.y[step],
                    t.z[step] - log.z[step],
                );
                d += f64::from((dx * dx + dy * dy + dz * dz).sqrt());
            }
            let per = d / n_valid as f64;
            ade_sum[r] += per;
            ade_all += per;
        }
        for (f, k) in features {
            ll[k].extend(histogram_log_likelihoods(
                f,
                &sim[k],
                &log_feats[k][HISTORY_STEPS..],
            ));
            masks[k].extend_from_slice(if k == 0 || k == 2 {
                &speed_valid
            } else {
                &accel_valid
            });
        }
    }
    // Interaction: boxes of every sim agent at every scored step, the log's
    // with its own dims and validity, each rollout's with the dims at the
    // current step, valid.
    let agents: Vec<usize> = {
        let want = sim_agent_ids(scenario);
        want.iter()
            .map(|id| {
                scenario
                    .tracks
                    .iter()
                    .position(|t| t.id == *id)
                    .expect("a sim agent is a track")
            })
            .collect()
    };
    let logs: Vec<(Trajectory, Vec<bool>)> = agents.iter().map(|&a| logged(scenario, a)).collect();
    let current = HISTORY_STEPS - 1;
    let dims: Vec<(f32, f32)> = agents
        .iter()
        .map(|&a| {
            let s = scenario.tracks[a].states[current];
            (s.length, s.width)
        })
        .collect();
    let eval_rows: Vec<usize> = ids
        .iter()
        .map(|id| {
            agents
                .iter()
                .position(|&a| scenario.tracks[a].id == *id)
                .expect("evaluated objects are sim agents")
        })
        .collect();
    // distances[object][rollout or log][step]
    let log_dist: Vec<Vec<f32>> = {
        let mut out = vec![Vec::with_capacity(SIM_STEPS); eval_rows.len()];
        for step in HISTORY_STEPS..STEPS {
            let (boxes, valid): (Vec<RoundedBox>, Vec<bool>) = agents
                .iter()
                .zip(&logs)
                .zip(&dims)
                .map(|((_, (t, v)), &(length, width))| {
                    (
                        RoundedBox {
                            x: t.x[step],
                            y: t.y[step],
                            heading: t.heading[step],
                            length,
                            width,
                        },
                        v[step],
                    )
                })
                .unzip();
            for (k, &row) in eval_rows.iter().enumerate() {
                out[k].push(nearest_object_distance(row, &boxes, &valid));
            }
        }
        out
    };
    let mut sim_dist: Vec<Vec<f32>> =
        vec![Vec::with_capacity(ROLLOUTS * SIM_STEPS); eval_rows.len()];
    let mut sim_coll: Vec<Vec<bool>> = vec![Vec::with_capacity(ROLLOUTS); eval_rows.len()];
    for scene in &rollouts.joint_scenes {
        let trajs: Vec<&super::proto::SimulatedTrajectory> = agents
            .iter()
            .map(|&a| {
                let id = scenario.tracks[a].id;
                scene
                    .simulated_trajectories
                    .iter()
                    .find(|t| i64::from(t.object_id) == id)
                    .ok_or_else(|| Error::Config(format!("a rollout has no object {id}")))
            })
            .collect::<Result<_>>()?;
        let mut hit = vec![false; eval_rows.len()];
        let valid = vec![true; agents.len()];
        for k in 0..SIM_STEPS {
            let boxes: Vec<RoundedBox> = trajs
                .iter()
                .zip(&dims)
                .map(|(t, &(length, width))| RoundedBox {
                    x: t.center_x[k],
                    y: t.center_y[k],
                    heading: t.heading[k],
                    length,
                    width,
                })
                .collect();
            for (e, &row) in eval_rows.iter().enumerate() {
                let d = nearest_object_distance(row, &boxes, &valid);
                sim_dist[e].push(d);
                hit[e] |= d < 0.0 && logs[row].1[HISTORY_STEPS + k];
            }
        }
        for (e, h) in hit.into_iter().enumerate() {
            sim_coll[e].push(h);
        }
    }
    let (mut dist_ll, mut dist_mask, mut coll_ll) = (Vec::new(), Vec::new(), Vec::new());
    for (e, &row) in eval_rows.iter().enumerate() {
        let v = &logs[row].1[HISTORY_STEPS..];
        dist_ll.extend(histogram_log_likelihoods(
            &config.distance_to_nearest_object,
            &sim_dist[e],
            &log_dist[e],
        ));
        dist_mask.extend_from_slice(v);
        let log_hit = log_dist[e].iter().zip(v).any(|(d, ok)| *ok && *d < 0.0);
        coll_ll.push(bernoulli_log_likelihood(
            config.collision_indication.pseudocount,
            &sim_coll[e],
            log_hit,
        ));
    }
    let all = vec![true; coll_ll.len()];
    let collisions = sim_coll.iter().flatten().filter(|h| **h).count();

    let n = ids.len().max(1) as f64;
    Ok(SimAgentMetrics {
        distance_to_nearest_object_likelihood: likelihood(&dist_ll, &dist_mask),
        collision_indication_likelihood: likelihood(&coll_ll, &all),
        simulated_collision_rate: collisions as f32 / (ROLLOUTS * eval_rows.len()).max(1) as f32,
        scenario_id: scenario.scenario_id.clone(),
        average_displacement_error: (ade_all / (n * ROLLOUTS as f64)) as f32,
        min_average_displacement_error: ade_sum.iter().map(|s| s / n).fold(f64::INFINITY, f64::min)
            as f32,
        linear_speed_likelihood: likelihood(&ll[0], &masks[0]),
        linear_acceleration_likelihood: likelihood(&ll[1], &masks[1]),
        angular_speed_likelihood: likelihood(&ll[2], &masks[2]),
        angular_acceleration_likelihood: likelihood(&ll[3], &masks[3]),
    })
}
