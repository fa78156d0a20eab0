//! Ego-centric observations: one `f32` vector per controlled agent, in the
//! agent's frame (x forward, y left, metres; headings relative to the
//! agent's), every feature clipped to finite bounds.
//!
//! Layout (`K` = [`ObsConfig::max_agents`], `M` = [`ObsConfig::map_chunks`],
//! `P` = [`ObsConfig::chunk_points`], `R` = route look-ahead points):
//!
//! | block  | size      | features |
//! |--------|-----------|----------|
//! | ego    | 8         | speed (m/s, signed), acceleration (m/s^2), yaw rate (rad/s), length, width (m), goal x, goal y (m), goal known (0/1) |
//! | route  | 3 R       | per look-ahead distance: x, y (m), valid |
//! | agents | 12 K      | nearest first: valid, x, y (m), cos and sin of relative heading, vx, vy (m/s, agent frame), length, width (m), vehicle, pedestrian, cyclist (one-hot) |
//! | map    | (8 + 2P) M | nearest first: valid, P points x, y (m), lane, road line, road edge, crosswalk (one-hot), signal stop, caution, go (one-hot, lanes with a signal) |
//!
//! Unused rows are all zero (valid = 0).

use super::config::ObsConfig;
use super::map_chunks::{ChunkKind, MapChunks};
use crate::dynamics::{DT, signed_speed};
use crate::geometry::wrap_angle;
use crate::scenario::{ObjectType, SignalState, TrackState};
use crate::sim::Simulator;

/// Bound of positions in the agent's frame (m).
pub const POSITION_BOUND_M: f32 = 200.0;
/// Bound of speeds and velocity components (m/s).
pub const SPEED_BOUND_MPS: f32 = 60.0;
/// Bound of accelerations (m/s^2).
pub const ACCEL_BOUND: f32 = 30.0;
/// Bound of yaw rates (rad/s).
pub const YAW_RATE_BOUND: f32 = 10.0;
/// Bound of box sizes (m).
pub const SIZE_BOUND_M: f32 = 30.0;

/// Half side of the first box searched for agents (m), doubled as for map pieces.
const AGENT_SEARCH_START_M: f32 = 20.0;
/// Half side of the first box searched for map pieces (m), doubled until
/// it holds enough pieces or reaches the map radius.
const MAP_SEARCH_START_M: f32 = 12.0;

/// Features per ego block.
pub const EGO_FEATURES: usize = 8;
/// Features per route point.
pub const ROUTE_FEATURES: usize = 3;
/// Features per observed agent.
pub const AGENT_FEATURES: usize = 12;

/// Where each block lies in an observation vector.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsLayout {
    config: ObsConfig,
    /// Offset of the route block.
    pub route: usize,
    /// Offset of the agents block.
    pub agents: usize,
    /// Offset of the map block.
    pub map: usize,
    /// Features per map piece (`8 + 2P`).
    pub map_features: usize,
    /// Length of the vector.
    pub dim: usize,
}

/// Reusable buffers of [`ObsLayout::observe`].
#[derive(Clone, Debug, Default)]
pub struct ObsScratch {
    nearest: TopK,
    /// Per track, the search reach that is likely to suffice for its next
    /// observation (agents, map pieces): the last K-th distance plus a margin
    /// for motion. Only a starting point: results never depend on it.
    reach: Vec<[f32; 2]>,
}

/// Added to the last K-th distance to start the next search (m): more than
/// anything moves in one step, so one search usually suffices.
const REACH_MARGIN_M: f32 = 4.0;

/// The `k` smallest `(squared distance, index)` offered so far, sorted
/// (ties broken by index): the same selection as sorting every candidate.
#[derive(Clone, Debug, Default)]
struct TopK {
    k: usize,
    items: Vec<(f32, u32)>,
    /// Square root of [`TopK::bound`] (infinite until `k` are kept).
    bound_sqrt: f32,
}

impl TopK {
    fn reset(&mut self, k: usize) {
        self.k = k;
        self.items.clear();
        self.bound_sqrt = f32::INFINITY;
    }

    /// The largest kept squared distance once `k` are kept (an offer
    /// beyond it is refused, so callers may skip it).
    #[inline]
    fn bound(&self) -> f32 {
        if self.items.len() < self.k {
            f32::INFINITY
        } else {
            self.items.last().map_or(f32::INFINITY, |x| x.0)
        }
    }

    #[inline]
    fn offer(&mut self, d2: f32, i: u32) {
        let key = (d2, i);
        let less = |a: &(f32, u32), b: &(f32, u32)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
        if self.items.len() == self.k {
            match self.items.last() {
                Some(last) if less(&key, last) => {
                    self.items.pop();
                }
                _ => return,
            }
        }
        // The kept items are sorted and offers come nearly in order: the
        // key's place, after every item below it, is found from the end.
        let mut at = self.items.len();
        while at > 0 && less(&key, &self.items[at - 1]) {
            at -= 1;
        }
        self.items.insert(at, key);
        if self.items.len() == self.k {
            self.bound_sqrt = self.bound().sqrt();
        }
    }
}

impl ObsLayout {
    /// The layout for `config`.
    pub fn new(config: &ObsConfig) -> Self {
        let route = EGO_FEATURES;
        let agents = route + ROUTE_FEATURES * config.route_lookahead_m.len();
        let map = agents + AGENT_FEATURES * config.max_agents;
        let map_features = 8 + 2 * config.chunk_points.max(2);
        Self {
            config: config.clone(),
            route,
            agents,
            map,
            map_features,
            dim: map + map_features * config.map_chunks,
        }
    }

    /// The observation settings.
    pub fn config(&self) -> &ObsConfig {
        &self.config
    }

    /// `(name, offset, length)` of each block: ego, route, agents, map.
    pub fn blocks(&self) -> [(&'static str, usize, usize); 4] {
        [
            ("ego", 0, EGO_FEATURES),
            ("route", self.route, self.agents - self.route),
            ("agents", self.agents, self.map - self.agents),
            ("map", self.map, self.dim - self.map),
        ]
    }

    /// Lower and upper bound of every feature, `[dim]` each.
    pub fn bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let (p, s, a, w, z) = (
            POSITION_BOUND_M,
            SPEED_BOUND_MPS,
            ACCEL_BOUND,
            YAW_RATE_BOUND,
            SIZE_BOUND_M,
        );
        let mut lo = Vec::with_capacity(self.dim);
        let mut hi = Vec::with_capacity(self.dim);
        let mut push = |l: f32, h: f32| {
            lo.push(l);
            hi.push(h);
        };
        for (l, h) in [
            (-s, s),
            (-a, a),
            (-w, w),
            (0.0, z),
            (0.0, z),
            (-p, p),
            (-p, p),
            (0.0, 1.0),
        ] {
            push(l, h);
        }
        for _ in &self.config.route_lookahead_m {
            for (l, h) in [(-p, p), (-p, p), (0.0, 1.0)] {
                push(l, h);
            }
        }
        for _ in 0..self.config.max_agents {
            for (l, h) in [
                (0.0, 1.0),
                (-p, p),
                (-p, p),
                (-1.0, 1.0),
                (-1.0, 1.0),
                (-s, s),
                (-s, s),
                (0.0, z),
                (0.0, z),
                (0.0, 1.0),
                (0.0, 1.0),
                (0.0, 1.0),
            ] {
                push(l, h);
            }
        }
        let pts = self.config.chunk_points.max(2);
        for _ in 0..self.config.map_chunks {
            push(0.0, 1.0);
            for _ in 0..2 * pts {
                push(-p, p);
            }
            for _ in 0..7 {
                push(0.0, 1.0);
            }
        }
        (lo, hi)
    }

    /// Writes the observation of track `i` of `sim` into `out` (`[dim]`),
    /// clipped to [`ObsLayout::bounds`] given as `lo`, `hi`. An invalid
    /// agent observes all zeros.
    pub fn observe(
        &self,
        sim: &Simulator,
        chunks: &MapChunks,
        i: usize,
        (lo, hi): (&[f32], &[f32]),
        scratch: &mut ObsScratch,
        out: &mut [f32],
    ) {
        out.fill(0.0);
        let states = sim.states();
        let me = states[i];
        if !me.valid {
            return;
        }
        let (sin, cos) = me.heading.sin_cos();
        let local = |x: f32, y: f32| {
            let (dx, dy) = (x - me.x, y - me.y);
            (dx * cos + dy * sin, -dx * sin + dy * cos)
        };
        // Ego.
        let speed = signed_speed(&me);
        out[0] = speed;
        let hist = sim.history();
        if hist.len() >= 2 {
            let prev = hist[hist.len() - 2][i];
            if prev.valid {
                out[1] = (speed - signed_speed(&prev)) / DT;
                out[2] = wrap_angle(me.heading - prev.heading) / DT;
            }
        }
        out[3] = me.length;
        out[4] = me.width;
        if let Some(g) = sim.goal(i) {
            (out[5], out[6]) = local(g[0], g[1]);
            out[7] = 1.0;
        }
        // Route ahead.
        if let Some((path, s, mut hint)) = sim.route_of(i) {
            for (k, d) in self.config.route_lookahead_m.iter().enumerate() {
                let [x, y] = path.position_near(s + d, &mut hint, true);
                let o = self.route + ROUTE_FEATURES * k;
                (out[o], out[o + 1]) = local(x, y);
                out[o + 2] = 1.0;
            }
        }
        // Nearest agents.
        // As for map pieces below: a small box first, widened until it
        // holds the K nearest.
        if scratch.reach.len() < states.len() {
            scratch
                .reach
                .resize(states.len(), [AGENT_SEARCH_START_M, MAP_SEARCH_START_M]);
        }
        let r = self.config.agent_radius_m;
        let top = &mut scratch.nearest;
        let mut reach = r.min(scratch.reach[i][0]);
        loop {
            top.reset(self.config.max_agents);
            // The grid holds the current positions (rebuilt by the step's metrics).
            sim.agent_grid().for_each_in_box_xy(
                [me.x - reach, me.y - reach, me.x + reach, me.y + reach],
                |j, x, y| {
                    let d2 = (x - me.x).powi(2) + (y - me.y).powi(2);
                    if j != i && d2 <= reach * reach && d2 <= top.bound() {
                        top.offer(d2, j as u32);
                    }
                },
            );
            if top.items.len() >= self.config.max_agents || reach >= r {
                break;
            }
            reach = (2.0 * reach).min(r);
        }
        scratch.reach[i][0] =
            (top.bound_sqrt + REACH_MARGIN_M).clamp(AGENT_SEARCH_START_M.min(r), r);
        let types = &sim.scenario().tracks;
        for (k, &(_, j)) in top.items.iter().enumerate() {
            let o: &TrackState = &states[j as usize];
            let base = self.agents + AGENT_FEATURES * k;
            let f = &mut out[base..base + AGENT_FEATURES];
            f[0] = 1.0;
            (f[1], f[2]) = local(o.x, o.y);
            let (s2, c2) = (o.heading - me.heading).sin_cos();
            f[3] = c2;
            f[4] = s2;
            f[5] = o.vx * cos + o.vy * sin;
            f[6] = -o.vx * sin + o.vy * cos;
            f[7] = o.length;
            f[8] = o.width;
            match types[j as usize].object_type {
                ObjectType::Vehicle => f[9] = 1.0,
                ObjectType::Pedestrian => f[10] = 1.0,
                ObjectType::Cyclist => f[11] = 1.0,
                ObjectType::Other => {}
            }
        }
        // Nearest map pieces.
        // Search a small box first and widen it until it holds the M
        // nearest: every piece with a point within `reach` of the agent is
        // found, so once M of them lie within it they are the nearest.
        let r = self.config.map_radius_m;
        // A piece lies no nearer than its centre's distance minus its
        // reach: skip it when that is beyond the search reach or the K-th
        // nearest so far (compared squared).
        let offer = |top: &mut TopK, c: usize, [cx, cy, rc]: [f32; 3], reach: f32| {
            let far = rc + reach.min(top.bound_sqrt);
            if (cx - me.x).powi(2) + (cy - me.y).powi(2) > far * far {
                return;
            }
            let d2 = chunks.distance2(c, me.x, me.y);
            if d2 <= reach * reach {
                top.offer(d2, c as u32);
            }
        };
        if let Some(candidates) = chunks.candidates(me.x, me.y, self.config.map_chunks, r) {
            // The agent's cell lists every piece that can be among them,
            // nearest first: past the K-th distance found, none can enter.
            top.reset(self.config.map_chunks);
            for c in candidates {
                if c.bound > top.bound_sqrt || c.bound > r {
                    break;
                }
                offer(top, c.piece as usize, c.centre, r);
            }
        } else {
            let mut reach = r.min(scratch.reach[i][1]);
            loop {
                top.reset(self.config.map_chunks);
                chunks.for_each_in_box(
                    [me.x - reach, me.y - reach, me.x + reach, me.y + reach],
                    |c| offer(top, c, chunks.bound(c), reach),
                );
                if top.items.len() >= self.config.map_chunks || reach >= r {
                    break;
                }
                reach = (2.0 * reach).min(r);
            }
            scratch.reach[i][1] =
                (top.bound_sqrt + REACH_MARGIN_M).clamp(MAP_SEARCH_START_M.min(r), r);
        }
        let signals = sim.map_index().signals.get(sim.t());
        let pts = chunks.points_per_chunk();
        for (k, &(_, c)) in top.items.iter().enumerate() {
            let base = self.map + self.map_features * k;
            let f = &mut out[base..base + self.map_features];
            f[0] = 1.0;
            // Pairs of slots zipped with the points: no bounds checks.
            for (xy, q) in f[1..1 + 2 * pts]
                .chunks_exact_mut(2)
                .zip(chunks.points(c as usize))
            {
                (xy[0], xy[1]) = local(q[0], q[1]);
            }
            let t = 1 + 2 * pts;
            match chunks.kind(c as usize) {
                ChunkKind::Lane(lane) => {
                    f[t] = 1.0;
                    let state = signals.and_then(|rows| {
                        rows.binary_search_by_key(&lane, |row| row.0)
                            .ok()
                            .map(|x| rows[x].1)
                    });
                    match state {
                        Some(
                            SignalState::Stop | SignalState::ArrowStop | SignalState::FlashingStop,
                        ) => f[t + 4] = 1.0,
                        Some(
                            SignalState::Caution
                            | SignalState::ArrowCaution
                            | SignalState::FlashingCaution,
                        ) => f[t + 5] = 1.0,
                        Some(SignalState::Go | SignalState::ArrowGo) => f[t + 6] = 1.0,
                        Some(SignalState::Unknown) | None => {}
                    }
                }
                ChunkKind::RoadLine => f[t + 1] = 1.0,
                ChunkKind::RoadEdge => f[t + 2] = 1.0,
                ChunkKind::Crosswalk => f[t + 3] = 1.0,
            }
        }
        // max / min rather than clamp: no bounds check, so the loop vectorises.
        for ((v, l), h) in out.iter_mut().zip(lo).zip(hi) {
            *v = v.max(*l).min(*h);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::TopK;
    use crate::rng::Rng;

    /// The kept items are the `k` smallest `(d2, index)` offered, in
    /// order, whatever the order of offers (nearly sorted, shuffled, ties).
    #[test]
    fn top_k_keeps_the_smallest_in_order() {
        let mut rng = Rng::new(5, 1);
        for case in 0..400 {
            let k = 1 + case % 17;
            let n = (rng.next_u64() % 40) as usize;
            let mut offers: Vec<(f32, u32)> = (0..n as u32)
                .map(|i| {
                    // Few distinct values, so that ties by index occur.
                    let d2 = (rng.next_u64() % 9) as f32 * 0.5;
                    (d2, i)
                })
                .collect();
            if case % 2 == 0 {
                // Nearly in order, as the cell lists offer them.
                offers.sort_by(|a, b| a.0.total_cmp(&b.0));
                for w in 0..n.saturating_sub(1) {
                    if rng.chance(0.2) {
                        offers.swap(w, w + 1);
                    }
                }
            }
            let mut top = TopK::default();
            top.reset(k);
            for &(d2, i) in &offers {
                top.offer(d2, i);
            }
            let mut want = offers.clone();
            want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            want.truncate(k);
            assert_eq!(top.items, want, "case {case}");
            let bound = if want.len() == k {
                want[k - 1].0
            } else {
                f32::INFINITY
            };
            assert_eq!(top.bound(), bound, "case {case}");
            assert_eq!(top.bound_sqrt, bound.sqrt(), "case {case}");
        }
    }
}
