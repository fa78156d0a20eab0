//! Lane connectivity derived from geometry, for sources that record none
//! (GPUDrive and Nocturne JSON).
//!
//! Lane `a` is taken to lead into lane `b` when the last point of `a` and the
//! first point of `b` are at most [`JOIN_DISTANCE_M`] apart in the x-y plane
//! and the direction of `a`'s last segment differs from that of `b`'s first
//! segment by at most [`JOIN_HEADING_RAD`]. `a.exit_lanes` then holds `b.id`
//! and `b.entry_lanes` holds `a.id`, each list in map order. WOMD lanes that
//! meet share their endpoint to within centimetres, and turn lanes leave
//! their approach nearly tangent, so these bounds keep real successors and
//! reject lanes that merely touch (opposing or crossing lanes). Candidates
//! are found through a grid of start points, so the cost grows with the
//! number of lanes, not its square.

use std::collections::BTreeMap;

use crate::scenario::{Lane, MapPoint};

/// Largest gap between a lane's end and its successor's start (m).
pub const JOIN_DISTANCE_M: f32 = 1.0;
/// Largest change of direction across a join (rad, 45 degrees).
pub const JOIN_HEADING_RAD: f32 = std::f32::consts::FRAC_PI_4;

fn cell(p: &MapPoint) -> (i64, i64) {
    (
        (p.x / JOIN_DISTANCE_M).floor() as i64,
        (p.y / JOIN_DISTANCE_M).floor() as i64,
    )
}

/// Direction (rad) from the first distinct point to the next along `pts`.
fn direction(mut pts: impl Iterator<Item = MapPoint>) -> Option<f32> {
    let a = pts.next()?;
    pts.find(|b| (b.x - a.x).hypot(b.y - a.y) > 1e-3)
        .map(|b| (b.y - a.y).atan2(b.x - a.x))
}

fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// Fills `entry_lanes` / `exit_lanes` of every lane from geometry, replacing
/// what they held.
pub fn derive_lane_connectivity(lanes: &mut [Lane]) {
    let mut starts: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    let mut start_dir = Vec::with_capacity(lanes.len());
    for (i, l) in lanes.iter().enumerate() {
        if let Some(p) = l.polyline.first() {
            starts.entry(cell(p)).or_default().push(i);
        }
        start_dir.push(direction(l.polyline.iter().copied()));
    }
    let mut exits: Vec<Vec<usize>> = vec![Vec::new(); lanes.len()];
    for (a, lane) in lanes.iter().enumerate() {
        let (Some(end), Some(end_dir)) = (
            lane.polyline.last(),
            // Direction of the last segment, pointing forwards.
            direction(lane.polyline.iter().rev().copied()).map(|d| d + std::f32::consts::PI),
        ) else {
            continue;
        };
        let (cx, cy) = cell(end);
        let mut found = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &b in starts.get(&(cx + dx, cy + dy)).into_iter().flatten() {
                    if b == a {
                        continue;
                    }
                    let s = lanes[b].polyline[0];
                    let close = (s.x - end.x).hypot(s.y - end.y) <= JOIN_DISTANCE_M;
                    let aligned = start_dir[b]
                        .map(|d| angle_diff(d, end_dir) <= JOIN_HEADING_RAD)
                        .unwrap_or(false);
                    if close && aligned {
                        found.push(b);
                    }
                }
            }
        }
        found.sort_unstable();
        exits[a] = found;
    }
    let ids: Vec<i64> = lanes.iter().map(|l| l.id).collect();
    for l in lanes.iter_mut() {
        l.entry_lanes.clear();
        l.exit_lanes.clear();
    }
    for (a, bs) in exits.iter().enumerate() {
        for &b in bs {
            lanes[a].exit_lanes.push(ids[b]);
        }
    }
    for (a, bs) in exits.iter().enumerate() {
        for &b in bs {
            lanes[b].entry_lanes.push(ids[a]);
        }
    }
    for l in lanes.iter_mut() {
        l.entry_lanes.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::LaneType;

    fn lane(id: i64, pts: &[(f32, f32)]) -> Lane {
        Lane::new(
            id,
            LaneType::SurfaceStreet,
            0.0,
            pts.iter().map(|&(x, y)| MapPoint::new(x, y, 0.0)).collect(),
        )
    }

    #[test]
    fn straight_and_turn_successors_are_found_opposing_lane_is_not() {
        let mut lanes = vec![
            lane(1, &[(0.0, 0.0), (10.0, 0.0)]),
            // Continues straight, starting 0.3 m after the end of lane 1.
            lane(2, &[(10.3, 0.0), (20.0, 0.0)]),
            // A gentle right turn leaving lane 1's end.
            lane(3, &[(10.0, 0.0), (13.0, -1.0), (15.0, -4.0)]),
            // Starts at lane 1's end but drives back the other way.
            lane(4, &[(10.0, 0.2), (0.0, 0.2)]),
            // Aligned but 3 m away.
            lane(5, &[(13.0, 0.0), (20.0, 0.0)]),
        ];
        derive_lane_connectivity(&mut lanes);
        assert_eq!(lanes[0].exit_lanes, vec![2, 3]);
        assert_eq!(lanes[1].entry_lanes, vec![1]);
        assert_eq!(lanes[2].entry_lanes, vec![1]);
        assert!(lanes[3].entry_lanes.is_empty());
        assert!(lanes[4].entry_lanes.is_empty());
    }
}
