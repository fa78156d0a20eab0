//! Signed distance to the road edge (`map_metric_features.py`), in `f32`
//! as the official code: negative on the road, positive off it.
//!
//! A query point (a bottom corner of a box) is paired with the road-edge
//! segment nearest in 3-D with vertical distances stretched 3x (so an
//! overpass is not taken for the road below), first of equals in edge
//! order; the result is the 2-D distance to that segment, signed by the
//! side of the point (starboard = off-road), with the convexity rule at
//! the segment's ends. An edge whose ends are within 1 m wraps around
//! only when it is (one of) the longest: the official code pads every
//! edge to the longest and wraps the padded array.

/// The value where a box is invalid.
pub const INVALID_ROAD_EDGE_DISTANCE: f32 = -1e10;
/// Vertical stretch of the nearest-segment search.
const Z_STRETCH: f32 = 3.0;
/// Points per chunk of an edge's bounding-box pruning.
const CHUNK: usize = 16;

/// Side of a cell of the chunk grid (m).
const CELL_M: f32 = 8.0;
/// Most cells of the chunk grid (a larger map gets larger cells).
const MAX_CELLS: usize = 1 << 16;

/// The road edges of a scene, prepared for queries: their segments in
/// chunks with bounding boxes, and a grid of the chunks by cell.
#[derive(Clone, Debug, Default)]
pub struct RoadEdges {
    edges: Vec<Edge>,
    /// Every chunk as `(edge, index in the edge's chunks)`, in edge order.
    chunks: Vec<(u32, u32)>,
    grid: Grid,
}

/// A uniform grid over the edges' extent: per cell, the chunks whose
/// bounding box overlaps it, in increasing order.
#[derive(Clone, Debug, Default)]
struct Grid {
    origin: [f32; 2],
    cell: f32,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn range(&self, lo: f32, hi: f32, o: f32, n: usize) -> (usize, usize) {
        let a = ((lo - o) / self.cell).floor().max(0.0) as usize;
        let b = ((hi - o) / self.cell).floor().max(0.0) as usize;
        (a.min(n - 1), b.min(n - 1))
    }
}

#[derive(Clone, Debug)]
struct Edge {
    points: Vec<[f32; 3]>,
    /// Whether the first and last segments are each other's neighbours.
    wraps: bool,
    /// 2-D bounding boxes of chunks of segments: `(first segment, min, max)`.
    chunks: Vec<(usize, [f32; 2], [f32; 2])>,
}

/// The squared 2-D distance of `p` to a bounding box.
fn bbox_distance2(p: [f32; 2], lo: [f32; 2], hi: [f32; 2]) -> f32 {
    let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
    let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
    dx * dx + dy * dy
}

fn bounds(pts: &[[f32; 3]]) -> ([f32; 2], [f32; 2]) {
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    for q in pts {
        for i in 0..2 {
            lo[i] = lo[i].min(q[i]);
            hi[i] = hi[i].max(q[i]);
        }
    }
    (lo, hi)
}

/// One segment's view of a query point.
struct Hit {
    d3: f32,
    d2: f32,
    t: f32,
    n: f32,
}

fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        // tf.sign keeps NaN and zero.
        x
    }
}

fn cross(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[1] - a[1] * b[0]
}

impl Edge {
    fn segment(&self, k: usize) -> [f32; 2] {
        let (a, b) = (self.points[k], self.points[k + 1]);
        [b[0] - a[0], b[1] - a[1]]
    }

    fn hit(&self, p: [f32; 3], k: usize) -> Hit {
        let (a, b) = (self.points[k], self.points[k + 1]);
        let sp = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
        let se = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let num = sp[0] * se[0] + sp[1] * se[1];
        let den = se[0] * se[0] + se[1] * se[1];
        let t = if den == 0.0 { 0.0 } else { num / den };
        let n = sign(cross([sp[0], sp[1]], [se[0], se[1]]));
        let c = t.clamp(0.0, 1.0);
        let q = [sp[0] - se[0] * c, sp[1] - se[1] * c, sp[2] - se[2] * c];
        let qz = q[2] * Z_STRETCH;
        Hit {
            d3: (q[0] * q[0] + q[1] * q[1] + qz * qz).sqrt(),
            d2: (q[0] * q[0] + q[1] * q[1]).sqrt(),
            t,
            n,
        }
    }

    /// The sign of the distance to segment `k` (`sign_to_segment`).
    fn signed(&self, p: [f32; 3], k: usize, h: &Hit) -> f32 {
        let last = self.points.len() - 2;
        let prior = if k > 0 {
            Some(k - 1)
        } else if self.wraps {
            Some(last)
        } else {
            None
        };
        let next = if k < last {
            Some(k + 1)
        } else if self.wraps {
            Some(0)
        } else {
            None
        };
        let pick = |other: usize, convex: bool| {
            let m = self.hit(p, other).n;
            if convex { h.n.max(m) } else { h.n.min(m) }
        };
        if h.t < 0.0 {
            // Without a wrap the prior segment is the segment itself.
            return match prior {
                Some(j) => pick(j, cross(self.segment(j), self.segment(k)) > 0.0),
                None => h.n,
            };
        }
        if h.t > 1.0 {
            return match next {
                Some(j) => pick(j, cross(self.segment(k), self.segment(j)) > 0.0),
                None => h.n,
            };
        }
        h.n
    }
}

impl RoadEdges {
    /// Prepares `edges` (each with at least two points, global `f32`).
    pub fn new(edges: &[Vec<[f32; 3]>]) -> Self {
        let edges = Self::edges_of(edges);
        let mut chunks = Vec::new();
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for (e, edge) in edges.iter().enumerate() {
            for (c, &(_, l, h)) in edge.chunks.iter().enumerate() {
                chunks.push((e as u32, c as u32));
                for i in 0..2 {
                    lo[i] = lo[i].min(l[i]);
                    hi[i] = hi[i].max(h[i]);
                }
            }
        }
        let mut grid = Grid::default();
        if !chunks.is_empty() && lo.iter().chain(&hi).all(|v| v.is_finite()) {
            let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
            let mut cell = CELL_M;
            while ((span / cell).ceil() as usize + 1).pow(2) > MAX_CELLS {
                cell *= 2.0;
            }
            let nx = ((hi[0] - lo[0]) / cell).floor() as usize + 1;
            let ny = ((hi[1] - lo[1]) / cell).floor() as usize + 1;
            grid = Grid {
                origin: lo,
                cell,
                nx,
                ny,
                cells: vec![Vec::new(); nx * ny],
            };
            for (id, &(e, c)) in chunks.iter().enumerate() {
                let (_, l, h) = edges[e as usize].chunks[c as usize];
                let (x0, x1) = grid.range(l[0], h[0], lo[0], nx);
                let (y0, y1) = grid.range(l[1], h[1], lo[1], ny);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        grid.cells[y * nx + x].push(id as u32);
                    }
                }
            }
        }
        Self {
            edges,
            chunks,
            grid,
        }
    }

    fn edges_of(edges: &[Vec<[f32; 3]>]) -> Vec<Edge> {
        let longest = edges.iter().map(Vec::len).max().unwrap_or(0);
        edges
            .iter()
            .filter(|e| e.len() >= 2)
            .map(|e| {
                let (f, l) = (e[0], e[e.len() - 1]);
                let d = [f[0] - l[0], f[1] - l[1], f[2] - l[2]];
                let cyclic = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 1.0;
                let segments = e.len() - 1;
                let chunks = (0..segments)
                    .step_by(CHUNK)
                    .map(|s| {
                        let (lo, hi) = bounds(&e[s..(s + CHUNK + 1).min(e.len())]);
                        (s, lo, hi)
                    })
                    .collect();
                Edge {
                    points: e.clone(),
                    wraps: cyclic && e.len() == longest,
                    chunks,
                }
            })
            .collect()
    }

    /// Whether there are no edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The signed 2-D distance of `p` to the nearest road edge (m).
    /// `hint` is a segment `(edge, segment)` to try first (the previous
    /// answer), which only speeds the search; the answer is returned with
    /// the segment it came from.
    pub fn signed_distance(
        &self,
        p: [f32; 3],
        hint: Option<(usize, usize)>,
    ) -> (f32, (usize, usize)) {
        let mut best = f32::INFINITY;
        if let Some((e, k)) = hint {
            best = self.edges[e].hit(p, k).d3;
        }
        // Chunks whose 2-D box is farther than the best 3-D distance (with
        // a margin for rounding) hold no nearer segment.
        let margin = 1e-3 * (1.0 + best.abs());
        let mut found: Option<(f32, usize, usize, Hit)> = None;
        let q = [p[0], p[1]];
        let far = |lo, hi, limit: f32| {
            let r = limit + margin;
            bbox_distance2(q, lo, hi) > r * r
        };
        // The chunks within the hint's distance, from the grid (in edge
        // order, so the first of equal distances wins as in a full scan),
        // or every chunk.
        let g = &self.grid;
        let candidates: Vec<u32> = if best.is_finite() && !g.cells.is_empty() {
            let r = best + margin;
            let (x0, x1) = g.range(q[0] - r, q[0] + r, g.origin[0], g.nx);
            let (y0, y1) = g.range(q[1] - r, q[1] + r, g.origin[1], g.ny);
            let mut c = Vec::new();
            for y in y0..=y1 {
                for x in x0..=x1 {
                    c.extend_from_slice(&g.cells[y * g.nx + x]);
                }
            }
            c.sort_unstable();
            c.dedup();
            c
        } else {
            (0..self.chunks.len() as u32).collect()
        };
        for id in candidates {
            let (ei, ci) = self.chunks[id as usize];
            let edge = &self.edges[ei as usize];
            let (s, lo, hi) = edge.chunks[ci as usize];
            if far(lo, hi, found.as_ref().map_or(best, |f| f.0.min(best))) {
                continue;
            }
            let end = (s + CHUNK).min(edge.points.len() - 1);
            for k in s..end {
                let h = edge.hit(p, k);
                if found.as_ref().is_none_or(|f| h.d3 < f.0) {
                    found = Some((h.d3, ei as usize, k, h));
                }
            }
        }
        match found {
            Some((_, e, k, h)) => (self.edges[e].signed(p, k, &h) * h.d2, (e, k)),
            None => (f32::NAN, (0, 0)),
        }
    }
}

/// The four bottom corners `(x, y, z - h/2)` of a full box, in the order of
/// `box_utils.get_upright_3d_box_corners`.
pub fn bottom_corners(
    x: f32,
    y: f32,
    z: f32,
    heading: f32,
    length: f32,
    width: f32,
    height: f32,
) -> [[f32; 3]; 4] {
    let c = super::interaction::corners(x, y, heading, length, width);
    let z = -(height * 0.5) + z;
    c.map(|[cx, cy]| [cx, cy, z])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The official test's case: a straight edge along +x with the road on
    /// its port (left) side: 1 m to the left is -1, 2 m to the right +2.
    #[test]
    fn signed_distances_as_the_official_test() {
        let edges = RoadEdges::new(&[vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 0.0, 0.0]]]);
        let (d, _) = edges.signed_distance([5.0, 1.0, 0.0], None);
        assert!((d + 1.0).abs() < 1e-6, "{d}");
        let (d, _) = edges.signed_distance([15.0, -2.0, 0.0], None);
        assert!((d - 2.0).abs() < 1e-6, "{d}");
        // Beyond the end: the distance to the end point, signed by side.
        let (d, _) = edges.signed_distance([23.0, -4.0, 0.0], None);
        assert!((d - 5.0).abs() < 1e-5, "{d}");
        // An overpass 5 m up is farther in stretched 3-D than the road
        // edge 4 m away at the same height (on whose starboard side the
        // point lies: off-road).
        let two = RoadEdges::new(&[
            vec![[0.0, 1.0, 5.0], [10.0, 1.0, 5.0]],
            vec![[0.0, 5.0, 0.0], [10.0, 5.0, 0.0]],
        ]);
        let (d, (e, _)) = two.signed_distance([5.0, 1.0, 0.0], None);
        assert_eq!(e, 1);
        assert!((d - 4.0).abs() < 1e-6, "{d}");
    }

    /// The grid and the hint only prune: every answer equals a full scan's.
    #[test]
    fn pruned_queries_equal_full_scans() {
        let mut seed = 7u64;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let edges: Vec<Vec<[f32; 3]>> = (0..12)
            .map(|_| {
                let (mut x, mut y, mut h) = (r() * 300.0 + 4000.0, r() * 300.0 - 2000.0, r() * 6.0);
                (0..(5 + (r() * 60.0) as usize))
                    .map(|_| {
                        h += (r() - 0.5) * 0.4;
                        x += h.cos() * (0.5 + r() * 3.0);
                        y += h.sin() * (0.5 + r() * 3.0);
                        [x, y, r()]
                    })
                    .collect()
            })
            .collect();
        let e = RoadEdges::new(&edges);
        for _ in 0..2000 {
            let p = [r() * 320.0 + 3990.0, r() * 320.0 - 2010.0, r()];
            let full = e.signed_distance(p, None);
            let hint = ((r() * edges.len() as f32) as usize % edges.len(), 0);
            let pruned = e.signed_distance(p, Some(hint));
            assert_eq!(full.0.to_bits(), pruned.0.to_bits(), "{p:?}");
            assert_eq!(full.1, pruned.1);
            assert_eq!(e.signed_distance(p, Some(full.1)), full);
        }
    }
}
