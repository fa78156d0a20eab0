//! The two metrics that measure the ego along lanes:
//!
//! - nuPlan's `ego_progress_along_expert_route`: the ego's progress along
//!   the expert's route (the logged path matched onto the lanes) against
//!   the expert's, `min(1, max(ego, 2) / max(expert, 2))`, 0 when the ego
//!   went back more than 2 m, 1 without a route; "making progress" is a
//!   ratio of at least 0.2.
//! - nuPlan's `driving_direction_compliance`: the ego's signed progress
//!   along the baseline of the lane it is in, summed over 11 samples (1 s
//!   back); the most negative sum scores 1 below 2 m, 0.5 below 6 m, else 0.
//!   A step that enters another lane (or leaves the lanes) adds 0, as in
//!   nuPlan (including its quirk that a distance of exactly 0 from the
//!   lane's start adds 0).

use super::lanes::LanePlace;
use crate::dynamics::DT;
use crate::geometry::{Path, norm};
use crate::lanes::{LaneIndex, Route};
use crate::scenario::{Track, TrackState};

/// Progress below this (m) counts as this, for either side of the ratio.
pub const MIN_PROGRESS_M: f32 = 2.0;
/// Ratio below which the ego is not making progress.
pub const MAKING_PROGRESS_RATIO: f32 = 0.2;
/// Samples in the driving-direction window (1 s back, both ends).
pub const DIRECTION_WINDOW: usize = 11;

/// Progress of the ego and of the expert along the expert's route (m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RouteProgress {
    /// The ego's progress; `None` without a route.
    pub ego_m: Option<f32>,
    /// The expert's progress.
    pub expert_m: Option<f32>,
}

impl RouteProgress {
    /// nuPlan's ratio in [0, 1].
    pub fn ratio(&self) -> f32 {
        match (self.ego_m, self.expert_m) {
            (Some(e), _) if e < -MIN_PROGRESS_M => 0.0,
            (Some(e), Some(x)) => (e.max(MIN_PROGRESS_M) / x.max(MIN_PROGRESS_M)).min(1.0),
            _ => 1.0,
        }
    }
}

/// Arc lengths of the valid states of `states` along `path`, each
/// projected near the previous one (so a route that comes back near
/// itself is followed, not jumped along).
fn arc_lengths(path: &Path, states: &[TrackState]) -> Vec<Option<f32>> {
    let mut last: Option<(f32, usize)> = None;
    states
        .iter()
        .map(|s| {
            if !s.valid {
                return None;
            }
            let range = last.map(|(l, seg)| {
                let lo = path.segment_near(l - 2.0, seg);
                (
                    lo,
                    path.segment_near(l + 2.0 + 3.0 * DT * norm(s.vx, s.vy), lo),
                )
            });
            let pr = path.project(s.x, s.y, range);
            last = Some((pr.s, range.map_or(pr.segment, |r| r.0)));
            Some(pr.s)
        })
        .collect()
}

/// The ego's and the expert's progress along the expert's route from step
/// `start` of `expert` (the ego's log): `ego` is the ego's states
/// `[steps]` from `start`.
pub fn route_progress(
    lanes: &LaneIndex,
    expert: &Track,
    start: usize,
    ego: &[TrackState],
) -> RouteProgress {
    let route = if lanes.is_empty() {
        Route::from_log(expert, start)
    } else {
        Route::map_matched(lanes, expert, start)
    };
    let Some(route) = route else {
        return RouteProgress::default();
    };
    let end = (start + ego.len()).min(expert.states.len());
    let logged = &expert.states[start..end];
    let along = |states: &[TrackState]| {
        let s = arc_lengths(&route.path, states);
        let first = s.iter().flatten().next().copied()?;
        let last = s.iter().rev().flatten().next().copied()?;
        Some(last - first)
    };
    RouteProgress {
        ego_m: along(ego),
        expert_m: along(logged),
    }
}

/// The most negative progress along lane baselines over any window of
/// [`DIRECTION_WINDOW`] samples (m, <= 0).
pub fn min_directional_progress(
    lanes: &LaneIndex,
    ego: &[TrackState],
    places: &[LanePlace],
) -> f32 {
    let mut steps = Vec::with_capacity(ego.len());
    let mut prev: Option<(usize, Option<f32>)> = None;
    for (s, place) in ego.iter().zip(places) {
        let Some((lane, _)) = place.lane.filter(|_| s.valid) else {
            steps.push(0.0);
            continue;
        };
        match prev {
            Some((p, last)) if p == lane => {
                let d = lanes.lanes[lane].path.project(s.x, s.y, None).s;
                let made = match last {
                    Some(l) if d != 0.0 => d - l,
                    _ => 0.0,
                };
                steps.push(made);
                prev = Some((lane, Some(d)));
            }
            _ => {
                steps.push(0.0);
                prev = Some((lane, None));
            }
        }
    }
    let mut worst = 0.0f32;
    for k in 0..steps.len() {
        let from = k.saturating_sub(DIRECTION_WINDOW - 1);
        worst = worst.min(steps[from..=k].iter().sum());
    }
    worst
}

/// nuPlan's driving-direction score of the most negative windowed progress.
pub fn direction_score(min_progress: f32) -> f32 {
    let back = -min_progress;
    if back < 2.0 {
        1.0
    } else if back < 6.0 {
        0.5
    } else {
        0.0
    }
}
