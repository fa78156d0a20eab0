//! A uniform grid over points, rebuilt each step by a counting sort in
//! `O(n + cells)`; a query reads one contiguous slice per grid column that
//! its box touches.

use super::cell_key::cell_coord;

/// Most cells per point (beyond [`MIN_CELLS`]) before the cells grow: keeps
/// the rebuild linear in the number of points when a few lie far apart.
const CELLS_PER_POINT: usize = 4;
/// Cells always allowed.
const MIN_CELLS: usize = 1024;

/// Points bucketed by cell in a flat column-major array (CSR layout).
#[derive(Clone, Debug, Default)]
pub struct PointGrid {
    /// Cell side asked for (m).
    base_cell: f32,
    /// Cell side in use (m): `base_cell`, doubled while the points are too
    /// scattered for [`CELLS_PER_POINT`].
    cell: f32,
    /// Cell key of the first column and row.
    origin: (i32, i32),
    /// Number of columns and rows.
    dims: (i32, i32),
    /// `[columns * rows + 1]`: where each cell's items begin in `items`.
    starts: Vec<u32>,
    /// `(item index, x, y)`, cell after cell, in the order they were given
    /// within a cell: the positions ride along so that a query can test
    /// distances without reading the caller's states.
    items: Vec<(u32, f32, f32)>,
    /// The points of the last rebuild: `(item, x, y)`.
    points: Vec<(u32, f32, f32)>,
    /// Scratch of the rebuild: each point's flat cell index, `[points]`.
    cells: Vec<u32>,
}

impl PointGrid {
    /// An empty grid with square cells of `cell` metres.
    pub fn new(cell: f32) -> Self {
        Self {
            base_cell: cell,
            cell,
            ..Default::default()
        }
    }

    fn key(&self, x: f32, y: f32) -> (i32, i32) {
        (cell_coord(x, self.cell), cell_coord(y, self.cell))
    }

    /// Flat index of the cell with key `k`, which must lie in the grid.
    fn flat(&self, k: (i32, i32)) -> usize {
        ((k.0 - self.origin.0) * self.dims.1 + (k.1 - self.origin.1)) as usize
    }

    /// Replaces the contents with `points`: `(item index, x, y)`, finite.
    pub fn rebuild(&mut self, points: impl IntoIterator<Item = (usize, f32, f32)>) {
        self.points.clear();
        self.points
            .extend(points.into_iter().map(|(i, x, y)| (i as u32, x, y)));
        self.items.clear();
        self.starts.clear();
        self.dims = (0, 0);
        self.cell = self.base_cell;
        if self.points.is_empty() {
            return;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for &(_, x, y) in &self.points {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let cap = (CELLS_PER_POINT * self.points.len() + MIN_CELLS) as f64;
        loop {
            let (lo, hi) = (self.key(x0, y0), self.key(x1, y1));
            let cells = (hi.0 as f64 - lo.0 as f64 + 1.0) * (hi.1 as f64 - lo.1 as f64 + 1.0);
            if cells <= cap {
                self.origin = lo;
                self.dims = (hi.0 - lo.0 + 1, hi.1 - lo.1 + 1);
                break;
            }
            self.cell *= 2.0;
        }
        let ncell = (self.dims.0 * self.dims.1) as usize;
        self.starts.resize(ncell + 1, 0);
        // Count each cell's points into its own slot, keeping each point's
        // cell for the fill.
        self.cells.clear();
        for &(_, x, y) in &self.points {
            let k = self.flat(self.key(x, y));
            self.cells.push(k as u32);
            self.starts[k] += 1;
        }
        // Running sums: starts[k] is now where cell k ends ...
        for k in 1..ncell {
            self.starts[k] += self.starts[k - 1];
        }
        self.items.resize(self.points.len(), (0, 0.0, 0.0));
        // ... and, filling each cell from its end backwards with the points
        // in reverse (so that a cell keeps the points' order), where it begins.
        for (&p, &k) in self.points.iter().zip(&self.cells).rev() {
            let k = k as usize;
            self.starts[k] -= 1;
            self.items[self.starts[k] as usize] = p;
        }
        self.starts[ncell] = self.points.len() as u32;
    }

    /// [`PointGrid::for_each_in_box`] with each item's position:
    /// `f(item, x, y)`, in the same order.
    pub fn for_each_in_box_xy(&self, b: [f32; 4], mut f: impl FnMut(usize, f32, f32)) {
        self.for_each_column(b, |column| {
            for &(i, x, y) in column {
                f(i as usize, x, y);
            }
        });
    }

    /// Calls `f` with the items of each column of cells that box `b`
    /// touches, column by column, each slice its cells from the lowest
    /// touched row up: one contiguous run per column in the column-major
    /// layout, from where its first touched cell begins to where the cell
    /// after its last touched one begins (`rows` apart between columns).
    #[inline]
    fn for_each_column(&self, b: [f32; 4], mut f: impl FnMut(&[(u32, f32, f32)])) {
        let Some((gx0, gx1, gy0, gy1)) = self.columns(b) else {
            return;
        };
        let rows = self.dims.1 as usize;
        let span = (gy1 - gy0) as usize + 1;
        let columns = (gx1 - gx0) as usize + 1;
        let first = self.flat((gx0, gy0));
        // Every start the walk reads, from the first column's first cell to
        // the cell after the last column's last one.
        let starts = &self.starts[first..=first + (columns - 1) * rows + span];
        for c in 0..columns {
            let a = c * rows;
            let (begin, end) = (starts[a] as usize, starts[a + span] as usize);
            f(&self.items[begin..end]);
        }
    }

    /// The columns and rows of cells that box `b` touches, clamped to the grid.
    fn columns(&self, b: [f32; 4]) -> Option<(i32, i32, i32, i32)> {
        if self.dims.0 == 0 {
            return None;
        }
        let (lo, hi) = (self.key(b[0], b[1]), self.key(b[2], b[3]));
        let (gx0, gx1) = (
            lo.0.max(self.origin.0),
            hi.0.min(self.origin.0 + self.dims.0 - 1),
        );
        let (gy0, gy1) = (
            lo.1.max(self.origin.1),
            hi.1.min(self.origin.1 + self.dims.1 - 1),
        );
        (gx0 <= gx1 && gy0 <= gy1).then_some((gx0, gx1, gy0, gy1))
    }

    /// Calls `f(item)` for every item in the cells that the box
    /// `[x0, y0, x1, y1]` touches (a superset of the items inside it), in a
    /// deterministic order (column by column, rows upwards).
    pub fn for_each_in_box(&self, b: [f32; 4], mut f: impl FnMut(usize)) {
        self.for_each_column(b, |column| {
            for &(i, _, _) in column {
                f(i as usize);
            }
        });
    }

    /// Cell side (m).
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// Calls `f(item)` for every item in the cells that a disc of `radius`
    /// around `(x, y)` touches (a superset of the items within `radius`), in
    /// a deterministic order.
    pub fn for_each_near(&self, x: f32, y: f32, radius: f32, f: impl FnMut(usize)) {
        self.for_each_in_box([x - radius, y - radius, x + radius, y + radius], f);
    }

    /// [`PointGrid::for_each_near`] with each item's position:
    /// `f(item, x, y)`, in the same order.
    pub fn for_each_near_xy(&self, x: f32, y: f32, radius: f32, f: impl FnMut(usize, f32, f32)) {
        self.for_each_in_box_xy([x - radius, y - radius, x + radius, y + radius], f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_point_within_radius() {
        let pts: Vec<(usize, f32, f32)> = (0..200)
            .map(|i| {
                (
                    i,
                    (i as f32 * 7.3) % 100.0 - 50.0,
                    (i as f32 * 3.1) % 80.0 - 40.0,
                )
            })
            .collect();
        let mut g = PointGrid::new(8.0);
        g.rebuild(pts.iter().copied());
        for &(_, qx, qy) in pts.iter().step_by(17) {
            let mut found = Vec::new();
            g.for_each_near(qx, qy, 12.0, |i| found.push(i));
            for &(i, x, y) in &pts {
                if (x - qx).hypot(y - qy) <= 12.0 {
                    assert!(found.contains(&i));
                }
            }
        }
    }

    #[test]
    fn scattered_points_grow_the_cells_and_are_still_found() {
        let mut pts: Vec<(usize, f32, f32)> =
            (0..50).map(|i| (i, i as f32, 0.5 * i as f32)).collect();
        pts.push((50, 1.0e6, -1.0e6));
        let mut g = PointGrid::new(8.0);
        g.rebuild(pts.iter().copied());
        assert!(g.cell() > 8.0);
        for &(i, x, y) in &pts {
            let mut found = Vec::new();
            g.for_each_near(x, y, 0.1, |j| found.push(j));
            assert!(found.contains(&i), "point {i}");
        }
        let mut all = Vec::new();
        g.for_each_in_box([-2.0e6, -2.0e6, 2.0e6, 2.0e6], |j| all.push(j));
        all.sort_unstable();
        assert_eq!(all, (0..51).collect::<Vec<_>>());
        g.rebuild(std::iter::empty());
        g.for_each_near(0.0, 0.0, 100.0, |_| panic!("empty grid"));
        assert_eq!(g.cell(), 8.0);
    }
}
