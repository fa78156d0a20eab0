//! [`LaneIndex`]: a scenario's lane graph (centrelines, exits, speed
//! limits) with a spatial index over centreline segments, used by routes,
//! IDM agents, metrics, observations and the policy.

use crate::geometry::{Path, wrap_angle};
use crate::scenario::RoadMap;
use crate::spatial::SegmentGrid;

/// Largest distance from a lane centreline for a match (m).
pub const MATCH_DISTANCE_M: f32 = 2.5;
/// Largest heading difference for a match (rad, 45 degrees).
pub const MATCH_HEADING_RAD: f32 = std::f32::consts::FRAC_PI_4;

/// Slack of [`LaneIndex::for_each_segment_near`]: an absolute part (m) and a part
/// per metre of the coordinates involved, together far above the rounding
/// of a projection's distance in `f32` (a few units of 2^-24 of them).
const BEYOND_SLACK_M: f32 = 1e-3;
const BEYOND_SLACK_PER_M: f32 = 1e-6;

/// One lane of the index.
#[derive(Clone, Debug)]
pub struct IndexedLane {
    /// The lane's feature id.
    pub id: i64,
    /// Centreline.
    pub path: Path,
    /// Indices of exit lanes.
    pub exits: Vec<usize>,
    /// Speed limit (m/s, 0 unknown).
    pub speed_limit: f32,
}

/// The lane graph with a spatial index over centreline segments.
#[derive(Clone, Debug, Default)]
pub struct LaneIndex {
    /// Lanes, in map order.
    pub lanes: Vec<IndexedLane>,
    /// `(lane index, segment index)` of every grid segment.
    segs: Vec<(u32, u32)>,
    /// Every grid segment's end points `[x0, y0, x1, y1]` (m) and its
    /// part of [`LaneIndex::for_each_segment_near`]'s slack.
    seg_xy: Vec<([f32; 4], f32)>,
    grid: SegmentGrid,
    /// `(lane id, lane index)` sorted by id.
    by_id: Vec<(i64, usize)>,
}

impl LaneIndex {
    /// Indexes the lanes of `map`.
    pub fn new(map: &RoadMap) -> Self {
        let mut by_id: Vec<(i64, usize)> = map
            .lanes
            .iter()
            .enumerate()
            .map(|(i, l)| (l.id, i))
            .collect();
        by_id.sort_unstable();
        let find = |id: i64| {
            by_id
                .binary_search_by_key(&id, |e| e.0)
                .ok()
                .map(|k| by_id[k].1)
        };
        let mut lanes = Vec::with_capacity(map.lanes.len());
        let mut segs = Vec::new();
        let mut seg_xy = Vec::new();
        for (li, l) in map.lanes.iter().enumerate() {
            let path = Path::new(l.polyline.iter().map(|p| [p.x, p.y])).unwrap_or_default();
            for (si, w) in path.points().windows(2).enumerate() {
                segs.push((li as u32, si as u32));
                seg_xy.push([w[0][0], w[0][1], w[1][0], w[1][1]]);
            }
            lanes.push(IndexedLane {
                id: l.id,
                exits: l.exit_lanes.iter().filter_map(|&id| find(id)).collect(),
                speed_limit: l.speed_limit_mps,
                path,
            });
        }
        Self {
            lanes,
            segs,
            grid: SegmentGrid::new(&seg_xy, 10.0),
            seg_xy: seg_xy
                .iter()
                .map(|&q| {
                    let size: f32 = q.iter().map(|v| v.abs()).sum();
                    (q, BEYOND_SLACK_M + BEYOND_SLACK_PER_M * size)
                })
                .collect(),
            by_id,
        }
    }

    /// Calls `f(k)` for the grid segments near `(x, y)` that may lie within
    /// `r` (m): those whose bounding box is farther than `r` by more than
    /// the slack are skipped, as [`Path::project`] onto them would give a
    /// distance above `r` too. Plain comparisons (they round monotonically,
    /// as `min` and `max` of the box would); a point that is not a number
    /// skips nothing.
    fn for_each_segment_near(&self, x: f32, y: f32, r: f32, mut f: impl FnMut(usize)) {
        let base = r + BEYOND_SLACK_PER_M * (x.abs() + y.abs());
        self.grid.for_each_near(x, y, r, |k| {
            let ([ax, ay, bx, by], slack) = self.seg_xy[k];
            let t = base + slack;
            let beyond = (ax - x > t && bx - x > t)
                || (x - ax > t && x - bx > t)
                || (ay - y > t && by - y > t)
                || (y - ay > t && y - by > t);
            if !beyond {
                f(k);
            }
        });
    }

    /// Whether the map has no lanes.
    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

    /// Index of the lane with feature id `id`.
    pub fn lane_by_id(&self, id: i64) -> Option<usize> {
        self.by_id
            .binary_search_by_key(&id, |e| e.0)
            .ok()
            .map(|k| self.by_id[k].1)
    }

    /// Matches a pose to `lane` near arc length `hint` (searching from 10 m
    /// before to 30 m after it; the whole lane when `None`): `(distance, s)`
    /// when within the match bounds.
    pub(super) fn match_lane(
        &self,
        lane: usize,
        x: f32,
        y: f32,
        heading: f32,
        hint: Option<f32>,
    ) -> Option<(f32, f32)> {
        let p = &self.lanes[lane].path;
        if p.points().len() < 2 {
            return None;
        }
        let range = hint.map(|h| (p.segment_at(h - 10.0), p.segment_at(h + 30.0)));
        let pr = p.project(x, y, range);
        let dh = wrap_angle(p.heading_at(pr.s) - heading).abs();
        // Off the ends of a lane does not count.
        let inside = pr.s > 0.0 && pr.s < p.length() || pr.lateral.abs() < 0.5;
        (pr.lateral.abs() <= MATCH_DISTANCE_M && dh <= MATCH_HEADING_RAD && inside)
            .then_some((pr.lateral.abs(), pr.s))
    }

    /// The nearest lane matching a pose (see the module docs): `(lane, s)`.
    /// Only the centreline segments that the grid puts near the pose are
    /// measured.
    pub fn nearest_lane(&self, x: f32, y: f32, heading: f32) -> Option<(usize, f32)> {
        let mut seen: Vec<(usize, usize)> = Vec::new();
        self.for_each_segment_near(x, y, MATCH_DISTANCE_M, |k| {
            seen.push((self.segs[k].0 as usize, self.segs[k].1 as usize));
        });
        seen.sort_unstable();
        seen.dedup();
        let mut best: Option<(f32, usize, f32)> = None;
        for (lane, seg) in seen {
            let p = &self.lanes[lane].path;
            let pr = p.project(x, y, Some((seg, seg)));
            let inside = pr.s > 0.0 && pr.s < p.length() || pr.lateral.abs() < 0.5;
            let d = pr.lateral.abs();
            // The heading, the dearest test, only for a nearer match.
            if d <= MATCH_DISTANCE_M
                && inside
                && best.is_none_or(|b| d < b.0)
                && wrap_angle(p.heading_at(pr.s) - heading).abs() <= MATCH_HEADING_RAD
            {
                best = Some((d, lane, pr.s));
            }
        }
        best.map(|(_, l, s)| (l, s))
    }

    /// [`LaneIndex::nearest_lane`]'s lane and the direction `[cos, sin]`
    /// of [`LaneIndex::nearest_centreline`], in one pass over the grid
    /// (what the per-step metrics of agents off any route need).
    pub fn lane_context(&self, x: f32, y: f32, heading: f32) -> (Option<usize>, Option<[f32; 2]>) {
        // Both answers are the smallest (distance, lane, segment) among
        // their candidates, so the grid's order and repeats do not matter.
        let mut lane_best: Option<(f32, usize, usize)> = None;
        let mut any_best: Option<(f32, usize, usize)> = None;
        let better = |b: Option<(f32, usize, usize)>, c: (f32, usize, usize)| {
            b.is_none_or(|b| (c.0, c.1, c.2) < (b.0, b.1, b.2))
        };
        self.for_each_segment_near(x, y, MATCH_DISTANCE_M, |k| {
            let (lane, seg) = (self.segs[k].0 as usize, self.segs[k].1 as usize);
            let p = &self.lanes[lane].path;
            let pr = p.project(x, y, Some((seg, seg)));
            let d = pr.lateral.abs();
            if d > MATCH_DISTANCE_M {
                return;
            }
            if better(any_best, (d, lane, seg)) {
                any_best = Some((d, lane, seg));
            }
            let inside = pr.s > 0.0 && pr.s < p.length() || d < 0.5;
            if inside
                && better(lane_best, (d, lane, seg))
                && wrap_angle(p.heading_on(pr.s, seg) - heading).abs() <= MATCH_HEADING_RAD
            {
                lane_best = Some((d, lane, seg));
            }
        });
        (
            lane_best.map(|b| b.1),
            any_best.map(|b| self.lanes[b.1].path.segment_direction(b.2)),
        )
    }

    /// Every lane whose area holds the point: within `half_width` (m) of
    /// its centreline, between its ends (0.5 m past them still counts, as
    /// for a match). Writes `(lane, |lateral offset|, arc length)` into
    /// `out`, by lane index, one entry per lane (its nearest segment).
    pub fn lanes_containing(
        &self,
        x: f32,
        y: f32,
        half_width: f32,
        out: &mut Vec<(usize, f32, f32)>,
    ) {
        out.clear();
        self.for_each_segment_near(x, y, half_width, |k| {
            let (lane, seg) = (self.segs[k].0 as usize, self.segs[k].1 as usize);
            let p = &self.lanes[lane].path;
            let pr = p.project(x, y, Some((seg, seg)));
            let d = pr.lateral.abs();
            let inside = pr.s > 0.0 && pr.s < p.length() || d < 0.5;
            if d > half_width || !inside {
                return;
            }
            match out.iter_mut().find(|e| e.0 == lane) {
                Some(e) if (d, pr.s) < (e.1, e.2) => *e = (lane, d, pr.s),
                Some(_) => {}
                None => out.push((lane, d, pr.s)),
            }
        });
        out.sort_unstable_by_key(|e| e.0);
    }

    /// The nearest lane centreline within [`MATCH_DISTANCE_M`] in any
    /// direction: `(lane, s, direction [cos, sin] there)`.
    pub fn nearest_centreline(&self, x: f32, y: f32) -> Option<(usize, f32, [f32; 2])> {
        let mut best: Option<(f32, usize, usize)> = None;
        self.for_each_segment_near(x, y, MATCH_DISTANCE_M, |k| {
            let (lane, seg) = (self.segs[k].0 as usize, self.segs[k].1 as usize);
            let pr = self.lanes[lane].path.project(x, y, Some((seg, seg)));
            let d = pr.lateral.abs();
            if d <= MATCH_DISTANCE_M && best.is_none_or(|b| (d, lane, seg) < (b.0, b.1, b.2)) {
                best = Some((d, lane, seg));
            }
        });
        best.map(|(_, lane, seg)| {
            let p = &self.lanes[lane].path;
            (
                lane,
                p.project(x, y, Some((seg, seg))).s,
                p.segment_direction(seg),
            )
        })
    }

    /// Lanes reachable from `from` through exits in at most `depth` steps
    /// that lead to `to`: the chain of intermediate lanes (excluding both).
    pub(super) fn chain(&self, from: usize, to: usize, depth: usize) -> Option<Vec<usize>> {
        let mut frontier = vec![(from, Vec::new())];
        for _ in 0..depth {
            let mut next = Vec::new();
            for (lane, via) in frontier {
                for &e in &self.lanes[lane].exits {
                    if e == to {
                        return Some(via);
                    }
                    let mut v = via.clone();
                    v.push(e);
                    next.push((e, v));
                }
            }
            frontier = next;
        }
        None
    }

    /// The exit of `lane` whose start direction is closest to its end direction.
    pub(super) fn straightest_exit(&self, lane: usize) -> Option<usize> {
        let p = &self.lanes[lane].path;
        let end = p.heading_at(p.length());
        self.lanes[lane].exits.iter().copied().min_by(|&a, &b| {
            let da = wrap_angle(self.lanes[a].path.heading_at(0.0) - end).abs();
            let db = wrap_angle(self.lanes[b].path.heading_at(0.0) - end).abs();
            da.total_cmp(&db).then(a.cmp(&b))
        })
    }
}
