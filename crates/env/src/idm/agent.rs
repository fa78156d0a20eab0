//! One IDM agent: longitudinal IDM along its route, lateral offset decaying
//! onto the route with distance travelled.

use super::leader::{Corridor, Obstacle, ObstacleKind};
use super::model::{IdmParams, idm_acceleration};
use crate::dynamics::{DT, signed_speed};
use crate::geometry::{distance_to_polygon, point_in_polygon};
use crate::lanes::{LaneIndex, Route};
use crate::scenario::{ObjectType, SignalState, TrackState};
use crate::spatial::PointGrid;

/// Distance over which the lateral offset from the route decays by 1/e (m):
/// the offset shrinks with distance travelled, so a stopped agent does not
/// slide sideways.
pub const LATERAL_DECAY_M: f32 = 12.0;
/// A stop sign counts as obeyed once the agent is this slow (m/s) ...
pub const STOP_SPEED_MPS: f32 = 0.3;
/// ... within this distance of its stop line (m).
pub const STOP_DISTANCE_M: f32 = 4.0;

/// After stopping at a stop sign, an agent goes only when no moving object is
/// within this distance of its stop line (m) ...
pub const JUNCTION_CLEAR_M: f32 = 10.0;
/// ... nor due there within this time (s) ...
pub const JUNCTION_GAP_S: f32 = 5.0;
/// ... and no agent that began waiting earlier waits at a stop line within
/// this distance (m), nor left one within the last [`JUNCTION_CROSSING_STEPS`]
/// steps: first come, first served.
pub const WAITING_NEIGHBOURHOOD_M: f32 = 30.0;
/// How long an agent that left a stop line keeps the junction (steps, 6 s).
pub const JUNCTION_CROSSING_STEPS: u32 = 60;
/// Pedestrians within this distance of a crosswalk on the route make the
/// agent wait before it (m).
pub const CROSSWALK_MARGIN_M: f32 = 1.5;

/// One signalised lane at one step: `(lane index, state, stop point (m))`.
pub type SignalRow = (usize, SignalState, [f32; 2]);
/// Signal states of one step, sorted by lane index.
pub type SignalTable = [SignalRow];

/// What an IDM agent sees of the world at one step (built by the
/// simulator from its view of the step, `SceneView::idm_world`).
pub struct World<'a> {
    /// Every agent's state at the current step.
    pub states: &'a [TrackState],
    /// Grid over the valid agents' centres, as in `states` (its copies of
    /// the centres are read in place of the states').
    pub grid: &'a PointGrid,
    /// The lane graph.
    pub lanes: &'a LaneIndex,
    /// Signal states at the current step.
    pub signals: &'a SignalTable,
    /// Sorted lane indices controlled by a stop sign.
    pub stop_lanes: &'a [usize],
    /// Every agent's type, `[num_agents]`.
    pub types: &'a [ObjectType],
    /// Crosswalk polygons of the map.
    pub crosswalks: &'a [Vec<[f32; 2]>],
    /// Per agent, the step at which it began waiting at a stop line (0: not waiting).
    pub waiting: &'a [u32],
    /// Per agent, the step at which it last left a stop line (0: never).
    pub cleared_at: &'a [u32],
    /// The current step (>= 1).
    pub t: u32,
    /// Largest half diagonal of any valid agent's box (m): what the
    /// neighbour search around a corridor allows for.
    pub max_radius: f32,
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
    /// Step at which it began waiting at a stop line (0: not waiting).
    pub waiting_since: u32,
    /// Step at which it last left a stop line (0: never).
    pub cleared_at: u32,
    /// Decisions taken at yellow signals, kept until the light turns green:
    /// `(lane, stop)`; an agent that chose to go keeps going through red.
    yellow: Vec<(usize, bool)>,
    /// Signal stop lines on the route: `(lane, stop point, route arc length)`.
    stop_lines: Vec<(usize, [f32; 2], f32)>,
    corridor: Corridor,
    /// What it followed at the last step.
    pub last_obstacle: Option<Obstacle>,
    /// Segment of the route's path that holds `s`.
    seg: usize,
}

/// Keeps `o` when it is nearer than `best` (a tie keeps the one found first).
fn offer_nearer(best: &mut Option<Obstacle>, o: Obstacle) {
    if best.is_none_or(|b| o.gap < b.gap) {
        *best = Some(o);
    }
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
            seg: route.path.segment_at(s),
            s,
            lateral,
            speed: signed_speed(state).max(0.0),
            route,
            params,
            cleared: Vec::new(),
            waiting_since: 0,
            cleared_at: 0,
            yellow: Vec::new(),
            stop_lines: Vec::new(),
            corridor: Corridor::default(),
            last_obstacle: None,
        }
    }

    /// Index of the segment of the route's path that holds [`IdmAgent::s`].
    pub fn segment(&self) -> usize {
        self.seg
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
        // Any object overlapping the corridor has its centre within the
        // corridor's half width plus its own half diagonal (plus half a
        // sample spacing) of a sample point.
        let [x0, y0, x1, y1] = self.corridor.bounding_box();
        let margin = self.corridor.half_width() + w.max_radius + self.corridor.step();
        let corridor = &self.corridor;
        w.grid.for_each_in_box_xy(
            [x0 - margin, y0 - margin, x1 + margin, y1 + margin],
            |j, x, y| {
                if j == me || !corridor.may_hold(x, y, w.max_radius) {
                    return;
                }
                // One that cannot come nearer than the nearest so far is
                // passed over: only a smaller gap replaces it (a tie keeps
                // the first found).
                if best.is_some_and(|b| corridor.gap_lower_bound(x, y, w.max_radius) >= b.gap) {
                    return;
                }
                let o = &w.states[j];
                if let Some((gap, speed)) =
                    corridor.gap_to([o.x, o.y, o.heading, o.length, o.width], o.vx, o.vy)
                {
                    offer_nearer(
                        &mut best,
                        Obstacle {
                            gap,
                            speed,
                            kind: ObstacleKind::Agent(j),
                        },
                    );
                }
            },
        );
        let mut offer = |o: Obstacle| offer_nearer(&mut best, o);
        let b = self.params.comfort_decel;
        // Stop lines and the route's end are seen from further than agents:
        // at least twice the comfortable stopping distance.
        let stop_horizon = lookahead.max(self.speed * self.speed / b + 60.0);
        let s_end = self.s + stop_horizon;
        for sp in &self.route.spans {
            if sp.end < self.s || sp.start > s_end {
                continue;
            }
            if let Ok(k) = w.signals.binary_search_by_key(&sp.lane, |e| e.0) {
                let (_, state, stop) = w.signals[k];
                // Where the stop point falls on the route, cached per lane and stop point.
                let cached = self
                    .stop_lines
                    .iter()
                    .find(|c| c.0 == sp.lane && c.1 == stop)
                    .map(|c| c.2);
                let line = cached.unwrap_or_else(|| {
                    let range = (
                        self.route.path.segment_at(sp.start - 5.0),
                        self.route.path.segment_at(sp.end),
                    );
                    let pr = self.route.path.project(stop[0], stop[1], Some(range));
                    let line = if pr.lateral.abs() < 3.0 {
                        pr.s
                    } else {
                        sp.start
                    };
                    self.stop_lines.push((sp.lane, stop, line));
                    line
                });
                let gap = self.corridor.gap_to_line(line);
                let mut decided = self.yellow.iter().find(|d| d.0 == sp.lane).map(|d| d.1);
                let must_stop = match state {
                    SignalState::Stop | SignalState::ArrowStop => decided != Some(false),
                    // Yellow: decide once whether IDM can stop braking no harder than 1.5 b.
                    SignalState::Caution | SignalState::ArrowCaution => *decided
                        .get_or_insert_with(|| {
                            let stop = idm_acceleration(
                                &self.params,
                                self.speed,
                                self.params.fallback_speed,
                                Some((gap.max(0.01), 0.0)),
                            ) >= -1.5 * b;
                            self.yellow.push((sp.lane, stop));
                            stop
                        }),
                    _ => {
                        self.yellow.retain(|d| d.0 != sp.lane);
                        false
                    }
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
                    let line = self.route.path.at(sp.end, false);
                    let stopped = gap < STOP_DISTANCE_M && self.speed < STOP_SPEED_MPS;
                    if stopped && self.waiting_since == 0 {
                        self.waiting_since = w.t.max(1);
                    }
                    if self.waiting_since > 0 && self.junction_clear(me, w, [line.x, line.y]) {
                        self.cleared.push(sp.lane);
                        self.waiting_since = 0;
                        self.cleared_at = w.t;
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
        for &(k, a, _) in self.route.crosswalk_ranges(w.crosswalks) {
            let gap = self.corridor.gap_to_line(a);
            if gap < -0.5 || a > s_end {
                continue;
            }
            let poly = &w.crosswalks[k];
            let (cx, cy) = centroid(poly);
            let r = poly
                .iter()
                .map(|p| (p[0] - cx).hypot(p[1] - cy))
                .fold(0.0, f32::max)
                + CROSSWALK_MARGIN_M;
            let mut busy = false;
            w.grid.for_each_near(cx, cy, r, |j| {
                let o = &w.states[j];
                if busy || j == me || w.types[j] != ObjectType::Pedestrian {
                    return;
                }
                let p = [o.x, o.y];
                let inside = point_in_polygon(p, poly);
                let near =
                    distance_to_polygon(p, poly) < CROSSWALK_MARGIN_M && o.vx.hypot(o.vy) > 0.3;
                busy = inside || near;
            });
            if busy {
                offer(Obstacle {
                    gap: gap.max(0.0),
                    speed: 0.0,
                    kind: ObstacleKind::Crosswalk,
                });
            }
        }
        let to_end = self.corridor.gap_to_line(self.route.path.length()) + self.params.min_gap;
        if !self.route.open_end && to_end < stop_horizon {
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
        let p = self.route.path.at_near(s, &mut self.seg, true);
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

fn centroid(poly: &[[f32; 2]]) -> (f32, f32) {
    let n = poly.len().max(1) as f32;
    let (sx, sy) = poly
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
    (sx / n, sy / n)
}

impl IdmAgent {
    /// Whether an agent waiting at a stop line at `line` may go: no moving
    /// object near the line or due there soon (objects behind it in its lane
    /// aside), and no one who began waiting earlier nearby.
    fn junction_clear(&self, me: usize, w: &World<'_>, line: [f32; 2]) -> bool {
        let st = &w.states[me];
        let (sin, cos) = st.heading.sin_cos();
        let mine = (self.waiting_since, me);
        let mut clear = true;
        w.grid.for_each_near(line[0], line[1], 80.0, |j| {
            if !clear || j == me {
                return;
            }
            let o = &w.states[j];
            let d = (o.x - line[0]).hypot(o.y - line[1]);
            let crossing = w.cleared_at[j] > 0
                && w.t.saturating_sub(w.cleared_at[j]) < JUNCTION_CROSSING_STEPS;
            if d < WAITING_NEIGHBOURHOOD_M
                && (w.waiting[j] > 0 && (w.waiting[j], j) < mine || crossing)
            {
                clear = false;
                return;
            }
            let v = o.vx.hypot(o.vy);
            if v < 0.5 || w.types[j] == ObjectType::Pedestrian && d > JUNCTION_CLEAR_M {
                return;
            }
            let (rx, ry) = (o.x - st.x, o.y - st.y);
            let along = rx * cos + ry * sin;
            let lat = -rx * sin + ry * cos;
            if along < 0.0 && lat.abs() < 2.5 {
                return; // queued behind in the same lane
            }
            let closing = (line[0] - o.x) * o.vx + (line[1] - o.y) * o.vy > 0.0;
            if d < JUNCTION_CLEAR_M || closing && d / v < JUNCTION_GAP_S {
                clear = false;
            }
        });
        clear
    }
}
