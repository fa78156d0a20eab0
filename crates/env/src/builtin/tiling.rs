//! Copies of a scenario side by side, for benchmarks that scale the
//! number of agents or the size of the map beyond what one built-in scene
//! holds.

use crate::scenario::{MapPoint, Scenario};

/// `s` with `copies` extra copies of its lanes, road edges and road lines
/// (not its crosswalks, signals or stop signs), copy `k` shifted `k *
/// spacing_m` metres north (feature ids offset by `100_000 k`); with
/// `traffic`, its tracks are copied along (track ids offset likewise), so
/// that agents grow with the map. Each copy is a separate road network.
pub fn tiled(s: &Scenario, copies: usize, traffic: bool, spacing_m: f32) -> Scenario {
    let mut out = s.clone();
    for k in 1..=copies {
        let dy = spacing_m * k as f32;
        let id = |i: i64| i + 100_000 * k as i64;
        let shift = |pts: &mut Vec<MapPoint>| pts.iter_mut().for_each(|p| p.y += dy);
        for l in &s.map.lanes {
            let mut l = l.clone();
            l.id = id(l.id);
            l.entry_lanes.iter_mut().for_each(|e| *e = id(*e));
            l.exit_lanes.iter_mut().for_each(|e| *e = id(*e));
            for n in l.left_neighbors.iter_mut().chain(&mut l.right_neighbors) {
                n.feature_id = id(n.feature_id);
                n.boundaries
                    .iter_mut()
                    .for_each(|b| b.boundary_feature_id = id(b.boundary_feature_id));
            }
            for b in l.left_boundaries.iter_mut().chain(&mut l.right_boundaries) {
                b.boundary_feature_id = id(b.boundary_feature_id);
            }
            shift(&mut l.polyline);
            out.map.lanes.push(l);
        }
        for e in &s.map.road_edges {
            let mut e = e.clone();
            e.id = id(e.id);
            shift(&mut e.polyline);
            out.map.road_edges.push(e);
        }
        for r in &s.map.road_lines {
            let mut r = r.clone();
            r.id = id(r.id);
            shift(&mut r.polyline);
            out.map.road_lines.push(r);
        }
        if traffic {
            for t in &s.tracks {
                let mut t = t.clone();
                t.id = id(t.id);
                t.states
                    .iter_mut()
                    .filter(|st| st.valid)
                    .for_each(|st| st.y += dy);
                out.tracks.push(t);
            }
        }
    }
    out
}
