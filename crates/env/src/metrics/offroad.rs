//! Off-road: a box corner at positive signed distance to the nearest road
//! edge (road on the left of the edge's direction), as in Waymax and the
//! Sim Agents metrics.

use crate::geometry::box_corners;
use crate::scenario::{ObjectType, TrackState};
use crate::spatial::EdgeIndex;

/// For each agent, `(offroad, valid)`: valid for valid vehicles and cyclists
/// on a map with road edges (pedestrians walk off the road legitimately).
/// `types` is `[num_agents]`. Writes into `out` (`[num_agents]`).
pub fn offroad_flags(
    states: &[TrackState],
    types: &[ObjectType],
    edges: &EdgeIndex,
    out: &mut Vec<(bool, bool)>,
) {
    out.clear();
    out.extend(states.iter().zip(types).map(|(s, t)| {
        let valid =
            s.valid && !edges.is_empty() && matches!(t, ObjectType::Vehicle | ObjectType::Cyclist);
        if !valid {
            return (false, false);
        }
        let off = box_corners(s.x, s.y, s.heading, s.length, s.width)
            .iter()
            .any(|c| {
                edges
                    .signed_distance(c[0], c[1])
                    .is_some_and(|d| d.distance > 0.0)
            });
        (off, true)
    }));
}
