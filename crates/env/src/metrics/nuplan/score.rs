//! [`NuplanScore`]: nuPlan's closed-loop score (CLS) of one ego over one
//! episode, with each of its components, computed from the states the
//! simulation went through ([`EgoEpisode`]).
//!
//! CLS = (no at-fault collisions x drivable area x driving direction x
//! making progress) x (5 progress + 5 TTC + 4 speed limit + 2 comfort) / 16,
//! as nuPlan's `closed_loop` aggregator weighs them. Besides the modules'
//! rules:
//!
//! - **drivable area**: 0 when a box corner is ever outside the drivable
//!   area by more than 0.3 m: more than 0.3 m beyond the road edges (road
//!   on their left) and more than 0.3 m outside every lane's area; on a
//!   map with neither, 1;
//! - **speed limit**: `max(0, 1 - sum(overspeed x dt) / (2.23 m/s x
//!   duration))`, overspeed measured where the ego's lane has a limit.

use super::collisions::{Collisions, ego_collisions};
use super::comfort::{ComfortLimits, ComfortSeries};
use super::lanes::{LANE_HALF_WIDTH_M, LaneJunctions, LanePlace, lane_places};
use super::route::{
    MAKING_PROGRESS_RATIO, RouteProgress, direction_score, min_directional_progress, route_progress,
};
use super::ttc::{TTC_BOUND_S, min_ttc};
use crate::dynamics::DT;
use crate::geometry::{box_corners, norm};
use crate::lanes::LaneIndex;
use crate::scenario::{ObjectType, Scenario, TrackState};
use crate::spatial::EdgeIndex;

/// How far outside the drivable area a corner may be (m).
pub const DRIVABLE_MARGIN_M: f32 = 0.3;
/// nuPlan's overspeed normaliser (m/s).
pub const MAX_OVERSPEED_MPS: f32 = 2.23;

/// One ego's episode: what the scorer reads.
#[derive(Clone, Copy, Debug)]
pub struct EgoEpisode<'a> {
    /// The scenario (the expert is the ego's logged track).
    pub scenario: &'a Scenario,
    /// Its lane graph.
    pub lanes: &'a LaneIndex,
    /// Its road edges.
    pub edges: &'a EdgeIndex,
    /// The ego's track index.
    pub ego: usize,
    /// States of every track at each step of the episode, `[steps][tracks]`,
    /// the first the start state.
    pub states: &'a [Vec<TrackState>],
    /// The scenario step of `states[0]`.
    pub start: usize,
}

/// The eight scores nuPlan's closed-loop score combines, each in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClsComponents {
    /// Multiplier: no at-fault collisions (1, else by category).
    pub no_at_fault_collisions: f32,
    /// Multiplier: drivable-area compliance (0 or 1).
    pub drivable_area_compliance: f32,
    /// Multiplier: driving-direction compliance (1, 0.5 or 0).
    pub driving_direction_compliance: f32,
    /// Multiplier: making progress (0 or 1).
    pub ego_is_making_progress: f32,
    /// Weighted 5: the progress ratio along the expert's route.
    pub ego_progress_along_expert_route: f32,
    /// Weighted 5: TTC within bound (0 or 1).
    pub time_to_collision_within_bound: f32,
    /// Weighted 4: speed-limit compliance.
    pub speed_limit_compliance: f32,
    /// Weighted 2: comfort (0 or 1).
    pub ego_is_comfortable: f32,
}

impl ClsComponents {
    /// The product of the four multipliers.
    pub fn multiplier(&self) -> f32 {
        self.no_at_fault_collisions
            * self.drivable_area_compliance
            * self.driving_direction_compliance
            * self.ego_is_making_progress
    }

    /// The weighted average of the four scores, in [0, 1].
    pub fn weighted(&self) -> f32 {
        (5.0 * self.ego_progress_along_expert_route
            + 5.0 * self.time_to_collision_within_bound
            + 4.0 * self.speed_limit_compliance
            + 2.0 * self.ego_is_comfortable)
            / 16.0
    }

    /// nuPlan's closed-loop score in [0, 1].
    pub fn cls(&self) -> f32 {
        self.multiplier() * self.weighted()
    }
}

/// nuPlan's closed-loop score of one ego: its components and what they
/// were measured from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NuplanScore {
    /// The eight scores.
    pub components: ClsComponents,
    /// The ego touched any track.
    pub collided: bool,
    /// At-fault collisions with vulnerable road users, vehicles and objects.
    pub at_fault_collisions: [usize; 3],
    /// The ego's progress along the expert's route (m).
    pub ego_progress_m: Option<f32>,
    /// The expert's progress (m).
    pub expert_progress_m: Option<f32>,
    /// Smallest TTC (s; infinite when none).
    pub min_ttc_s: f32,
    /// Most negative progress along lanes within 1.1 s (m).
    pub min_directional_progress_m: f32,
    /// Farthest a corner was outside the drivable area (m; 0 inside).
    pub max_drivable_violation_m: f32,
    /// Mean distance to the expert's position over the steps where both
    /// are valid, after the start (m).
    pub ade_m: Option<f32>,
}

impl NuplanScore {
    /// nuPlan's closed-loop score in [0, 1].
    pub fn cls(&self) -> f32 {
        self.components.cls()
    }

    /// Whether the ego had an at-fault collision.
    pub fn at_fault(&self) -> bool {
        self.at_fault_collisions.iter().sum::<usize>() > 0
    }
}

/// How far the worst corner of `s` is outside the drivable area (m, 0 inside).
fn drivable_violation(
    lanes: &LaneIndex,
    edges: &EdgeIndex,
    s: &TrackState,
    scratch: &mut Vec<(usize, f32, f32)>,
) -> f32 {
    let mut worst = 0.0f32;
    for p in box_corners(s.x, s.y, s.heading, s.length, s.width) {
        let beyond_edges = if edges.is_empty() {
            f32::INFINITY
        } else {
            edges
                .signed_distance(p[0], p[1])
                .map_or(f32::INFINITY, |d| d.distance)
        };
        if beyond_edges <= 0.0 {
            continue;
        }
        let outside_lanes = if lanes.is_empty() {
            f32::INFINITY
        } else {
            lanes.lanes_containing(p[0], p[1], LANE_HALF_WIDTH_M + DRIVABLE_MARGIN_M, scratch);
            match scratch.iter().map(|e| e.1).min_by(f32::total_cmp) {
                Some(d) => (d - LANE_HALF_WIDTH_M).max(0.0),
                None => f32::INFINITY,
            }
        };
        let v = beyond_edges.min(outside_lanes);
        if v.is_finite() {
            worst = worst.max(v);
        } else if !(edges.is_empty() && lanes.is_empty()) {
            // Beyond the edges and far from every lane: at least the margin out.
            worst = worst.max(beyond_edges.min(DRIVABLE_MARGIN_M + LANE_HALF_WIDTH_M));
        }
    }
    worst
}

/// Scores one ego's episode by nuPlan's rules (see the module docs).
pub fn score_episode(ep: &EgoEpisode<'_>, comfort: &ComfortLimits) -> NuplanScore {
    let s = ep.scenario;
    let ego: Vec<TrackState> = ep.states.iter().map(|row| row[ep.ego]).collect();
    let junctions = LaneJunctions::new(ep.lanes);
    let places: Vec<LanePlace> = lane_places(ep.lanes, &junctions, &ego);
    let types: Vec<ObjectType> = s.tracks.iter().map(|t| t.object_type).collect();
    let collisions: Collisions = ego_collisions(ep.ego, ep.states, &places, &types);
    let mut first_contact = vec![None; types.len()];
    for c in &collisions.contacts {
        first_contact[c.1] = Some(c.0);
    }
    let mut at_fault = vec![false; ep.states.len()];
    for t in collisions.at_fault_steps() {
        at_fault[t] = true;
    }
    let ttc = min_ttc(ep.ego, ep.states, &places, &first_contact, &at_fault);
    let progress: RouteProgress = route_progress(ep.lanes, &s.tracks[ep.ego], ep.start, &ego);
    let ratio = progress.ratio();
    let min_dir = min_directional_progress(ep.lanes, &ego, &places);
    let mut scratch = Vec::new();
    let mut worst = 0.0f32;
    let (mut overspeed, mut live) = (0.0f32, 0usize);
    let (mut disp, mut ndisp) = (0.0f32, 0usize);
    for (k, (e, place)) in ego.iter().zip(&places).enumerate() {
        if !e.valid {
            continue;
        }
        live += 1;
        worst = worst.max(drivable_violation(ep.lanes, ep.edges, e, &mut scratch));
        if let Some((lane, _)) = place.lane {
            let limit = ep.lanes.lanes[lane].speed_limit;
            if limit > 0.0 {
                overspeed += (norm(e.vx, e.vy) - limit).max(0.0) * DT;
            }
        }
        let log = s.tracks[ep.ego]
            .states
            .get(ep.start + k)
            .copied()
            .unwrap_or_default();
        if k > 0 && log.valid {
            disp += norm(e.x - log.x, e.y - log.y);
            ndisp += 1;
        }
    }
    let duration = live as f32 * DT;
    let comfortable =
        ComfortSeries::of(&ego.iter().copied().filter(|e| e.valid).collect::<Vec<_>>())
            .is_none_or(|c| c.comfortable(comfort));
    let components = ClsComponents {
        no_at_fault_collisions: collisions.score(),
        drivable_area_compliance: if worst > DRIVABLE_MARGIN_M { 0.0 } else { 1.0 },
        driving_direction_compliance: direction_score(min_dir),
        ego_is_making_progress: if ratio >= MAKING_PROGRESS_RATIO {
            1.0
        } else {
            0.0
        },
        ego_progress_along_expert_route: ratio,
        time_to_collision_within_bound: if ttc > TTC_BOUND_S { 1.0 } else { 0.0 },
        speed_limit_compliance: if duration > 0.0 {
            (1.0 - overspeed / (MAX_OVERSPEED_MPS * duration)).max(0.0)
        } else {
            1.0
        },
        ego_is_comfortable: if comfortable { 1.0 } else { 0.0 },
    };
    NuplanScore {
        components,
        collided: !collisions.contacts.is_empty(),
        at_fault_collisions: collisions.at_fault,
        ego_progress_m: progress.ego_m,
        expert_progress_m: progress.expert_m,
        min_ttc_s: ttc,
        min_directional_progress_m: min_dir,
        max_drivable_violation_m: worst,
        ade_m: (ndisp > 0).then(|| disp / ndisp as f32),
    }
}
