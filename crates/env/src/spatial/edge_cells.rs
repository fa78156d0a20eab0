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
//!   cell with a lower bound of its distance, by segment index, for the
//!   searches of a disc around a point of the cell.

use std::sync::OnceLock;

use super::segment_grid::SegmentGrid;

/// Radius (m) around a cell that its near list covers; a disc search of a
/// larger radius uses the grid.
pub const NEAR_RADIUS_M: f32 = 10.0;

/// Cells with lists at most; a larger grid searches its cells as before.
const MAX_LISTED_CELLS: usize = 1 << 18;

/// Slack (m) on every bound, far above the rounding of an `f32` distance
/// on maps of up to tens of kilometres.
const BOUND_SLACK_M: f64 = 0.02;

/// The tie band of the nearest-segment search (m).
const TIE_BAND_M: f64 = 1e-5;

/// The two lists of one cell, each built when first asked for.
#[derive(Clone, Debug, Default)]
pub struct CellLists {
    /// `(segment, ring)` in the ring search's order around the cell.
    ring_order: OnceLock<Box<[(u32, u32)]>>,
    /// `(lower bound of the distance from the cell (m), segment)` of the
    /// segments within [`NEAR_RADIUS_M`] of the cell, by segment.
    near: OnceLock<Box<[(f32, u32)]>>,
}

/// Lazily built [`CellLists`], one slot per cell of a [`SegmentGrid`].
#[derive(Clone, Debug, Default)]
pub struct EdgeCells {
    /// `[dims.1 * dims.0]`, row-major; empty when the grid has too many cells.
    cells: Vec<CellLists>,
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
            cells: (0..n).map(|_| CellLists::default()).collect(),
        }
    }

    fn slot(&self, grid: &SegmentGrid, c: (i32, i32)) -> Option<&CellLists> {
        let (w, h) = grid.dims();
        if self.cells.is_empty() || c.0 < 0 || c.1 < 0 || c.0 >= w || c.1 >= h {
            return None;
        }
        Some(&self.cells[(c.1 * w + c.0) as usize])
    }

    /// The ring list of cell `c`: `(segment, ring)` in the ring search's
    /// order; `None` for a cell outside the grid or a grid without lists.
    pub fn ring_order(
        &self,
        grid: &SegmentGrid,
        segments: &[[f32; 4]],
        c: (i32, i32),
    ) -> Option<&[(u32, u32)]> {
        let slot = self.slot(grid, c)?;
        Some(slot.ring_order.get_or_init(|| ring_list(grid, segments, c)))
    }

    /// The near list of cell `c`: `(lower bound (m), segment)` of the
    /// segments within [`NEAR_RADIUS_M`], ascending; `None` as for
    /// [`EdgeCells::ring_order`].
    pub fn near(
        &self,
        grid: &SegmentGrid,
        segments: &[[f32; 4]],
        c: (i32, i32),
    ) -> Option<&[(f32, u32)]> {
        let slot = self.slot(grid, c)?;
        Some(slot.near.get_or_init(|| near_list(grid, segments, c)))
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

/// Squared distance (m^2) from `(px, py)` to segment `s`.
fn point_segment2(px: f64, py: f64, s: [f64; 4]) -> f64 {
    let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - s[0]) * dx + (py - s[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (px - s[0] - t * dx, py - s[1] - t * dy);
    ex * ex + ey * ey
}

/// A lower bound (m) of the distance from a point of `rect` to segment
/// `s`: the distance between `rect` and the segment's bounding box.
fn lower_bound(rect: [f64; 4], s: [f32; 4]) -> f64 {
    let s = s.map(f64::from);
    let gap = |lo: f64, hi: f64, a: f64, b: f64| (a.min(b) - hi).max(lo - a.max(b)).max(0.0);
    let (gx, gy) = (
        gap(rect[0], rect[2], s[0], s[2]),
        gap(rect[1], rect[3], s[1], s[3]),
    );
    (gx * gx + gy * gy).sqrt()
}

/// The greatest distance (m) from a point of `rect` to segment `s`:
/// distance to a segment is convex in the point, so it is a corner's.
fn upper_bound(rect: [f64; 4], s: [f32; 4]) -> f64 {
    let s = s.map(f64::from);
    [
        [rect[0], rect[1]],
        [rect[2], rect[1]],
        [rect[2], rect[3]],
        [rect[0], rect[3]],
    ]
    .iter()
    .map(|c| point_segment2(c[0], c[1], s))
    .fold(0.0, f64::max)
    .sqrt()
}

/// One bit per segment: which ones a list has met.
struct Seen(Vec<u64>);

impl Seen {
    fn new(n: usize) -> Self {
        Self(vec![0; n.div_ceil(64)])
    }

    /// Marks segment `i`; whether it was not marked before.
    fn insert(&mut self, i: usize) -> bool {
        let (word, bit) = (i / 64, 1u64 << (i % 64));
        let fresh = self.0[word] & bit == 0;
        self.0[word] |= bit;
        fresh
    }
}

fn ring_list(grid: &SegmentGrid, segments: &[[f32; 4]], c: (i32, i32)) -> Box<[(u32, u32)]> {
    let rect = cell_rect(grid, c);
    let side = f64::from(grid.cell());
    // Every point of the cell has a best distance no greater than `reach`,
    // the least greatest distance of the segments seen so far: a later
    // segment whose least distance exceeds it by more than the tie band can
    // neither become the nearest nor join its ties, and once a ring lies
    // farther than `reach` every point's search has stopped.
    let mut seen = Seen::new(segments.len());
    let mut list = Vec::new();
    let mut reach = f64::INFINITY;
    for ring in 0..=grid.max_ring(c) {
        if reach < (f64::from(ring) - 1.0) * side - BOUND_SLACK_M {
            break;
        }
        grid.for_each_on_ring(c, ring, |i| {
            if !seen.insert(i) {
                return;
            }
            if lower_bound(rect, segments[i]) - BOUND_SLACK_M <= reach + TIE_BAND_M {
                list.push((i as u32, ring as u32));
            }
            reach = reach.min(upper_bound(rect, segments[i]) + BOUND_SLACK_M);
        });
    }
    list.into_boxed_slice()
}

fn near_list(grid: &SegmentGrid, segments: &[[f32; 4]], c: (i32, i32)) -> Box<[(f32, u32)]> {
    let rect = cell_rect(grid, c);
    let mid = (0.5 * (rect[0] + rect[2]), 0.5 * (rect[1] + rect[3]));
    let half_diagonal = 0.5 * (rect[2] - rect[0]).hypot(rect[3] - rect[1]);
    let mut seen = Seen::new(segments.len());
    let mut list = Vec::new();
    grid.for_each_near(
        mid.0 as f32,
        mid.1 as f32,
        (half_diagonal + f64::from(NEAR_RADIUS_M) + BOUND_SLACK_M) as f32,
        |i| {
            if !seen.insert(i) {
                return;
            }
            let lower = lower_bound(rect, segments[i]) - BOUND_SLACK_M;
            if lower <= f64::from(NEAR_RADIUS_M) {
                list.push((lower.max(0.0) as f32, i as u32));
            }
        },
    );
    // By index: a disc search keeps those within its reach in the order
    // the nearest-segment searches need, without sorting them.
    list.sort_unstable_by_key(|e| e.1);
    list.into_boxed_slice()
}
