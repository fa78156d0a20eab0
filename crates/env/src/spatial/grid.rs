//! A uniform grid over points, rebuilt each step: `O(n log n)` to build,
//! queries touch only the cells a disc covers.

/// Points bucketed by cell, sorted by cell key.
#[derive(Clone, Debug, Default)]
pub struct PointGrid {
    cell: f32,
    /// `(cell key, item index)`, sorted.
    entries: Vec<((i32, i32), u32)>,
}

impl PointGrid {
    /// An empty grid with square cells of `cell` metres.
    pub fn new(cell: f32) -> Self {
        Self {
            cell,
            entries: Vec::new(),
        }
    }

    fn key(&self, x: f32, y: f32) -> (i32, i32) {
        (
            (x / self.cell).floor() as i32,
            (y / self.cell).floor() as i32,
        )
    }

    /// Replaces the contents with `points`: `(item index, x, y)`.
    pub fn rebuild(&mut self, points: impl IntoIterator<Item = (usize, f32, f32)>) {
        self.entries.clear();
        for (i, x, y) in points {
            let k = self.key(x, y);
            self.entries.push((k, i as u32));
        }
        self.entries.sort_unstable();
    }

    /// Calls `f(item)` for every item in the cells that the box
    /// `[x0, y0, x1, y1]` touches (a superset of the items inside it), in a
    /// deterministic order.
    pub fn for_each_in_box(&self, b: [f32; 4], mut f: impl FnMut(usize)) {
        let (lo, hi) = (self.key(b[0], b[1]), self.key(b[2], b[3]));
        for cx in lo.0..=hi.0 {
            let start = self.entries.partition_point(|e| e.0 < (cx, lo.1));
            for e in &self.entries[start..] {
                if e.0.0 != cx || e.0.1 > hi.1 {
                    break;
                }
                f(e.1 as usize);
            }
        }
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
}
