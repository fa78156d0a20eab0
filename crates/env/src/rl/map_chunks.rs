//! Map polylines (lanes, road lines, road edges, crosswalk outlines) cut
//! into pieces of at most [`ObsConfig::chunk_length_m`], each resampled at
//! [`ObsConfig::chunk_points`] evenly spaced points, with a grid over the
//! pieces' centres for nearest-piece queries, and per cell of a second
//! grid the pieces that can be an observation's nearest from anywhere in
//! the cell ([`MapChunks::candidates`]).

use std::sync::OnceLock;

use super::config::ObsConfig;
use crate::geometry::Path;
use crate::scenario::RoadMap;
use crate::spatial::PointGrid;

/// Cell size of the grid over piece points (m).
const CHUNK_GRID_CELL_M: f32 = 10.0;

/// Side of the cells of the candidate grid (m), at least.
const CANDIDATE_CELL_M: f32 = 5.0;
/// Cells of the candidate grid at most: a larger map gets larger cells.
const MAX_CANDIDATE_CELLS: usize = 1 << 18;
/// Slack added to the candidate radius (m), far above the rounding of
/// the `f32` distances it bounds.
const CANDIDATE_SLACK_M: f32 = 0.05;

/// What a map piece belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChunkKind {
    /// A lane centreline (index into the map's lanes).
    Lane(usize),
    /// A painted road line.
    RoadLine,
    /// A road edge.
    RoadEdge,
    /// A crosswalk outline.
    Crosswalk,
}

/// The pieces of one map.
#[derive(Clone, Debug, Default)]
pub struct MapChunks {
    /// Points per piece.
    points_per_chunk: usize,
    /// `[num_chunks * points_per_chunk][x, y]` (scenario frame, m).
    points: Vec<[f32; 2]>,
    /// `[num_chunks]`.
    kinds: Vec<ChunkKind>,
    /// Grid over the pieces' centres (the mean of their points).
    grid: PointGrid,
    /// Largest distance from a piece's centre to one of its points (m).
    max_reach: f32,
    /// Per piece: centre x, y and the largest distance from it to a point (m).
    bounds: Vec<[f32; 3]>,
    /// Candidate pieces per cell of a grid over the map.
    candidates: CandidateGrid,
}

/// One of a cell's candidate pieces, with a copy of the piece's
/// [`MapChunks::bound`] so that a scan of the list reads one array.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Lower bound of the piece's distance from any point of the cell (m).
    pub bound: f32,
    /// The piece.
    pub piece: u32,
    /// The piece's centre x, y and the largest distance from it to one of
    /// its points (m), as [`MapChunks::bound`] gives them.
    pub centre: [f32; 3],
}

/// A cell's candidate pieces, nearest bound first.
type CellList = Box<[Candidate]>;

/// A grid over the map's extent (grown by the map radius) whose cells each
/// hold, once first asked for, every piece that can be among the `count`
/// nearest pieces within `radius` of some point of the cell, with a lower
/// bound of its distance from the cell (nearest first).
#[derive(Clone, Debug, Default)]
struct CandidateGrid {
    /// Lower-left corner (m).
    origin: [f32; 2],
    /// Cell side (m).
    cell: f32,
    /// Columns and rows.
    dims: [usize; 2],
    /// The observation's piece count and radius (m) the lists serve.
    count: usize,
    radius: f32,
    /// `[rows * columns]`, row-major.
    cells: Vec<OnceLock<CellList>>,
}

impl MapChunks {
    /// Cuts the polylines of `map` as `config` says.
    pub fn new(map: &RoadMap, config: &ObsConfig) -> Self {
        let p = config.chunk_points.max(2);
        let mut out = Self {
            points_per_chunk: p,
            ..Default::default()
        };
        let xy =
            |pts: &[crate::scenario::MapPoint]| pts.iter().map(|q| [q.x, q.y]).collect::<Vec<_>>();
        for (i, l) in map.lanes.iter().enumerate() {
            out.add(&xy(&l.polyline), ChunkKind::Lane(i), config.chunk_length_m);
        }
        for l in &map.road_lines {
            out.add(&xy(&l.polyline), ChunkKind::RoadLine, config.chunk_length_m);
        }
        for e in &map.road_edges {
            out.add(&xy(&e.polyline), ChunkKind::RoadEdge, config.chunk_length_m);
        }
        for c in &map.crosswalks {
            let mut ring = xy(&c.polygon);
            if let Some(&first) = ring.first() {
                ring.push(first);
            }
            out.add(&ring, ChunkKind::Crosswalk, config.chunk_length_m);
        }
        let centres: Vec<[f32; 2]> = out
            .points
            .chunks(p)
            .map(|c| {
                let n = c.len() as f32;
                let (sx, sy) = c.iter().fold((0.0, 0.0), |a, q| (a.0 + q[0], a.1 + q[1]));
                [sx / n, sy / n]
            })
            .collect();
        out.bounds = out
            .points
            .chunks(p)
            .zip(&centres)
            .map(|(c, m)| {
                let r = c
                    .iter()
                    .map(|q| (q[0] - m[0]).hypot(q[1] - m[1]))
                    .fold(0.0, f32::max);
                [m[0], m[1], r]
            })
            .collect();
        out.max_reach = out.bounds.iter().map(|b| b[2]).fold(0.0, f32::max);
        let mut grid = PointGrid::new(CHUNK_GRID_CELL_M);
        grid.rebuild(centres.iter().enumerate().map(|(k, m)| (k, m[0], m[1])));
        out.grid = grid;
        out.candidates = CandidateGrid::over(&out.points, config);
        out
    }

    fn add(&mut self, pts: &[[f32; 2]], kind: ChunkKind, max_len: f32) {
        let Some(path) = Path::new(pts.iter().copied()) else {
            return;
        };
        let len = path.length();
        let pieces = ((len / max_len.max(0.1)).ceil() as usize).max(1);
        let piece = len / pieces as f32;
        let p = self.points_per_chunk;
        let mut hint = 0;
        for k in 0..pieces {
            let from = k as f32 * piece;
            let step = piece / (p - 1) as f32;
            path.sample(from, step, p, &mut hint, |_, x, y, _, _| {
                self.points.push([x, y]);
            });
            self.kinds.push(kind);
        }
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Whether the map has no pieces.
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }

    /// Points per piece.
    pub fn points_per_chunk(&self) -> usize {
        self.points_per_chunk
    }

    /// The points of piece `c`, `[points_per_chunk][x, y]`.
    pub fn points(&self, c: usize) -> &[[f32; 2]] {
        &self.points[c * self.points_per_chunk..(c + 1) * self.points_per_chunk]
    }

    /// Centre `(x, y)` of piece `c` and the largest distance from it to one
    /// of the piece's points (m): a bound on the piece's distance.
    pub fn bound(&self, c: usize) -> [f32; 3] {
        self.bounds[c]
    }

    /// What piece `c` belongs to.
    pub fn kind(&self, c: usize) -> ChunkKind {
        self.kinds[c]
    }

    /// Calls `f(piece)` once for every piece that may have a point inside
    /// the box `[x0, y0, x1, y1]` (a superset of them).
    pub fn for_each_in_box(&self, b: [f32; 4], f: impl FnMut(usize)) {
        let r = self.max_reach;
        self.grid
            .for_each_in_box([b[0] - r, b[1] - r, b[2] + r, b[3] + r], f);
    }

    /// Squared distance from `(x, y)` to the nearest point of piece `c` (m^2).
    #[inline]
    pub fn distance2(&self, c: usize, x: f32, y: f32) -> f32 {
        // A comparison instead of `f32::min`: the same answer, as a sum of
        // squares is never -0 and a NaN term is skipped by both.
        self.points(c)
            .iter()
            .map(|q| (q[0] - x).powi(2) + (q[1] - y).powi(2))
            .fold(f32::INFINITY, |m, d| if d < m { d } else { m })
    }

    /// The pieces among which the `count` nearest pieces within `radius` of
    /// `(x, y)` are, whatever the point of its cell, each with a lower
    /// bound of its distance from any point of the cell (m), nearest bound
    /// first (ties by piece): once a bound passes the `count`-th distance
    /// found, no later piece can enter. `count` and `radius` must be the
    /// observation settings the pieces were cut with: `None` for others or
    /// a point off the grid (the caller searches instead). A cell's list is
    /// made when first asked for.
    pub fn candidates(&self, x: f32, y: f32, count: usize, radius: f32) -> Option<&[Candidate]> {
        let g = &self.candidates;
        if g.cells.is_empty() || count != g.count || radius != g.radius {
            return None;
        }
        let (fx, fy) = ((x - g.origin[0]) / g.cell, (y - g.origin[1]) / g.cell);
        // NaN and points off the grid fail these.
        if !(fx >= 0.0 && fy >= 0.0 && fx < g.dims[0] as f32 && fy < g.dims[1] as f32) {
            return None;
        }
        let (cx, cy) = (fx as usize, fy as usize);
        let list = g.cells[cy * g.dims[0] + cx].get_or_init(|| self.cell_candidates(cx, cy));
        Some(list)
    }

    /// Every piece whose distance from the centre `p` of cell `(cx, cy)`
    /// is at most `min(d_K + h, r) + h`, with `d_K` the distance of the
    /// `K`-th nearest piece within `r` of `p` (infinite with fewer) and `h`
    /// the cell's half diagonal: a piece among the K nearest within `r` of
    /// a point `q` of the cell lies within `min(d_K(q), r)` of `q`, and
    /// `d_K(q) <= d_K + h`, `|p - q| <= h`. Each with `d(p) - h`, less a
    /// slack for rounding, as its bound.
    fn cell_candidates(&self, cx: usize, cy: usize) -> CellList {
        let g = &self.candidates;
        let h = g.cell * std::f32::consts::FRAC_1_SQRT_2;
        let p = [
            g.origin[0] + (cx as f32 + 0.5) * g.cell,
            g.origin[1] + (cy as f32 + 0.5) * g.cell,
        ];
        let within = |reach: f32| -> Vec<(f32, u32)> {
            let mut out = Vec::new();
            let b = [p[0] - reach, p[1] - reach, p[0] + reach, p[1] + reach];
            self.for_each_in_box(b, |c| {
                let d2 = self.distance2(c, p[0], p[1]);
                if d2 <= reach * reach {
                    out.push((d2, c as u32));
                }
            });
            out
        };
        // d_K: a small disc first, doubled until it holds K pieces or is the radius.
        let mut reach = (4.0 * g.cell).min(g.radius);
        let d_k = loop {
            let mut near = within(reach);
            if g.count > 0 && near.len() >= g.count {
                near.select_nth_unstable_by(g.count - 1, |a, b| a.0.total_cmp(&b.0));
                break near[g.count - 1].0.sqrt();
            }
            if reach >= g.radius {
                break f32::INFINITY;
            }
            reach = (2.0 * reach).min(g.radius);
        };
        let reach = (d_k + h).min(g.radius) + h + CANDIDATE_SLACK_M;
        let mut list: Vec<(f32, u32)> = within(reach)
            .into_iter()
            .map(|(d2, c)| (d2.sqrt() - h - CANDIDATE_SLACK_M, c))
            .collect();
        list.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        list.into_iter()
            .map(|(bound, piece)| Candidate {
                bound,
                piece,
                centre: self.bounds[piece as usize],
            })
            .collect()
    }
}

impl CandidateGrid {
    /// A grid over the extent of `points` grown by the map radius, its
    /// cells empty until asked for; no grid without points or pieces to observe.
    fn over(points: &[[f32; 2]], config: &ObsConfig) -> Self {
        let r = config.map_radius_m;
        if points.is_empty() || config.map_chunks == 0 || !r.is_finite() {
            return Self::default();
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for q in points {
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let (w, h) = (hi[0] - lo[0] + 2.0 * r, hi[1] - lo[1] + 2.0 * r);
        if !(w.is_finite() && h.is_finite()) {
            return Self::default();
        }
        let cell = CANDIDATE_CELL_M.max((w * h / MAX_CANDIDATE_CELLS as f32).sqrt());
        let dims = [
            ((w / cell).ceil() as usize).max(1),
            ((h / cell).ceil() as usize).max(1),
        ];
        Self {
            origin: [lo[0] - r, lo[1] - r],
            cell,
            dims,
            count: config.map_chunks,
            radius: r,
            cells: (0..dims[0] * dims[1]).map(|_| OnceLock::new()).collect(),
        }
    }
}
