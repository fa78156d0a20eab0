//! The colours of rendered frames.

use crate::sim::Controller;

/// A palette entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Colour {
    /// Off the road.
    Background,
    /// Road edges.
    RoadEdge,
    /// Lane centrelines.
    Lane,
    /// Painted road lines.
    RoadLine,
    /// Crosswalks.
    Crosswalk,
    /// Red signal.
    SignalStop,
    /// Yellow signal.
    SignalCaution,
    /// Green signal.
    SignalGo,
    /// Agents replaying their log.
    Log,
    /// IDM agents.
    Idm,
    /// Agents driven by external actions.
    External,
    /// Agents driven by a policy.
    Policy,
    /// Constant-velocity and static agents.
    Kinematic,
    /// The SDC's route.
    Route,
    /// Outline of the SDC's box.
    SdcOutline,
}

/// RGB of each [`Colour`], in order.
pub const PALETTE: [[u8; 3]; 15] = [
    [28, 30, 34],
    [205, 205, 205],
    [78, 84, 104],
    [150, 140, 70],
    [96, 96, 100],
    [230, 45, 45],
    [240, 200, 40],
    [40, 200, 70],
    [70, 130, 230],
    [245, 140, 40],
    [225, 60, 200],
    [60, 220, 220],
    [150, 150, 150],
    [250, 250, 130],
    [255, 255, 255],
];

impl Colour {
    /// The colour an agent with `controller` is drawn in.
    pub fn of(controller: Controller) -> Self {
        match controller {
            Controller::Log => Colour::Log,
            Controller::Idm => Colour::Idm,
            Controller::External => Colour::External,
            Controller::Policy => Colour::Policy,
            Controller::ConstantVelocity | Controller::Static => Colour::Kinematic,
        }
    }

    /// Its RGB value.
    pub fn rgb(self) -> [u8; 3] {
        PALETTE[self as usize]
    }
}
