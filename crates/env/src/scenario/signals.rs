//! Traffic-signal states over time.

use super::coded_enum::coded_enum;
use super::map::MapPoint;

coded_enum! {
    /// State of the signal controlling one lane (WOMD `TrafficSignalLaneState.State`).
    pub enum SignalState {
        /// Not known (0).
        Unknown = "unknown",
        /// Red arrow (1).
        ArrowStop = "arrow_stop",
        /// Yellow arrow (2).
        ArrowCaution = "arrow_caution",
        /// Green arrow (3).
        ArrowGo = "arrow_go",
        /// Red (4).
        Stop = "stop",
        /// Yellow (5).
        Caution = "caution",
        /// Green (6).
        Go = "go",
        /// Flashing red (7).
        FlashingStop = "flashing_stop",
        /// Flashing yellow (8).
        FlashingCaution = "flashing_caution",
    }
}

/// The signal of one controlled lane at one timestep.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalLaneState {
    /// Id of the lane the signal controls (a [`super::Lane::id`]).
    pub lane_id: i64,
    /// The signal's state.
    pub state: SignalState,
    /// Where a vehicle on that lane must stop, in the scenario frame (m).
    pub stop_point: MapPoint,
}

/// All signal lane states at one timestep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DynamicMapState {
    /// One entry per controlled lane observed at this step.
    pub lane_states: Vec<SignalLaneState>,
}
