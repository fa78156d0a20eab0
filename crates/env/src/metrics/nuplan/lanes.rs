//! Where the ego is on the lane graph at each step, as nuPlan's
//! lane-change metric records it for the metrics that read it: the lane
//! (or intersection connector) its centre is in, whether its corners are
//! all in that lane or lanes connected to it, and whether it is in an
//! intersection.
//!
//! WOMD and the built-in maps give lane centrelines, not lane polygons: a
//! lane's area is every point within [`LANE_HALF_WIDTH_M`] of its
//! centreline between its ends (a 3.7 m lane). A connector is a lane in a
//! junction: one with several entries, or entered from a lane that branches.

use crate::geometry::box_corners;
use crate::lanes::LaneIndex;
use crate::scenario::TrackState;

/// Half the width of a lane (m).
pub const LANE_HALF_WIDTH_M: f32 = 1.85;

/// The ego's place on the lanes at one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LanePlace {
    /// The lane its centre is in (the previous step's while it still is,
    /// else the one nearest its centreline) and the arc length there.
    pub lane: Option<(usize, f32)>,
    /// Every corner is in that lane or a lane connected to it (nuPlan's
    /// "in common or connected route objects"); false off the lanes.
    pub common_or_connected: bool,
    /// The lane is a connector (see the module docs).
    pub in_intersection: bool,
}

/// Per lane, how many lanes enter it, and whether a branching lane does.
#[derive(Clone, Debug, Default)]
pub struct LaneJunctions {
    entries: Vec<u32>,
    from_branch: Vec<bool>,
}

impl LaneJunctions {
    /// The junction facts of every lane of `lanes`.
    pub fn new(lanes: &LaneIndex) -> Self {
        let n = lanes.lanes.len();
        let mut entries = vec![0u32; n];
        let mut from_branch = vec![false; n];
        for l in &lanes.lanes {
            for &e in &l.exits {
                entries[e] += 1;
                from_branch[e] |= l.exits.len() >= 2;
            }
        }
        Self {
            entries,
            from_branch,
        }
    }

    /// Whether lane `l` is a connector.
    pub fn is_connector(&self, l: usize) -> bool {
        self.entries[l] >= 2 || self.from_branch[l]
    }
}

/// The ego's [`LanePlace`] at every step of `ego` (`[steps]`).
pub fn lane_places(
    lanes: &LaneIndex,
    junctions: &LaneJunctions,
    ego: &[TrackState],
) -> Vec<LanePlace> {
    let mut out = Vec::with_capacity(ego.len());
    let mut here = Vec::new();
    let mut corner = Vec::new();
    let mut prev: Option<usize> = None;
    for s in ego {
        if !s.valid || lanes.is_empty() {
            out.push(LanePlace::default());
            prev = None;
            continue;
        }
        lanes.lanes_containing(s.x, s.y, LANE_HALF_WIDTH_M, &mut here);
        let chosen = prev
            .and_then(|p| here.iter().find(|e| e.0 == p))
            .or_else(|| {
                here.iter()
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            })
            .map(|e| (e.0, e.2));
        prev = chosen.map(|c| c.0);
        let Some((lane, _)) = chosen else {
            out.push(LanePlace::default());
            continue;
        };
        let connected = |c: usize| {
            c == lane
                || lanes.lanes[lane].exits.contains(&c)
                || lanes.lanes[c].exits.contains(&lane)
        };
        let common_or_connected = box_corners(s.x, s.y, s.heading, s.length, s.width)
            .iter()
            .all(|p| {
                lanes.lanes_containing(p[0], p[1], LANE_HALF_WIDTH_M, &mut corner);
                corner.iter().any(|e| connected(e.0))
            });
        out.push(LanePlace {
            lane: chosen,
            common_or_connected,
            in_intersection: junctions.is_connector(lane),
        });
    }
    out
}
