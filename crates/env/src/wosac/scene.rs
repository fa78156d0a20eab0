//! What the metrics read of a scenario, in `f32` global coordinates as the
//! official code builds it (`ObjectTrajectories.from_scenario`: the
//! proto's doubles rounded to `f32`, invalid states keeping their raw
//! values), and the 91-step trajectories of one rollout
//! (`converters.joint_scene_to_trajectories`).
//!
//! A [`LogScene`] is made from the WOMD `Scenario` proto itself
//! ([`LogScene::from_proto`], exact) or from a loaded [`Scenario`]
//! ([`LogScene::from_scenario`], through [`crate::io::to_proto`]: local
//! coordinates plus the origin, invalid states zero).

use super::proto::ScenarioRollouts;
use super::submission::{ROLLOUTS, SIM_STEPS};
use crate::error::{Error, Result};
use crate::io::womd_proto as pb;
use crate::scenario::Scenario;

/// Logged steps before the simulated ones (the current step is the last).
pub const HISTORY_STEPS: usize = 11;
/// Steps of a whole trajectory: history and simulation.
pub const STEPS: usize = HISTORY_STEPS + SIM_STEPS;
/// The current step.
pub const CURRENT: usize = HISTORY_STEPS - 1;
/// WOMD's `TYPE_SURFACE_STREET` lane type.
const SURFACE_STREET: i32 = 2;
/// WOMD's `TYPE_VEHICLE` object type.
pub const VEHICLE: i32 = 1;

/// One sim agent: a track valid at the current step.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// Track id.
    pub id: i64,
    /// WOMD object type (1 vehicle, 2 pedestrian, 3 cyclist).
    pub object_type: i32,
    /// Length, width, height at the current step (m): every rollout's.
    pub length: f32,
    /// Width (m).
    pub width: f32,
    /// Height (m).
    pub height: f32,
    /// Velocity at the current step (m/s, global x and y).
    pub velocity: [f32; 2],
    /// The logged trajectory, `[STEPS]`, raw values where invalid.
    pub log: Trajectory,
    /// Logged validity, `[STEPS]`.
    pub valid: Vec<bool>,
}

/// Positions and headings of one object over [`STEPS`] steps (global m, rad).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// x (m), `[STEPS]`.
    pub x: Vec<f32>,
    /// y (m).
    pub y: Vec<f32>,
    /// z (m).
    pub z: Vec<f32>,
    /// Heading (rad).
    pub heading: Vec<f32>,
}

/// One traffic-signal state of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Signal {
    /// The controlled lane's id.
    pub lane: i64,
    /// WOMD `TrafficSignalLaneState.State` (1 arrow stop, 4 stop, ...).
    pub state: i32,
    /// Stop point (global x, y, m).
    pub stop_point: [f32; 2],
}

/// The scenario as the metrics read it.
#[derive(Clone, Debug, PartialEq)]
pub struct LogScene {
    /// The scenario's id.
    pub scenario_id: String,
    /// The sim agents, in track order.
    pub agents: Vec<Agent>,
    /// Rows of [`Self::agents`] that are evaluated (the SDC and the tracks
    /// to predict), by increasing id.
    pub eval: Vec<usize>,
    /// Road edges with at least two points, `[edge][point]` of `(x, y, z)`.
    pub road_edges: Vec<Vec<[f32; 3]>>,
    /// Surface-street lanes with at least two points: id and polyline.
    pub lanes: Vec<(i64, Vec<[f32; 3]>)>,
    /// Signal states per step, `[steps][signal]` (as many steps as the
    /// scenario records; empty when it records none).
    pub signals: Vec<Vec<Signal>>,
}

fn point(p: &pb::MapPoint) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

impl LogScene {
    /// Reads `scenario` as the official code does; `file` names it in
    /// errors. A scenario with fewer than [`STEPS`] steps, or with an
    /// evaluated object that is not a sim agent, is refused.
    pub fn from_proto(scenario: &pb::Scenario, file: &str) -> Result<Self> {
        let err = |detail: String| Error::Format {
            file: file.to_string(),
            detail: format!("scenario {}: {detail}", scenario.scenario_id),
        };
        if usize::try_from(scenario.current_time_index).ok() != Some(CURRENT) {
            return Err(err(format!(
                "the current time index is {}; the Sim Agents challenge needs {CURRENT} (11 logged steps)",
                scenario.current_time_index
            )));
        }
        let mut agents = Vec::new();
        for t in &scenario.tracks {
            if t.states.len() < STEPS {
                return Err(err(format!(
                    "track {} has {} states; the challenge needs {STEPS} (1.1 s of history and 8 s to score)",
                    t.id,
                    t.states.len()
                )));
            }
            let now = &t.states[CURRENT];
            if !now.valid {
                continue;
            }
            let mut log = Trajectory::default();
            let mut valid = Vec::with_capacity(STEPS);
            for s in &t.states[..STEPS] {
                log.x.push(s.center_x as f32);
                log.y.push(s.center_y as f32);
                log.z.push(s.center_z as f32);
                log.heading.push(s.heading);
                valid.push(s.valid);
            }
            agents.push(Agent {
                id: i64::from(t.id),
                object_type: t.object_type,
                length: now.length,
                width: now.width,
                height: now.height,
                velocity: [now.velocity_x, now.velocity_y],
                log,
                valid,
            });
        }
        let track_id = |i: i32| -> Result<i64> {
            usize::try_from(i)
                .ok()
                .and_then(|i| scenario.tracks.get(i))
                .map(|t| i64::from(t.id))
                .ok_or_else(|| err(format!("track index {i} is out of range")))
        };
        let mut ids = vec![track_id(scenario.sdc_track_index)?];
        for r in &scenario.tracks_to_predict {
            ids.push(track_id(r.track_index)?);
        }
        ids.sort_unstable();
        ids.dedup();
        let eval = ids
            .iter()
            .map(|id| {
                agents.iter().position(|a| a.id == *id).ok_or_else(|| {
                    err(format!(
                        "evaluated object {id} is not valid at the current step"
                    ))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut road_edges = Vec::new();
        let mut lanes = Vec::new();
        for f in &scenario.map_features {
            match &f.feature_data {
                Some(pb::FeatureData::RoadEdge(e)) if e.polyline.len() >= 2 => {
                    road_edges.push(e.polyline.iter().map(point).collect());
                }
                Some(pb::FeatureData::Lane(l))
                    if l.r#type == SURFACE_STREET && l.polyline.len() >= 2 =>
                {
                    lanes.push((f.id, l.polyline.iter().map(point).collect()));
                }
                _ => {}
            }
        }
        let signals = scenario
            .dynamic_map_states
            .iter()
            .map(|d| {
                d.lane_states
                    .iter()
                    .map(|s| Signal {
                        lane: s.lane,
                        state: s.state,
                        stop_point: s
                            .stop_point
                            .as_ref()
                            .map_or([0.0, 0.0], |p| [p.x as f32, p.y as f32]),
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            scenario_id: scenario.scenario_id.clone(),
            agents,
            eval,
            road_edges,
            lanes,
            signals,
        })
    }

    /// Reads a loaded scenario (built-in or from any format) through its
    /// WOMD proto: global coordinates are local ones plus the origin.
    pub fn from_scenario(scenario: &Scenario) -> Result<Self> {
        Self::from_proto(&crate::io::to_proto(scenario), "<scenario>")
    }

    /// Ids of the sim agents, in track order.
    pub fn sim_agent_ids(&self) -> Vec<i64> {
        self.agents.iter().map(|a| a.id).collect()
    }

    /// Ids of the evaluated objects, increasing.
    pub fn eval_ids(&self) -> Vec<i64> {
        self.eval.iter().map(|&r| self.agents[r].id).collect()
    }

    /// The logged future as one rollout (`converters.scenario_to_joint_scene`).
    pub fn log_sample(&self) -> Sample {
        Sample {
            traj: self.agents.iter().map(|a| a.log.clone()).collect(),
            valid: self.agents.iter().map(|a| a.valid.clone()).collect(),
        }
    }

    /// The rollouts' samples: the log's history, then each joint scene's
    /// 80 steps (valid) for every agent. `rollouts` must have passed
    /// [`super::validate_rollouts`] against this scene.
    pub fn samples(&self, rollouts: &ScenarioRollouts) -> Result<Vec<Sample>> {
        if rollouts.joint_scenes.len() != ROLLOUTS {
            return Err(Error::Config(format!(
                "scenario {}: expected {ROLLOUTS} rollouts, got {}",
                self.scenario_id,
                rollouts.joint_scenes.len()
            )));
        }
        let mut valid = vec![vec![true; STEPS]; self.agents.len()];
        for (v, a) in valid.iter_mut().zip(&self.agents) {
            v[..HISTORY_STEPS].copy_from_slice(&a.valid[..HISTORY_STEPS]);
        }
        rollouts
            .joint_scenes
            .iter()
            .enumerate()
            .map(|(r, scene)| {
                let traj = self
                    .agents
                    .iter()
                    .map(|a| {
                        let st = scene
                            .simulated_trajectories
                            .iter()
                            .find(|t| i64::from(t.object_id) == a.id)
                            .filter(|t| {
                                [&t.center_x, &t.center_y, &t.center_z, &t.heading]
                                    .iter()
                                    .all(|v| v.len() == SIM_STEPS)
                            })
                            .ok_or_else(|| {
                                Error::Config(format!(
                                    "scenario {}: rollout {r} has no 80-step trajectory of object {}",
                                    self.scenario_id, a.id
                                ))
                            })?;
                        let join = |h: &[f32], s: &[f32]| {
                            let mut v = h[..HISTORY_STEPS].to_vec();
                            v.extend_from_slice(s);
                            v
                        };
                        Ok(Trajectory {
                            x: join(&a.log.x, &st.center_x),
                            y: join(&a.log.y, &st.center_y),
                            z: join(&a.log.z, &st.center_z),
                            heading: join(&a.log.heading, &st.heading),
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(Sample {
                    traj,
                    valid: valid.clone(),
                })
            })
            .collect()
    }
}

/// Reads every scenario of `path`, as the simulator loads it and as the
/// metrics see it: WOMD records from their protos (exact), JSON scenarios
/// through their model. `format` `None` infers it from the file name.
pub fn read_log_scenes(
    path: &std::path::Path,
    format: Option<crate::io::Format>,
) -> Result<Vec<(Scenario, LogScene)>> {
    read_records(path, format, None).map(|(out, _)| out)
}

/// Reads the scenarios at `records` (0-based, increasing) of `path` in
/// one pass, skipping the records before and between them undecoded; a
/// record past the file's end is an error naming it.
pub fn read_log_scenes_at(
    path: &std::path::Path,
    format: Option<crate::io::Format>,
    records: &[usize],
) -> Result<Vec<(Scenario, LogScene)>> {
    if records.windows(2).any(|w| w[0] >= w[1]) {
        return Err(Error::Config(format!(
            "{}: records must be increasing, got {records:?}",
            path.display()
        )));
    }
    let (out, available) = read_records(path, format, Some(records))?;
    if out.len() < records.len() {
        return Err(Error::IndexOutOfRange {
            file: path.display().to_string(),
            index: records[out.len()],
            available,
        });
    }
    Ok(out)
}

fn read_records(
    path: &std::path::Path,
    format: Option<crate::io::Format>,
    wanted: Option<&[usize]>,
) -> Result<(Vec<(Scenario, LogScene)>, usize)> {
    use prost::Message;
    let format = match format {
        Some(f) => f,
        None => crate::io::Format::infer(path)?,
    };
    let file = path.display().to_string();
    let mut out = Vec::new();
    let mut next = wanted.map(|w| w.iter().copied().peekable());
    // Records seen (read or skipped) up to where the reading stopped.
    let seen;
    let decode = |buf: &[u8], record: usize| -> Result<(Scenario, LogScene)> {
        // The model's checks first: they name the record and field.
        let model = crate::io::decode_scenario(buf, &file, record)?;
        let proto = pb::Scenario::decode(buf).map_err(|e| Error::Format {
            file: file.clone(),
            detail: format!("record {record}: not a Scenario protobuf: {e}"),
        })?;
        let scene = LogScene::from_proto(&proto, &format!("{file} (record {record})"))?;
        Ok((model, scene))
    };
    if let (crate::io::Format::Womd, Some(wanted)) = (format, wanted)
        && !crate::io::is_gzip(path)?
    {
        // Each wanted record read at its offset through the shard's index.
        let index = crate::io::RecordIndex::open(path, &Default::default())?;
        let mut buf = Vec::new();
        for &r in wanted.iter().take_while(|&&r| r < index.records()) {
            let record = index.read_payload(path, r, &mut buf)?;
            out.push(decode(&buf, record)?);
        }
        seen = index.records();
    } else if format == crate::io::Format::Womd {
        let mut reader = crate::io::TfRecordReader::open(path)?;
        let mut buf = Vec::new();
        loop {
            let record = reader.position();
            match next.as_mut().map(|n| n.peek().copied()) {
                Some(None) => break,
                Some(Some(r)) if r > record => {
                    if !reader.skip_record()? {
                        break;
                    }
                    continue;
                }
                Some(Some(_)) => {
                    next.as_mut().map(|n| n.next());
                }
                None => {}
            }
            if !reader.read_record(&mut buf)? {
                break;
            }
            out.push(decode(&buf, record)?);
        }
        seen = reader.position();
    } else if wanted.is_none_or(|w| w.first() == Some(&0)) {
        for s in crate::io::ScenarioReader::open(path, Some(format))? {
            let s = s?;
            let scene = LogScene::from_scenario(&s)?;
            out.push((s, scene));
        }
        seen = out.len();
    } else {
        seen = 1;
    }
    Ok((out, seen))
}

/// One joint scene over [`STEPS`] steps: every agent's trajectory and
/// validity (`[agents]` of `[STEPS]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Trajectories, in [`LogScene::agents`] order.
    pub traj: Vec<Trajectory>,
    /// Validity, `[agents][STEPS]`.
    pub valid: Vec<Vec<bool>>,
}
