//! What the evaluations share: the predicted future of the agent rows
//! ([`Future`]), the agent classes errors are broken down by
//! ([`AgentClass`]), and [`score`], which adds one scene's predictions to a
//! [`Tally`] (collisions, off-road, scene ADE) with the simulator's own
//! collision and off-road tests.

use mdgsim_env::metrics::offroad::{OffroadState, offroad_flags};
use mdgsim_env::metrics::overlap::collision_flags;
use mdgsim_env::scenario::{ObjectType, Scenario, TrackState};
use mdgsim_env::sim::Simulator;
use mdgsim_env::spatial::PointGrid;

use crate::error::Result;
use crate::model::Mdg;

/// Classes of scored agents, where errors concentrate: the SDC (the agent
/// a planner controls), agents that turn (their logged heading changes by
/// more than [`TURNING_RAD`] over the horizon) and agents far from the
/// SDC (more than [`FAR_M`] at the current step); the last two exclude the
/// SDC and may overlap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentClass {
    /// The self-driving car.
    Sdc,
    /// Other agents whose logged heading turns by more than [`TURNING_RAD`].
    Turning,
    /// Other agents more than [`FAR_M`] from the SDC now.
    Far,
    /// Every other agent: not the SDC, not turning, not far.
    Other,
}

/// Heading change over the logged horizon that makes an agent
/// [`AgentClass::Turning`] (rad).
pub const TURNING_RAD: f32 = 0.5;

/// Distance from the SDC that makes an agent [`AgentClass::Far`] (m).
pub const FAR_M: f32 = 80.0;

pub(crate) const CLASSES: [AgentClass; 4] = [
    AgentClass::Sdc,
    AgentClass::Turning,
    AgentClass::Far,
    AgentClass::Other,
];

/// Running sums of one class.
#[derive(Clone, Copy, Default)]
pub(crate) struct ClassTally {
    pub(crate) agents: usize,
    pub(crate) ade: f64,
    pub(crate) ade_count: usize,
    pub(crate) offroad: usize,
    pub(crate) road_samples: usize,
}

/// The classes of each row agent (several for a far agent that turns).
fn classes_of(
    scenario: &Scenario,
    now: &[TrackState],
    rows: &[usize],
    t0: usize,
) -> Vec<[bool; 4]> {
    let sdc = scenario.sdc_track_index;
    let sdc_pos = sdc
        .and_then(|i| scenario.tracks[i].states.get(t0))
        .filter(|s| s.valid);
    rows.iter()
        .zip(now)
        .map(|(&i, s)| {
            if Some(i) == sdc {
                return [true, false, false, false];
            }
            let st = &scenario.tracks[i].states;
            let turn = st.iter().skip(t0 + 1).rfind(|g| g.valid).is_some_and(|g| {
                let d = (g.heading - s.heading).rem_euclid(std::f32::consts::TAU);
                d.min(std::f32::consts::TAU - d) > TURNING_RAD
            });
            let far = sdc_pos.is_some_and(|p| (s.x - p.x).hypot(s.y - p.y) > FAR_M);
            [false, turn, far, !turn && !far]
        })
        .collect()
}

/// Predicted poses `[rows][T]` of one sample: `[x, y, heading]`, `None`
/// where the agent is absent (only the log has gaps).
pub(crate) type Future = Vec<Vec<Option<[f32; 3]>>>;

/// Running sums of one method.
#[derive(Default)]
pub(crate) struct Tally {
    pub(crate) collided: usize,
    pub(crate) agent_samples: usize,
    pub(crate) offroad: usize,
    pub(crate) road_samples: usize,
    pub(crate) sade: f64,
    pub(crate) min_sade: f64,
    pub(crate) scenes: usize,
    pub(crate) agents: usize,
    pub(crate) seconds: f64,
    pub(crate) samples: usize,
    pub(crate) classes: [ClassTally; 4],
}

/// One MDG sample's poses for the first `rows` rows.
pub(crate) fn mdg_future(
    model: &Mdg,
    p: &crate::model::Prepared,
    actions: &candle_core::Tensor,
    rows: usize,
) -> Result<Future> {
    let states = model.rollout(p, actions)?.squeeze(0)?.to_vec3::<f32>()?;
    Ok(states
        .into_iter()
        .take(rows)
        .map(|steps| {
            steps
                .into_iter()
                .map(|s| Some([s[0], s[1], s[2]]))
                .collect()
        })
        .collect())
}

pub(crate) fn constant_velocity(sim: &Simulator, rows: &[usize], horizon: usize) -> Future {
    let dt = mdgsim_env::dynamics::DT;
    rows.iter()
        .map(|&i| {
            let s = sim.states()[i];
            (1..=horizon)
                .map(|k| {
                    let t = k as f32 * dt;
                    Some([s.x + s.vx * t, s.y + s.vy * t, s.heading])
                })
                .collect()
        })
        .collect()
}

/// Adds one scene's predictions to the tally.
// Steps index every agent's future at once (`future[r][k]`).
#[allow(clippy::needless_range_loop)]
pub(crate) fn score(
    scenario: &Scenario,
    sim: &Simulator,
    rows: &[usize],
    futures: &[Future],
    t0: usize,
    tally: &mut Tally,
) {
    let n = rows.len();
    let now: Vec<TrackState> = rows.iter().map(|&i| sim.states()[i]).collect();
    let types: Vec<ObjectType> = rows
        .iter()
        .map(|&i| scenario.tracks[i].object_type)
        .collect();
    let edges = &sim.map_index().edges;
    // Who is scored: agents not colliding now (CR), vehicles and cyclists
    // on the road now (OR).
    let (mut grid, mut hits, mut pairs) = (PointGrid::new(12.0), Vec::new(), Vec::new());
    grid.rebuild(
        now.iter()
            .enumerate()
            .filter(|(_, s)| s.valid)
            .map(|(r, s)| (r, s.x, s.y)),
    );
    collision_flags(&now, &grid, &mut hits, &mut pairs);
    let colliding_now = hits.clone();
    let mut flags = Vec::new();
    offroad_flags(
        &now,
        &types,
        edges,
        &mut OffroadState::default(),
        &mut flags,
    );
    let on_road_now: Vec<bool> = flags.iter().map(|&(off, valid)| valid && !off).collect();
    let classes = classes_of(scenario, &now, rows, t0);
    for member in &classes {
        for (c, &m) in member.iter().enumerate() {
            tally.classes[c].agents += usize::from(m);
        }
    }
    let mut scene_ades = Vec::with_capacity(futures.len());
    for future in futures {
        let horizon = future.first().map_or(0, |f| f.len());
        let mut collided = vec![false; n];
        let mut offroad = vec![false; n];
        let mut offroad_valid = vec![false; n];
        let mut cache = OffroadState::default();
        let mut states = now.clone();
        for k in 0..horizon {
            for (r, s) in states.iter_mut().enumerate() {
                match future[r][k] {
                    Some([x, y, h]) => (s.x, s.y, s.heading, s.valid) = (x, y, h, true),
                    None => s.valid = false,
                }
            }
            // The simulator's collision test over the scored agents.
            grid.rebuild(
                states
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.valid && s.x.is_finite() && s.y.is_finite())
                    .map(|(r, s)| (r, s.x, s.y)),
            );
            collision_flags(&states, &grid, &mut hits, &mut pairs);
            for (c, &hit) in collided.iter_mut().zip(&hits) {
                *c |= hit;
            }
            offroad_flags(&states, &types, edges, &mut cache, &mut flags);
            for (r, &(off, valid)) in flags.iter().enumerate() {
                offroad[r] |= off && valid && on_road_now[r];
                offroad_valid[r] |= valid && on_road_now[r];
            }
        }
        let scored = colliding_now.iter().filter(|&&c| !c).count();
        tally.collided += collided
            .iter()
            .zip(&colliding_now)
            .filter(|&(&c, &now)| c && !now)
            .count();
        tally.agent_samples += scored;
        tally.offroad += offroad.iter().filter(|&&c| c).count();
        tally.road_samples += offroad_valid.iter().filter(|&&c| c).count();
        for (r, member) in classes.iter().enumerate() {
            for (c, _) in member.iter().enumerate().filter(|(_, m)| **m) {
                tally.classes[c].offroad += usize::from(offroad[r]);
                tally.classes[c].road_samples += usize::from(offroad_valid[r]);
            }
        }
        // Scene ADE against the log.
        let (mut sum, mut agents) = (0.0f64, 0usize);
        for (r, &i) in rows.iter().enumerate() {
            let st = &scenario.tracks[i].states;
            let (mut d, mut m) = (0.0f64, 0usize);
            for (k, p) in future[r].iter().enumerate() {
                let Some(p) = p else { continue };
                if let Some(g) = st.get(t0 + k + 1).filter(|g| g.valid) {
                    d += ((p[0] - g.x) as f64).hypot((p[1] - g.y) as f64);
                    m += 1;
                }
            }
            if m > 0 {
                sum += d / m as f64;
                agents += 1;
                for (c, _) in classes[r].iter().enumerate().filter(|(_, m)| **m) {
                    tally.classes[c].ade += d / m as f64;
                    tally.classes[c].ade_count += 1;
                }
            }
        }
        scene_ades.push(if agents == 0 {
            0.0
        } else {
            sum / agents as f64
        });
    }
    tally.sade += scene_ades.iter().sum::<f64>() / scene_ades.len().max(1) as f64;
    tally.min_sade += scene_ades.iter().copied().fold(f64::INFINITY, f64::min);
    tally.scenes += 1;
    tally.agents += n;
    tally.samples = futures.len();
}
