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

    /// The box `(length, width, height)` in metres given to a valid state
    /// whose source records no size (a zero length or width, as in real
    /// Nocturne and WOMD logs): a mid-size car 4.5 x 2.0 x 1.5, a
    /// pedestrian 0.8 x 0.8 x 1.8, a cyclist with the bicycle 1.9 x 0.8 x
    /// 1.8, anything else 1.0 x 1.0 x 1.0. Only the unknown dimensions are
    /// replaced (see [`TrackState::fill_unknown_size`]).
    pub fn default_box(self) -> (f32, f32, f32) {
        match self {
            ObjectType::Vehicle => (4.5, 2.0, 1.5),
            ObjectType::Pedestrian => (0.8, 0.8, 1.8),
            ObjectType::Cyclist => (1.9, 0.8, 1.8),
            ObjectType::Other => (1.0, 1.0, 1.0),
        }
    }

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
    /// Takes a zero length or width of a valid state as unknown and gives
    /// it that dimension of `object_type`'s [`ObjectType::default_box`]
    /// (with the default height when the height is zero too); returns
    /// whether anything was replaced. Negative and non-finite sizes are
    /// left for [`crate::scenario::Scenario::validate`] to refuse.
    pub fn fill_unknown_size(&mut self, object_type: ObjectType) -> bool {
        if !self.valid || (self.length != 0.0 && self.width != 0.0) {
            return false;
        }
        let (length, width, height) = object_type.default_box();
        if self.length == 0.0 {
            self.length = length;
        }
        if self.width == 0.0 {
            self.width = width;
        }
        if self.height == 0.0 {
            self.height = height;
        }
        true
    }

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
