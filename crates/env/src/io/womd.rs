//! Conversion between WOMD `Scenario` protos and the scenario model.

use prost::Message;

use super::womd_proto as pb;
use crate::error::{Error, Result};
use crate::scenario::{
    BoundarySegment, DynamicMapState, Lane, LaneNeighbor, LaneType, MapPoint, ObjectType, Origin,
    PolygonFeature, RequiredPrediction, RoadEdge, RoadEdgeType, RoadLine, RoadLineType, RoadMap,
    Scenario, SignalLaneState, SignalState, StopSign, Track, TrackState,
};

/// Metres per second in one mile per hour.
pub const MPS_PER_MPH: f64 = 0.447_04;

/// Decodes one serialized `Scenario` proto; `file` and `record` name it in errors.
pub fn decode_scenario(bytes: &[u8], file: &str, record: usize) -> Result<Scenario> {
    let proto = pb::Scenario::decode(bytes).map_err(|e| Error::Decode {
        file: file.to_string(),
        record,
        detail: e.to_string(),
    })?;
    from_proto(&proto, file, record)
}

/// Serializes a scenario as a WOMD `Scenario` proto, in global coordinates
/// (`local + origin`).
pub fn encode_scenario(scenario: &Scenario) -> Vec<u8> {
    to_proto(scenario).encode_to_vec()
}

/// Picks the scenario frame's origin from raw global data (see [`Origin`]).
fn choose_origin(p: &pb::Scenario) -> Origin {
    let current = usize::try_from(p.current_time_index).ok();
    let sdc_state = usize::try_from(p.sdc_track_index)
        .ok()
        .and_then(|i| p.tracks.get(i))
        .zip(current)
        .and_then(|(t, c)| t.states.get(c))
        .filter(|s| s.valid);
    let any_state = || p.tracks.iter().flat_map(|t| &t.states).find(|s| s.valid);
    if let Some(s) = sdc_state.or_else(any_state) {
        return Origin {
            x: s.center_x,
            y: s.center_y,
            z: s.center_z,
        };
    }
    let first_point = p.map_features.iter().find_map(|f| match &f.feature_data {
        Some(pb::FeatureData::Lane(l)) => l.polyline.first(),
        Some(pb::FeatureData::RoadLine(l)) => l.polyline.first(),
        Some(pb::FeatureData::RoadEdge(l)) => l.polyline.first(),
        Some(pb::FeatureData::StopSign(s)) => s.position.as_ref(),
        Some(
            pb::FeatureData::Crosswalk(q)
            | pb::FeatureData::SpeedBump(q)
            | pb::FeatureData::Driveway(q),
        ) => q.polygon.first(),
        None => None,
    });
    first_point
        .map(|m| Origin {
            x: m.x,
            y: m.y,
            z: m.z,
        })
        .unwrap_or_default()
}

struct Ctx<'a> {
    file: &'a str,
    record: usize,
    origin: Origin,
}

impl Ctx<'_> {
    fn point(&self, p: &pb::MapPoint) -> MapPoint {
        MapPoint {
            x: (p.x - self.origin.x) as f32,
            y: (p.y - self.origin.y) as f32,
            z: (p.z - self.origin.z) as f32,
        }
    }

    fn points(&self, ps: &[pb::MapPoint]) -> Vec<MapPoint> {
        ps.iter().map(|p| self.point(p)).collect()
    }

    fn err(&self, field: String, detail: String) -> Error {
        Error::schema(self.file, self.record, field, detail)
    }

    fn index(&self, v: i32, field: impl FnOnce() -> String) -> Result<usize> {
        usize::try_from(v).map_err(|_| self.err(field(), format!("{v} is negative")))
    }

    fn enum_value<T>(
        &self,
        v: i32,
        conv: impl Fn(i32) -> Option<T>,
        what: &str,
        field: impl FnOnce() -> String,
    ) -> Result<T> {
        conv(v).ok_or_else(|| self.err(field(), format!("{v} is not a valid {what}")))
    }

    fn boundaries(&self, bs: &[pb::BoundarySegment], field: &str) -> Result<Vec<BoundarySegment>> {
        bs.iter()
            .enumerate()
            .map(|(i, b)| {
                Ok(BoundarySegment {
                    lane_start_index: b.lane_start_index,
                    lane_end_index: b.lane_end_index,
                    boundary_feature_id: b.boundary_feature_id,
                    boundary_type: self.enum_value(
                        b.boundary_type,
                        RoadLineType::from_womd,
                        "road line type",
                        || format!("{field}[{i}].boundary_type"),
                    )?,
                })
            })
            .collect()
    }

    fn neighbors(&self, ns: &[pb::LaneNeighbor], field: &str) -> Result<Vec<LaneNeighbor>> {
        ns.iter()
            .enumerate()
            .map(|(i, n)| {
                Ok(LaneNeighbor {
                    feature_id: n.feature_id,
                    self_start_index: n.self_start_index,
                    self_end_index: n.self_end_index,
                    neighbor_start_index: n.neighbor_start_index,
                    neighbor_end_index: n.neighbor_end_index,
                    boundaries: self
                        .boundaries(&n.boundaries, &format!("{field}[{i}].boundaries"))?,
                })
            })
            .collect()
    }
}

fn object_type_from_womd(v: i32) -> Option<ObjectType> {
    match v {
        0 | 4 => Some(ObjectType::Other),
        1 => Some(ObjectType::Vehicle),
        2 => Some(ObjectType::Pedestrian),
        3 => Some(ObjectType::Cyclist),
        _ => None,
    }
}

fn object_type_to_womd(t: ObjectType) -> i32 {
    match t {
        ObjectType::Vehicle => 1,
        ObjectType::Pedestrian => 2,
        ObjectType::Cyclist => 3,
        ObjectType::Other => 4,
    }
}

/// Converts a decoded proto to the scenario model (re-centred, `f32`) and
/// validates it.
pub fn from_proto(p: &pb::Scenario, file: &str, record: usize) -> Result<Scenario> {
    from_proto_at(p, file, record, choose_origin(p))
}

/// Decodes what [`encode_scenario`] wrote for a scenario whose origin was
/// `origin`: re-centred on that same origin, the result equals the
/// encoded scenario exactly (what pickling relies on).
pub fn decode_scenario_at(bytes: &[u8], origin: Origin, file: &str) -> Result<Scenario> {
    let proto = pb::Scenario::decode(bytes).map_err(|e| Error::Decode {
        file: file.to_string(),
        record: 0,
        detail: e.to_string(),
    })?;
    from_proto_at(&proto, file, 0, origin)
}

fn from_proto_at(p: &pb::Scenario, file: &str, record: usize, origin: Origin) -> Result<Scenario> {
    let cx = Ctx {
        file,
        record,
        origin,
    };
    let o = cx.origin;
    let mut tracks = Vec::with_capacity(p.tracks.len());
    for (ti, t) in p.tracks.iter().enumerate() {
        let object_type =
            cx.enum_value(t.object_type, object_type_from_womd, "object type", || {
                format!("tracks[{ti}].object_type")
            })?;
        let states = t
            .states
            .iter()
            .map(|s| {
                if !s.valid {
                    return TrackState::default();
                }
                TrackState {
                    x: (s.center_x - o.x) as f32,
                    y: (s.center_y - o.y) as f32,
                    z: (s.center_z - o.z) as f32,
                    heading: s.heading,
                    vx: s.velocity_x,
                    vy: s.velocity_y,
                    length: s.length,
                    width: s.width,
                    height: s.height,
                    valid: true,
                }
            })
            .collect();
        tracks.push(Track {
            id: i64::from(t.id),
            object_type,
            states,
        });
    }

    let mut map = RoadMap::default();
    for (fi, f) in p.map_features.iter().enumerate() {
        let field = |s: &str| format!("map_features[{fi}] (id {}).{s}", f.id);
        match &f.feature_data {
            Some(pb::FeatureData::Lane(l)) => map.lanes.push(Lane {
                id: f.id,
                lane_type: cx.enum_value(l.r#type, LaneType::from_womd, "lane type", || {
                    field("lane.type")
                })?,
                speed_limit_mps: (l.speed_limit_mph * MPS_PER_MPH) as f32,
                interpolating: l.interpolating,
                polyline: cx.points(&l.polyline),
                entry_lanes: l.entry_lanes.clone(),
                exit_lanes: l.exit_lanes.clone(),
                left_neighbors: cx.neighbors(&l.left_neighbors, &field("lane.left_neighbors"))?,
                right_neighbors: cx
                    .neighbors(&l.right_neighbors, &field("lane.right_neighbors"))?,
                left_boundaries: cx
                    .boundaries(&l.left_boundaries, &field("lane.left_boundaries"))?,
                right_boundaries: cx
                    .boundaries(&l.right_boundaries, &field("lane.right_boundaries"))?,
            }),
            Some(pb::FeatureData::RoadLine(l)) => map.road_lines.push(RoadLine {
                id: f.id,
                line_type: cx.enum_value(
                    l.r#type,
                    RoadLineType::from_womd,
                    "road line type",
                    || field("road_line.type"),
                )?,
                polyline: cx.points(&l.polyline),
            }),
            Some(pb::FeatureData::RoadEdge(e)) => map.road_edges.push(RoadEdge {
                id: f.id,
                edge_type: cx.enum_value(
                    e.r#type,
                    RoadEdgeType::from_womd,
                    "road edge type",
                    || field("road_edge.type"),
                )?,
                polyline: cx.points(&e.polyline),
            }),
            Some(pb::FeatureData::StopSign(s)) => map.stop_signs.push(StopSign {
                id: f.id,
                controlled_lanes: s.lane.clone(),
                position: s
                    .position
                    .as_ref()
                    .map(|m| cx.point(m))
                    .ok_or_else(|| cx.err(field("stop_sign.position"), "missing".into()))?,
            }),
            Some(pb::FeatureData::Crosswalk(q)) => map.crosswalks.push(PolygonFeature {
                id: f.id,
                polygon: cx.points(&q.polygon),
            }),
            Some(pb::FeatureData::SpeedBump(q)) => map.speed_bumps.push(PolygonFeature {
                id: f.id,
                polygon: cx.points(&q.polygon),
            }),
            Some(pb::FeatureData::Driveway(q)) => map.driveways.push(PolygonFeature {
                id: f.id,
                polygon: cx.points(&q.polygon),
            }),
            None => return Err(cx.err(field("feature_data"), "no feature data is set".into())),
        }
    }

    let mut dynamic_map_states = Vec::with_capacity(p.dynamic_map_states.len());
    for (di, d) in p.dynamic_map_states.iter().enumerate() {
        let mut lane_states = Vec::with_capacity(d.lane_states.len());
        for (li, s) in d.lane_states.iter().enumerate() {
            let field = |name: &str| format!("dynamic_map_states[{di}].lane_states[{li}].{name}");
            lane_states.push(SignalLaneState {
                lane_id: s.lane,
                state: cx.enum_value(s.state, SignalState::from_womd, "signal state", || {
                    field("state")
                })?,
                stop_point: s
                    .stop_point
                    .as_ref()
                    .map(|m| cx.point(m))
                    .ok_or_else(|| cx.err(field("stop_point"), "missing".into()))?,
            });
        }
        dynamic_map_states.push(DynamicMapState { lane_states });
    }

    let mut tracks_to_predict = Vec::with_capacity(p.tracks_to_predict.len());
    for (i, r) in p.tracks_to_predict.iter().enumerate() {
        let difficulty = u8::try_from(r.difficulty)
            .ok()
            .filter(|d| *d <= 2)
            .ok_or_else(|| {
                cx.err(
                    format!("tracks_to_predict[{i}].difficulty"),
                    format!("{} is not a valid difficulty (0, 1 or 2)", r.difficulty),
                )
            })?;
        tracks_to_predict.push(RequiredPrediction {
            track_index: cx.index(r.track_index, || {
                format!("tracks_to_predict[{i}].track_index")
            })?,
            difficulty,
        });
    }

    let mut scenario = Scenario {
        scenario_id: p.scenario_id.clone(),
        timestamps: p.timestamps_seconds.clone(),
        current_time_index: cx.index(p.current_time_index, || "current_time_index".into())?,
        sdc_track_index: Some(cx.index(p.sdc_track_index, || "sdc_track_index".into())?),
        tracks,
        tracks_to_predict,
        objects_of_interest: p
            .objects_of_interest
            .iter()
            .map(|&i| i64::from(i))
            .collect(),
        map,
        dynamic_map_states,
        origin: o,
        unknown_sizes: 0,
    };
    scenario.fill_unknown_sizes();
    scenario.validate(file, record)?;
    Ok(scenario)
}

fn point_to_proto(p: &MapPoint, o: &Origin) -> pb::MapPoint {
    pb::MapPoint {
        x: f64::from(p.x) + o.x,
        y: f64::from(p.y) + o.y,
        z: f64::from(p.z) + o.z,
    }
}

fn boundaries_to_proto(bs: &[BoundarySegment]) -> Vec<pb::BoundarySegment> {
    bs.iter()
        .map(|b| pb::BoundarySegment {
            lane_start_index: b.lane_start_index,
            lane_end_index: b.lane_end_index,
            boundary_feature_id: b.boundary_feature_id,
            boundary_type: b.boundary_type.to_womd(),
        })
        .collect()
}

fn neighbors_to_proto(ns: &[LaneNeighbor]) -> Vec<pb::LaneNeighbor> {
    ns.iter()
        .map(|n| pb::LaneNeighbor {
            feature_id: n.feature_id,
            self_start_index: n.self_start_index,
            self_end_index: n.self_end_index,
            neighbor_start_index: n.neighbor_start_index,
            neighbor_end_index: n.neighbor_end_index,
            boundaries: boundaries_to_proto(&n.boundaries),
        })
        .collect()
}

/// Converts the scenario model back to a proto in global coordinates.
///
/// Track ids and object-of-interest ids must fit in `i32` (the proto's type);
/// larger values are saturated.
pub fn to_proto(s: &Scenario) -> pb::Scenario {
    let o = &s.origin;
    let pts = |v: &[MapPoint]| v.iter().map(|p| point_to_proto(p, o)).collect::<Vec<_>>();
    let id32 = |id: i64| id.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32;
    let idx32 = |i: usize| i32::try_from(i).unwrap_or(i32::MAX);
    let m = &s.map;
    let mut features = Vec::with_capacity(m.num_features());
    let mut push = |id, data| {
        features.push(pb::MapFeature {
            id,
            feature_data: Some(data),
        })
    };
    for l in &m.lanes {
        push(
            l.id,
            pb::FeatureData::Lane(pb::LaneCenter {
                speed_limit_mph: f64::from(l.speed_limit_mps) / MPS_PER_MPH,
                r#type: l.lane_type.to_womd(),
                interpolating: l.interpolating,
                polyline: pts(&l.polyline),
                entry_lanes: l.entry_lanes.clone(),
                exit_lanes: l.exit_lanes.clone(),
                left_boundaries: boundaries_to_proto(&l.left_boundaries),
                right_boundaries: boundaries_to_proto(&l.right_boundaries),
                left_neighbors: neighbors_to_proto(&l.left_neighbors),
                right_neighbors: neighbors_to_proto(&l.right_neighbors),
            }),
        );
    }
    for l in &m.road_lines {
        push(
            l.id,
            pb::FeatureData::RoadLine(pb::RoadLine {
                r#type: l.line_type.to_womd(),
                polyline: pts(&l.polyline),
            }),
        );
    }
    for e in &m.road_edges {
        push(
            e.id,
            pb::FeatureData::RoadEdge(pb::RoadEdge {
                r#type: e.edge_type.to_womd(),
                polyline: pts(&e.polyline),
            }),
        );
    }
    for st in &m.stop_signs {
        push(
            st.id,
            pb::FeatureData::StopSign(pb::StopSign {
                lane: st.controlled_lanes.clone(),
                position: Some(point_to_proto(&st.position, o)),
            }),
        );
    }
    let polygon = |q: &PolygonFeature| pb::Polygon {
        polygon: pts(&q.polygon),
    };
    for q in &m.crosswalks {
        push(q.id, pb::FeatureData::Crosswalk(polygon(q)));
    }
    for q in &m.speed_bumps {
        push(q.id, pb::FeatureData::SpeedBump(polygon(q)));
    }
    for q in &m.driveways {
        push(q.id, pb::FeatureData::Driveway(polygon(q)));
    }
    pb::Scenario {
        scenario_id: s.scenario_id.clone(),
        timestamps_seconds: s.timestamps.clone(),
        current_time_index: idx32(s.current_time_index),
        tracks: s
            .tracks
            .iter()
            .map(|t| pb::Track {
                id: id32(t.id),
                object_type: object_type_to_womd(t.object_type),
                states: t
                    .states
                    .iter()
                    .map(|st| pb::ObjectState {
                        center_x: if st.valid { f64::from(st.x) + o.x } else { 0.0 },
                        center_y: if st.valid { f64::from(st.y) + o.y } else { 0.0 },
                        center_z: if st.valid { f64::from(st.z) + o.z } else { 0.0 },
                        length: st.length,
                        width: st.width,
                        height: st.height,
                        heading: st.heading,
                        velocity_x: st.vx,
                        velocity_y: st.vy,
                        valid: st.valid,
                    })
                    .collect(),
            })
            .collect(),
        dynamic_map_states: s
            .dynamic_map_states
            .iter()
            .map(|d| pb::DynamicMapState {
                lane_states: d
                    .lane_states
                    .iter()
                    .map(|l| pb::TrafficSignalLaneState {
                        lane: l.lane_id,
                        state: l.state.to_womd(),
                        stop_point: Some(point_to_proto(&l.stop_point, o)),
                    })
                    .collect(),
            })
            .collect(),
        map_features: features,
        sdc_track_index: s.sdc_track_index.map(idx32).unwrap_or(0),
        objects_of_interest: s.objects_of_interest.iter().map(|&i| id32(i)).collect(),
        tracks_to_predict: s
            .tracks_to_predict
            .iter()
            .map(|r| pb::RequiredPrediction {
                track_index: idx32(r.track_index),
                difficulty: i32::from(r.difficulty),
            })
            .collect(),
    }
}
