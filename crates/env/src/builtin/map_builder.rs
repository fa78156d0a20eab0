//! Assembling a [`RoadMap`] from polylines, with entry lanes inverted from exits.

use super::shapes::map_points;
use crate::scenario::{
    ConnectivitySource, Lane, LaneType, PolygonFeature, RoadEdge, RoadEdgeType, RoadLine,
    RoadLineType, RoadMap, StopSign,
};

/// Accumulates map features.
#[derive(Default)]
pub struct MapBuilder {
    map: RoadMap,
}

impl MapBuilder {
    /// Adds a lane; returns its index.
    pub fn lane(
        &mut self,
        id: i64,
        pts: &[[f32; 2]],
        speed_limit: f32,
        lane_type: LaneType,
        interpolating: bool,
    ) -> usize {
        self.map.lanes.push(Lane {
            interpolating,
            ..Lane::new(id, lane_type, speed_limit, map_points(pts))
        });
        self.map.lanes.len() - 1
    }

    /// Connects lane `from` (index) to lane `to`.
    pub fn connect(&mut self, from: usize, to: usize) {
        let id = self.map.lanes[to].id;
        self.map.lanes[from].exit_lanes.push(id);
    }

    /// Adds a road edge (road on its left).
    pub fn edge(&mut self, id: i64, pts: &[[f32; 2]], edge_type: RoadEdgeType) {
        self.map.road_edges.push(RoadEdge {
            id,
            edge_type,
            polyline: map_points(pts),
        });
    }

    /// Adds a painted line.
    pub fn road_line(&mut self, id: i64, pts: &[[f32; 2]], line_type: RoadLineType) {
        self.map.road_lines.push(RoadLine {
            id,
            line_type,
            polyline: map_points(pts),
        });
    }

    /// Adds a crosswalk polygon.
    pub fn crosswalk(&mut self, id: i64, poly: &[[f32; 2]]) {
        self.map.crosswalks.push(PolygonFeature {
            id,
            polygon: map_points(poly),
        });
    }

    /// Adds a stop sign controlling `lanes` (ids).
    pub fn stop_sign(&mut self, id: i64, at: [f32; 2], lanes: Vec<i64>) {
        self.map.stop_signs.push(StopSign {
            id,
            controlled_lanes: lanes,
            position: crate::scenario::MapPoint::new(at[0], at[1], 0.0),
        });
    }

    /// Finishes: fills entry lanes from exits.
    pub fn build(mut self) -> RoadMap {
        let links: Vec<(i64, i64)> = self
            .map
            .lanes
            .iter()
            .flat_map(|l| l.exit_lanes.iter().map(move |&e| (l.id, e)))
            .collect();
        for (from, to) in links {
            if let Some(l) = self.map.lanes.iter_mut().find(|l| l.id == to) {
                l.entry_lanes.push(from);
            }
        }
        self.map.connectivity = ConnectivitySource::Recorded;
        self.map
    }
}
