//! [`Reference`]: a driven agent's reference route for the progress
//! metrics (its IDM route, else its log matched to the map), with the arc
//! lengths of its logged positions, fixed by the log and computed once.

use crate::dynamics::DT;
use crate::geometry::{Path, norm};
use crate::lanes::Route;
use crate::scenario::Track;

/// A driven agent's reference route for the progress metric.
#[derive(Clone, Debug)]
pub(crate) struct Reference {
    pub(super) path: Path,
    pub(super) s0: f32,
    /// Last arc length of the agent and its path segment 2 m before it.
    pub(super) last: (f32, usize),
    /// Step the reference starts at.
    pub(super) t0: usize,
    /// Arc length of the agent's logged position at each step from `t0`
    /// (`None` where the log is invalid): fixed by the log, so computed once.
    pub(super) log_s: Vec<Option<f32>>,
}

impl Reference {
    /// Projects near the previous arc length: from 2 m before to 2 m plus
    /// three steps at `speed` (m/s) after it, more than the point moves in
    /// one step of 0.1 s.
    pub(super) fn advance(path: &Path, last: &mut (f32, usize), x: f32, y: f32, speed: f32) -> f32 {
        let lo = path.segment_near(last.0 - 2.0, last.1);
        let hi = path.segment_near(last.0 + 2.0 + 3.0 * DT * speed, lo);
        let s = path.project(x, y, Some((lo, hi))).s;
        *last = (s, lo);
        s
    }

    /// The reference of `track` from step `t` along `route` (its IDM
    /// route, or its log map-matched): the arc lengths of its start and of
    /// its logged positions.
    pub(super) fn new(route: Route, track: &Track, t: usize) -> Self {
        let st = &track.states[t];
        let s0 = route.path.project(st.x, st.y, None).s;
        let seg = route.path.segment_at(s0 - 2.0);
        let mut last_log = (s0, seg);
        let log_s = track.states[t..]
            .iter()
            .map(|l| {
                l.valid
                    .then(|| Self::advance(&route.path, &mut last_log, l.x, l.y, norm(l.vx, l.vy)))
            })
            .collect();
        Self {
            path: route.path,
            s0,
            last: (s0, seg),
            t0: t,
            log_s,
        }
    }
}
