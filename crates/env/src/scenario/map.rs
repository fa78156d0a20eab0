//! The static map: lane centrelines and their graph, road lines and edges,
//! crosswalks, speed bumps, driveways, stop signs.

use super::coded_enum::coded_enum;

/// A map point in the scenario frame (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MapPoint {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// z (m); 0 for 2-D sources.
    pub z: f32,
}

impl MapPoint {
    /// A point from its coordinates.
    pub const fn new(x: f32, y: f32, z: f32) -> Self {
        Self { x, y, z }
    }
}

coded_enum! {
    /// Lane type (WOMD `LaneCenter.LaneType`).
    pub enum LaneType {
        /// Not given (0).
        Undefined = "undefined",
        /// Freeway (1).
        Freeway = "freeway",
        /// Surface street (2).
        SurfaceStreet = "surface_street",
        /// Bike lane (3).
        BikeLane = "bike_lane",
    }
}

coded_enum! {
    /// Painted line type (WOMD `RoadLine.RoadLineType`).
    pub enum RoadLineType {
        /// Unknown (0).
        Unknown = "unknown",
        /// Broken single white (1).
        BrokenSingleWhite = "broken_single_white",
        /// Solid single white (2).
        SolidSingleWhite = "solid_single_white",
        /// Solid double white (3).
        SolidDoubleWhite = "solid_double_white",
        /// Broken single yellow (4).
        BrokenSingleYellow = "broken_single_yellow",
        /// Broken double yellow (5).
        BrokenDoubleYellow = "broken_double_yellow",
        /// Solid single yellow (6).
        SolidSingleYellow = "solid_single_yellow",
        /// Solid double yellow (7).
        SolidDoubleYellow = "solid_double_yellow",
        /// Passing double yellow (8).
        PassingDoubleYellow = "passing_double_yellow",
    }
}

coded_enum! {
    /// Road edge type (WOMD `RoadEdge.RoadEdgeType`).
    pub enum RoadEdgeType {
        /// Unknown (0).
        Unknown = "unknown",
        /// The outer boundary of the road (1).
        Boundary = "boundary",
        /// A median between carriageways (2).
        Median = "median",
    }
}

/// Where a lane's neighbour runs alongside it (WOMD `LaneNeighbor`).
/// Indices are into the polylines of this lane (`self_*`) and of the
/// neighbour (`neighbor_*`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LaneNeighbor {
    /// The neighbouring lane's id.
    pub feature_id: i64,
    /// First index of this lane's polyline alongside the neighbour.
    pub self_start_index: i32,
    /// Last index of this lane's polyline alongside the neighbour.
    pub self_end_index: i32,
    /// First index of the neighbour's polyline.
    pub neighbor_start_index: i32,
    /// Last index of the neighbour's polyline.
    pub neighbor_end_index: i32,
    /// Boundaries between the two lanes.
    pub boundaries: Vec<BoundarySegment>,
}

/// A stretch of a lane bounded by a road line or edge (WOMD `BoundarySegment`).
#[derive(Clone, Debug, PartialEq)]
pub struct BoundarySegment {
    /// First polyline index of the lane that this boundary covers.
    pub lane_start_index: i32,
    /// Last polyline index of the lane that this boundary covers.
    pub lane_end_index: i32,
    /// Id of the road line or road edge feature.
    pub boundary_feature_id: i64,
    /// The boundary's line type.
    pub boundary_type: RoadLineType,
}

/// How a map's lane connectivity (entry / exit lanes) was obtained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ConnectivitySource {
    /// Recorded in the source data (WOMD).
    #[default]
    Recorded,
    /// Derived from lane geometry at load time because the source has none
    /// (GPUDrive / Nocturne JSON); see `io::connectivity`.
    DerivedFromGeometry,
}

/// A lane centreline and its place in the lane graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    /// Map feature id (unique across all features of a map).
    pub id: i64,
    /// Lane type.
    pub lane_type: LaneType,
    /// Speed limit (m/s); 0 when the source gives none.
    pub speed_limit_mps: f32,
    /// Whether the lane is an interpolated connection through an intersection.
    pub interpolating: bool,
    /// Centreline, in driving direction, scenario frame (m); roughly 0.5 m apart in WOMD.
    pub polyline: Vec<MapPoint>,
    /// Ids of lanes that lead into this one.
    pub entry_lanes: Vec<i64>,
    /// Ids of lanes this one leads into.
    pub exit_lanes: Vec<i64>,
    /// Neighbours on the left.
    pub left_neighbors: Vec<LaneNeighbor>,
    /// Neighbours on the right.
    pub right_neighbors: Vec<LaneNeighbor>,
    /// Boundaries on the left.
    pub left_boundaries: Vec<BoundarySegment>,
    /// Boundaries on the right.
    pub right_boundaries: Vec<BoundarySegment>,
}

impl Lane {
    /// A lane with no graph links, neighbours or boundaries yet; not an
    /// interpolated connector.
    pub fn new(
        id: i64,
        lane_type: LaneType,
        speed_limit_mps: f32,
        polyline: Vec<MapPoint>,
    ) -> Self {
        Self {
            id,
            lane_type,
            speed_limit_mps,
            interpolating: false,
            polyline,
            entry_lanes: Vec::new(),
            exit_lanes: Vec::new(),
            left_neighbors: Vec::new(),
            right_neighbors: Vec::new(),
            left_boundaries: Vec::new(),
            right_boundaries: Vec::new(),
        }
    }
}

/// A painted road line.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadLine {
    /// Map feature id.
    pub id: i64,
    /// Line type.
    pub line_type: RoadLineType,
    /// Polyline, scenario frame (m).
    pub polyline: Vec<MapPoint>,
}

/// A road edge. The road lies on the left of the polyline's direction, so a
/// point at positive signed distance (to the right) is off-road.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadEdge {
    /// Map feature id.
    pub id: i64,
    /// Edge type.
    pub edge_type: RoadEdgeType,
    /// Polyline, scenario frame (m).
    pub polyline: Vec<MapPoint>,
}

/// A polygonal map feature: crosswalk, speed bump or driveway.
#[derive(Clone, Debug, PartialEq)]
pub struct PolygonFeature {
    /// Map feature id.
    pub id: i64,
    /// Polygon vertices, scenario frame (m), not repeated at the end.
    pub polygon: Vec<MapPoint>,
}

/// A stop sign and the lanes it controls.
#[derive(Clone, Debug, PartialEq)]
pub struct StopSign {
    /// Map feature id.
    pub id: i64,
    /// Ids of the lanes the sign controls (may be empty in converted data).
    pub controlled_lanes: Vec<i64>,
    /// The sign's position, scenario frame (m).
    pub position: MapPoint,
}

/// The static map of a scenario.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RoadMap {
    /// Lane centrelines.
    pub lanes: Vec<Lane>,
    /// Painted road lines.
    pub road_lines: Vec<RoadLine>,
    /// Road edges.
    pub road_edges: Vec<RoadEdge>,
    /// Crosswalk polygons.
    pub crosswalks: Vec<PolygonFeature>,
    /// Speed-bump polygons.
    pub speed_bumps: Vec<PolygonFeature>,
    /// Driveway polygons.
    pub driveways: Vec<PolygonFeature>,
    /// Stop signs.
    pub stop_signs: Vec<StopSign>,
    /// Where the lanes' entry / exit lists come from.
    pub connectivity: ConnectivitySource,
}

impl RoadMap {
    /// Total number of map features of every kind.
    pub fn num_features(&self) -> usize {
        self.lanes.len()
            + self.road_lines.len()
            + self.road_edges.len()
            + self.crosswalks.len()
            + self.speed_bumps.len()
            + self.driveways.len()
            + self.stop_signs.len()
    }

    /// Number of polyline and polygon points of every feature (stop-sign
    /// positions excluded).
    pub fn num_polyline_points(&self) -> usize {
        self.lanes.iter().map(|l| l.polyline.len()).sum::<usize>()
            + self
                .road_lines
                .iter()
                .map(|l| l.polyline.len())
                .sum::<usize>()
            + self
                .road_edges
                .iter()
                .map(|e| e.polyline.len())
                .sum::<usize>()
            + [&self.crosswalks, &self.speed_bumps, &self.driveways]
                .iter()
                .flat_map(|v| v.iter())
                .map(|p| p.polygon.len())
                .sum::<usize>()
    }

    /// Index into [`RoadMap::lanes`] of the lane with this id.
    pub fn lane_index(&self, id: i64) -> Option<usize> {
        self.lanes.iter().position(|l| l.id == id)
    }
}
