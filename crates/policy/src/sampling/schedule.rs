//! Inference mask schedules `m_L, ..., m_0`: start from noise under a fully
//! noised mask (every level K) and end clean (every level 0). At each step
//! the denoiser predicts clean actions from `z_l` under `m_l`, which are
//! re-noised to `m_(l-1)` (see [`crate::NoiseSchedule::renoise`]).
//!
//! - one-step: `[K..., 0...]` (L = 1);
//! - along time: an L-step diagonal; at stage `j` of `L`, action step `t`
//!   has level `ceil(K (1 - clamp((j / L - s_t) / w, 0, 1)))` with window
//!   `w = 1 / L` and start `s_t = (1 - w) t / (T_a - 1)`: levels fall step by
//!   step over the traversed action steps, the same for every agent, never
//!   rising between stages and never falling with time within a stage;
//! - along agents: a chosen order of agents is fixed one group at a time
//!   (L groups), levels constant over an agent's steps;
//! - user-given: any list of masks that starts fully noised, ends clean and
//!   never raises a level.

use mdgsim_env::names::{Named, parse};

use crate::config::limits::SCHEDULE_STEPS;
use crate::error::{Error, Result};
use crate::model::masks::Mask;

/// The named kinds of schedule ([`crate::sampling::named_schedule`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleKind {
    /// [`Schedule::one_step`].
    OneStep,
    /// [`Schedule::along_time`].
    Time,
    /// [`Schedule::along_agents`].
    Agents,
    /// [`Schedule::custom`], from masks.
    Custom,
}

impl Named for ScheduleKind {
    const WHAT: &'static str = "schedule";
    const NAMES: &'static [(&'static str, Self)] = &[
        ("one_step", ScheduleKind::OneStep),
        ("time", ScheduleKind::Time),
        ("agents", ScheduleKind::Agents),
        ("custom", ScheduleKind::Custom),
    ];
}

impl ScheduleKind {
    /// The kinds a closed-loop controller replans with (no masks given).
    pub const CLOSED_LOOP: [ScheduleKind; 3] = [
        ScheduleKind::OneStep,
        ScheduleKind::Time,
        ScheduleKind::Agents,
    ];

    /// The name (`one_step`, `time`, `agents`, `custom`).
    pub fn name(self) -> &'static str {
        mdgsim_env::names::name_of(self)
    }
}

impl std::str::FromStr for ScheduleKind {
    type Err = Error;
    fn from_str(name: &str) -> Result<Self> {
        Ok(parse(name)?)
    }
}

fn check_steps(what: &str, l: usize) -> Result<()> {
    if l > SCHEDULE_STEPS {
        return Err(Error::Schedule(format!(
            "{what} has {l} steps, over the limit of {SCHEDULE_STEPS}"
        )));
    }
    Ok(())
}

/// A validated schedule of masks, first `m_L` (all K), last `m_0` (all 0).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schedule {
    masks: Vec<Mask>,
}

impl Schedule {
    /// One denoising step.
    pub fn one_step(agents: usize, steps: usize, levels: u8) -> Self {
        Self {
            masks: vec![
                Mask::filled(agents, steps, levels),
                Mask::filled(agents, steps, 0),
            ],
        }
    }

    /// `l` denoising steps along time (see the module docs).
    pub fn along_time(agents: usize, steps: usize, levels: u8, l: usize) -> Result<Self> {
        check_steps("along_time", l)?;
        if l == 0 {
            return Err(Error::Schedule("along_time needs at least one step".into()));
        }
        let w = 1.0 / l as f64;
        let masks = (0..=l)
            .map(|j| {
                let p = j as f64 / l as f64;
                let mut m = Mask::filled(agents, steps, 0);
                for t in 0..steps {
                    let s = if steps > 1 {
                        (1.0 - w) * t as f64 / (steps - 1) as f64
                    } else {
                        0.0
                    };
                    let done = ((p - s) / w).clamp(0.0, 1.0);
                    // Rounding guards against 1 - 1e-16 staying above level 0.
                    let level = (levels as f64 * (1.0 - done) - 1e-9).ceil().max(0.0) as u8;
                    for i in 0..agents {
                        m.levels[i * steps + t] = level;
                    }
                }
                m
            })
            .collect();
        Self::custom(masks, levels)
    }

    /// `l` denoising steps along agents: `order` (a permutation of
    /// `0..agents`, e.g. nearest the SDC first) is cut into `l` groups of
    /// near-equal size, fixed one group per step.
    pub fn along_agents(order: &[usize], steps: usize, levels: u8, l: usize) -> Result<Self> {
        let agents = order.len();
        let mut seen = vec![false; agents];
        for &i in order {
            if i >= agents || std::mem::replace(&mut seen[i], true) {
                return Err(Error::Schedule(format!(
                    "agent order must be a permutation of 0..{agents}, got {order:?}"
                )));
            }
        }
        if l == 0 || l > agents.max(1) {
            return Err(Error::Schedule(format!(
                "along_agents needs 1 to {agents} steps, got {l}"
            )));
        }
        let masks = (0..=l)
            .map(|j| {
                let mut m = Mask::filled(agents, steps, levels);
                // Groups 0..j are fixed: the first round(j * N / L) agents of the order.
                let fixed = (j * agents + l / 2) / l;
                for &i in &order[..fixed.min(agents)] {
                    for t in 0..steps {
                        m.levels[i * steps + t] = 0;
                    }
                }
                m
            })
            .collect();
        Self::custom(masks, levels)
    }

    /// A user-given schedule, checked: at least two masks of one shape,
    /// levels at most `levels`, the first all `levels`, the last all 0, and
    /// no level rising from one mask to the next. Errors name the mask.
    pub fn custom(masks: Vec<Mask>, levels: u8) -> Result<Self> {
        let Some(first) = masks.first() else {
            return Err(Error::Schedule(
                "a schedule needs at least two masks".into(),
            ));
        };
        if masks.len() < 2 {
            return Err(Error::Schedule(
                "a schedule needs at least two masks".into(),
            ));
        }
        check_steps("a custom schedule", masks.len() - 1)?;
        let (n, t) = (first.agents, first.steps);
        for (k, m) in masks.iter().enumerate() {
            if m.agents != n || m.steps != t || m.levels.len() != n * t {
                return Err(Error::Schedule(format!(
                    "mask {k} is {}x{} ({} levels), expected {n}x{t}",
                    m.agents,
                    m.steps,
                    m.levels.len()
                )));
            }
            if let Some(&l) = m.levels.iter().find(|&&l| l > levels) {
                return Err(Error::Schedule(format!(
                    "mask {k} holds level {l} above K = {levels}"
                )));
            }
            if k > 0
                && m.levels
                    .iter()
                    .zip(&masks[k - 1].levels)
                    .any(|(a, b)| a > b)
            {
                return Err(Error::Schedule(format!(
                    "mask {k} raises a level of mask {}",
                    k - 1
                )));
            }
        }
        if first.levels.iter().any(|&l| l != levels) {
            return Err(Error::Schedule(
                "the first mask must be fully noised (every level K)".into(),
            ));
        }
        if masks
            .last()
            .is_some_and(|m| m.levels.iter().any(|&l| l != 0))
        {
            return Err(Error::Schedule(
                "the last mask must be clean (every level 0)".into(),
            ));
        }
        Ok(Self { masks })
    }

    /// The masks, `m_L` first.
    pub fn masks(&self) -> &[Mask] {
        &self.masks
    }

    /// Denoising steps L.
    pub fn steps(&self) -> usize {
        self.masks.len() - 1
    }
}
