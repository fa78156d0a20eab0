//! Aggregates of benchmark rows per (planner, background): means over
//! scenarios with a 95 % confidence interval of the CLS, the ego's rates per
//! scenario and the background's per vehicle agent-step.

use super::runner::ScenarioRow;

/// One (planner, background) over a scenario set.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Planner name.
    pub planner: String,
    /// Background name.
    pub background: String,
    /// Ego episodes scored.
    pub scenarios: usize,
    /// Mean CLS.
    pub cls: f64,
    /// Half width of the 95 % confidence interval of the mean CLS
    /// (1.96 sample standard deviations over the square root of the count).
    pub cls_ci95: f64,
    /// Mean of each component.
    pub no_at_fault_collisions: f64,
    /// Mean drivable-area compliance.
    pub drivable_area_compliance: f64,
    /// Mean driving-direction compliance.
    pub driving_direction_compliance: f64,
    /// Mean making-progress.
    pub ego_is_making_progress: f64,
    /// Mean progress ratio.
    pub ego_progress_along_expert_route: f64,
    /// Mean TTC within bound.
    pub time_to_collision_within_bound: f64,
    /// Mean speed-limit compliance.
    pub speed_limit_compliance: f64,
    /// Mean comfort.
    pub ego_is_comfortable: f64,
    /// Share of episodes where the ego collided.
    pub ego_collision_rate: f64,
    /// Share with an at-fault collision.
    pub ego_at_fault_collision_rate: f64,
    /// Share where the ego left the drivable area.
    pub ego_offroad_rate: f64,
    /// Mean progress ratio (the same as its component; kept under the
    /// name tables use).
    pub progress: f64,
    /// Mean ADE of the ego to the expert (m).
    pub ade: f64,
    /// Background vehicle agent-steps in collision, as a fraction.
    pub background_collision_rate: f64,
    /// Background vehicle agent-steps off-road, as a fraction.
    pub background_offroad_rate: f64,
    /// Agent-steps simulated.
    pub agent_steps: u64,
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Aggregates `rows` per (planner, background), in order of first appearance.
pub fn summarise(rows: &[ScenarioRow]) -> Vec<Summary> {
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !keys.contains(&(r.planner.as_str(), r.background.as_str())) {
            keys.push((&r.planner, &r.background));
        }
    }
    keys.into_iter()
        .map(|(p, b)| {
            let g: Vec<&ScenarioRow> = rows
                .iter()
                .filter(|r| r.planner == p && r.background == b)
                .collect();
            let col =
                |f: fn(&ScenarioRow) -> f64| mean(&g.iter().map(|r| f(r)).collect::<Vec<_>>());
            let cls: Vec<f64> = g.iter().map(|r| f64::from(r.cls)).collect();
            let m = mean(&cls);
            let n = cls.len();
            let ci = if n < 2 {
                0.0
            } else {
                let var = cls.iter().map(|c| (c - m).powi(2)).sum::<f64>() / (n - 1) as f64;
                1.96 * (var / n as f64).sqrt()
            };
            let ades: Vec<f64> = g.iter().filter_map(|r| r.ade_m.map(f64::from)).collect();
            let sum = |f: fn(&ScenarioRow) -> u64| g.iter().map(|r| f(r)).sum::<u64>();
            Summary {
                planner: p.to_string(),
                background: b.to_string(),
                scenarios: n,
                cls: m,
                cls_ci95: ci,
                no_at_fault_collisions: col(|r| f64::from(r.components.no_at_fault_collisions)),
                drivable_area_compliance: col(|r| f64::from(r.components.drivable_area_compliance)),
                driving_direction_compliance: col(|r| {
                    f64::from(r.components.driving_direction_compliance)
                }),
                ego_is_making_progress: col(|r| f64::from(r.components.ego_is_making_progress)),
                ego_progress_along_expert_route: col(|r| {
                    f64::from(r.components.ego_progress_along_expert_route)
                }),
                time_to_collision_within_bound: col(|r| {
                    f64::from(r.components.time_to_collision_within_bound)
                }),
                speed_limit_compliance: col(|r| f64::from(r.components.speed_limit_compliance)),
                ego_is_comfortable: col(|r| f64::from(r.components.ego_is_comfortable)),
                ego_collision_rate: col(|r| f64::from(u8::from(r.ego_collision))),
                ego_at_fault_collision_rate: col(|r| f64::from(u8::from(r.ego_at_fault_collision))),
                ego_offroad_rate: col(|r| f64::from(u8::from(r.ego_offroad))),
                progress: col(|r| f64::from(r.components.ego_progress_along_expert_route)),
                ade: mean(&ades),
                background_collision_rate: ratio(
                    sum(|r| r.background_collisions),
                    sum(|r| r.background_agent_steps),
                ),
                background_offroad_rate: ratio(
                    sum(|r| r.background_offroad),
                    sum(|r| r.background_offroad_steps),
                ),
                agent_steps: sum(|r| r.agent_steps),
            }
        })
        .collect()
}
