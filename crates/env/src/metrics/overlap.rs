//! Collisions between agents' oriented boxes.
//!
//! Broad phase: agents' centres go into a [`PointGrid`]; each agent is tested
//! only against agents whose centres lie within its circumradius plus the
//! largest circumradius in the scene, so the
//! cost grows with the number of nearby pairs, not agents squared. Narrow
//! phase: parry2d's exact cuboid-cuboid test (touching counts).

use crate::geometry::{boxes_overlap, norm};
use crate::scenario::TrackState;
use crate::spatial::PointGrid;

/// For each agent, whether its box overlaps another valid agent's box
/// (`false` for invalid agents). `grid` must hold the valid agents' centres.
/// Writes the flags into `out` (`[num_agents]`) and the overlapping pairs
/// `(i, j)`, `i < j`, into `pairs`; returns the number of pairs.
pub fn collision_flags(
    states: &[TrackState],
    grid: &PointGrid,
    out: &mut Vec<bool>,
    pairs: &mut Vec<(usize, usize)>,
) -> usize {
    out.clear();
    pairs.clear();
    out.resize(states.len(), false);
    let max_r = states
        .iter()
        .filter(|s| s.valid)
        .map(|s| 0.5 * norm(s.length, s.width))
        .fold(0.0f32, f32::max);
    for (i, a) in states.iter().enumerate() {
        if !a.valid {
            continue;
        }
        let ra = 0.5 * norm(a.length, a.width);
        let reach = ra + max_r;
        grid.for_each_near_xy(a.x, a.y, reach, |j, x, y| {
            // Beyond any box's reach: passed over without reading its state.
            if j <= i || norm(a.x - x, a.y - y) > reach {
                return;
            }
            let b = &states[j];
            let rb = 0.5 * norm(b.length, b.width);
            if norm(a.x - b.x, a.y - b.y) > ra + rb {
                return;
            }
            if boxes_overlap(
                [a.x, a.y, a.heading, a.length, a.width],
                [b.x, b.y, b.heading, b.length, b.width],
            ) {
                out[i] = true;
                out[j] = true;
                pairs.push((i, j));
            }
        });
    }
    pairs.len()
}
