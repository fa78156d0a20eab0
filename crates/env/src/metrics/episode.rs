//! Per-episode summaries of the per-step metrics, and nuPlan's closed-loop
//! score (CLS).
//!
//! CLS = (product of multipliers) x (5 progress + 5 TTC + 4 speed limit +
//! 2 comfort) / 16, with multipliers: no at-fault collision (0 with a
//! vehicle, cyclist or pedestrian, 0.5 with another object, else 1),
//! drivable-area compliance (0 if ever off-road), driving-direction
//! compliance (1 / 0.5 / 0 when the most it drove against the lane direction
//! within any 1 s is at most 2 m / at most 6 m / more) and making progress
//! (progress ratio >= 0.2). Progress is the ratio of the agent's progress
//! along its reference route to the log's, 1 when the log moves less than
//! 5 m. TTC scores 1 when the TTC never fell below 0.95 s. The speed-limit
//! score is `max(0, 1 - sum(overspeed dt) / (2.23 m/s x duration))`.
//! Comfort scores 1 when every step is within nuPlan's bounds.

use super::step::StepMetrics;
use super::ttc::TTC_BOUND_S;
use crate::dynamics::DT;
use crate::scenario::ObjectType;

/// nuPlan's overspeed normaliser (m/s).
pub const MAX_OVERSPEED_MPS: f32 = 2.23;
/// Steps in the driving-direction window (1 s).
pub const DIRECTION_WINDOW_STEPS: usize = 10;

/// One agent's episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentSummary {
    /// Steps at which the agent was live.
    pub steps: usize,
    /// Collided at any step.
    pub collided: bool,
    /// Type of the first agent it collided with while at fault.
    pub at_fault_with: Option<ObjectType>,
    /// Off-road at any step.
    pub offroad: bool,
    /// Mean displacement from the log over steps where both are valid (m).
    pub ade: Option<f32>,
    /// Displacement from the log at the last step where both are valid (m).
    pub fde: Option<f32>,
    /// Share of transitions beyond the unicycle model's bounds.
    pub infeasible_rate: Option<f32>,
    /// Most distance driven against the lane direction within any 1 s (m).
    pub max_wrong_way_1s: f32,
    /// Progress along its reference route (m).
    pub progress_m: Option<f32>,
    /// The log's progress along the same route (m).
    pub log_progress_m: Option<f32>,
    /// Reached its goal at some step.
    pub goal_reached: bool,
    /// Smallest time to collision (s).
    pub min_ttc: f32,
    /// Every step within nuPlan's comfort bounds.
    pub comfortable: bool,
    /// nuPlan's speed-limit compliance score in [0, 1].
    pub speed_limit_score: f32,
}

impl AgentSummary {
    /// Summarises agent `i` over `steps` (the metrics after each step).
    pub fn new(i: usize, steps: &[StepMetrics], goal_radius: f32) -> Self {
        let mut s = AgentSummary {
            min_ttc: f32::INFINITY,
            comfortable: true,
            ..Default::default()
        };
        let (mut disp, mut ndisp, mut infeasible, mut ninf) = (0.0f32, 0usize, 0usize, 0usize);
        let mut overspeed = 0.0f32;
        let mut window: Vec<f32> = Vec::new();
        for m in steps {
            if !m.live[i] {
                continue;
            }
            s.steps += 1;
            s.collided |= m.collision[i];
            if s.at_fault_with.is_none() {
                s.at_fault_with = m.at_fault_with[i];
            }
            s.offroad |= m.offroad_valid[i] && m.offroad[i];
            if m.log_displacement_valid[i] {
                disp += m.log_displacement[i];
                ndisp += 1;
                s.fde = Some(m.log_displacement[i]);
            }
            if let Some(inf) = m.infeasible[i] {
                ninf += 1;
                infeasible += usize::from(inf);
            }
            if let Some(c) = m.comfortable[i] {
                s.comfortable &= c;
            }
            if let Some(w) = m.wrong_way_m[i] {
                window.push(w);
                if window.len() > DIRECTION_WINDOW_STEPS {
                    window.remove(0);
                }
                s.max_wrong_way_1s = s.max_wrong_way_1s.max(window.iter().sum());
            }
            if let Some(p) = m.progress_m[i] {
                s.progress_m = Some(p);
            }
            if let Some(p) = m.log_progress_m[i] {
                s.log_progress_m = Some(p);
            }
            if let Some(d) = m.goal_distance[i] {
                s.goal_reached |= d <= goal_radius;
            }
            s.min_ttc = s.min_ttc.min(m.ttc[i]);
            overspeed += m.speed_excess[i].unwrap_or(0.0) * DT;
        }
        s.ade = (ndisp > 0).then(|| disp / ndisp as f32);
        s.infeasible_rate = (ninf > 0).then(|| infeasible as f32 / ninf as f32);
        let duration = s.steps as f32 * DT;
        s.speed_limit_score = if duration > 0.0 {
            (1.0 - overspeed / (MAX_OVERSPEED_MPS * duration)).max(0.0)
        } else {
            1.0
        };
        s
    }

    /// nuPlan's progress ratio in [0, 1].
    pub fn progress_ratio(&self) -> f32 {
        match (self.progress_m, self.log_progress_m) {
            (_, Some(log)) if log < 5.0 => 1.0,
            (Some(p), Some(log)) => (p / log).clamp(0.0, 1.0),
            _ => 1.0,
        }
    }

    /// Driving-direction compliance: 1, 0.5 or 0.
    pub fn direction_compliance(&self) -> f32 {
        if self.max_wrong_way_1s <= 2.0 {
            1.0
        } else if self.max_wrong_way_1s <= 6.0 {
            0.5
        } else {
            0.0
        }
    }

    /// nuPlan's closed-loop score in [0, 1] (see the module docs).
    pub fn closed_loop_score(&self) -> f32 {
        let collision = match self.at_fault_with {
            Some(ObjectType::Other) => 0.5,
            Some(_) => 0.0,
            None => 1.0,
        };
        let drivable = if self.offroad { 0.0 } else { 1.0 };
        let progress = self.progress_ratio();
        let making_progress = if progress >= 0.2 { 1.0 } else { 0.0 };
        let multipliers = collision * drivable * self.direction_compliance() * making_progress;
        let ttc = if self.min_ttc >= TTC_BOUND_S {
            1.0
        } else {
            0.0
        };
        let comfort = if self.comfortable { 1.0 } else { 0.0 };
        multipliers * (5.0 * progress + 5.0 * ttc + 4.0 * self.speed_limit_score + 2.0 * comfort)
            / 16.0
    }
}
