//! A whole closed-loop rollout drawn frame by frame into a GIF: the SDC on
//! one of the simulator's own controllers, everyone else on the background
//! (log, IDM, or a policy such as MDG).

use std::path::Path;
use std::sync::Arc;

use super::{RenderConfig, render, write_gif};
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::sim::{BackgroundMode, Controller, Policy, Selector, SimConfig, Simulator};

/// Settings of [`render_rollout`].
#[derive(Clone, Debug, PartialEq)]
pub struct RolloutOptions {
    /// What drives the SDC: a controller that needs no input
    /// ([`Controller::is_builtin`]).
    pub sdc: Controller,
    /// What drives everyone else.
    pub background: BackgroundMode,
    /// Steps to run; `None` runs to the end of the log.
    pub horizon: Option<usize>,
    /// Frame size and view.
    pub render: RenderConfig,
    /// Frames per second of the GIF, 1 to [`RolloutOptions::MAX_FPS`].
    pub fps: u32,
}

impl RolloutOptions {
    /// The highest frame rate a GIF's centisecond delays can show.
    pub const MAX_FPS: u32 = 100;
}

impl Default for RolloutOptions {
    fn default() -> Self {
        Self {
            sdc: Controller::Idm,
            background: BackgroundMode::Idm,
            horizon: None,
            render: RenderConfig::default(),
            fps: 10,
        }
    }
}

/// Runs `scenario` closed loop with `opts` and writes every step's frame
/// (the first included) to the GIF at `path`; returns the number of
/// frames. A [`BackgroundMode::Policy`] background needs `policy`. Settings
/// are checked before anything runs.
pub fn render_rollout(
    scenario: Arc<Scenario>,
    opts: &RolloutOptions,
    mut policy: Option<&mut dyn Policy>,
    path: &Path,
) -> Result<usize> {
    if !opts.sdc.is_builtin() {
        return Err(Error::Config(format!(
            "the SDC of a rendered rollout needs a controller of its own (log, idm, constant_velocity or static), got {}",
            opts.sdc.name()
        )));
    }
    if opts.fps == 0 || opts.fps > RolloutOptions::MAX_FPS {
        return Err(Error::Config(format!(
            "fps must be between 1 and {}, got {}",
            RolloutOptions::MAX_FPS,
            opts.fps
        )));
    }
    if opts.background == BackgroundMode::Policy && policy.is_none() {
        return Err(Error::Config(
            "a policy background needs the policy that drives it (an MDGTraffic)".into(),
        ));
    }
    let config = SimConfig {
        controlled: if scenario.sdc_track_index.is_some() {
            vec![Selector::Sdc]
        } else {
            vec![]
        },
        controller: opts.sdc,
        background: opts.background,
        horizon: opts.horizon,
        ..Default::default()
    };
    let mut sim = Simulator::new(scenario, config)?;
    let mut frames = vec![render(&sim, &opts.render)?];
    while !sim.done() {
        let p: Option<&mut dyn Policy> = match policy {
            Some(ref mut p) => Some(&mut **p),
            None => None,
        };
        sim.step(&[], &[], p)?;
        frames.push(render(&sim, &opts.render)?);
    }
    write_gif(path, &frames, (100 / opts.fps) as u16)?;
    Ok(frames.len())
}
