//! Map polylines (lanes, road lines, road edges, crosswalk outlines) cut
//! into pieces of at most [`ObsConfig::chunk_length_m`], each resampled at
//! [`ObsConfig::chunk_points`] evenly spaced points, with a grid over the
//! pieces' centres for nearest-piece queries.

use super::config::ObsConfig;
use crate::geometry::Path;
use crate::scenario::RoadMap;
use crate::spatial::PointGrid;

/// Cell size of the grid over piece points (m).
const CHUNK_GRID_CELL_M: f32 = 10.0;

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
}
