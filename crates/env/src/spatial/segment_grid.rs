//! A static uniform grid over line segments (road edges, lane centrelines).

use super::cell_key::cell_coord;

/// Segments `[ax, ay, bx, by]` bucketed by every cell their bounding box
/// touches; cells are stored in one flat array (CSR layout). The cell side
/// doubles while the grid would exceed [`MAX_CELLS`] cells, so that memory
/// stays bounded for maps of any extent.
#[derive(Clone, Debug, Default)]
pub struct SegmentGrid {
    cell: f32,
    origin: (f32, f32),
    dims: (i32, i32),
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per segment, the cells it is bucketed in: `[x0, x1, y0, y1]` (inclusive).
    spans: Vec<[i32; 4]>,
}

/// Most cells of one grid (about 4 M, 16 MB of counts).
pub const MAX_CELLS: u64 = 1 << 22;

impl SegmentGrid {
    /// Buckets `segments` (finite coordinates) into cells of `cell`
    /// metres, or larger cells where the segments spread over more than
    /// [`MAX_CELLS`] of them.
    pub fn new(segments: &[[f32; 4]], cell: f32) -> Self {
        if segments.is_empty() {
            return Self {
                cell,
                ..Default::default()
            };
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for s in segments {
            x0 = x0.min(s[0]).min(s[2]);
            y0 = y0.min(s[1]).min(s[3]);
            x1 = x1.max(s[0]).max(s[2]);
            y1 = y1.max(s[1]).max(s[3]);
        }
        // Extents in f64: the difference of two large f32 values may overflow f32.
        let (ex, ey) = (f64::from(x1) - f64::from(x0), f64::from(y1) - f64::from(y0));
        let side = |extent: f64, cell: f32| (extent / f64::from(cell)).floor() as u64 + 1;
        let mut cell = cell;
        while side(ex, cell).saturating_mul(side(ey, cell)) > MAX_CELLS {
            cell *= 2.0;
        }
        let dims = (side(ex, cell) as i32, side(ey, cell) as i32);
        let ncell = (dims.0 * dims.1) as usize;
        let mut counts = vec![0u32; ncell + 1];
        let index = |v: f32, o: f32, n: i32| {
            (((f64::from(v) - f64::from(o)) / f64::from(cell)).floor() as i64)
                .clamp(0, i64::from(n) - 1) as i32
        };
        let span = |s: &[f32; 4]| {
            (
                index(s[0].min(s[2]), x0, dims.0),
                index(s[0].max(s[2]), x0, dims.0),
                index(s[1].min(s[3]), y0, dims.1),
                index(s[1].max(s[3]), y0, dims.1),
            )
        };
        let spans: Vec<[i32; 4]> = segments
            .iter()
            .map(|s| {
                let (a, b, c, d) = span(s);
                [a, b, c, d]
            })
            .collect();
        for &[a, b, c, d] in &spans {
            for cy in c..=d {
                for cx in a..=b {
                    counts[(cy * dims.0 + cx) as usize + 1] += 1;
                }
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[ncell] as usize];
        for (i, &[a, b, c, d]) in spans.iter().enumerate() {
            for cy in c..=d {
                for cx in a..=b {
                    let k = (cy * dims.0 + cx) as usize;
                    items[fill[k] as usize] = i as u32;
                    fill[k] += 1;
                }
            }
        }
        Self {
            cell,
            origin: (x0, y0),
            dims,
            starts: counts,
            items,
            spans,
        }
    }

    /// Grid size in cells `(columns, rows)`; `(0, 0)` without segments.
    pub fn dims(&self) -> (i32, i32) {
        self.dims
    }

    /// Lower-left corner of cell `(0, 0)` (m).
    pub fn origin(&self) -> (f32, f32) {
        self.origin
    }

    /// The cells `(lo, hi)` (inclusive, inside the grid) that
    /// [`SegmentGrid::for_each_near`] visits for a disc; empty (`lo > hi`
    /// on an axis) when the disc misses the grid.
    pub fn cells_near(&self, x: f32, y: f32, radius: f32) -> ((i32, i32), (i32, i32)) {
        let (lo, hi) = (
            self.cell_of(x - radius, y - radius),
            self.cell_of(x + radius, y + radius),
        );
        (
            (lo.0.max(0), lo.1.max(0)),
            (hi.0.min(self.dims.0 - 1), hi.1.min(self.dims.1 - 1)),
        )
    }

    /// Whether segment `i` is bucketed in a cell of the range `(lo, hi)`
    /// (inclusive), i.e. whether a search of those cells reports it.
    pub fn buckets_meet(&self, i: usize, (lo, hi): ((i32, i32), (i32, i32))) -> bool {
        let [x0, x1, y0, y1] = self.spans[i];
        x0 <= hi.0 && x1 >= lo.0 && y0 <= hi.1 && y1 >= lo.1
    }

    /// Cell side (m).
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// The cell containing `(x, y)` (may lie outside the grid).
    pub fn cell_of(&self, x: f32, y: f32) -> (i32, i32) {
        (
            cell_coord(x - self.origin.0, self.cell),
            cell_coord(y - self.origin.1, self.cell),
        )
    }

    /// Largest ring around `c` that can still hold a cell of the grid.
    pub fn max_ring(&self, c: (i32, i32)) -> i32 {
        let dx = c.0.max(self.dims.0 - 1 - c.0).max(-c.0);
        let dy = c.1.max(self.dims.1 - 1 - c.1).max(-c.1);
        dx.max(dy).max(0)
    }

    /// Segment indices in the cells on the square ring `ring` around `c`
    /// (ring 0 is the cell itself); a segment may be reported more than once.
    pub fn for_each_on_ring(&self, c: (i32, i32), ring: i32, mut f: impl FnMut(usize)) {
        for gy in c.1 - ring..=c.1 + ring {
            if gy < 0 || gy >= self.dims.1 {
                continue;
            }
            let step = if (gy - c.1).abs() == ring {
                1
            } else {
                (2 * ring).max(1)
            };
            let mut gx = c.0 - ring;
            while gx <= c.0 + ring {
                if gx >= 0 && gx < self.dims.0 {
                    let k = (gy * self.dims.0 + gx) as usize;
                    for &i in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                        f(i as usize);
                    }
                }
                gx += step;
            }
        }
    }

    /// Segment indices in every cell that a disc of `radius` around `(x, y)` touches.
    pub fn for_each_near(&self, x: f32, y: f32, radius: f32, mut f: impl FnMut(usize)) {
        if self.starts.is_empty() {
            return;
        }
        let (lo, hi) = self.cells_near(x, y, radius);
        for gy in lo.1..=hi.1 {
            for gx in lo.0..=hi.0 {
                let k = (gy * self.dims.0 + gx) as usize;
                for &i in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                    f(i as usize);
                }
            }
        }
    }
}
