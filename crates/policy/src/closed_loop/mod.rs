//! MDG in the loop: the controller that drives any subset of agents as the
//! simulator's `Policy` (replanning, known rows, reuse, route guidance),
//! the scene-wide keeping apart of its plans, and the actor that acts for
//! an RL env's own agents.

pub mod actor;
pub mod controller;
pub mod scene_apart;

pub use actor::MdgActor;
pub use controller::{ClosedLoopStats, ControllerOptions, MdgController, RouteFrom};
