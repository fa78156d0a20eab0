//! One IDM agent: longitudinal IDM along its route, lateral offset decaying
//! onto the route with distance travelled.

use super::leader::{Corridor, Obstacle, ObstacleKind};
use super::model::{IdmParams, idm_acceleration};
use super::route::{LaneIndex, Route};
use crate::dynamics::{DT, signed_speed};
use crate::scenario::{SignalState, TrackState};
use crate::spatial::PointGrid;

/// Distance over which the lateral offset from the route decays by 1/e (m):
/// the offset shrinks with distance travelled, so a stopped agent does not
/// slide sideways.
pub const LATERAL_DECAY_M: f32 = 12.0;
/// A stop sign counts as obeyed once the agent is this slow (m/s) ...
pub const STOP_SPEED_MPS: f32 = 0.3;
/// ... within this distance of its stop line (m).
pub const STOP_DISTANCE_M: f32 = 4.0;

/// Signal states of one step, by lane index, sorted: `(lane, state, stop point s on lane)`.
pub type SignalTable = [(usize, SignalState, [f32; 2])];

/// What an IDM agent sees of the world at one step.
pub struct World<'a> {
    /// Every agent's state at the current step.
    pub states: &'a [TrackState],
    /// Grid over the valid agents' centres.
    pub grid: &'a PointGrid,
    /// The lane graph.
    pub lanes: &'a LaneIndex,
    /// Signal states at the current step.
    pub signals: &'a SignalTable,
    /// Sorted lane indices controlled by a stop sign.
    pub stop_lanes: &'a [usize],
}

/// An agent driven by IDM along a route.
#[derive(Clone, Debug)]
pub struct IdmAgent {
    /// Its route.
    pub route: Route,
    /// Arc length of its centre on the route (m).
    pub s: f32,
    /// Lateral offset from the route (m, left positive).
    pub lateral: f32,
    /// Speed (m/s, >= 0).
    pub speed: f32,
    /// Parameters.
    pub params: IdmParams,
    /// Lanes whose stop sign it has stopped at.
    cleared: Vec<usize>,
    corridor: Corridor,
    /// What it followed at the last step.
    pub last_obstacle: Option<Obstacle>,
}

impl IdmAgent {
    /// Starts an agent at `state` on `route`.
    pub fn new(route: Route, state: &TrackState, params: IdmParams) -> Self {
        let pr = route.path.project(state.x, state.y, None);
        // Beyond either end of the path, extend it straight so that the
        // agent's pose is reproduced exactly at the start.
        let foot = route.path.at(pr.s, false);
        let (sin, cos) = foot.heading.sin_cos();
        let (dx, dy) = (state.x - foot.x, state.y - foot.y);
        let along = dx * cos + dy * sin;
        let beyond = (pr.s <= 0.0 && along < 0.0) || (pr.s >= route.path.length() && along > 0.0);
        let (s, lateral) = if beyond {
            (pr.s + along, -dx * sin + dy * cos)
        } else {
            (pr.s, pr.lateral)
        };
        Self {
            s,
            lateral,
            speed: signed_speed(state).max(0.0),
            route,
            params,
            cleared: Vec::new(),
            corridor: Corridor::default(),
            last_obstacle: None,
        }
    }

    fn desired_speed(&self, lanes: &LaneIndex) -> f32 {
        if let Some(v) = self.params.desired_speed {
            return v;
        }
        self.route
            .span_at(self.s)
            .map(|sp| lanes.lanes[sp.lane].speed_limit)
            .filter(|&v| v > 0.0)
            .unwrap_or(self.params.fallback_speed)
    }

    /// The nearest obstacle ahead: agents, red / yellow signals, unobeyed
    /// stop signs and the route's end.
    fn nearest_obstacle(&mut self, me: usize, w: &World<'_>) -> Option<Obstacle> {
        let st = &w.states[me];
        let lookahead = (self.speed * 4.0 + 25.0).clamp(30.0, 120.0);
        self.corridor
            .rebuild(&self.route.path, self.s, st.length, st.width, lookahead);
        let mut best: Option<Obstacle> = None;
        let mut offer = |o: Obstacle| {
            if best.is_none_or(|b| o.gap < b.gap) {
                best = Some(o);
            }
        };
        let (cx, cy, r) = self.corridor.bounding_disc();
        w.grid.for_each_near(cx, cy, r + 6.0, |j| {
            if j == me {
                return;
            }
            let o = &w.states[j];
            if let Some((gap, speed)) =
                self.corridor
                    .gap_to([o.x, o.y, o.heading, o.length, o.width], o.vx, o.vy)
            {
                offer(Obstacle {
                    gap,
                    speed,
                    kind: ObstacleKind::Agent(j),
                });
            }
        });
        let s_end = self.s + lookahead;
        let b = self.params.comfort_decel;
        for sp in &self.route.spans {
            if sp.end < self.s || sp.start > s_end {
                continue;
            }
            if let Ok(k) = w.signals.binary_search_by_key(&sp.lane, |e| e.0) {
                let (_, state, stop) = w.signals[k];
                let pr = self.route.path.project(
                    stop[0],
                    stop[1],
                    Some((
                        self.route.path.segment_at(sp.start - 5.0),
                        self.route.path.segment_at(sp.end),
                    )),
                );
                let line = if pr.lateral.abs() < 3.0 {
                    pr.s
                } else {
                    sp.start
                };
                let gap = self.corridor.gap_to_line(line);
                let must_stop = match state {
                    SignalState::Stop | SignalState::ArrowStop => true,
                    // Yellow: stop when that is possible at a comfortable deceleration.
                    SignalState::Caution | SignalState::ArrowCaution => {
                        self.speed * self.speed <= 2.0 * b * gap.max(0.0)
                    }
                    _ => false,
                };
                if must_stop && gap > -0.5 {
                    offer(Obstacle {
                        gap: gap.max(0.0),
                        speed: 0.0,
                        kind: ObstacleKind::Signal,
                    });
                }
            }
            if w.stop_lanes.binary_search(&sp.lane).is_ok() && !self.cleared.contains(&sp.lane) {
                let gap = self.corridor.gap_to_line(sp.end);
                if gap > -0.5 {
                    if gap < STOP_DISTANCE_M && self.speed < STOP_SPEED_MPS {
                        self.cleared.push(sp.lane);
                    } else {
                        offer(Obstacle {
                            gap: gap.max(0.0),
                            speed: 0.0,
                            kind: ObstacleKind::StopSign,
                        });
                    }
                }
            }
        }
        let to_end = self.corridor.gap_to_line(self.route.path.length()) + self.params.min_gap;
        if to_end < lookahead {
            offer(Obstacle {
                gap: to_end.max(0.0),
                speed: 0.0,
                kind: ObstacleKind::RouteEnd,
            });
        }
        best
    }

    /// Advances one step of [`DT`]; returns the new state (size and validity
    /// carried over from `w.states[me]`).
    pub fn step(&mut self, me: usize, w: &World<'_>) -> TrackState {
        let st = w.states[me];
        let obstacle = self.nearest_obstacle(me, w);
        self.last_obstacle = obstacle;
        let v0 = self.desired_speed(w.lanes);
        let a = idm_acceleration(
            &self.params,
            self.speed,
            v0,
            obstacle.map(|o| (o.gap, o.speed)),
        );
        let v = (self.speed + a * DT).max(0.0);
        let ds = v * DT;
        let lateral = self.lateral * (-ds / LATERAL_DECAY_M).exp();
        let s = self.s + ds;
        let p = self.route.path.at(s, true);
        let heading = if ds > 1e-4 {
            crate::geometry::wrap_angle(p.heading + (lateral - self.lateral).atan2(ds))
        } else {
            st.heading
        };
        let (sin_p, cos_p) = p.heading.sin_cos();
        let (sin, cos) = heading.sin_cos();
        self.s = s;
        self.lateral = lateral;
        self.speed = v;
        TrackState {
            x: p.x - lateral * sin_p,
            y: p.y + lateral * cos_p,
            heading,
            vx: v * cos,
            vy: v * sin,
            ..st
        }
    }
}
