//! Scene tensorisation: the inputs of MDG's encoder, and the training
//! targets, from a simulator state at any step.
//!
//! - Agents: the `N` valid agents nearest the SDC (the SDC first), each
//!   with `H` steps of history in its own current frame (x forward, y
//!   left): `[N, H, 7]` = x, y, heading, speed, length, width, height.
//! - Map: the `N_m` map pieces nearest the SDC (lanes, road lines, road
//!   edges, crosswalk outlines cut into pieces of `N_w` points, the same
//!   pieces as the RL observations), each in its first point's frame:
//!   `[N_m, N_w, 3]` = x, y, heading of the segment; with kind and the
//!   lane's signal state.
//! - Poses `[x, y, heading]` (scenario frame) of every agent and piece, for
//!   the relative-pose encodings `e_ij` ([`relative_poses`]).
//! - Route (planning, when the config asks for `R > 0` pieces): the SDC's
//!   route ahead (the one it is driving on in the simulator, else its log
//!   map-matched onto the lanes) cut into `R` pieces of `N_w` points spaced
//!   like the map pieces, each in its first point's frame: `[R, N_w, 3]`.
//! - Targets (while the log lasts): each agent's future actions over
//!   `T_a` action steps, the unicycle expert actions between logged states
//!   averaged over each chunk and normalised, `[N, T_a, 2]`, with validity.
//!
//! Padding rows are zero with validity false.

use mdgsim_env::dynamics::signed_speed;
use mdgsim_env::geometry::wrap_angle;
use mdgsim_env::lanes::Route;
use mdgsim_env::rl::{ChunkKind, MapChunks, ObsConfig};
use mdgsim_env::scenario::{ObjectType, Scenario, SignalState, TrackState};
use mdgsim_env::sim::SceneView;

use crate::config::{MapAround, MdgConfig};

/// Features per history step.
pub const AGENT_FEATURES: usize = 7;
/// Features per polyline point.
pub const POLYLINE_FEATURES: usize = 3;

/// The tensors of one scene (flat, row-major; shapes in the field docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneTensors {
    /// Track index of each agent row, `[N]` (`None`: padding).
    pub agents: Vec<Option<usize>>,
    /// `[N, H, 7]`.
    pub history: Vec<f32>,
    /// `[N, H]`.
    pub history_valid: Vec<bool>,
    /// Current pose of each agent, `[N][x, y, heading]` (scenario frame).
    pub agent_pose: Vec<[f32; 3]>,
    /// `[N]`: 0 vehicle, 1 pedestrian, 2 cyclist, 3 other (padding 3).
    pub agent_type: Vec<u8>,
    /// Current state of each agent for the dynamics layer, `[N][x, y, heading, speed]`.
    pub agent_state: Vec<[f32; 4]>,
    /// Box length of each agent (m), `[N]` (padding 0): the class that
    /// bounds the curvature action.
    pub agent_length: Vec<f32>,
    /// Box width of each agent (m), `[N]` (padding 0).
    pub agent_width: Vec<f32>,
    /// `[N_m, N_w, 3]`.
    pub polylines: Vec<f32>,
    /// `[N_m]`: the piece exists.
    pub polyline_valid: Vec<bool>,
    /// First point and heading of each piece, `[N_m][x, y, heading]`.
    pub polyline_pose: Vec<[f32; 3]>,
    /// `[N_m]`: 0 lane, 1 road line, 2 road edge, 3 crosswalk.
    pub polyline_type: Vec<u8>,
    /// `[N_m]`: 0 none, 1 stop, 2 caution, 3 go (signalised lanes).
    pub polyline_signal: Vec<u8>,
    /// Normalised future actions `[N, T_a, 2]` (zero where unknown).
    pub target_actions: Vec<f32>,
    /// `[N, T_a]`: the log covers the action step.
    pub target_valid: Vec<bool>,
    /// The ego's route pieces `[R, N_w, 3]` (empty when `R = 0`).
    pub route: Vec<f32>,
    /// `[R]`: the piece exists.
    pub route_valid: Vec<bool>,
    /// First point and heading of each route piece, `[R][x, y, heading]`.
    pub route_pose: Vec<[f32; 3]>,
    /// Traffic-light tokens: the stop point and its lane's heading,
    /// `[N_s][x, y, heading]` (scenario frame), nearest an agent row first.
    pub signal_pose: Vec<[f32; 3]>,
    /// `[N_s]`: 0 unknown, 1 stop, 2 caution, 3 go.
    pub signal_state: Vec<u8>,
    /// `[N_s]`: the light exists.
    pub signal_valid: Vec<bool>,
}

/// The token code of a signal state: 0 unknown, 1 stop, 2 caution, 3 go.
pub fn signal_code(state: Option<SignalState>) -> u8 {
    match state {
        Some(SignalState::Stop | SignalState::ArrowStop | SignalState::FlashingStop) => 1,
        Some(SignalState::Caution | SignalState::ArrowCaution | SignalState::FlashingCaution) => 2,
        Some(SignalState::Go | SignalState::ArrowGo) => 3,
        _ => 0,
    }
}

/// Writes `pts` (at least two) into `out` `[N_w, 3]` in the frame of the
/// first point and the first segment; returns that frame `[x, y, heading]`.
fn local_piece(pts: &[[f32; 2]], out: &mut [f32]) -> [f32; 3] {
    let (x0, y0) = (pts[0][0], pts[0][1]);
    let h0 = (pts[1][1] - y0).atan2(pts[1][0] - x0);
    let (sin, cos) = h0.sin_cos();
    for (k, q) in pts.iter().enumerate() {
        let (dx, dy) = (q[0] - x0, q[1] - y0);
        // Direction of the segment leaving the point (entering it, for the last).
        let (u, v) = if k + 1 < pts.len() {
            (*q, pts[k + 1])
        } else {
            (pts[k - 1], *q)
        };
        let seg = (v[1] - u[1]).atan2(v[0] - u[0]);
        let f = &mut out[k * POLYLINE_FEATURES..][..POLYLINE_FEATURES];
        f[0] = dx * cos + dy * sin;
        f[1] = -dx * sin + dy * cos;
        f[2] = wrap_angle(seg - h0);
    }
    [x0, y0, h0]
}

/// Builds [`SceneTensors`] for a config (its `agents`, `polylines`,
/// `waypoints`, `history`, `horizon`, `chunk`); the map pieces are built
/// once per scenario.
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    config: MdgConfig,
    chunks: MapChunks,
}

impl SceneBuilder {
    /// A builder for `scenario`'s map.
    pub fn new(scenario: &Scenario, config: &MdgConfig) -> Self {
        let obs = ObsConfig {
            chunk_points: config.waypoints,
            chunk_length_m: 2.0 * config.waypoints as f32,
            ..ObsConfig::default()
        };
        Self {
            config: config.clone(),
            chunks: MapChunks::new(&scenario.map, &obs),
        }
    }

    /// The tensors of `view`'s step: the `N` valid agents nearest the SDC
    /// (the SDC first).
    pub fn build(&self, view: &SceneView<'_>) -> SceneTensors {
        self.build_with(view, &[])
    }

    /// The tensors of `view`'s step with the valid agents of `first`
    /// (track indices, at most `N`) as the first rows, in that order, then
    /// the other valid agents nearest any of them (nearest the SDC when
    /// `first` is empty, the SDC first) up to `N` rows.
    pub fn build_with(&self, view: &SceneView<'_>, first: &[usize]) -> SceneTensors {
        let c = &self.config;
        let (n, h, nm, nw) = (c.agents, c.history, c.polylines, c.waypoints);
        let t_a = c.action_steps();
        let s = view.scenario;
        let states = view.states;
        let hist = view.history;
        let sdc = s.sdc_track_index.filter(|&i| states[i].valid);
        let centre = sdc
            .map(|i| (states[i].x, states[i].y))
            .or_else(|| states.iter().find(|st| st.valid).map(|st| (st.x, st.y)))
            .unwrap_or((0.0, 0.0));
        let d2 = |x: f32, y: f32| (x - centre.0).powi(2) + (y - centre.1).powi(2);
        let forced: Vec<usize> = first
            .iter()
            .copied()
            .filter(|&i| states.get(i).is_some_and(|st| st.valid))
            .take(n)
            .collect();
        // Distance of an agent to the nearest forced one (to the SDC without).
        let key = |i: usize| -> f32 {
            let (x, y) = (states[i].x, states[i].y);
            if forced.is_empty() {
                d2(x, y)
            } else {
                forced
                    .iter()
                    .map(|&j| (states[j].x - x).powi(2) + (states[j].y - y).powi(2))
                    .fold(f32::INFINITY, f32::min)
            }
        };
        // Agents: the forced ones, then the SDC (without forced ones), then
        // by distance (ties by index).
        let mut rest: Vec<usize> = (0..states.len())
            .filter(|&i| states[i].valid && !forced.contains(&i))
            .collect();
        let lead = if forced.is_empty() { sdc } else { None };
        rest.sort_by(|&a, &b| {
            (Some(b) == lead)
                .cmp(&(Some(a) == lead))
                .then(key(a).total_cmp(&key(b)))
                .then(a.cmp(&b))
        });
        let mut order = forced.clone();
        order.extend(rest);
        order.truncate(n);
        let mut out = SceneTensors {
            agents: vec![None; n],
            history: vec![0.0; n * h * AGENT_FEATURES],
            history_valid: vec![false; n * h],
            agent_pose: vec![[0.0; 3]; n],
            agent_type: vec![3; n],
            agent_state: vec![[0.0; 4]; n],
            agent_length: vec![0.0; n],
            agent_width: vec![0.0; n],
            polylines: vec![0.0; nm * nw * POLYLINE_FEATURES],
            polyline_valid: vec![false; nm],
            polyline_pose: vec![[0.0; 3]; nm],
            polyline_type: vec![0; nm],
            polyline_signal: vec![0; nm],
            target_actions: vec![0.0; n * t_a * 2],
            target_valid: vec![false; n * t_a],
            route: vec![0.0; c.route_pieces * nw * POLYLINE_FEATURES],
            route_valid: vec![false; c.route_pieces],
            route_pose: vec![[0.0; 3]; c.route_pieces],
            signal_pose: vec![[0.0; 3]; c.signals],
            signal_state: vec![0; c.signals],
            signal_valid: vec![false; c.signals],
        };
        let model = c.actions.dynamics();
        for (row, &i) in order.iter().enumerate() {
            let me = states[i];
            out.agents[row] = Some(i);
            out.agent_pose[row] = [me.x, me.y, me.heading];
            out.agent_state[row] = [me.x, me.y, me.heading, signed_speed(&me)];
            out.agent_length[row] = me.length;
            out.agent_width[row] = me.width;
            out.agent_type[row] = match s.tracks[i].object_type {
                ObjectType::Vehicle => 0,
                ObjectType::Pedestrian => 1,
                ObjectType::Cyclist => 2,
                ObjectType::Other => 3,
            };
            let (sin, cos) = me.heading.sin_cos();
            // History: the last H steps, oldest first, ending now.
            let from = hist.len().saturating_sub(h);
            for (k, step) in hist[from..].iter().enumerate() {
                let st: &TrackState = &step[i];
                let slot = h - (hist.len() - from) + k;
                if !st.valid {
                    continue;
                }
                let (dx, dy) = (st.x - me.x, st.y - me.y);
                let f = &mut out.history[(row * h + slot) * AGENT_FEATURES..][..AGENT_FEATURES];
                f[0] = dx * cos + dy * sin;
                f[1] = -dx * sin + dy * cos;
                f[2] = wrap_angle(st.heading - me.heading);
                f[3] = signed_speed(st);
                f[4] = st.length;
                f[5] = st.width;
                f[6] = st.height;
                out.history_valid[row * h + slot] = true;
            }
            // Targets from the log: mean expert action over each chunk.
            let track = &s.tracks[i].states;
            let t0 = view.t;
            for k in 0..t_a {
                let (mut sum, mut ok) = ([0.0f32; 2], true);
                for q in 0..c.chunk {
                    let (a, b) = (t0 + k * c.chunk + q, t0 + k * c.chunk + q + 1);
                    match (track.get(a), track.get(b)) {
                        (Some(x), Some(y)) if x.valid && y.valid => {
                            let e = model.expert_action(x, y);
                            sum[0] += e[0];
                            sum[1] += e[1];
                        }
                        _ => ok = false,
                    }
                }
                if ok {
                    let base = (row * t_a + k) * 2;
                    for (d, total) in sum.iter().enumerate() {
                        out.target_actions[base + d] =
                            (total / c.chunk as f32 - c.action_mean[d]) / c.action_std[d];
                    }
                    out.target_valid[row * t_a + k] = true;
                }
            }
        }
        let chosen = self.choose_pieces(&out, d2);
        let signals = Some(view.signals());
        for (row, &p) in chosen.iter().enumerate() {
            let pts: Vec<[f32; 2]> = self.chunks.points(p).iter().map(|q| [q[0], q[1]]).collect();
            out.polyline_valid[row] = true;
            out.polyline_pose[row] = local_piece(
                &pts,
                &mut out.polylines[row * nw * POLYLINE_FEATURES..][..nw * POLYLINE_FEATURES],
            );
            let (kind, signal) = match self.chunks.kind(p) {
                ChunkKind::Lane(lane) => {
                    let state = signals.and_then(|rows| {
                        rows.binary_search_by_key(&lane, |r| r.0)
                            .ok()
                            .map(|x| rows[x].1)
                    });
                    (0, signal_code(state))
                }
                ChunkKind::RoadLine => (1, 0),
                ChunkKind::RoadEdge => (2, 0),
                ChunkKind::Crosswalk => (3, 0),
            };
            out.polyline_type[row] = kind;
            out.polyline_signal[row] = signal;
        }
        if let Some(i) = sdc.filter(|_| c.route_pieces > 0) {
            self.route(view, i, &mut out);
        }
        if c.signals > 0 {
            self.signals(view, &mut out);
        }
        out
    }

    /// The `N_s` traffic lights of the current step nearest an agent row
    /// (ties by lane index): stop point, the heading of its lane there, state.
    fn signals(&self, view: &SceneView<'_>, out: &mut SceneTensors) {
        let rows = view.signals();
        let lanes = &view.scenario.map.lanes;
        let agents: Vec<[f32; 3]> = out
            .agents
            .iter()
            .zip(&out.agent_pose)
            .filter(|(a, _)| a.is_some())
            .map(|(_, p)| *p)
            .collect();
        let mut lights: Vec<(f32, usize)> = rows
            .iter()
            .enumerate()
            .map(|(k, &(_, _, [x, y]))| {
                let d = agents
                    .iter()
                    .map(|p| (p[0] - x).powi(2) + (p[1] - y).powi(2))
                    .fold(f32::INFINITY, f32::min);
                (d, k)
            })
            .collect();
        lights.sort_by(|a, b| a.0.total_cmp(&b.0).then(rows[a.1].0.cmp(&rows[b.1].0)));
        for (slot, &(_, k)) in lights.iter().take(self.config.signals).enumerate() {
            let (lane, state, [x, y]) = rows[k];
            // The heading of the lane segment nearest the stop point.
            let heading = lanes.get(lane).map_or(0.0, |l| {
                l.polyline
                    .windows(2)
                    .min_by(|a, b| {
                        let d = |w: &[mdgsim_env::scenario::MapPoint]| {
                            (0.5 * (w[0].x + w[1].x) - x).powi(2)
                                + (0.5 * (w[0].y + w[1].y) - y).powi(2)
                        };
                        d(a).total_cmp(&d(b))
                    })
                    .map_or(0.0, |w| (w[1].y - w[0].y).atan2(w[1].x - w[0].x))
            });
            out.signal_pose[slot] = [x, y, heading];
            out.signal_state[slot] = signal_code(Some(state));
            out.signal_valid[slot] = true;
        }
    }

    /// Indices of the `N_m` map pieces of the scene, in row order (see
    /// [`MapAround`]); `d2` is the squared distance to the SDC.
    fn choose_pieces(&self, out: &SceneTensors, d2: impl Fn(f32, f32) -> f32) -> Vec<usize> {
        let nm = self.config.polylines;
        let nearest = |dist: &dyn Fn(f32, f32) -> f32| -> Vec<usize> {
            let mut pieces: Vec<(f32, usize)> = (0..self.chunks.len())
                .map(|p| {
                    let d = self
                        .chunks
                        .points(p)
                        .iter()
                        .map(|q| dist(q[0], q[1]))
                        .fold(f32::INFINITY, f32::min);
                    (d, p)
                })
                .collect();
            let k = nm.min(pieces.len());
            if k < pieces.len() {
                pieces.select_nth_unstable_by(k, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                pieces.truncate(k);
            }
            pieces.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            pieces.into_iter().map(|(_, p)| p).collect()
        };
        match self.config.map_around {
            MapAround::Sdc => nearest(&d2),
            MapAround::Agents => {
                // Each agent row's nearest pieces, then a round robin over
                // the rows by rank until N_m pieces are chosen.
                let lists: Vec<Vec<usize>> = out
                    .agents
                    .iter()
                    .zip(&out.agent_pose)
                    .filter(|(a, _)| a.is_some())
                    .map(|(_, pose)| {
                        let (x, y) = (pose[0], pose[1]);
                        nearest(&move |px: f32, py: f32| (px - x).powi(2) + (py - y).powi(2))
                    })
                    .collect();
                let mut taken = vec![false; self.chunks.len()];
                let mut chosen = Vec::with_capacity(nm);
                for rank in 0..nm {
                    for list in &lists {
                        if chosen.len() == nm {
                            return chosen;
                        }
                        if let Some(&p) = list.get(rank)
                            && !std::mem::replace(&mut taken[p], true)
                        {
                            chosen.push(p);
                        }
                    }
                }
                chosen
            }
        }
    }

    /// The SDC's route pieces ahead of it (see the module docs).
    fn route(&self, view: &SceneView<'_>, i: usize, out: &mut SceneTensors) {
        let (nw, r) = (self.config.waypoints, self.config.route_pieces);
        let me = view.states[i];
        let matched;
        let path = match view.route_of(i) {
            Some((path, _, _)) => path,
            None => {
                matched = Route::map_matched(&view.map.lanes, &view.scenario.tracks[i], view.t);
                match &matched {
                    Some(route) => &route.path,
                    None => return,
                }
            }
        };
        let s0 = path.project(me.x, me.y, None).s;
        // Pieces as long as the map pieces, N_w points each.
        let length = 2.0 * nw as f32;
        let gap = length / (nw - 1).max(1) as f32;
        let mut hint = path.segment_at(s0);
        for piece in 0..r {
            let start = s0 + piece as f32 * length;
            if start + gap > path.length() {
                break;
            }
            let pts: Vec<[f32; 2]> = (0..nw)
                .map(|k| {
                    let p = path.at_near(start + k as f32 * gap, &mut hint, true);
                    [p.x, p.y]
                })
                .collect();
            out.route_valid[piece] = true;
            out.route_pose[piece] = local_piece(
                &pts,
                &mut out.route[piece * nw * POLYLINE_FEATURES..][..nw * POLYLINE_FEATURES],
            );
        }
    }
}

/// Pose of each of `others` in the frame of each of `tokens`:
/// `[tokens.len(), others.len()][dx, dy, dheading]` (what the relative
/// attention's `e_ij` embeds).
pub fn relative_poses(tokens: &[[f32; 3]], others: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut out = Vec::with_capacity(tokens.len() * others.len());
    for a in tokens {
        let (sin, cos) = a[2].sin_cos();
        for b in others {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            out.push([
                dx * cos + dy * sin,
                -dx * sin + dy * cos,
                wrap_angle(b[2] - a[2]),
            ]);
        }
    }
    out
}
