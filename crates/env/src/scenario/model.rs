//! The [`Scenario`] type.

use super::map::RoadMap;
use super::signals::DynamicMapState;
use super::tracks::Track;
use crate::error::{Error, Result};

/// The translation from the source's global frame to the scenario frame:
/// `global = local as f64 + origin` (metres).
///
/// Loaders pick the SDC's position at the current time index when it is
/// valid, else the first valid state of any track, else the first map point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Origin {
    /// Global x of the scenario frame's origin (m).
    pub x: f64,
    /// Global y (m).
    pub y: f64,
    /// Global z (m).
    pub z: f64,
}

/// A track the benchmark asks to be predicted (WOMD `RequiredPrediction`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RequiredPrediction {
    /// Index into [`Scenario::tracks`].
    pub track_index: usize,
    /// Difficulty level: 0 none, 1 level 1, 2 level 2.
    pub difficulty: u8,
}

/// One recorded driving scene: tracks, map and signal states.
///
/// Invariants (checked by [`Scenario::validate`], which every loader calls):
/// every track has `num_timesteps()` states; `current_time_index`,
/// `sdc_track_index` and every `tracks_to_predict` index are in range;
/// `dynamic_map_states` is empty or has one entry per timestep; valid
/// states and map points are finite.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scenario {
    /// The source's scenario id (WOMD: 16 hex digits).
    pub scenario_id: String,
    /// Time of each step (s), `[num_timesteps]`; 0.1 s apart in WOMD.
    pub timestamps: Vec<f64>,
    /// Index of the "current" step: steps `0..=current_time_index` are history
    /// (10 in WOMD: 11 history steps, 80 future).
    pub current_time_index: usize,
    /// Index into `tracks` of the self-driving car; `None` when the source
    /// does not say (Nocturne JSON).
    pub sdc_track_index: Option<usize>,
    /// All recorded objects.
    pub tracks: Vec<Track>,
    /// Tracks to predict, with difficulty.
    pub tracks_to_predict: Vec<RequiredPrediction>,
    /// Ids ([`Track::id`]) of objects of interest (interacting agents).
    pub objects_of_interest: Vec<i64>,
    /// The static map.
    pub map: RoadMap,
    /// Signal states per timestep, `[num_timesteps]` or empty when the
    /// source records none.
    pub dynamic_map_states: Vec<DynamicMapState>,
    /// The global position of the scenario frame's origin.
    pub origin: Origin,
    /// Valid states whose source recorded no size (zero length or width)
    /// and that took their type's [`super::ObjectType::default_box`]
    /// (set by [`Scenario::fill_unknown_sizes`], which every loader calls).
    pub unknown_sizes: usize,
}

/// Farthest a valid state or map point may lie from the scenario origin
/// (m); real scenes span a few kilometres.
pub const MAX_COORDINATE_M: f32 = 1.0e6;

impl Scenario {
    /// Number of timesteps.
    pub fn num_timesteps(&self) -> usize {
        self.timestamps.len()
    }

    /// The SDC's track, when known.
    pub fn sdc(&self) -> Option<&Track> {
        self.sdc_track_index.and_then(|i| self.tracks.get(i))
    }

    /// Index of the track with this id.
    pub fn track_index(&self, id: i64) -> Option<usize> {
        self.tracks.iter().position(|t| t.id == id)
    }

    /// Gives every valid state with a zero length or width its type's
    /// default box ([`super::TrackState::fill_unknown_size`]) and adds the
    /// number of such states to [`Scenario::unknown_sizes`]. Loaders call
    /// it before [`Scenario::validate`], which still refuses negative and
    /// non-finite sizes.
    pub fn fill_unknown_sizes(&mut self) {
        for track in &mut self.tracks {
            for s in &mut track.states {
                self.unknown_sizes += usize::from(s.fill_unknown_size(track.object_type));
            }
        }
    }

    /// Checks the invariants listed on [`Scenario`]; `file` and `record`
    /// name the source in the error.
    pub fn validate(&self, file: &str, record: usize) -> Result<()> {
        let t = self.num_timesteps();
        let err = |field: String, detail: String| Err(Error::schema(file, record, field, detail));
        if t == 0 {
            return err("timestamps".into(), "the scenario has no timesteps".into());
        }
        if self.current_time_index >= t {
            return err(
                "current_time_index".into(),
                format!(
                    "{} is out of range for {t} timesteps",
                    self.current_time_index
                ),
            );
        }
        for (i, track) in self.tracks.iter().enumerate() {
            if track.states.len() != t {
                return err(
                    format!("tracks[{i}].states"),
                    format!(
                        "track id {} has {} states, expected one per timestep ({t})",
                        track.id,
                        track.states.len()
                    ),
                );
            }
        }
        if let Some(sdc) = self.sdc_track_index
            && sdc >= self.tracks.len()
        {
            return err(
                "sdc_track_index".into(),
                format!("{sdc} is out of range for {} tracks", self.tracks.len()),
            );
        }
        for (i, p) in self.tracks_to_predict.iter().enumerate() {
            if p.track_index >= self.tracks.len() {
                return err(
                    format!("tracks_to_predict[{i}].track_index"),
                    format!(
                        "{} is out of range for {} tracks",
                        p.track_index,
                        self.tracks.len()
                    ),
                );
            }
        }
        for (i, track) in self.tracks.iter().enumerate() {
            if let Some(k) = track.states.iter().position(|s| {
                s.valid
                    && ![
                        s.x, s.y, s.z, s.heading, s.vx, s.vy, s.length, s.width, s.height,
                    ]
                    .iter()
                    .all(|v| v.is_finite())
            }) {
                return err(
                    format!("tracks[{i}].states[{k}]"),
                    format!(
                        "track id {} has a non-finite value in a valid state",
                        track.id
                    ),
                );
            }
            if let Some(k) = track
                .states
                .iter()
                .position(|s| s.valid && [s.x, s.y, s.z].iter().any(|v| v.abs() > MAX_COORDINATE_M))
            {
                return err(
                    format!("tracks[{i}].states[{k}]"),
                    format!(
                        "track id {} is more than {MAX_COORDINATE_M} m from the scenario origin",
                        track.id
                    ),
                );
            }
            if let Some(k) = track
                .states
                .iter()
                .position(|s| s.valid && !(s.length > 0.0 && s.width > 0.0 && s.height >= 0.0))
            {
                let s = track.states[k];
                return err(
                    format!("tracks[{i}].states[{k}]"),
                    format!(
                        "track id {} has a valid state of size {} x {} x {} m: sizes must be non-negative and finite (a zero length or width is unknown and takes the type's default box)",
                        track.id, s.length, s.width, s.height
                    ),
                );
            }
        }
        let m = &self.map;
        let finite = |pts: &[super::map::MapPoint]| {
            pts.iter().all(|p| {
                [p.x, p.y, p.z]
                    .iter()
                    .all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M)
            })
        };
        let bad = m
            .lanes
            .iter()
            .map(|l| (l.id, &l.polyline))
            .chain(m.road_lines.iter().map(|l| (l.id, &l.polyline)))
            .chain(m.road_edges.iter().map(|e| (e.id, &e.polyline)))
            .chain(
                [&m.crosswalks, &m.speed_bumps, &m.driveways]
                    .into_iter()
                    .flatten()
                    .map(|p| (p.id, &p.polygon)),
            )
            .find(|(_, pts)| !finite(pts));
        if let Some((id, _)) = bad {
            return err(
                format!("map feature id {id}"),
                format!(
                    "has a non-finite coordinate or one more than {MAX_COORDINATE_M} m from the scenario origin"
                ),
            );
        }
        if let Some(st) = m
            .stop_signs
            .iter()
            .find(|st| !finite(std::slice::from_ref(&st.position)))
        {
            return err(
                format!("stop sign id {}", st.id),
                format!("has a non-finite position or one more than {MAX_COORDINATE_M} m away"),
            );
        }
        for (k, d) in self.dynamic_map_states.iter().enumerate() {
            if let Some(l) = d
                .lane_states
                .iter()
                .find(|l| !finite(std::slice::from_ref(&l.stop_point)))
            {
                return err(
                    format!("dynamic_map_states[{k}]"),
                    format!("signal of lane {} has a non-finite stop point", l.lane_id),
                );
            }
        }
        if !self.dynamic_map_states.is_empty() && self.dynamic_map_states.len() != t {
            return err(
                "dynamic_map_states".into(),
                format!(
                    "{} entries, expected none or one per timestep ({t})",
                    self.dynamic_map_states.len()
                ),
            );
        }
        Ok(())
    }
}
