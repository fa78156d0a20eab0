//! Recorded agent tracks.

/// Kind of road user.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ObjectType {
    /// Car, truck, bus.
    Vehicle,
    /// Person on foot.
    Pedestrian,
    /// Bicycle or motorcycle rider.
    Cyclist,
    /// Anything else, including WOMD's `TYPE_UNSET`.
    Other,
}

impl ObjectType {
    /// All types, in the order used by summaries.
    pub const ALL: [ObjectType; 4] = [
        ObjectType::Vehicle,
        ObjectType::Pedestrian,
        ObjectType::Cyclist,
        ObjectType::Other,
    ];

    /// Lower-case name (`"vehicle"`, `"pedestrian"`, `"cyclist"`, `"other"`).
    pub fn as_str(self) -> &'static str {
        match self {
            ObjectType::Vehicle => "vehicle",
            ObjectType::Pedestrian => "pedestrian",
            ObjectType::Cyclist => "cyclist",
            ObjectType::Other => "other",
        }
    }
}

/// The state of one track at one timestep.
///
/// Positions in the scenario frame (metres), heading in radians, velocity in
/// the scenario frame (m/s), box size in metres. When `valid` is false the
/// object was not observed at that step and every other field is zero:
/// never use such a state as data.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrackState {
    /// Box centre x (m).
    pub x: f32,
    /// Box centre y (m).
    pub y: f32,
    /// Box centre z (m).
    pub z: f32,
    /// Yaw of the box's long axis (rad, counter-clockwise from +x).
    pub heading: f32,
    /// Velocity along x (m/s).
    pub vx: f32,
    /// Velocity along y (m/s).
    pub vy: f32,
    /// Box length along the heading (m).
    pub length: f32,
    /// Box width (m).
    pub width: f32,
    /// Box height (m).
    pub height: f32,
    /// Whether the object was observed at this step.
    pub valid: bool,
}

impl TrackState {
    /// Speed (m/s), the norm of `(vx, vy)`.
    pub fn speed(&self) -> f32 {
        self.vx.hypot(self.vy)
    }
}

/// One recorded object over the whole scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The object's id in the source data (unique within a scenario).
    pub id: i64,
    /// What kind of road user it is.
    pub object_type: ObjectType,
    /// One state per timestep: `states.len() == scenario.num_timesteps()`.
    pub states: Vec<TrackState>,
}

impl Track {
    /// Number of valid states.
    pub fn num_valid(&self) -> usize {
        self.states.iter().filter(|s| s.valid).count()
    }
}
