//! The metrics of one step ([`crate::metrics::StepMetrics`]), computed after the agents
//! move.

use super::config::{Controller, MetricSet};
use super::reference::Reference;
use super::simulator::Simulator;
use crate::geometry::norm;
use crate::metrics::{
    TtcBounds, classify, collision_flags, motion, offroad_flags, time_to_collision,
};
use crate::scenario::{ObjectType, TrackState};

impl Simulator {
    /// This step's metrics of every agent ([`crate::metrics::StepMetrics`]): collisions and
    /// who is at fault, off-road, displacement from the log, comfort and
    /// feasibility, time to collision, speeding, wrong-way driving,
    /// progress along the reference and distance to the goal.
    pub(super) fn compute_metrics(&mut self) {
        let n = self.states.len();
        // After the start, this step's metrics go to the history (in a
        // recycled buffer); at the start they are kept apart.
        let keep = self.t > self.start && self.config.keep_metrics_history;
        let mut m = if keep {
            self.spare_metrics.pop().unwrap_or_default()
        } else {
            std::mem::take(&mut self.metrics)
        };
        m.reset(n);
        self.rebuild_grid();
        m.collision_pairs =
            collision_flags(&self.states, &self.grid, &mut m.collision, &mut self.pairs);
        for &(i, j) in &self.pairs {
            for (a, b) in [(i, j), (j, i)] {
                if m.at_fault_with[a].is_none() && classify(&self.states[a], &self.states[b]).1 {
                    m.at_fault_with[a] = Some(self.types[b]);
                }
            }
        }
        offroad_flags(
            &self.states,
            &self.types,
            &self.map.edges,
            &mut self.offroad,
            &mut self.scratch_off,
        );
        for &(o, v) in &self.scratch_off {
            m.offroad.push(o);
            m.offroad_valid.push(v);
        }
        let ttc_bounds = TtcBounds::of(&self.states);
        let hist = self.history.len();
        let full = self.config.metrics == MetricSet::Full;
        for (i, s) in self.states.iter().enumerate() {
            m.live[i] = s.valid;
            let track = &self.scenario.tracks[i];
            let log = track.states.get(self.t).copied().unwrap_or_default();
            let valid = s.valid && log.valid;
            m.log_displacement_valid.push(valid);
            m.log_displacement.push(if valid {
                norm(s.x - log.x, s.y - log.y)
            } else {
                0.0
            });
            if !s.valid || self.controllers[i] == Controller::Log {
                continue;
            }
            let vehicle_like = matches!(self.types[i], ObjectType::Vehicle | ObjectType::Cyclist);
            if full && vehicle_like && hist >= 2 {
                let mut window = [TrackState::default(); 4];
                let from = hist.saturating_sub(4);
                for (w, h) in window.iter_mut().zip(&self.history[from..]) {
                    *w = h[i];
                }
                let window = &window[..hist - from];
                let mo = motion(window);
                m.comfortable[i] = mo.comfortable(&self.config.comfort);
                m.infeasible[i] = mo.infeasible();
            }
            if full && vehicle_like {
                m.ttc[i] = time_to_collision(i, &self.states, &self.grid, &ttc_bounds);
            }
            if full && vehicle_like && !self.map.lanes.is_empty() {
                // IDM agents drive along lanes: their route gives the lane
                // and its direction; others are matched to the map.
                let (lane, dir) = match &self.idm[i] {
                    Some(a) => (
                        a.route.span_at(a.s).map(|sp| sp.lane),
                        Some(a.route.path.segment_direction(a.segment())),
                    ),
                    None => self.map.lanes.lane_context(s.x, s.y, s.heading),
                };
                let limit = lane.map(|l| self.map.lanes.lanes[l].speed_limit);
                if let Some(limit) = limit.filter(|&l| l > 0.0) {
                    m.speed_excess[i] = Some((norm(s.vx, s.vy) - limit).max(0.0));
                }
                if hist >= 2 {
                    let prev = self.history[hist - 2][i];
                    if prev.valid
                        && let Some(dir) = dir
                    {
                        let along = (s.x - prev.x) * dir[0] + (s.y - prev.y) * dir[1];
                        m.wrong_way_m[i] = Some((-along).max(0.0));
                    }
                }
            }
            if let Some(r) = &mut self.reference[i] {
                // An IDM agent's reference is its own route: its arc length is known.
                let progress = match &self.idm[i] {
                    Some(a) => a.s,
                    None => Reference::advance(&r.path, &mut r.last, s.x, s.y, norm(s.vx, s.vy)),
                };
                m.progress_m[i] = Some(progress - r.s0);
                m.log_progress_m[i] = r
                    .log_s
                    .get(self.t - r.t0)
                    .copied()
                    .flatten()
                    .map(|s| s - r.s0);
            }
            let goal = self.goal_xy[i];
            m.goal_distance[i] = goal.map(|g| norm(s.x - g[0], s.y - g[1]));
        }
        if keep {
            self.metrics_history.push(m);
        } else {
            self.metrics = m;
        }
    }
}
