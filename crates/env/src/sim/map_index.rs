//! [`MapIndex`]: the static indexes of a scenario's map (lanes, road
//! edges, stop signs, signal states per step, crosswalks), built once and
//! shared by every simulator, controller and metric of that scenario.

use crate::idm::SignalRow;
use crate::lanes::LaneIndex;
use crate::scenario::Scenario;
use crate::spatial::EdgeIndex;

/// Cell size of the road-edge grid (m).
const EDGE_GRID_CELL_M: f32 = 4.0;

/// Static indexes of a scenario's map, built once and shared by every
/// simulator of that scenario.
#[derive(Debug, Default)]
pub struct MapIndex {
    /// Lane graph and centreline index.
    pub lanes: LaneIndex,
    /// Road-edge index for off-road checks.
    pub edges: EdgeIndex,
    /// Sorted lane indices controlled by stop signs.
    pub stop_lanes: Vec<usize>,
    /// Per logged step, signal states by lane index (sorted); empty past the log.
    pub signals: Vec<Vec<SignalRow>>,
    /// Crosswalk polygons.
    pub crosswalks: Vec<Vec<[f32; 2]>>,
}

impl MapIndex {
    /// Builds the indexes of `s`.
    pub fn new(s: &Scenario) -> Self {
        let lanes = LaneIndex::new(&s.map);
        let mut stop_lanes: Vec<usize> = s
            .map
            .stop_signs
            .iter()
            .flat_map(|st| {
                st.controlled_lanes
                    .iter()
                    .filter_map(|&id| lanes.lane_by_id(id))
            })
            .collect();
        stop_lanes.sort_unstable();
        stop_lanes.dedup();
        let signals = s
            .dynamic_map_states
            .iter()
            .map(|d| {
                let mut v: Vec<_> = d
                    .lane_states
                    .iter()
                    .filter_map(|l| {
                        lanes
                            .lane_by_id(l.lane_id)
                            .map(|i| (i, l.state, [l.stop_point.x, l.stop_point.y]))
                    })
                    .collect();
                v.sort_by_key(|e| e.0);
                v.dedup_by_key(|e| e.0);
                v
            })
            .collect();
        Self {
            crosswalks: s
                .map
                .crosswalks
                .iter()
                .map(|c| c.polygon.iter().map(|p| [p.x, p.y]).collect())
                .collect(),
            edges: EdgeIndex::new(&s.map, EDGE_GRID_CELL_M),
            lanes,
            stop_lanes,
            signals,
        }
    }
}
