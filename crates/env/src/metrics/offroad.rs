//! Off-road: a box corner at positive signed distance to the nearest road
//! edge (road on the left of the edge's direction), as in Waymax and the
//! Sim Agents metrics.

use crate::geometry::{box_corners, norm};
use crate::scenario::{ObjectType, TrackState};
use crate::spatial::EdgeIndex;

/// What the last exact query said about an agent's centre: where it was and
/// its signed distance to the road edges. Distances change by at most the
/// distance moved, so later steps can often skip the query.
#[derive(Clone, Copy, Debug, Default)]
pub struct EdgeCache {
    x: f32,
    y: f32,
    distance: f32,
    known: bool,
}

/// For each agent, `(offroad, valid)`: valid for valid vehicles and cyclists
/// on a map with road edges (pedestrians walk off the road legitimately).
/// `types` is `[num_agents]`; `cache` (`[num_agents]`, grown as needed)
/// carries exact distances between calls. Writes into `out` (`[num_agents]`).
pub fn offroad_flags(
    states: &[TrackState],
    types: &[ObjectType],
    edges: &EdgeIndex,
    cache: &mut Vec<EdgeCache>,
    out: &mut Vec<(bool, bool)>,
) {
    out.clear();
    cache.resize(states.len(), EdgeCache::default());
    let candidates = &mut Vec::new();
    for ((s, t), c) in states.iter().zip(types).zip(cache.iter_mut()) {
        let valid =
            s.valid && !edges.is_empty() && matches!(t, ObjectType::Vehicle | ObjectType::Cyclist);
        if !valid {
            c.known = false;
            out.push((false, false));
            continue;
        }
        // A box whose circumcircle crosses no edge lies wholly on the side of its centre.
        let r = 0.5 * norm(s.length, s.width);
        if c.known && c.distance.abs() - norm(s.x - c.x, s.y - c.y) > r {
            out.push((c.distance > 0.0, true));
            continue;
        }
        if let Some(d) = edges.signed_distance(s.x, s.y) {
            *c = EdgeCache {
                x: s.x,
                y: s.y,
                distance: d.distance,
                known: true,
            };
            if d.distance.abs() > r {
                out.push((d.distance > 0.0, true));
                continue;
            }
        }
        // A corner's nearest segment lies within |d| + 2r of the centre.
        let reach = c.distance.abs() + 2.0 * r + 0.01;
        candidates.clear();
        edges.candidates_near(s.x, s.y, reach, candidates);
        let off = box_corners(s.x, s.y, s.heading, s.length, s.width)
            .iter()
            .any(|p| {
                edges
                    .signed_distance_among(p[0], p[1], candidates)
                    .is_some_and(|d| d.distance > 0.0)
            });
        out.push((off, true));
    }
}
