//! Planar geometry used by the simulator: angles, arc-length paths, boxes.

mod angle;
mod boxes;
mod curves;
mod path;
mod polygon;
mod rounding;

pub use angle::{norm, wrap_angle};
pub use boxes::{box_corners, boxes_apart_moving, boxes_overlap};
pub use curves::cubic_bezier;
pub use path::{Path, PathPoint, Projection};
pub use polygon::{bounding_box, distance_to_polygon, point_in_polygon};
pub(crate) use rounding::{ceil_f32, ceil_i64, floor_i64, round_index};
