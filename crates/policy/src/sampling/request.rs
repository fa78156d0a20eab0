//! A whole sampling request by track ids, as the Python layer and scripts
//! make one: a named schedule (agents ordered by track id, or custom
//! masks), samples and seed, and optional guidance of some tracks toward
//! goals or by an objective. [`SampleRequest::run`] checks it all before
//! sampling and returns the trajectories with the track id of each row.

use mdgsim_env::scenario::Scenario;

use super::guidance::{GoalReaching, Guidance, Objective};
use super::sampler::{
    SampleOptions, Trajectories, named_schedule, rows_in_order, target_rows, trajectories,
};
use crate::config::limits::SAMPLES;
use crate::data::scene::SceneTensors;
use crate::error::{Error, Result};
use crate::model::mdg::Mdg;

/// What to sample from one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRequest {
    /// Schedule name (`one_step`, `time`, `agents`, `custom`).
    pub schedule: String,
    /// Denoising steps of the `time` and `agents` schedules.
    pub steps: usize,
    /// Joint samples, 1 to [`SAMPLES`].
    pub num_samples: usize,
    /// Seed of the noise.
    pub seed: u64,
    /// Track ids in the order the `agents` schedule fixes them (the rest
    /// follow in row order).
    pub order: Option<Vec<i64>>,
    /// Masks `[L + 1][N * T_a]` of a `custom` schedule.
    pub masks: Option<Vec<Vec<u8>>>,
    /// Track ids to guide (with `goals`, or with the objective given to
    /// [`SampleRequest::run`]).
    pub targets: Option<Vec<i64>>,
    /// One goal per target, `[x, y]` (scenario frame, m), reached at the
    /// end of the horizon.
    pub goals: Option<Vec<[f32; 2]>>,
    /// Guidance alpha, in `(0, 1]`.
    pub alpha: f32,
    /// Keep the guided agents' boxes apart from their neighbours'
    /// ([`crate::sampling::separation`]).
    pub keep_apart: bool,
}

impl Default for SampleRequest {
    fn default() -> Self {
        Self {
            schedule: "one_step".into(),
            steps: 1,
            num_samples: 1,
            seed: 0,
            order: None,
            masks: None,
            targets: None,
            goals: None,
            alpha: 0.8,
            keep_apart: true,
        }
    }
}

/// The trajectories of a request and the track id of each row.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSample {
    /// `[S, rows, T, 3]` poses.
    pub trajectories: Trajectories,
    /// The track id of each row, `[rows]`.
    pub track_ids: Vec<i64>,
}

impl SampleRequest {
    /// Checks what needs no scene: the sample count, the goals (finite,
    /// one per target unless an objective moves the targets) and alpha.
    pub fn check(&self, with_objective: bool) -> Result<()> {
        if self.num_samples == 0 || self.num_samples > SAMPLES {
            return Err(Error::Config(format!(
                "num_samples must be between 1 and {SAMPLES}, got {}",
                self.num_samples
            )));
        }
        if let Some(g) = self
            .goals
            .iter()
            .flatten()
            .find(|g| !g.iter().all(|v| v.is_finite()))
        {
            return Err(Error::Config(format!("goals must be finite, got {g:?}")));
        }
        if let Some(targets) = &self.targets {
            if !with_objective && self.goals.as_ref().map(Vec::len) != Some(targets.len()) {
                return Err(Error::Config(
                    "guidance needs one goal per target, or an objective".into(),
                ));
            }
            if !(self.alpha > 0.0 && self.alpha <= 1.0) {
                return Err(Error::Config(format!(
                    "guidance_alpha must be in (0, 1], got {}",
                    self.alpha
                )));
            }
        }
        Ok(())
    }

    /// Samples `tensors` (the scene of `scenario` at some step): the rows'
    /// track ids resolve `order` and `targets`; targets are guided by
    /// `objective` when given, else toward `goals`.
    pub fn run(
        &self,
        model: &Mdg,
        scenario: &Scenario,
        tensors: &SceneTensors,
        objective: Option<&mut dyn Objective>,
    ) -> Result<SceneSample> {
        self.check(objective.is_some())?;
        let c = &model.config;
        let rows: Vec<usize> = tensors.agents.iter().flatten().copied().collect();
        let track_ids: Vec<i64> = rows.iter().map(|&i| scenario.tracks[i].id).collect();
        let order = self
            .order
            .as_ref()
            .map(|want| rows_in_order(&track_ids, want, c.agents))
            .transpose()?;
        let guided = self
            .targets
            .as_ref()
            .map(|t| target_rows(&track_ids, t))
            .transpose()?;
        let schedule = named_schedule(c, &self.schedule, self.steps, order, self.masks.clone())?;
        let opts = SampleOptions::new(schedule, self.num_samples, self.seed)?;
        let trajectories = match guided {
            None => trajectories(model, tensors, &opts, None)?,
            Some(rows) => {
                let mut goal_reaching = GoalReaching {
                    goals: self.goals.clone().unwrap_or_default(),
                };
                let objective: &mut dyn Objective = match objective {
                    Some(o) => o,
                    None => &mut goal_reaching,
                };
                let mut g = Guidance {
                    rows,
                    alpha: self.alpha,
                    objective,
                    keep_apart: self.keep_apart,
                };
                trajectories(model, tensors, &opts, Some(&mut g))?
            }
        };
        Ok(SceneSample {
            trajectories,
            track_ids,
        })
    }
}
