//! Recording a built-in scenario's "log" from a simulation of varied traffic.
//!
//! Vehicles and cyclists enter at the map's entry lanes at random times
//! (when the entry is clear), each with a random route through the lane
//! graph, size and IDM parameters, and drive with the same lane-aware IDM
//! agents as reactive mode (signals, stop signs, crosswalks, corridor
//! leaders). On highways they change lanes when the target gap is safe and
//! the move pays (or must, on an acceleration lane). Pedestrians cross on
//! walk phases. After a warm-up that fills the roads, 91 steps of 0.1 s are
//! recorded; the SDC and tracks to predict are picked from the vehicles seen.

use crate::dynamics::DT;
use crate::geometry::wrap_angle;
use crate::idm::{IdmAgent, IdmParams, ObstacleKind, SignalRow, World};
use crate::lanes::{LaneIndex, Route};
use crate::rng::Rng;
use crate::scenario::{
    DynamicMapState, ObjectType, Origin, RequiredPrediction, RoadMap, Scenario, SignalLaneState,
    SignalState, Track, TrackState,
};
use crate::spatial::PointGrid;

/// Number of recorded steps (WOMD: 91 at 0.1 s).
pub const RECORDED_STEPS: usize = 91;
/// Index of the current step in the recording.
pub const CURRENT_INDEX: usize = 10;

/// A place where traffic enters, with the routes (lane index chains) it takes.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Mean arrivals per second.
    pub rate: f32,
    /// Routes with their weights; all start on the same lane.
    pub routes: Vec<(Vec<usize>, f32)>,
    /// Whether the routes run off the map at their end (else agents stop there).
    pub open_end: bool,
}

/// A pedestrian crossing: walkers go from one end to the other, either way.
#[derive(Clone, Debug)]
pub struct Walkway {
    /// One end (m).
    pub a: [f32; 2],
    /// The other end (m).
    pub b: [f32; 2],
}

/// A vehicle parked for the whole recording (along a curb or in a lot):
/// an obstacle to traffic, never the SDC nor a track to predict.
#[derive(Clone, Debug)]
pub struct ParkedCar {
    /// Centre (m).
    pub at: [f32; 2],
    /// Heading (rad).
    pub heading: f32,
    /// Length, width, height (m).
    pub size: (f32, f32, f32),
}

/// One phase of a fixed-time signal program.
#[derive(Clone, Debug)]
pub struct Phase {
    /// Duration in steps.
    pub steps: usize,
    /// State of each signalised lane (lane index) during the phase.
    pub lanes: Vec<(usize, SignalState)>,
    /// Walkways whose pedestrians may start crossing in this phase.
    pub walk: Vec<usize>,
}

/// What a family hands to the recorder.
pub struct TrafficSpec {
    /// The map.
    pub map: RoadMap,
    /// Entries.
    pub entries: Vec<Entry>,
    /// Pedestrian crossings.
    pub walkways: Vec<Walkway>,
    /// Fixed-time signal program (empty: no signals).
    pub phases: Vec<Phase>,
    /// Whether vehicles change lanes.
    pub lane_changes: bool,
    /// Lanes on which (and onto which) lane changes are allowed.
    pub changeable: Vec<usize>,
    /// Lanes that vehicles must leave by changing lanes (acceleration lanes).
    pub must_leave: Vec<usize>,
    /// Desired speed range of vehicles (m/s).
    pub speed_range: (f32, f32),
    /// Share of trucks among vehicles.
    pub truck_share: f32,
    /// Share of cyclists among entering traffic.
    pub cyclist_share: f32,
    /// Warm-up before recording (steps).
    pub warmup: usize,
    /// Parked vehicles.
    pub parked: Vec<ParkedCar>,
}

enum Kind {
    Driven(Box<IdmAgent>),
    Walking { to: [f32; 2], speed: f32 },
    Parked,
}

struct Agent {
    id: i64,
    object_type: ObjectType,
    state: TrackState,
    kind: Kind,
    recorded: Vec<(usize, TrackState)>,
    next_change_check: usize,
}

fn signal_table(
    spec: &TrafficSpec,
    lanes: &LaneIndex,
    t: usize,
    offset: usize,
) -> (Vec<SignalRow>, Option<usize>, usize) {
    let cycle: usize = spec.phases.iter().map(|p| p.steps).sum();
    if cycle == 0 {
        return (Vec::new(), None, 0);
    }
    let mut k = (t + offset) % cycle;
    for (pi, p) in spec.phases.iter().enumerate() {
        if k < p.steps {
            let mut v: Vec<_> = p
                .lanes
                .iter()
                .map(|&(l, st)| {
                    let path = &lanes.lanes[l].path;
                    let end = path.points()[path.points().len() - 1];
                    (l, st, end)
                })
                .collect();
            v.sort_by_key(|e| e.0);
            return (v, Some(pi), k);
        }
        k -= p.steps;
    }
    unreachable!("k < cycle")
}

fn random_params(rng: &mut Rng, spec: &TrafficSpec, cyclist: bool) -> IdmParams {
    let v0 = if cyclist {
        rng.range(4.0, 6.5)
    } else {
        rng.range(spec.speed_range.0, spec.speed_range.1)
    };
    IdmParams {
        desired_speed: Some(v0),
        fallback_speed: v0,
        min_gap: rng.range(1.5, 3.0),
        time_headway: rng.range(1.2, 2.0),
        max_accel: rng.range(1.0, 2.0),
        comfort_decel: rng.range(1.5, 3.0),
        exponent: 4.0,
        max_decel: 8.0,
    }
}

fn state_at(x: f32, y: f32, heading: f32, speed: f32, size: (f32, f32, f32)) -> TrackState {
    TrackState {
        x,
        y,
        z: 0.0,
        heading,
        vx: speed * heading.cos(),
        vy: speed * heading.sin(),
        length: size.0,
        width: size.1,
        height: size.2,
        valid: true,
    }
}

/// Whether a box-sized region around `(x, y)` is free of agents.
fn clear_at(agents: &[Agent], x: f32, y: f32, radius: f32) -> bool {
    agents
        .iter()
        .all(|a| (a.state.x - x).hypot(a.state.y - y) > radius + 0.5 * a.state.length)
}

/// A safe lane change for agent `i`, if one is wanted and possible.
fn lane_change(i: usize, agents: &[Agent], lanes: &LaneIndex, spec: &TrafficSpec) -> Option<Route> {
    let a = &agents[i];
    let Kind::Driven(idm) = &a.kind else {
        return None;
    };
    let st = a.state;
    let cur = idm.route.span_at(idm.s)?.lane;
    if !spec.changeable.contains(&cur) {
        return None;
    }
    let mandatory = spec.must_leave.contains(&cur);
    let slow_leader = matches!(idm.last_obstacle, Some(o) if matches!(o.kind, ObstacleKind::Agent(_)) && o.gap < 50.0 && o.speed < idm.params.desired_speed.unwrap_or(30.0) - 3.0);
    if !mandatory && !slow_leader {
        return None;
    }
    let (sin, cos) = st.heading.sin_cos();
    let v = idm.speed;
    for side in [1.0f32, -1.0] {
        let (tx, ty) = (st.x - side * 3.7 * sin, st.y + side * 3.7 * cos);
        let Some((target, _)) = lanes.nearest_lane(tx, ty, st.heading) else {
            continue;
        };
        if target == cur || spec.must_leave.contains(&target) || !spec.changeable.contains(&target)
        {
            continue;
        }
        let tpath = &lanes.lanes[target].path;
        let me = tpath.project(st.x, st.y, None);
        if (me.lateral.abs() - 3.7).abs() > 1.0 || me.s + 60.0 > tpath.length() + 400.0 {
            continue;
        }
        let safe = agents.iter().enumerate().all(|(j, o)| {
            if j == i {
                return true;
            }
            let near = (o.state.x - st.x).hypot(o.state.y - st.y) < 300.0;
            // Someone else is moving into the same lane: wait.
            if let Kind::Driven(d) = &o.kind
                && near
                && d.route
                    .spans
                    .first()
                    .is_some_and(|sp| sp.lane == target && d.s < sp.start)
            {
                return false;
            }
            let p = tpath.project(o.state.x, o.state.y, None);
            if p.lateral.abs() > 2.5 || !near {
                return true;
            }
            let along = p.s - me.s;
            let half = 0.5 * (st.length + o.state.length);
            let vj = o.state.vx.hypot(o.state.vy);
            // MOBIL's safety criterion: neither the new follower nor this
            // vehicle would have to brake harder than 2 m/s^2.
            const SAFE_DECEL: f32 = 2.0;
            if along >= 0.0 {
                let gap = along - half;
                gap > 5.0
                    && crate::idm::idm_acceleration(
                        &idm.params,
                        v,
                        idm.params.fallback_speed,
                        Some((gap, vj)),
                    ) >= -SAFE_DECEL
            } else {
                let gap = -along - half;
                let follower = match &o.kind {
                    Kind::Driven(d) => d.params.clone(),
                    Kind::Walking { .. } | Kind::Parked => IdmParams::default(),
                };
                gap > 5.0
                    && crate::idm::idm_acceleration(
                        &follower,
                        vj,
                        follower.fallback_speed,
                        Some((gap, v)),
                    ) >= -SAFE_DECEL
            }
        });
        if safe {
            return Route::lane_change(
                lanes,
                st.x,
                st.y,
                st.heading,
                target,
                (v * 1.8).clamp(20.0, 45.0),
                true,
            );
        }
    }
    None
}

/// Runs the traffic simulation and records a scenario.
pub fn record(spec: TrafficSpec, rng: &mut Rng, scenario_id: String) -> Scenario {
    let lanes = LaneIndex::new(&spec.map);
    let crosswalks: Vec<Vec<[f32; 2]>> = spec
        .map
        .crosswalks
        .iter()
        .map(|c| c.polygon.iter().map(|p| [p.x, p.y]).collect())
        .collect();
    let mut stop_lanes: Vec<usize> = spec
        .map
        .stop_signs
        .iter()
        .flat_map(|s| {
            s.controlled_lanes
                .iter()
                .filter_map(|&id| lanes.lane_by_id(id))
        })
        .collect();
    stop_lanes.sort_unstable();
    let cycle: usize = spec.phases.iter().map(|p| p.steps).sum::<usize>().max(1);
    let offset = (rng.next_u64() % cycle as u64) as usize;
    let total = spec.warmup + RECORDED_STEPS;
    let mut agents: Vec<Agent> = Vec::new();
    let mut finished: Vec<Agent> = Vec::new();
    let mut next_id: i64 = 1;
    let mut grid = PointGrid::new(25.0);
    let mut dynamic = Vec::with_capacity(RECORDED_STEPS);
    for p in &spec.parked {
        agents.push(Agent {
            id: next_id,
            object_type: ObjectType::Vehicle,
            state: state_at(p.at[0], p.at[1], p.heading, 0.0, p.size),
            kind: Kind::Parked,
            recorded: Vec::new(),
            next_change_check: usize::MAX,
        });
        next_id += 1;
    }
    let parked_ids = 1..next_id;
    for t in 0..total {
        let (signals, phase, in_phase) = signal_table(&spec, &lanes, t, offset);
        // Arrivals.
        for e in &spec.entries {
            if !rng.chance(e.rate * DT) {
                continue;
            }
            let k = rng.weighted(&e.routes.iter().map(|r| r.1).collect::<Vec<_>>());
            let route_lanes = &e.routes[k].0;
            let cyclist = rng.chance(spec.cyclist_share);
            let truck = !cyclist && rng.chance(spec.truck_share);
            let size = if cyclist {
                (1.8, 0.7, 1.7)
            } else if truck {
                (rng.range(7.0, 11.0), 2.5, 3.2)
            } else {
                (
                    rng.range(4.2, 5.0),
                    rng.range(1.8, 2.05),
                    rng.range(1.4, 1.8),
                )
            };
            // The whole box starts on the map.
            let start = lanes.lanes[route_lanes[0]]
                .path
                .at(0.5 * size.0 + 1.0, false);
            if !clear_at(&agents, start.x, start.y, 0.5 * size.0 + 10.0) {
                continue;
            }
            let Some(route) =
                Route::along_lanes(&lanes, route_lanes, [start.x, start.y], e.open_end)
            else {
                continue;
            };
            let params = random_params(rng, &spec, cyclist);
            let v0 = params.desired_speed.unwrap_or(10.0);
            // Enter at the highest speed (up to 0.8 v0) at which IDM would not
            // brake harder than 2 m/s^2 for the nearest agent ahead on the route.
            let ahead = agents
                .iter()
                .filter_map(|a| {
                    let p = route.path.project(a.state.x, a.state.y, None);
                    let gap = p.s - 0.5 * (a.state.length + size.0) - (0.5 * size.0 + 1.0);
                    // Agents changing into this lane count too.
                    let joining = matches!(&a.kind, Kind::Driven(d) if d.route.spans.first().is_some_and(|sp| sp.lane == route_lanes[0]));
                    ((p.lateral.abs() < 2.0 || joining) && gap > -5.0).then(|| (gap, a.state.vx.hypot(a.state.vy)))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let mut speed = 0.8 * v0;
            while speed > 0.0
                && crate::idm::idm_acceleration(
                    &params,
                    speed,
                    v0,
                    ahead.map(|(g, v)| (g.max(0.1), v)),
                ) < -2.0
            {
                speed = (speed - 0.5).max(0.0);
            }
            let st = state_at(start.x, start.y, start.heading, speed, size);
            let agent = IdmAgent::new(route, &st, params);
            agents.push(Agent {
                id: next_id,
                object_type: if cyclist {
                    ObjectType::Cyclist
                } else {
                    ObjectType::Vehicle
                },
                state: st,
                kind: Kind::Driven(Box::new(agent)),
                recorded: Vec::new(),
                next_change_check: t + 10 + (next_id as usize % 10),
            });
            next_id += 1;
        }
        // Pedestrians start crossing early in a walk phase.
        if let Some(pi) = phase
            && in_phase < 40
        {
            for &w in &spec.phases[pi].walk {
                if !rng.chance(0.03) {
                    continue;
                }
                let wk = &spec.walkways[w];
                let (from, to) = if rng.chance(0.5) {
                    (wk.a, wk.b)
                } else {
                    (wk.b, wk.a)
                };
                let h = (to[1] - from[1]).atan2(to[0] - from[0]);
                // Keep to the right of the walking direction.
                let (s, c) = h.sin_cos();
                let (fx, fy) = (from[0] + 0.8 * s, from[1] - 0.8 * c);
                let (tx, ty) = (to[0] + 0.8 * s, to[1] - 0.8 * c);
                if !clear_at(&agents, fx, fy, 1.5) {
                    continue;
                }
                let speed = rng.range(1.1, 1.6);
                agents.push(Agent {
                    id: next_id,
                    object_type: ObjectType::Pedestrian,
                    state: state_at(fx, fy, h, speed, (0.6, 0.6, 1.75)),
                    kind: Kind::Walking {
                        to: [tx, ty],
                        speed,
                    },
                    recorded: Vec::new(),
                    next_change_check: usize::MAX,
                });
                next_id += 1;
            }
        }
        // Record.
        if t >= spec.warmup {
            let r = t - spec.warmup;
            for a in agents.iter_mut() {
                a.recorded.push((r, a.state));
            }
            dynamic.push(DynamicMapState {
                lane_states: signals
                    .iter()
                    .map(|&(l, st, p)| SignalLaneState {
                        lane_id: lanes.lanes[l].id,
                        state: st,
                        stop_point: crate::scenario::MapPoint::new(p[0], p[1], 0.0),
                    })
                    .collect(),
            });
        }
        // Lane changes.
        if spec.lane_changes {
            for i in 0..agents.len() {
                if t < agents[i].next_change_check || agents[i].object_type != ObjectType::Vehicle {
                    continue;
                }
                agents[i].next_change_check = t + 10;
                if let Some(route) = lane_change(i, &agents, &lanes, &spec) {
                    let a = &mut agents[i];
                    if let Kind::Driven(idm) = &mut a.kind {
                        let params = idm.params.clone();
                        let speed = idm.speed;
                        let st = TrackState {
                            vx: speed * a.state.heading.cos(),
                            vy: speed * a.state.heading.sin(),
                            ..a.state
                        };
                        **idm = IdmAgent::new(route, &st, params);
                        a.next_change_check = t + 60;
                    }
                }
            }
        }
        // Step everyone.
        let states: Vec<TrackState> = agents.iter().map(|a| a.state).collect();
        let types: Vec<ObjectType> = agents.iter().map(|a| a.object_type).collect();
        let waiting: Vec<u32> = agents
            .iter()
            .map(|a| match &a.kind {
                Kind::Driven(d) => d.waiting_since,
                Kind::Walking { .. } | Kind::Parked => 0,
            })
            .collect();
        let cleared_at: Vec<u32> = agents
            .iter()
            .map(|a| match &a.kind {
                Kind::Driven(d) => d.cleared_at,
                Kind::Walking { .. } | Kind::Parked => 0,
            })
            .collect();
        grid.rebuild(states.iter().enumerate().map(|(i, s)| (i, s.x, s.y)));
        let max_radius = states
            .iter()
            .filter(|s| s.valid)
            .map(|s| 0.5 * crate::geometry::norm(s.length, s.width))
            .fold(0.0f32, f32::max);
        let world = World {
            states: &states,
            grid: &grid,
            lanes: &lanes,
            signals: &signals,
            stop_lanes: &stop_lanes,
            types: &types,
            crosswalks: &crosswalks,
            waiting: &waiting,
            cleared_at: &cleared_at,
            max_radius,
            t: t as u32 + 1,
        };
        let mut done = Vec::new();
        for (i, a) in agents.iter_mut().enumerate() {
            match &mut a.kind {
                Kind::Driven(idm) => {
                    a.state = idm.step(i, &world);
                    if idm.route.open_end
                        && idm.s > idm.route.path.length() - 0.5 * a.state.length - 1.0
                    {
                        done.push(i);
                    }
                }
                Kind::Parked => {}
                Kind::Walking { to, speed } => {
                    let (dx, dy) = (to[0] - a.state.x, to[1] - a.state.y);
                    let d = dx.hypot(dy);
                    // Keep 1.2 m behind a slower walker ahead in the same file.
                    let (ux, uy) = (dx / d.max(1e-6), dy / d.max(1e-6));
                    let mut v = *speed;
                    for (j, o) in states.iter().enumerate() {
                        if j == i || types[j] != ObjectType::Pedestrian {
                            continue;
                        }
                        let (rx, ry) = (o.x - a.state.x, o.y - a.state.y);
                        let along = rx * ux + ry * uy;
                        if along > 0.0 && along < 1.2 + v * DT && (rx * uy - ry * ux).abs() < 0.8 {
                            v = v
                                .min((o.vx * ux + o.vy * uy).max(0.0))
                                .min((along - 1.2).max(0.0) / DT);
                        }
                    }
                    if d < v * DT || d < 0.05 {
                        done.push(i);
                    } else {
                        a.state.x += ux * v * DT;
                        a.state.y += uy * v * DT;
                        a.state.vx = ux * v;
                        a.state.vy = uy * v;
                        a.state.heading = wrap_angle(dy.atan2(dx));
                    }
                }
            }
        }
        for &i in done.iter().rev() {
            finished.push(agents.remove(i));
        }
    }
    finished.extend(agents);
    finished.retain(|a| !a.recorded.is_empty());
    finished.sort_by_key(|a| a.id);
    let tracks: Vec<Track> = finished
        .iter()
        .map(|a| {
            let mut states = vec![TrackState::default(); RECORDED_STEPS];
            for &(r, st) in &a.recorded {
                states[r] = st;
            }
            Track {
                id: a.id,
                object_type: a.object_type,
                states,
            }
        })
        .collect();
    let parked: Vec<bool> = tracks.iter().map(|t| parked_ids.contains(&t.id)).collect();
    let (sdc, ttp) = choose_sdc(&tracks, &parked);
    Scenario {
        scenario_id,
        timestamps: (0..RECORDED_STEPS)
            .map(|i| i as f64 * f64::from(DT))
            .collect(),
        current_time_index: CURRENT_INDEX,
        sdc_track_index: sdc,
        tracks_to_predict: ttp
            .into_iter()
            .map(|track_index| RequiredPrediction {
                track_index,
                difficulty: 0,
            })
            .collect(),
        objects_of_interest: Vec::new(),
        tracks,
        map: spec.map,
        dynamic_map_states: if spec.phases.is_empty() {
            Vec::new()
        } else {
            dynamic
        },
        origin: Origin::default(),
        unknown_sizes: 0,
    }
}

/// Vehicles besides the SDC among a built-in scenario's tracks to predict, at most.
pub const MAX_TRACKS_TO_PREDICT: usize = 8;

/// The SDC: the vehicle valid at the current step with the most valid steps,
/// nearest the map origin on ties; tracks to predict: up to 8 other vehicles
/// valid now and for at least 50 steps, nearest the SDC first. `parked`
/// vehicles are neither.
fn choose_sdc(tracks: &[Track], parked: &[bool]) -> (Option<usize>, Vec<usize>) {
    let now = |t: &Track| t.states[CURRENT_INDEX];
    let candidates: Vec<usize> = (0..tracks.len())
        .filter(|&i| {
            tracks[i].object_type == ObjectType::Vehicle && now(&tracks[i]).valid && !parked[i]
        })
        .collect();
    let sdc = candidates.iter().copied().max_by(|&a, &b| {
        let (sa, sb) = (now(&tracks[a]), now(&tracks[b]));
        tracks[a]
            .num_valid()
            .cmp(&tracks[b].num_valid())
            .then(sb.x.hypot(sb.y).total_cmp(&sa.x.hypot(sa.y)))
            .then(b.cmp(&a))
    });
    let Some(sdc) = sdc else {
        return (None, Vec::new());
    };
    let p = now(&tracks[sdc]);
    let mut ttp: Vec<usize> = candidates
        .into_iter()
        .filter(|&i| i != sdc && tracks[i].num_valid() >= 50)
        .collect();
    ttp.sort_by(|&a, &b| {
        let (sa, sb) = (now(&tracks[a]), now(&tracks[b]));
        (sa.x - p.x)
            .hypot(sa.y - p.y)
            .total_cmp(&(sb.x - p.x).hypot(sb.y - p.y))
            .then(a.cmp(&b))
    });
    ttp.truncate(MAX_TRACKS_TO_PREDICT);
    ttp.insert(0, sdc);
    (Some(sdc), ttp)
}
