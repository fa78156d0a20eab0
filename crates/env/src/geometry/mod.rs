//! Planar geometry used by the simulator: angles, arc-length paths, boxes.

mod angle;
mod boxes;
mod path;

pub use angle::wrap_angle;
pub use boxes::{box_corners, boxes_overlap};
pub use path::{Path, PathPoint, Projection};
