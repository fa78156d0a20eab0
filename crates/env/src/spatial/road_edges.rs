//! Signed distance to the road edges, for off-road checks.
//!
//! Road edges are polylines with the road on their left (WOMD, Waymax and
//! the Sim Agents convention). The signed distance of a point is its
//! distance to the nearest edge segment, positive when the point lies to the
//! right of that segment (off the road). Segments are bucketed in a uniform
//! grid; a query searches rings of cells outwards until no closer segment
//! can exist, so its cost depends on the local density, not the map size.
//! Each cell keeps, once first asked for, the short lists of segments that
//! such a search from the cell can meet ([`super::edge_cells`]), so that
//! later queries from the cell read the list instead of the grid.

use super::edge_cells::{EdgeCells, NEAR_RADIUS_M};
use super::segment_grid::SegmentGrid;
use crate::geometry::norm;
use crate::scenario::RoadMap;

/// Margin (m) of the triangle-inequality skip in
/// [`EdgeIndex::signed_distances_near`]: the search's tie band (1e-5 m)
/// plus far more than the rounding of three `f32` distances.
const SKIP_SLACK_M: f32 = 1e-3;

/// Signed distance to the nearest road edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedDistance {
    /// Distance (m), positive off-road (right of the edge), negative on-road.
    pub distance: f32,
    /// Index of the nearest segment.
    pub segment: usize,
}

/// Grid of road-edge segments.
#[derive(Clone, Debug, Default)]
pub struct EdgeIndex {
    /// Segments `[a.x, a.y, b.x, b.y]`.
    segments: Vec<[f32; 4]>,
    /// Per segment `[a.x, a.y, dx, dy, dx^2 + dy^2]` (`d = b - a`), what a
    /// distance query reads, computed once by the same expressions.
    frames: Vec<[f32; 5]>,
    grid: SegmentGrid,
    cells: EdgeCells,
}

impl EdgeIndex {
    /// Builds the index over every road edge of `map` (cells of `cell` m).
    pub fn new(map: &RoadMap, cell: f32) -> Self {
        let mut segments = Vec::new();
        for e in &map.road_edges {
            for w in e.polyline.windows(2) {
                if norm(w[1].x - w[0].x, w[1].y - w[0].y) > 1e-4 {
                    segments.push([w[0].x, w[0].y, w[1].x, w[1].y]);
                }
            }
        }
        Self::from_segments(segments, cell)
    }

    /// Builds the index over explicit segments.
    pub fn from_segments(segments: Vec<[f32; 4]>, cell: f32) -> Self {
        let grid = SegmentGrid::new(&segments, cell);
        let cells = EdgeCells::new(&grid);
        let frames = segments
            .iter()
            .map(|&[ax, ay, bx, by]| {
                let (dx, dy) = (bx - ax, by - ay);
                [ax, ay, dx, dy, dx * dx + dy * dy]
            })
            .collect();
        Self {
            segments,
            frames,
            grid,
            cells,
        }
    }

    /// Whether there are no road edges.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Number of segments.
    pub fn num_segments(&self) -> usize {
        self.segments.len()
    }

    fn seg_distance(&self, i: usize, x: f32, y: f32) -> (f32, f32) {
        let [ax, ay, dx, dy, len2] = self.frames[i];
        let t = (((x - ax) * dx + (y - ay) * dy) / len2).clamp(0.0, 1.0);
        let d = norm(x - ax - t * dx, y - ay - t * dy);
        // Right of the direction of travel: negative cross product.
        let cross = dx * (y - ay) - dy * (x - ax);
        (d, cross)
    }

    /// Signed distance of `(x, y)` to the nearest edge; `None` without edges.
    ///
    /// When the nearest point is a vertex shared by two consecutive segments,
    /// the sign follows the corner: at a left turn (road inside) the point is
    /// off-road when right of either segment, at a right turn only when
    /// right of both.
    pub fn signed_distance(&self, x: f32, y: f32) -> Option<SignedDistance> {
        if self.segments.is_empty() {
            return None;
        }
        let center = self.grid.cell_of(x, y);
        let mut acc = Nearest::default();
        match self.cells.ring_order(&self.grid, &self.segments, center) {
            Some(list) => self.search_ring_list(list, x, y, &mut acc),
            None => self.search_rings(center, x, y, &mut acc),
        }
        Some(self.resolve(&mut acc))
    }

    /// The ring search: rings of cells around `center` outwards, until no
    /// segment not yet seen can be nearer than the best one.
    fn search_rings(&self, center: (i32, i32), x: f32, y: f32, acc: &mut Nearest) {
        let c = self.grid.cell();
        for ring in 0..=self.grid.max_ring(center) {
            // Every segment not yet seen is at least (ring - 1) * cell away.
            if acc.best < (ring as f32 - 1.0) * c {
                break;
            }
            self.grid
                .for_each_on_ring(center, ring, |i| acc.offer(i, self.seg_distance(i, x, y)));
        }
    }

    /// [`EdgeIndex::search_rings`] over a cell's ring list: the same
    /// segments in the same order, with the same stopping rule.
    fn search_ring_list(&self, list: &[(u32, u32)], x: f32, y: f32, acc: &mut Nearest) {
        let c = self.grid.cell();
        let mut ring = 0;
        for &(i, r) in list {
            if r != ring {
                ring = r;
                if acc.best < (ring as f32 - 1.0) * c {
                    break;
                }
            }
            acc.offer(i as usize, self.seg_distance(i as usize, x, y));
        }
    }

    /// Into `out`, by ascending index, each once with its distance from
    /// `(x, y)`: the segments that the grid cells around the disc of
    /// `reach` about `(x, y)` hold and that lie within `reach` of it.
    fn segments_within(&self, x: f32, y: f32, reach: f32, out: &mut Vec<(u32, f32)>) {
        out.clear();
        self.grid.for_each_near(x, y, reach, |i| {
            let d = self.seg_distance(i, x, y).0;
            if d <= reach {
                out.push((i as u32, d));
            }
        });
        out.sort_unstable_by_key(|e| e.0);
        out.dedup_by_key(|e| e.0);
    }

    /// [`EdgeIndex::segments_within`] from a cell's near list (`reach` at
    /// most [`NEAR_RADIUS_M`]): the same segments.
    fn segments_within_list(
        &self,
        near: &[(f32, u32)],
        x: f32,
        y: f32,
        reach: f32,
        out: &mut Vec<(u32, f32)>,
    ) {
        out.clear();
        let cells = self.grid.cells_near(x, y, reach);
        // The list is by index, so `out` is too.
        for &(lower, i) in near {
            if lower <= reach && self.grid.buckets_meet(i as usize, cells) {
                let d = self.seg_distance(i as usize, x, y).0;
                if d <= reach {
                    out.push((i, d));
                }
            }
        }
    }

    /// Signed distances of several `points` that all lie within `radius`
    /// of `(x, y)`, each to its nearest segment, written into `out`
    /// (`[points.len()]`). The nearest segment of every point must lie
    /// within `reach` of `(x, y)` (`reach >= |signed distance of (x, y)| +
    /// 2 radius` guarantees it). `scratch` is reused between calls. `None`
    /// without edges.
    ///
    /// Each point offers the segments within reach to its nearest search
    /// by ascending index, passing over those that the triangle
    /// inequality puts beyond its best distance so far by more than the
    /// search's tie band (with [`SKIP_SLACK_M`] to spare): the search could
    /// neither take them nor tie them, so the answer is the same.
    pub fn signed_distances_near(
        &self,
        x: f32,
        y: f32,
        reach: f32,
        points: &[[f32; 2]],
        scratch: &mut Vec<(u32, f32)>,
        out: &mut [f32],
    ) -> Option<()> {
        if self.segments.is_empty() {
            return None;
        }
        // The grid's cells hold a superset: keep the segments truly within
        // reach (each once), then search those per point.
        let near = (reach <= NEAR_RADIUS_M)
            .then(|| {
                self.cells
                    .near(&self.grid, &self.segments, self.grid.cell_of(x, y))
            })
            .flatten();
        match near {
            Some(near) => self.segments_within_list(near, x, y, reach, scratch),
            None => self.segments_within(x, y, reach, scratch),
        }
        for (p, o) in points.iter().zip(out.iter_mut()) {
            let mut acc = Nearest::default();
            // A segment at `d` from (x, y) is at least `d - rho` from the point.
            let rho = norm(p[0] - x, p[1] - y);
            for &(i, d) in scratch.iter() {
                if d - rho > acc.best + SKIP_SLACK_M {
                    continue;
                }
                acc.offer(i as usize, self.seg_distance(i as usize, p[0], p[1]));
            }
            *o = if acc.len == 0 {
                // Cannot happen when `reach` is as documented; answer exactly.
                self.signed_distance(p[0], p[1])?.distance
            } else {
                self.resolve(&mut acc).distance
            };
        }
        Some(())
    }

    #[inline]
    fn resolve(&self, acc: &mut Nearest) -> SignedDistance {
        if acc.len == 1 {
            // One nearest segment (nearly always): its side decides.
            let (segment, cross) = acc.ties[0];
            return SignedDistance {
                distance: if cross < 0.0 { acc.best } else { -acc.best },
                segment,
            };
        }
        self.resolve_ties(acc)
    }

    /// [`EdgeIndex::resolve`] with several segments tied at the nearest
    /// distance: the lowest index answers, unless two consecutive ones
    /// share the nearest vertex, whose turn decides.
    fn resolve_ties(&self, acc: &mut Nearest) -> SignedDistance {
        let ties = &mut acc.ties[..acc.len];
        ties.sort_unstable_by_key(|t| t.0);
        let (segment, cross) = ties[0];
        let mut off = cross < 0.0;
        for w in ties.windows(2) {
            let (i, ci) = w[0];
            let (j, cj) = w[1];
            let [ax, ay, bx, by] = self.segments[i];
            let [cx2, cy2, dx2, dy2] = self.segments[j];
            if j == i + 1 && (bx - cx2).abs() < 1e-5 && (by - cy2).abs() < 1e-5 {
                let turn = (bx - ax) * (dy2 - cy2) - (by - ay) * (dx2 - cx2);
                off = if turn > 0.0 {
                    ci < 0.0 || cj < 0.0
                } else {
                    ci < 0.0 && cj < 0.0
                };
                break;
            }
        }
        SignedDistance {
            distance: if off { acc.best } else { -acc.best },
            segment,
        }
    }
}

/// Running nearest-segment search: the best distance and the segments tied at it.
struct Nearest {
    best: f32,
    /// `(segment, cross product)` of the segments within a hair of `best`
    /// (a vertex shared by more than [`MAX_TIES`] segments keeps the first ones).
    ties: [(usize, f32); MAX_TIES],
    len: usize,
}

/// Most segments tied at the nearest distance that a query keeps.
const MAX_TIES: usize = 8;

impl Default for Nearest {
    fn default() -> Self {
        Self {
            best: f32::INFINITY,
            ties: [(0, 0.0); MAX_TIES],
            len: 0,
        }
    }
}

impl Nearest {
    fn offer(&mut self, i: usize, (d, cross): (f32, f32)) {
        if d < self.best - 1e-5 {
            self.best = d;
            self.ties[0] = (i, cross);
            self.len = 1;
        } else if d <= self.best + 1e-5
            && self.len < MAX_TIES
            && !self.ties[..self.len].iter().any(|t| t.0 == i)
        {
            self.best = self.best.min(d);
            self.ties[self.len] = (i, cross);
            self.len += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin::{Family, generate};
    use crate::rng::Rng;

    #[test]
    fn sign_follows_road_on_the_left() {
        // Edge along +x: the road is at y > 0.
        let idx =
            EdgeIndex::from_segments(vec![[0.0, 0.0, 10.0, 0.0], [10.0, 0.0, 20.0, 0.0]], 5.0);
        let on = idx.signed_distance(5.0, 1.0).unwrap();
        assert!((on.distance + 1.0).abs() < 1e-6);
        let off = idx.signed_distance(15.0, -0.1).unwrap();
        assert!((off.distance - 0.1).abs() < 1e-6);
        // Vertex of a left turn (road inside): beyond the corner is off-road.
        let idx2 =
            EdgeIndex::from_segments(vec![[0.0, 0.0, 10.0, 0.0], [10.0, 0.0, 10.0, 10.0]], 5.0);
        assert!(idx2.signed_distance(11.0, -1.0).unwrap().distance > 0.0);
        assert!(idx2.signed_distance(9.0, 1.0).unwrap().distance < 0.0);
        // Vertex of a right turn: the road wraps around the corner.
        let idx3 =
            EdgeIndex::from_segments(vec![[0.0, 0.0, 10.0, 0.0], [10.0, 0.0, 10.0, -10.0]], 5.0);
        assert!(idx3.signed_distance(11.0, 1.0).unwrap().distance < 0.0);
        assert!(idx3.signed_distance(9.0, -1.0).unwrap().distance > 0.0);
        // Far away points still find the edge.
        let far = idx.signed_distance(300.0, -200.0).unwrap();
        assert!(far.distance > 0.0);
    }

    #[test]
    fn distances_near_a_centre_match_the_exact_query() {
        // A zig-zag edge with short segments, points around several centres.
        let segs: Vec<[f32; 4]> = (0..60)
            .map(|k| {
                let (x0, x1) = (k as f32 * 0.7, (k + 1) as f32 * 0.7);
                let y = |x: f32| (x * 0.9).sin() * 1.5;
                [x0, y(x0), x1, y(x1)]
            })
            .collect();
        let idx = EdgeIndex::from_segments(segs, 4.0);
        let mut scratch = Vec::new();
        for c in 0..40 {
            let (x, y) = (c as f32 * 1.1, (c as f32 * 0.37).cos() * 3.0);
            let r = 2.5;
            let pts: Vec<[f32; 2]> = (0..4)
                .map(|k| {
                    let a = k as f32 * 1.7 + c as f32;
                    [x + r * a.cos(), y + r * a.sin()]
                })
                .collect();
            let d = idx.signed_distance(x, y).unwrap().distance;
            let mut out = [0.0; 4];
            idx.signed_distances_near(x, y, d.abs() + 2.0 * r + 0.01, &pts, &mut scratch, &mut out)
                .unwrap();
            for (p, o) in pts.iter().zip(out) {
                assert_eq!(
                    o,
                    idx.signed_distance(p[0], p[1]).unwrap().distance,
                    "{p:?}"
                );
            }
        }
    }

    fn bits(acc: &Nearest) -> (u32, Vec<(usize, u32)>) {
        let ties = acc.ties[..acc.len]
            .iter()
            .map(|t| (t.0, t.1.to_bits()))
            .collect();
        (acc.best.to_bits(), ties)
    }

    /// The cell lists against the grid searches they replace, at `points`:
    /// the same running state of the nearest search (best distance and
    /// every tie, bit for bit) and the same segments within each reach.
    fn assert_lists_match_the_grid(idx: &EdgeIndex, points: &[[f32; 2]]) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut listed = 0;
        for &[x, y] in points {
            let center = idx.grid.cell_of(x, y);
            let mut grid = Nearest::default();
            idx.search_rings(center, x, y, &mut grid);
            let Some(ring_order) = idx.cells.ring_order(&idx.grid, &idx.segments, center) else {
                continue;
            };
            let near = idx.cells.near(&idx.grid, &idx.segments, center).unwrap();
            listed += 1;
            let mut list = Nearest::default();
            idx.search_ring_list(ring_order, x, y, &mut list);
            assert_eq!(bits(&list), bits(&grid), "nearest search at ({x}, {y})");
            for reach in [0.3f32, 2.0, 5.5, 9.0, NEAR_RADIUS_M] {
                idx.segments_within(x, y, reach, &mut a);
                idx.segments_within_list(near, x, y, reach, &mut b);
                assert_eq!(a, b, "segments within {reach} m of ({x}, {y})");
            }
        }
        assert!(
            listed * 2 > points.len(),
            "{listed} of {} points listed",
            points.len()
        );
    }

    #[test]
    fn cell_lists_search_like_the_grid_on_every_family() {
        let mut rng = Rng::new(7, 0);
        for family in Family::ALL {
            let map = generate(family, 3).map;
            let idx = EdgeIndex::new(&map, 4.0);
            let (ox, oy) = idx.grid.origin();
            let (w, h) = idx.grid.dims();
            let side = idx.grid.cell();
            let mut points = Vec::new();
            for _ in 0..3000 {
                let (u, v) = (rng.unit(), rng.unit());
                points.push([ox + u * w as f32 * side, oy + v * h as f32 * side]);
            }
            // On and beside cell boundaries, and on the edges' own vertices.
            for k in 0..400 {
                let (cx, cy) = ((k * 7) % w.max(1), (k * 13) % h.max(1));
                let (x, y) = (ox + cx as f32 * side, oy + cy as f32 * side);
                for e in [-1e-4f32, 0.0, 1e-4] {
                    points.push([x + e, y + 0.37 * side]);
                    points.push([x + 0.61 * side, y + e]);
                }
            }
            for s in idx.segments.iter().step_by(3) {
                points.push([s[0], s[1]]);
                points.push([s[0] + 0.3, s[1] - 0.2]);
            }
            assert_lists_match_the_grid(&idx, &points);
        }
    }

    /// [`EdgeIndex::signed_distances_near`] against offering every
    /// segment within reach to each point, bit for bit.
    fn assert_near_matches_every_segment(idx: &EdgeIndex, x: f32, y: f32, radius: f32) {
        let d = idx.signed_distance(x, y).unwrap().distance;
        let reach = d.abs() + 2.0 * radius + 0.01;
        let points: Vec<[f32; 2]> = (0..6)
            .map(|k| {
                let a = k as f32 * 1.1 + x;
                [x + radius * a.cos(), y + radius * a.sin()]
            })
            .collect();
        let (mut scratch, mut within) = (Vec::new(), Vec::new());
        let mut out = [0.0; 6];
        idx.signed_distances_near(x, y, reach, &points, &mut scratch, &mut out)
            .unwrap();
        idx.segments_within(x, y, reach, &mut within);
        for (p, o) in points.iter().zip(out) {
            let mut acc = Nearest::default();
            for &(i, _) in &within {
                acc.offer(i as usize, idx.seg_distance(i as usize, p[0], p[1]));
            }
            assert_eq!(
                o.to_bits(),
                idx.resolve(&mut acc).distance.to_bits(),
                "{p:?}"
            );
        }
    }

    #[test]
    fn box_corners_skip_only_segments_their_search_would_pass_over() {
        let mut rng = Rng::new(5, 0);
        for family in Family::ALL {
            let idx = EdgeIndex::new(&generate(family, 1).map, 4.0);
            for s in idx.segments.clone().iter().step_by(2) {
                let (x, y) = (s[0] + rng.range(-3.0, 3.0), s[1] + rng.range(-3.0, 3.0));
                assert_near_matches_every_segment(&idx, x, y, rng.range(0.5, 3.0));
            }
        }
        let circle = fine_circle();
        for _ in 0..300 {
            let (x, y) = (20.0 + rng.range(-0.01, 0.01), 20.0 + rng.range(-0.01, 0.01));
            // At radius 0 the skip's bound is tight: only its tie band keeps the ties.
            assert_near_matches_every_segment(&circle, x, y, 0.0);
            assert_near_matches_every_segment(&circle, x, y, rng.range(0.0, 0.02));
        }
    }

    /// 720 segments of a circle of 9 m about (20, 20).
    fn fine_circle() -> EdgeIndex {
        let (cx, cy, r) = (20.0f32, 20.0f32, 9.0f32);
        let n = 720;
        let at = |k: usize| {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            (cx + r * a.cos(), cy + r * a.sin())
        };
        let segments = (0..n)
            .map(|k| {
                let (p, q) = (at(k), at(k + 1));
                [p.0, p.1, q.0, q.1]
            })
            .collect();
        EdgeIndex::from_segments(segments, 4.0)
    }

    #[test]
    fn cell_lists_keep_the_ties_of_a_fine_circle() {
        // Near the centre of a fine circle every segment lies within a hair
        // of the nearest, so the ties depend on the order of the offers.
        let (cx, cy) = (20.0f32, 20.0f32);
        let idx = fine_circle();
        let mut rng = Rng::new(11, 0);
        let mut points = vec![[cx, cy]];
        for _ in 0..2000 {
            let (u, v) = (rng.unit() - 0.5, rng.unit() - 0.5);
            points.push([cx + 1e-3 * u, cy + 1e-3 * v]);
            points.push([cx + 30.0 * u, cy + 30.0 * v]);
        }
        assert_lists_match_the_grid(&idx, &points);
        let mut acc = Nearest::default();
        idx.search_rings(idx.grid.cell_of(cx, cy), cx, cy, &mut acc);
        assert!(acc.len > 1, "the circle's centre has ties");
    }
}
