//! The metrics of one step, per agent, each with its validity.

use crate::scenario::ObjectType;

/// Metrics after one step, `[num_tracks]` each. `Option` fields are `None`
/// where the metric does not apply; the kinematic, TTC, speed-limit,
/// direction, progress and goal metrics are computed for the agents the
/// simulator drives (every controller but `log`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepMetrics {
    /// Agent valid at this step.
    pub live: Vec<bool>,
    /// Box overlaps another valid agent's box.
    pub collision: Vec<bool>,
    /// For a collision in which the agent is at fault (nuPlan's rules), the
    /// type of the agent it hit.
    pub at_fault_with: Vec<Option<ObjectType>>,
    /// A box corner is off-road.
    pub offroad: Vec<bool>,
    /// Whether `offroad` applies (valid vehicles and cyclists on a map with road edges).
    pub offroad_valid: Vec<bool>,
    /// Distance (m) from the logged position at this step.
    pub log_displacement: Vec<f32>,
    /// Whether `log_displacement` applies (agent and log valid).
    pub log_displacement_valid: Vec<bool>,
    /// Number of overlapping pairs.
    pub collision_pairs: usize,
    /// Within nuPlan's comfort bounds.
    pub comfortable: Vec<Option<bool>>,
    /// Last transition beyond the unicycle model's bounds.
    pub infeasible: Vec<Option<bool>>,
    /// Time to collision (s), infinite when none within the horizon.
    pub ttc: Vec<f32>,
    /// Speed above the lane's limit (m/s, >= 0), where the lane has one.
    pub speed_excess: Vec<Option<f32>>,
    /// Distance moved against the direction of the nearest lane in this step (m, >= 0).
    pub wrong_way_m: Vec<Option<f32>>,
    /// Progress along the agent's reference route since the start (m).
    pub progress_m: Vec<Option<f32>>,
    /// The log's progress along the same route by this step (m), where the log is valid.
    pub log_progress_m: Vec<Option<f32>>,
    /// Distance to the agent's goal (m): its configured goal, else its last logged position.
    pub goal_distance: Vec<Option<f32>>,
}

impl StepMetrics {
    /// Empties every field and sizes them for `n` agents with "not applicable" values.
    pub fn reset(&mut self, n: usize) {
        self.live.clear();
        self.live.resize(n, false);
        self.collision.clear();
        self.at_fault_with.clear();
        self.at_fault_with.resize(n, None);
        self.offroad.clear();
        self.offroad_valid.clear();
        self.log_displacement.clear();
        self.log_displacement_valid.clear();
        self.collision_pairs = 0;
        for v in [&mut self.comfortable, &mut self.infeasible] {
            v.clear();
            v.resize(n, None);
        }
        self.ttc.clear();
        self.ttc.resize(n, f32::INFINITY);
        for v in [
            &mut self.speed_excess,
            &mut self.wrong_way_m,
            &mut self.progress_m,
            &mut self.log_progress_m,
            &mut self.goal_distance,
        ] {
            v.clear();
            v.resize(n, None);
        }
    }
}
