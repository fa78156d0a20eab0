//! How an agent starts: an IDM agent gets its route (to its goal, else
//! its log map-matched onto the lanes), a driven agent its reference
//! route for progress; both are cached per start step, since they depend
//! only on the scenario, the controller and that step, and reused across
//! resets.

use super::config::Controller;
use super::reference::Reference;
use super::simulator::Simulator;
use crate::error::{Error, Result};
use crate::idm::IdmAgent;
use crate::lanes::Route;

impl Simulator {
    /// Starts track `i` at step `t`: an IDM agent gets its route (cached).
    pub(super) fn start_agent(&mut self, i: usize, t: usize) -> Result<()> {
        if self.controllers[i] != Controller::Idm {
            return Ok(());
        }
        let track = &self.scenario.tracks[i];
        let st = &track.states[t];
        let goal = self
            .config
            .goals
            .iter()
            .find(|g| g.0 == track.id)
            .map(|g| g.1);
        // Routes, and where an agent starts on its route, depend only on the
        // scenario and the start step: reuse the agent as first built, with
        // the parameters of now (`IdmAgent::new` only stores them).
        if let Some((_, fresh)) = self.start_cache[i].iter().find(|c| c.0 == t) {
            let mut agent = fresh.clone();
            agent.params = self.idm_params(track.id);
            self.idm[i] = Some(agent);
            return Ok(());
        }
        let route = match goal {
            Some(g) => {
                Route::to_goal(&self.map.lanes, st.x, st.y, st.heading, g).ok_or_else(|| {
                    Error::CannotRoute {
                        scenario: self.scenario.scenario_id.clone(),
                        detail: format!("no lane route from track {} to its goal {g:?}", track.id),
                    }
                })?
            }
            None => {
                Route::map_matched(&self.map.lanes, track, t).ok_or_else(|| Error::CannotRoute {
                    scenario: self.scenario.scenario_id.clone(),
                    detail: format!("track {} has no valid state to route from", track.id),
                })?
            }
        };
        // Computed now so that the cached copy carries it into every episode.
        route.crosswalk_ranges(&self.map.crosswalks);
        let agent = IdmAgent::new(route, st, self.idm_params(track.id));
        self.start_cache[i].push((t, agent.clone()));
        self.idm[i] = Some(agent);
        Ok(())
    }

    /// IDM parameters of the track with id `id`.
    pub(super) fn idm_params(&self, id: i64) -> crate::idm::IdmParams {
        self.config
            .idm_overrides
            .iter()
            .find(|o| o.0 == id)
            .map_or_else(|| self.config.idm.clone(), |o| o.1.clone())
    }

    /// Reference route of a driven agent: its IDM route, else its log
    /// map-matched from `t` (its logged positions where no lane matches).
    pub(super) fn set_reference(&mut self, i: usize, t: usize) {
        // Like routes, references depend only on the scenario, the agent's
        // controller and the start step: reuse them across resets.
        if let Some((_, r)) = self.reference_cache[i].iter().find(|c| c.0 == t) {
            self.reference[i] = r.clone();
            return;
        }
        let track = &self.scenario.tracks[i];
        let route = match &self.idm[i] {
            Some(a) => Some(a.route.clone()),
            None if self.map.lanes.is_empty() => Route::from_log(track, t),
            None => Route::map_matched(&self.map.lanes, track, t),
        };
        self.reference[i] = route.map(|r| Reference::new(r, track, t));
        self.reference_cache[i].push((t, self.reference[i].clone()));
    }
}
