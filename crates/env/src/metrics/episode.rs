//! Per-episode summaries of the per-step metrics, for every agent the
//! simulator drives (what RL infos and rewards read). nuPlan's closed-loop
//! score of an ego, by nuPlan's own rules, is [`super::nuplan`]'s.

use super::nuplan::score::MAX_OVERSPEED_MPS;
use super::step::StepMetrics;
use crate::dynamics::DT;
use crate::scenario::ObjectType;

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
}
