//! Counts that describe a scenario at a glance (what `mdgsim inspect` prints).

use serde::Serialize;

use super::model::Scenario;
use super::tracks::ObjectType;

/// Number of tracks of each type.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TrackTypeCounts {
    /// Vehicles.
    pub vehicle: usize,
    /// Pedestrians.
    pub pedestrian: usize,
    /// Cyclists.
    pub cyclist: usize,
    /// Everything else.
    pub other: usize,
}

/// Number of map features of each kind.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MapFeatureCounts {
    /// Lane centrelines.
    pub lane: usize,
    /// Road lines.
    pub road_line: usize,
    /// Road edges.
    pub road_edge: usize,
    /// Crosswalks.
    pub crosswalk: usize,
    /// Speed bumps.
    pub speed_bump: usize,
    /// Stop signs.
    pub stop_sign: usize,
    /// Driveways.
    pub driveway: usize,
}

/// A scenario's vital statistics; serialises to the JSON of `mdgsim inspect --json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The scenario id.
    pub scenario_id: String,
    /// Number of timesteps.
    pub num_timesteps: usize,
    /// Index of the current step.
    pub current_time_index: usize,
    /// Index of the SDC's track (`null` when unknown).
    pub sdc_track_index: Option<usize>,
    /// Number of tracks.
    pub num_tracks: usize,
    /// Tracks per type.
    pub track_types: TrackTypeCounts,
    /// Valid states over all tracks and steps.
    pub valid_states: usize,
    /// Track indices to predict, in the source's order.
    pub tracks_to_predict: Vec<usize>,
    /// Number of map features.
    pub num_map_features: usize,
    /// Map features per kind.
    pub map_feature_types: MapFeatureCounts,
    /// Polyline and polygon points over all map features (stop-sign positions excluded).
    pub map_polyline_points: usize,
    /// Number of timesteps with a dynamic map state.
    pub dynamic_map_states_steps: usize,
    /// Signal lane states summed over all timesteps.
    pub signal_lane_states: usize,
    /// Valid states whose source recorded no size and that took their
    /// type's default box ([`Scenario::unknown_sizes`]).
    pub unknown_sizes: usize,
    /// Where lane connectivity comes from: `"recorded"` or `"derived_from_geometry"`.
    pub lane_connectivity: &'static str,
}

impl Scenario {
    /// Computes the [`Summary`].
    pub fn summary(&self) -> Summary {
        let mut track_types = TrackTypeCounts::default();
        for t in &self.tracks {
            *match t.object_type {
                ObjectType::Vehicle => &mut track_types.vehicle,
                ObjectType::Pedestrian => &mut track_types.pedestrian,
                ObjectType::Cyclist => &mut track_types.cyclist,
                ObjectType::Other => &mut track_types.other,
            } += 1;
        }
        let m = &self.map;
        Summary {
            scenario_id: self.scenario_id.clone(),
            num_timesteps: self.num_timesteps(),
            current_time_index: self.current_time_index,
            sdc_track_index: self.sdc_track_index,
            num_tracks: self.tracks.len(),
            track_types,
            valid_states: self.tracks.iter().map(|t| t.num_valid()).sum(),
            tracks_to_predict: self
                .tracks_to_predict
                .iter()
                .map(|p| p.track_index)
                .collect(),
            num_map_features: m.num_features(),
            map_feature_types: MapFeatureCounts {
                lane: m.lanes.len(),
                road_line: m.road_lines.len(),
                road_edge: m.road_edges.len(),
                crosswalk: m.crosswalks.len(),
                speed_bump: m.speed_bumps.len(),
                stop_sign: m.stop_signs.len(),
                driveway: m.driveways.len(),
            },
            map_polyline_points: m.num_polyline_points(),
            dynamic_map_states_steps: self.dynamic_map_states.len(),
            signal_lane_states: self
                .dynamic_map_states
                .iter()
                .map(|d| d.lane_states.len())
                .sum(),
            unknown_sizes: self.unknown_sizes,
            lane_connectivity: match m.connectivity {
                super::map::ConnectivitySource::Recorded => "recorded",
                super::map::ConnectivitySource::DerivedFromGeometry => "derived_from_geometry",
            },
        }
    }
}
