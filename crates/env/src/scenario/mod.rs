//! The scenario model: recorded tracks, the static map and the signal states
//! of one driving scene.
//!
//! Frames and units, used throughout:
//! - *scenario frame*: the source's global frame translated by
//!   [`Scenario::origin`] (metres, right-handed, x east / y north for WOMD),
//!   stored as `f32`. `global = local as f64 + origin`.
//! - headings are radians, counter-clockwise from +x, in `(-pi, pi]` as
//!   recorded; speeds m/s; sizes metres; time seconds.

mod coded_enum;
mod map;
mod model;
mod signals;
mod summary;
mod tracks;

pub use map::{
    BoundarySegment, ConnectivitySource, Lane, LaneNeighbor, LaneType, MapPoint, PolygonFeature,
    RoadEdge, RoadEdgeType, RoadLine, RoadLineType, RoadMap, StopSign,
};
pub use model::{MAX_COORDINATE_M, Origin, RequiredPrediction, Scenario};
pub use signals::{DynamicMapState, SignalLaneState, SignalState};
pub use summary::{MapFeatureCounts, Summary, TrackTypeCounts};
pub use tracks::{ObjectType, Track, TrackState};
