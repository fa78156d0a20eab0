//! Signed distance to the road edges, for off-road checks.
//!
//! Road edges are polylines with the road on their left (WOMD, Waymax and
//! the Sim Agents convention). The signed distance of a point is its
//! distance to the nearest edge segment, positive when the point lies to the
//! right of that segment (off the road). Segments are bucketed in a uniform
//! grid; a query searches rings of cells outwards until no closer segment
//! can exist, so its cost depends on the local density, not the map size.

use super::segment_grid::SegmentGrid;
use crate::geometry::norm;
use crate::scenario::RoadMap;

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
    grid: SegmentGrid,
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
        Self { segments, grid }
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
        let [ax, ay, bx, by] = self.segments[i];
        let (dx, dy) = (bx - ax, by - ay);
        let t = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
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
        let c = self.grid.cell();
        let center = self.grid.cell_of(x, y);
        let mut acc = Nearest::default();
        for ring in 0..=self.grid.max_ring(center) {
            // Every segment not yet seen is at least (ring - 1) * cell away.
            if acc.best < (ring as f32 - 1.0) * c {
                break;
            }
            self.grid
                .for_each_on_ring(center, ring, |i| acc.offer(i, self.seg_distance(i, x, y)));
        }
        Some(self.resolve(&mut acc))
    }

    /// Signed distances of several `points` that all lie within `radius`
    /// of `(x, y)`, each to its nearest segment, written into `out`
    /// (`[points.len()]`). The nearest segment of every point must lie
    /// within `reach` of `(x, y)` (`reach >= |signed distance of (x, y)| +
    /// 2 radius` guarantees it). `scratch` is reused between calls. `None`
    /// without edges.
    pub fn signed_distances_near(
        &self,
        x: f32,
        y: f32,
        reach: f32,
        points: &[[f32; 2]],
        scratch: &mut Vec<u32>,
        out: &mut [f32],
    ) -> Option<()> {
        if self.segments.is_empty() {
            return None;
        }
        // The grid's cells hold a superset: keep the segments truly within
        // reach (each once), then search those per point.
        scratch.clear();
        self.grid.for_each_near(x, y, reach, |i| {
            if self.seg_distance(i, x, y).0 <= reach {
                scratch.push(i as u32);
            }
        });
        scratch.sort_unstable();
        scratch.dedup();
        for (p, o) in points.iter().zip(out.iter_mut()) {
            let mut acc = Nearest::default();
            for &i in scratch.iter() {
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

    fn resolve(&self, acc: &mut Nearest) -> SignedDistance {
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
}
