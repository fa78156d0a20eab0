//! Off-road: a box corner at positive signed distance to the nearest road
//! edge (road on the left of the edge's direction), as in Waymax and the
//! Sim Agents metrics.

use crate::geometry::{box_corners, norm};
use crate::scenario::{ObjectType, TrackState};
use crate::spatial::EdgeIndex;

/// What the last exact queries said about an agent: where its centre and
/// its box corners were and their signed distances to the road edges.
/// Distances change by at most the distance moved, so later steps can often
/// skip the queries (parked and slow vehicles nearly always do).
#[derive(Clone, Copy, Debug, Default)]
struct EdgeCache {
    x: f32,
    y: f32,
    distance: f32,
    known: bool,
    /// Per corner `(x, y, signed distance)`.
    corners: [[f32; 3]; 4],
    corners_known: bool,
}

/// Scratch space and per-agent caches of [`offroad_flags`].
#[derive(Clone, Debug, Default)]
pub struct OffroadState {
    /// `[num_agents]`, grown as needed.
    cache: Vec<EdgeCache>,
    /// Candidate segments of the current query, with their distances from its centre.
    candidates: Vec<(u32, f32)>,
}

impl OffroadState {
    /// Forgets every cached distance (after agents jump, e.g. on reset).
    pub fn clear(&mut self) {
        self.cache.clear();
    }
}

/// For each agent, `(offroad, valid)`: valid for valid vehicles and cyclists
/// on a map with road edges (pedestrians walk off the road legitimately).
/// `types` is `[num_agents]`; `state` carries exact distances between calls.
/// Writes into `out` (`[num_agents]`).
pub fn offroad_flags(
    states: &[TrackState],
    types: &[ObjectType],
    edges: &EdgeIndex,
    state: &mut OffroadState,
    out: &mut Vec<(bool, bool)>,
) {
    out.clear();
    state.cache.resize(states.len(), EdgeCache::default());
    let candidates = &mut state.candidates;
    for ((s, t), c) in states.iter().zip(types).zip(state.cache.iter_mut()) {
        let valid =
            s.valid && !edges.is_empty() && matches!(t, ObjectType::Vehicle | ObjectType::Cyclist);
        if !valid {
            c.known = false;
            c.corners_known = false;
            out.push((false, false));
            continue;
        }
        // A box whose circumcircle crosses no edge lies wholly on the side of its centre.
        let r = 0.5 * norm(s.length, s.width);
        if c.known && c.distance.abs() - norm(s.x - c.x, s.y - c.y) > r {
            out.push((c.distance > 0.0, true));
            continue;
        }
        let corners = box_corners(s.x, s.y, s.heading, s.length, s.width);
        // Corners that have not moved past their last distance keep their side.
        if c.corners_known
            && corners
                .iter()
                .zip(&c.corners)
                .all(|(p, q)| q[2].abs() - norm(p[0] - q[0], p[1] - q[1]) > 1e-4)
        {
            out.push((c.corners.iter().any(|q| q[2] > 0.0), true));
            continue;
        }
        let Some(d) = edges.signed_distance(s.x, s.y) else {
            out.push((false, false));
            continue;
        };
        (c.x, c.y, c.distance, c.known) = (s.x, s.y, d.distance, true);
        if d.distance.abs() > r {
            out.push((d.distance > 0.0, true));
            continue;
        }
        // A corner's nearest segment lies within |d| + 2r of the centre.
        let reach = d.distance.abs() + 2.0 * r + 0.01;
        let mut dist = [0.0f32; 4];
        edges.signed_distances_near(s.x, s.y, reach, &corners, candidates, &mut dist);
        for ((q, p), d) in c.corners.iter_mut().zip(&corners).zip(dist) {
            *q = [p[0], p[1], d];
        }
        c.corners_known = true;
        out.push((dist.iter().any(|&d| d > 0.0), true));
    }
}
