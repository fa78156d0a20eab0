//! Per-cell candidate lists of the road-edge index: for one cell of its
//! segment grid, which segments a query from anywhere in the cell can
//! possibly be answered by, built once when the cell is first asked for.
//!
//! Both lists reproduce the grid searches they replace exactly (the same
//! segments offered in the same order, only the ones that cannot change
//! the answer left out), so the signed distances stay bitwise the same:
//!
//! - the ring list is the ring search's own visiting order around the
//!   cell, cut where every point of the cell has stopped searching, with
//!   the segments that are farther than an earlier segment's farthest
//!   point (plus the tie band) left out;
//! - the near list holds every segment within [`NEAR_RADIUS_M`] of the
//!   cell with a lower bound of its distance, nearest first, for the
//!   searches of a disc around a point of the cell.

use std::collections::HashSet;
use std::sync::OnceLock;

use super::segment_grid::SegmentGrid;

/// Radius (m) around a cell that its near list covers; a disc search of a
/// larger radius uses the grid.
pub const NEAR_RADIUS_M: f32 = 12.0;

/// Cells with lists at most; a larger grid searches its cells as before.
const MAX_LISTED_CELLS: usize = 1 << 18;

/// Slack (m) on every bound, far above the rounding of an `f32` distance
/// on maps of up to tens of kilometres.
const BOUND_SLACK_M: f64 = 0.02;

/// The tie band of the nearest-segment search (m).
const TIE_BAND_M: f64 = 1e-5;

/// The two lists of one cell.
#[derive(Clone, Debug)]
pub struct CellLists {
    /// `(segment, ring)` in the ring search's order around the cell.
    pub ring_order: Box<[(u32, u32)]>,
    /// `(lower bound of the distance from the cell (m), segment)` of the
    /// segments within [`NEAR_RADIUS_M`] of the cell, ascending.
    pub near: Box<[(f32, u32)]>,
}

/// Lazily built [`CellLists`], one slot per cell of a [`SegmentGrid`].
#[derive(Clone, Debug, Default)]
pub struct EdgeCells {
    /// `[dims.1 * dims.0]`, row-major; empty when the grid has too many cells.
    cells: Vec<OnceLock<CellLists>>,
}

impl EdgeCells {
    /// Empty slots for every cell of `grid` (none above [`MAX_LISTED_CELLS`]).
    pub fn new(grid: &SegmentGrid) -> Self {
        let (w, h) = grid.dims();
        let n = (w.max(0) as usize).saturating_mul(h.max(0) as usize);
        if n > MAX_LISTED_CELLS {
            return Self::default();
        }
        Self {
            cells: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    /// The lists of cell `c`, or `None` for a cell outside the grid or a
    /// grid without lists.
    pub fn lists(
        &self,
        grid: &SegmentGrid,
        segments: &[[f32; 4]],
        c: (i32, i32),
    ) -> Option<&CellLists> {
        let (w, h) = grid.dims();
        if self.cells.is_empty() || c.0 < 0 || c.1 < 0 || c.0 >= w || c.1 >= h {
            return None;
        }
        let slot = &self.cells[(c.1 * w + c.0) as usize];
        Some(slot.get_or_init(|| build(grid, segments, c)))
    }
}

/// The cell `c`'s rectangle `[x0, y0, x1, y1]`, widened by the rounding of
/// the cell lookup.
fn cell_rect(grid: &SegmentGrid, c: (i32, i32)) -> [f64; 4] {
    let (ox, oy) = grid.origin();
    let side = f64::from(grid.cell());
    let (x0, y0) = (
        f64::from(ox) + f64::from(c.0) * side,
        f64::from(oy) + f64::from(c.1) * side,
    );
    let pad = BOUND_SLACK_M + 1e-6 * (x0.abs() + y0.abs() + side);
    [x0 - pad, y0 - pad, x0 + side + pad, y0 + side + pad]
}

fn point_segment(px: f64, py: f64, s: [f64; 4]) -> f64 {
    let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - s[0]) * dx + (py - s[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - s[0] - t * dx).hypot(py - s[1] - t * dy)
}

/// Whether segments `p` and `q` cross or touch.
fn segments_meet(p: [f64; 4], q: [f64; 4]) -> bool {
    let orient = |ax: f64, ay: f64, bx: f64, by: f64, cx: f64, cy: f64| {
        (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    };
    let d1 = orient(q[0], q[1], q[2], q[3], p[0], p[1]);
    let d2 = orient(q[0], q[1], q[2], q[3], p[2], p[3]);
    let d3 = orient(p[0], p[1], p[2], p[3], q[0], q[1]);
    let d4 = orient(p[0], p[1], p[2], p[3], q[2], q[3]);
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// Least and greatest distance (m) from a point of `rect` to segment `s`.
fn rect_bounds(rect: [f64; 4], s: [f32; 4]) -> (f64, f64) {
    let s = s.map(f64::from);
    let corners = [
        [rect[0], rect[1]],
        [rect[2], rect[1]],
        [rect[2], rect[3]],
        [rect[0], rect[3]],
    ];
    // Distance to a segment is convex in the point: its greatest value over
    // the rectangle is at a corner.
    let far = corners
        .iter()
        .map(|c| point_segment(c[0], c[1], s))
        .fold(0.0, f64::max);
    let inside = |x: f64, y: f64| x >= rect[0] && x <= rect[2] && y >= rect[1] && y <= rect[3];
    if inside(s[0], s[1]) || inside(s[2], s[3]) {
        return (0.0, far);
    }
    let mut near = f64::INFINITY;
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let side = [a[0], a[1], b[0], b[1]];
        if segments_meet(side, s) {
            return (0.0, far);
        }
        near = near
            .min(point_segment(a[0], a[1], s))
            .min(point_segment(s[0], s[1], side))
            .min(point_segment(s[2], s[3], side));
    }
    (near, far)
}

fn build(grid: &SegmentGrid, segments: &[[f32; 4]], c: (i32, i32)) -> CellLists {
    let rect = cell_rect(grid, c);
    let side = f64::from(grid.cell());
    // Ring list. Every point of the cell has a best distance no greater
    // than `reach`, the least greatest distance of the segments seen so
    // far: a later segment whose least distance exceeds it by more than
    // the tie band can neither become the nearest nor join its ties, and
    // once a ring lies farther than `reach` every point's search has stopped.
    let mut seen = HashSet::new();
    let mut ring_order = Vec::new();
    let mut reach = f64::INFINITY;
    for ring in 0..=grid.max_ring(c) {
        if reach < (f64::from(ring) - 1.0) * side - BOUND_SLACK_M {
            break;
        }
        grid.for_each_on_ring(c, ring, |i| {
            if !seen.insert(i) {
                return;
            }
            let (near, far) = rect_bounds(rect, segments[i]);
            if near - BOUND_SLACK_M <= reach + TIE_BAND_M {
                ring_order.push((i as u32, ring as u32));
            }
            reach = reach.min(far + BOUND_SLACK_M);
        });
    }
    // Near list.
    let mid = (0.5 * (rect[0] + rect[2]), 0.5 * (rect[1] + rect[3]));
    let half_diagonal = 0.5 * (rect[2] - rect[0]).hypot(rect[3] - rect[1]);
    let mut near = Vec::new();
    seen.clear();
    grid.for_each_near(
        mid.0 as f32,
        mid.1 as f32,
        (half_diagonal + f64::from(NEAR_RADIUS_M) + BOUND_SLACK_M) as f32,
        |i| {
            if !seen.insert(i) {
                return;
            }
            let lower = rect_bounds(rect, segments[i]).0 - BOUND_SLACK_M;
            if lower <= f64::from(NEAR_RADIUS_M) {
                near.push((lower.max(0.0) as f32, i as u32));
            }
        },
    );
    near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    CellLists {
        ring_order: ring_order.into_boxed_slice(),
        near: near.into_boxed_slice(),
    }
}
