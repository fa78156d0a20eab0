//! Broad-phase spatial indexes, deterministic (sorted, no hashing) so that
//! iteration order never depends on a hash seed.

mod cell_key;
mod edge_cells;
mod grid;
mod road_edges;
mod segment_grid;

pub use grid::PointGrid;
pub use road_edges::{EdgeIndex, SignedDistance};
pub use segment_grid::SegmentGrid;
