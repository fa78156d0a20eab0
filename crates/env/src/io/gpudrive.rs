//! GPUDrive JSON scenarios (WOMD converted by GPUDrive's tooling) and the
//! older Nocturne flavour of the same layout.
//!
//! The caller names the flavour ([`JsonFlavor`]) or lets it be sniffed
//! ([`JsonFlavor::sniff`], [`parse_json_scenario_sniffed`]): GPUDrive
//! objects carry `id` and `height`, Nocturne's carry neither. Differences
//! handled here:
//! - GPUDrive: headings in radians, 3-D positions, `metadata` with the SDC
//!   index, objects of interest and tracks to predict.
//! - Nocturne: headings in degrees (-10000 at invalid steps), positions
//!   read as 2-D (z = 0); objects may lack `id` (their index is the id) and
//!   `height` ([`NOCTURNE_DEFAULT_HEIGHT_M`]); roads may lack `id` (their
//!   index); `goalPosition` is not read (goals default to the last logged
//!   position); `metadata` and a scenario name are optional (the file's
//!   stem names it).
//!
//! Neither flavour stores timestamps or the current time index: steps are
//! taken to be 0.1 s apart from t = 0 and the current index is 10 (the WOMD
//! convention), or the last step for shorter scenarios. Neither stores lane
//! connectivity: it is derived from geometry (see [`super::connectivity`]).
//! Lane, road-line and road-edge subtypes come from GPUDrive's
//! `map_element_id` (lanes 0-3, road lines 5-13, road edges 14-16, in WOMD's
//! enum order) and are "undefined" / "unknown" when it is absent. Speed
//! limits are not recorded (0), nor are the lanes a stop sign controls.
//! Invalid steps (which may hold -10000 sentinels) become zero states.

use serde_json::Value;

use super::connectivity::derive_lane_connectivity;
use super::json_path::Node;
use crate::error::{Error, Result};
use crate::scenario::{
    ConnectivitySource, DynamicMapState, Lane, LaneType, MapPoint, ObjectType, Origin,
    PolygonFeature, RequiredPrediction, RoadEdge, RoadEdgeType, RoadLine, RoadLineType, RoadMap,
    Scenario, SignalLaneState, SignalState, StopSign, Track, TrackState,
};

/// Which JSON layout a file follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JsonFlavor {
    /// GPUDrive: radians, 3-D.
    GpuDrive,
    /// Nocturne: degrees, 2-D.
    Nocturne,
}

impl JsonFlavor {
    /// The flavour of a parsed document, told by its first object: one
    /// with neither `id` nor `height` is Nocturne's, anything else
    /// GPUDrive's (whose errors then name what is missing; a missing
    /// `height` says how to read a Nocturne file).
    pub fn sniff(doc: &Value) -> JsonFlavor {
        let first = doc
            .get("objects")
            .and_then(Value::as_array)
            .and_then(|o| o.first())
            .and_then(Value::as_object);
        match first {
            Some(o) if !o.contains_key("id") && !o.contains_key("height") => JsonFlavor::Nocturne,
            _ => JsonFlavor::GpuDrive,
        }
    }
}

/// Time between steps in both JSON flavours (s).
pub const JSON_STEP_SECONDS: f64 = 0.1;
/// Current time index assumed for JSON scenarios (WOMD convention).
pub const JSON_CURRENT_TIME_INDEX: usize = 10;
/// Height given to Nocturne objects that record none (m).
pub const NOCTURNE_DEFAULT_HEIGHT_M: f64 = 1.5;

type Xyz = (f64, f64, f64);

fn point(n: &Node<'_>, flavor: JsonFlavor) -> Result<Xyz> {
    let x = n.get("x")?.f64()?;
    let y = n.get("y")?.f64()?;
    let z = match flavor {
        JsonFlavor::GpuDrive => n.opt("z")?.map(|z| z.f64()).transpose()?.unwrap_or(0.0),
        JsonFlavor::Nocturne => 0.0,
    };
    Ok((x, y, z))
}

fn local(p: Xyz, o: &Origin) -> MapPoint {
    MapPoint::new((p.0 - o.x) as f32, (p.1 - o.y) as f32, (p.2 - o.z) as f32)
}

struct RawObject {
    id: i64,
    object_type: ObjectType,
    position: Vec<Xyz>,
    heading: Vec<f64>,
    velocity: Vec<(f64, f64)>,
    valid: Vec<bool>,
    size: (f32, f32, f32),
}

/// Parses the array `key` of `n` element by element; when `steps` is given,
/// its length must equal it.
fn per_step<T>(
    n: &Node<'_>,
    key: &str,
    steps: Option<usize>,
    parse: impl Fn(&Node<'_>) -> Result<T>,
) -> Result<Vec<T>> {
    let node = n.get(key)?;
    let out = node
        .items()?
        .iter()
        .map(parse)
        .collect::<Result<Vec<_>>>()?;
    match steps {
        Some(t) if out.len() != t => Err(node.error(format!(
            "{} entries, expected {t} (one per step)",
            out.len()
        ))),
        _ => Ok(out),
    }
}

/// The `id` of an object or road; Nocturne files may omit it (`index` then).
fn id_or_index(n: &Node<'_>, flavor: JsonFlavor, index: usize) -> Result<i64> {
    match (flavor, n.opt("id")?) {
        (_, Some(id)) => id.i64(),
        (JsonFlavor::Nocturne, None) => Ok(index as i64),
        (JsonFlavor::GpuDrive, None) => Err(n.error("missing key id")),
    }
}

fn parse_object(
    n: &Node<'_>,
    flavor: JsonFlavor,
    steps: Option<usize>,
    index: usize,
) -> Result<RawObject> {
    let type_node = n.get("type")?;
    let object_type = match type_node.str()? {
        "vehicle" => ObjectType::Vehicle,
        "pedestrian" => ObjectType::Pedestrian,
        "cyclist" => ObjectType::Cyclist,
        "other" | "unset" => ObjectType::Other,
        t => {
            return Err(type_node.error(format!(
                "unknown object type {t:?} (expected vehicle, pedestrian, cyclist or other)"
            )));
        }
    };
    let position = per_step(n, "position", steps, |p| point(p, flavor))?;
    let steps = Some(position.len());
    let heading = per_step(n, "heading", steps, |h| h.f64())?;
    let velocity = per_step(n, "velocity", steps, |v| {
        Ok((v.get("x")?.f64()?, v.get("y")?.f64()?))
    })?;
    let valid = per_step(n, "valid", steps, |v| v.bool())?;
    let height = match flavor {
        JsonFlavor::GpuDrive => match n.opt("height")? {
            Some(h) => h.f64()?,
            None => {
                return Err(n.error(
                    "missing key `height`, which every GPUDrive object carries: the file looks \
                     like Nocturne's layout (objects without heights, headings in degrees); load \
                     it with format \"nocturne\", or leave the format out to have it detected",
                ));
            }
        },
        JsonFlavor::Nocturne => n
            .opt("height")?
            .map(|h| h.f64())
            .transpose()?
            .unwrap_or(NOCTURNE_DEFAULT_HEIGHT_M),
    };
    let length = n.get("length")?.f64()?;
    let width = n.get("width")?.f64()?;
    // Zero is an unknown size (real Nocturne files hold width = length = 0):
    // the scenario gives such states their type's default box.
    if valid.contains(&true) && !(length >= 0.0 && width >= 0.0 && height >= 0.0) {
        return Err(n.error(format!(
            "object size {length} x {width} x {height} m: sizes must be non-negative and finite (0 is unknown)"
        )));
    }
    Ok(RawObject {
        id: id_or_index(n, flavor, index)?,
        object_type,
        position,
        heading,
        velocity,
        valid,
        size: (length as f32, width as f32, height as f32),
    })
}

fn subtype<T>(road: &Node<'_>, offset: i64, from: fn(i32) -> Option<T>, default: T) -> Result<T> {
    let Some(id_node) = road.opt("map_element_id")? else {
        return Ok(default);
    };
    let id = id_node.i64()?;
    i32::try_from(id - offset)
        .ok()
        .and_then(from)
        .ok_or_else(|| {
            id_node.error(format!(
                "{id} is not a valid map_element_id for this road type"
            ))
        })
}

fn parse_document(text: &str, file: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| Error::Format {
        file: file.to_string(),
        detail: format!(
            "invalid JSON at line {}, column {}: {e}",
            e.line(),
            e.column()
        ),
    })
}

/// Parses one JSON scenario document of the given flavour; `file` names it
/// in errors (a GPUDrive object without `height` says how to read a
/// Nocturne file).
pub fn parse_json_scenario(text: &str, file: &str, flavor: JsonFlavor) -> Result<Scenario> {
    let doc = parse_document(text, file)?;
    from_json(&Node::root(&doc, file), file, flavor)
}

/// Parses one JSON scenario document whose flavour is told by its objects
/// ([`JsonFlavor::sniff`]); `file` names it in errors.
pub fn parse_json_scenario_sniffed(text: &str, file: &str) -> Result<Scenario> {
    let doc = parse_document(text, file)?;
    from_json(&Node::root(&doc, file), file, JsonFlavor::sniff(&doc))
}

fn from_json(root: &Node<'_>, file: &str, flavor: JsonFlavor) -> Result<Scenario> {
    let scenario_id = match (root.opt("scenario_id")?, root.opt("name")?, flavor) {
        (Some(n), _, _) | (None, Some(n), _) => n.str()?.to_string(),
        (None, None, JsonFlavor::Nocturne) => std::path::Path::new(file)
            .file_stem()
            .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned()),
        (None, None, JsonFlavor::GpuDrive) => return Err(root.error("missing key scenario_id")),
    };
    let objects_node = root.get("objects")?;
    let object_nodes = objects_node.items()?;
    if object_nodes.is_empty() {
        return Err(objects_node.error("no objects: the number of timesteps cannot be known"));
    }
    let mut raw = Vec::with_capacity(object_nodes.len());
    let mut steps = None;
    for (index, n) in object_nodes.iter().enumerate() {
        let o = parse_object(n, flavor, steps, index)?;
        steps = Some(o.position.len());
        raw.push(o);
    }
    let t = steps.unwrap_or(0);
    let current_time_index = JSON_CURRENT_TIME_INDEX.min(t.saturating_sub(1));

    let mut sdc_track_index = None;
    let mut objects_of_interest = Vec::new();
    let mut tracks_to_predict = Vec::new();
    if let Some(meta) = root.opt("metadata")? {
        if let Some(n) = meta.opt("sdc_track_index")? {
            sdc_track_index = Some(n.usize()?);
        }
        if let Some(n) = meta.opt("objects_of_interest")? {
            objects_of_interest = n.items()?.iter().map(|i| i.i64()).collect::<Result<_>>()?;
        }
        if let Some(n) = meta.opt("tracks_to_predict")? {
            for r in n.items()? {
                let d = match r.opt("difficulty")? {
                    Some(d) => {
                        let v = d.i64()?;
                        u8::try_from(v).ok().filter(|v| *v <= 2).ok_or_else(|| {
                            d.error(format!("{v} is not a valid difficulty (0, 1 or 2)"))
                        })?
                    }
                    None => 0,
                };
                tracks_to_predict.push(RequiredPrediction {
                    track_index: r.get("track_index")?.usize()?,
                    difficulty: d,
                });
            }
        }
    }

    let roads_node = root.get("roads")?;
    let road_nodes = roads_node.items()?;
    let mut raw_roads = Vec::with_capacity(road_nodes.len());
    for r in &road_nodes {
        let geometry = r
            .get("geometry")?
            .items()?
            .iter()
            .map(|p| point(p, flavor))
            .collect::<Result<Vec<_>>>()?;
        raw_roads.push(geometry);
    }

    // Origin: SDC at the current step, else the first valid state, else the first road point.
    let sdc_valid = sdc_track_index
        .and_then(|i| raw.get(i))
        .filter(|o| o.valid.get(current_time_index) == Some(&true))
        .map(|o| o.position[current_time_index]);
    let first_valid = || {
        raw.iter()
            .find_map(|o| o.valid.iter().position(|v| *v).map(|i| o.position[i]))
    };
    let first_road = || raw_roads.iter().find_map(|g| g.first().copied());
    let origin = sdc_valid
        .or_else(first_valid)
        .or_else(first_road)
        .map(|(x, y, z)| Origin { x, y, z })
        .unwrap_or_default();

    let to_rad = match flavor {
        JsonFlavor::GpuDrive => 1.0,
        JsonFlavor::Nocturne => std::f64::consts::PI / 180.0,
    };
    let tracks = raw
        .iter()
        .map(|o| Track {
            id: o.id,
            object_type: o.object_type,
            states: (0..t)
                .map(|i| {
                    if !o.valid[i] {
                        return TrackState::default();
                    }
                    let p = local(o.position[i], &origin);
                    TrackState {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                        heading: (o.heading[i] * to_rad) as f32,
                        vx: o.velocity[i].0 as f32,
                        vy: o.velocity[i].1 as f32,
                        length: o.size.0,
                        width: o.size.1,
                        height: o.size.2,
                        valid: true,
                    }
                })
                .collect(),
        })
        .collect();

    let mut map = RoadMap {
        connectivity: ConnectivitySource::DerivedFromGeometry,
        ..Default::default()
    };
    for (index, (r, geometry)) in road_nodes.iter().zip(&raw_roads).enumerate() {
        let id = id_or_index(r, flavor, index)?;
        let pts: Vec<MapPoint> = geometry.iter().map(|p| local(*p, &origin)).collect();
        let type_node = r.get("type")?;
        match type_node.str()? {
            "lane" => map.lanes.push(Lane::new(
                id,
                subtype(r, 0, LaneType::from_womd, LaneType::Undefined)?,
                0.0,
                pts,
            )),
            "road_line" => map.road_lines.push(RoadLine {
                id,
                line_type: subtype(r, 5, RoadLineType::from_womd, RoadLineType::Unknown)?,
                polyline: pts,
            }),
            "road_edge" => map.road_edges.push(RoadEdge {
                id,
                edge_type: subtype(r, 14, RoadEdgeType::from_womd, RoadEdgeType::Unknown)?,
                polyline: pts,
            }),
            "stop_sign" => map.stop_signs.push(StopSign {
                id,
                controlled_lanes: Vec::new(),
                position: *pts
                    .first()
                    .ok_or_else(|| r.get("geometry").map_or_else(|e| e, |g| g.error("empty")))?,
            }),
            "crosswalk" => map.crosswalks.push(PolygonFeature { id, polygon: pts }),
            "speed_bump" => map.speed_bumps.push(PolygonFeature { id, polygon: pts }),
            "driveway" => map.driveways.push(PolygonFeature { id, polygon: pts }),
            other => {
                return Err(type_node.error(format!("unknown road type {other:?}")));
            }
        }
    }
    derive_lane_connectivity(&mut map.lanes);

    let dynamic_map_states = match root.opt("tl_states")? {
        Some(n) => parse_tl_states(&n, t, &origin, flavor)?,
        None => Vec::new(),
    };

    let mut scenario = Scenario {
        scenario_id,
        timestamps: (0..t).map(|i| i as f64 * JSON_STEP_SECONDS).collect(),
        current_time_index,
        sdc_track_index,
        tracks,
        tracks_to_predict,
        objects_of_interest,
        map,
        dynamic_map_states,
        origin,
        unknown_sizes: 0,
    };
    scenario.fill_unknown_sizes();
    scenario.validate(file, 0)?;
    Ok(scenario)
}

/// Traffic lights: an object keyed by lane id (or a list of entries with a
/// `lane_id`), each `{state: [name], x: [..], y: [..], z?: [..],
/// time_index?: [..]}`: one entry per observed step, at `time_index[i]`
/// (or step `i` when absent). Empty input gives no dynamic map states.
fn parse_tl_states(
    n: &Node<'_>,
    steps: usize,
    origin: &Origin,
    flavor: JsonFlavor,
) -> Result<Vec<DynamicMapState>> {
    let entries: Vec<(i64, Node<'_>)> = match n.value {
        Value::Object(_) => n
            .members()?
            .into_iter()
            .map(|(k, v)| {
                let id = k
                    .parse::<i64>()
                    .map_err(|_| v.error(format!("key {k:?} is not a lane id")))?;
                Ok((id, v))
            })
            .collect::<Result<_>>()?,
        Value::Array(_) => n
            .items()?
            .into_iter()
            .map(|v| Ok((v.get("lane_id")?.i64()?, v)))
            .collect::<Result<_>>()?,
        _ => return Err(n.error("expected an object or an array of traffic lights")),
    };
    if entries.is_empty() {
        return Ok(Vec::new());
    }
    let mut out = vec![DynamicMapState::default(); steps];
    for (lane_id, e) in entries {
        let states = e.get("state")?.items()?;
        let xs = e.get("x")?.items()?;
        let ys = e.get("y")?.items()?;
        let zs = match (flavor, e.opt("z")?) {
            (JsonFlavor::GpuDrive, Some(z)) => Some(z.items()?),
            _ => None,
        };
        let times = e.opt("time_index")?.map(|t| t.items()).transpose()?;
        for (i, s) in states.iter().enumerate() {
            let name = s.str()?;
            let state = SignalState::from_name(name)
                .ok_or_else(|| s.error(format!("unknown signal state {name:?}")))?;
            let nth = |v: &[Node<'_>], what: &str| -> Result<f64> {
                v.get(i)
                    .ok_or_else(|| e.error(format!("`{what}` is shorter than `state`")))?
                    .f64()
            };
            let x = nth(&xs, "x")?;
            let y = nth(&ys, "y")?;
            let z = zs
                .as_deref()
                .map(|zs| nth(zs, "z"))
                .transpose()?
                .unwrap_or(0.0);
            let step = match &times {
                Some(ts) => ts
                    .get(i)
                    .ok_or_else(|| e.error("`time_index` is shorter than `state`"))?
                    .usize()?,
                None => i,
            };
            let slot = out.get_mut(step).ok_or_else(|| {
                e.error(format!(
                    "time index {step} is out of range for {steps} steps"
                ))
            })?;
            slot.lane_states.push(SignalLaneState {
                lane_id,
                state,
                stop_point: local((x, y, z), origin),
            });
        }
    }
    Ok(out)
}
