//! [`Route`]s: map matching of logged trajectories onto the lane graph,
//! extension past the log, goal routing.
//!
//! A logged trajectory is matched onto the lane graph sample by sample
//! (every 2 m of travel): each sample takes the nearest lane within
//! [`MATCH_DISTANCE_M`](super::index::MATCH_DISTANCE_M) whose direction is within [`MATCH_HEADING_RAD`](super::index::MATCH_HEADING_RAD) of
//! the agent's heading, preferring the current lane and its successors so
//! that overlapping lanes in intersections do not flip the match. Consecutive
//! matches are joined through exit lanes (up to three lanes apart); where no
//! such chain exists the agent changed lanes, and the path crosses over to
//! the new lane over [`LANE_CHANGE_LENGTH_M`]. Past the log's end the route
//! follows the straightest exit lane for [`EXTENSION_M`] when the agent was
//! still moving (an agent that stops at the end of its log, e.g. a parked
//! car, keeps that end as its destination). An agent whose first sample
//! matches no lane follows its logged positions instead
//! ([`RouteSource::Log`]).

use std::collections::BinaryHeap;

use super::index::LaneIndex;
use crate::geometry::{Path, bounding_box, cubic_bezier, point_in_polygon};
use crate::scenario::Track;

/// Length of the cross-over path of a lane change (m).
pub const LANE_CHANGE_LENGTH_M: f32 = 10.0;
/// How far routes extend past the end of the log (m).
pub const EXTENSION_M: f32 = 300.0;

/// How a route was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RouteSource {
    /// Map-matched onto the lane graph.
    MapMatched,
    /// Routed through the lane graph to a goal.
    Goal,
    /// The agent's logged positions (no lane matched its start).
    Log,
}

/// A lane along a route: the route's arc lengths `[start, end]` on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneSpan {
    /// Index into [`LaneIndex::lanes`].
    pub lane: usize,
    /// Route arc length where the lane begins (m).
    pub start: f32,
    /// Route arc length where the lane ends (m).
    pub end: f32,
}

/// A path for an IDM agent and the lanes it runs through.
#[derive(Clone, Debug)]
pub struct Route {
    /// The path, in driving direction.
    pub path: Path,
    /// Lanes along the path, in order (empty for [`RouteSource::Log`]).
    pub spans: Vec<LaneSpan>,
    /// How the route was made.
    pub source: RouteSource,
    /// Whether the route runs on past its last point (an agent leaving the
    /// map): no stop at its end.
    pub open_end: bool,
    /// Crosswalks on the route, computed on first use (see [`Route::crosswalk_ranges`]).
    pub crosswalks: std::sync::OnceLock<Vec<(usize, f32, f32)>>,
}

/// Lane-sequence element: a lane and, for a lane change onto it, where.
#[derive(Clone, Copy, Debug)]
enum Step {
    Follow(usize),
    ChangeAt(usize, [f32; 2]),
}

impl Step {
    fn lane(&self) -> usize {
        match *self {
            Step::Follow(l) | Step::ChangeAt(l, _) => l,
        }
    }
}

/// Builds the route path from a start point and a lane sequence.
/// The shortest chain of lanes (by length, Dijkstra) from lane `start` to
/// lane `target`, both included; `None` when `target` is unreachable.
fn lane_chain(index: &LaneIndex, start: usize, target: usize) -> Option<Vec<usize>> {
    let (dist, prev) = lane_distances(index, start, f32::INFINITY);
    dist[target]
        .is_finite()
        .then(|| chain_from(&prev, start, target))
}

/// The lanes from `start` to a reached `target` along Dijkstra's
/// predecessors `prev` ([`lane_distances`]), both included.
fn chain_from(prev: &[usize], start: usize, target: usize) -> Vec<usize> {
    let mut chain = vec![target];
    while *chain.last().expect("non-empty") != start {
        chain.push(prev[*chain.last().expect("non-empty")]);
    }
    chain.reverse();
    chain
}

/// The lanes that continue the chain `lanes` (non-empty) along the
/// straightest exits for [`EXTENSION_M`] of lane length, stopping before a
/// lane already on the chain or where no exit leads on.
fn straightest_extension<'a>(
    index: &'a LaneIndex,
    lanes: &[usize],
) -> impl Iterator<Item = usize> + 'a {
    let mut visited = lanes.to_vec();
    let mut lane = *lanes.last().expect("non-empty");
    let mut extension = 0.0;
    std::iter::from_fn(move || {
        if extension >= EXTENSION_M {
            return None;
        }
        let e = index.straightest_exit(lane)?;
        if visited.contains(&e) {
            return None;
        }
        visited.push(e);
        extension += index.lanes[e].path.length();
        lane = e;
        Some(e)
    })
}

/// Dijkstra from lane `start` over the lane graph: per lane, the length of
/// lane from the start of `start` to its own start (infinite when not
/// reached within `max_m`) and its predecessor on that shortest path.
fn lane_distances(index: &LaneIndex, start: usize, max_m: f32) -> (Vec<f32>, Vec<usize>) {
    let n = index.lanes.len();
    let mut dist = vec![f32::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[start] = 0.0;
    heap.push(std::cmp::Reverse((ordered(0.0), start)));
    while let Some(std::cmp::Reverse((d, u))) = heap.pop() {
        let d = f32::from_bits(d);
        if d > dist[u] {
            continue;
        }
        for &v in &index.lanes[u].exits {
            let nd = d + index.lanes[u].path.length();
            if nd < dist[v] && nd <= max_m {
                dist[v] = nd;
                prev[v] = u;
                heap.push(std::cmp::Reverse((ordered(nd), v)));
            }
        }
    }
    (dist, prev)
}

fn build(
    index: &LaneIndex,
    start: [f32; 2],
    steps: &[Step],
    end_at: Option<[f32; 2]>,
) -> Option<Route> {
    let mut pts: Vec<[f32; 2]> = Vec::new();
    // (lane, index of its first point in `pts`, arc length on the lane where
    // it was entered, route arc length where it begins).
    let mut lane_starts: Vec<(usize, usize, f32, f32)> = Vec::new();
    let length = |pts: &[[f32; 2]]| -> f32 {
        pts.windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum()
    };
    let push = |pts: &mut Vec<[f32; 2]>, p: [f32; 2]| {
        if pts
            .last()
            .is_none_or(|q: &[f32; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-3)
        {
            pts.push(p);
        }
    };
    // Appends the lane's centreline between arc lengths `from` and `to`.
    let append = |pts: &mut Vec<[f32; 2]>, lane: usize, from: f32, to: f32| {
        let path = &index.lanes[lane].path;
        let a = path.at(from, false);
        push(pts, [a.x, a.y]);
        for (p, &s) in path.points().iter().zip(path.arc_lengths()) {
            if s > from + 1e-3 && s < to - 1e-3 {
                push(pts, *p);
            }
        }
        let b = path.at(to, false);
        push(pts, [b.x, b.y]);
    };
    for (k, step) in steps.iter().enumerate() {
        let lane = step.lane();
        let path = &index.lanes[lane].path;
        let from = match *step {
            Step::Follow(_) if k == 0 => path.project(start[0], start[1], None).s,
            Step::Follow(_) => 0.0,
            Step::ChangeAt(_, c) => {
                // Cut the previous lane at the change point, then cross over.
                let &(prev, first, prev_from, _) = lane_starts.last()?;
                let s_prev = index.lanes[prev]
                    .path
                    .project(c[0], c[1], None)
                    .s
                    .max(prev_from);
                pts.truncate(first);
                append(&mut pts, prev, prev_from, s_prev);
                (path.project(c[0], c[1], None).s + LANE_CHANGE_LENGTH_M).min(path.length())
            }
        };
        // A lane's first point may coincide with the previous lane's last one.
        let first = pts.len().saturating_sub(1);
        lane_starts.push((lane, first, from, length(&pts)));
        append(&mut pts, lane, from, path.length());
    }
    if let Some(goal) = end_at {
        // Truncate at the goal's projection.
        let tmp = Path::new(pts.iter().copied())?;
        let pr = tmp.project(goal[0], goal[1], None);
        let keep = tmp.arc_lengths().iter().take_while(|&&s| s < pr.s).count();
        pts.truncate(keep.max(1));
        let g = tmp.at(pr.s, false);
        push(&mut pts, [g.x, g.y]);
    }
    let path = Path::new(pts.iter().copied())?;
    let total = path.length();
    let mut spans = Vec::with_capacity(lane_starts.len());
    for (k, &(lane, _, _, start)) in lane_starts.iter().enumerate() {
        let end = lane_starts.get(k + 1).map_or(total, |next| next.3);
        if start < total || k == 0 {
            spans.push(LaneSpan {
                lane,
                start: start.min(total),
                end: end.min(total),
            });
        }
    }
    Some(Route {
        path,
        spans,
        source: RouteSource::MapMatched,
        open_end: false,
        crosswalks: Default::default(),
    })
}

impl Route {
    /// A route along the logged positions of `track` from step `t0`.
    pub fn from_log(track: &Track, t0: usize) -> Option<Route> {
        let path = Path::new(
            track.states[t0..]
                .iter()
                .filter(|s| s.valid)
                .map(|s| [s.x, s.y]),
        )?;
        Some(Route {
            path,
            spans: Vec::new(),
            source: RouteSource::Log,
            open_end: false,
            crosswalks: Default::default(),
        })
    }

    /// Map-matches `track`'s log from step `t0` (see the module docs);
    /// falls back to [`Route::from_log`] when its start matches no lane.
    pub fn map_matched(index: &LaneIndex, track: &Track, t0: usize) -> Option<Route> {
        let states: Vec<_> = track.states[t0..].iter().filter(|s| s.valid).collect();
        let first = *states.first()?;
        let Some((l0, s0)) = index.nearest_lane(first.x, first.y, first.heading) else {
            return Route::from_log(track, t0);
        };
        let mut steps = vec![Step::Follow(l0)];
        let mut cur_s = s0;
        let mut last_xy = [first.x, first.y];
        for s in &states[1..] {
            if (s.x - last_xy[0]).hypot(s.y - last_xy[1]) < 2.0 {
                continue;
            }
            last_xy = [s.x, s.y];
            let cur = steps.last().expect("non-empty").lane();
            // Prefer the current lane, then its successors.
            if let Some((_, sp)) = index.match_lane(cur, s.x, s.y, s.heading, Some(cur_s))
                && sp < index.lanes[cur].path.length() - 1e-3
            {
                cur_s = sp;
                continue;
            }
            let succ = index.lanes[cur].exits.iter().find_map(|&e| {
                index
                    .match_lane(e, s.x, s.y, s.heading, Some(0.0))
                    .map(|m| (e, m.1))
            });
            let Some((next, next_s)) = succ.or_else(|| index.nearest_lane(s.x, s.y, s.heading))
            else {
                continue;
            };
            cur_s = next_s;
            if next == cur {
                continue;
            }
            if index.lanes[cur].exits.contains(&next) {
                steps.push(Step::Follow(next));
            } else if let Some(via) = index.chain(cur, next, 3) {
                steps.extend(via.into_iter().map(Step::Follow));
                steps.push(Step::Follow(next));
            } else {
                steps.push(Step::ChangeAt(next, [s.x, s.y]));
            }
        }
        let last = *states.last().expect("non-empty");
        let travelled = (last.x - first.x).hypot(last.y - first.y);
        let moving = crate::dynamics::signed_speed(last) > 1.0
            || travelled > 5.0 && track.states.last().is_some_and(|s| s.valid);
        let mut route = if moving {
            let visited: Vec<usize> = steps.iter().map(|s| s.lane()).collect();
            steps.extend(straightest_extension(index, &visited).map(Step::Follow));
            build(index, [first.x, first.y], &steps, None)?
        } else {
            build(index, [first.x, first.y], &steps, Some([last.x, last.y]))?
        };
        route.source = RouteSource::MapMatched;
        Some(route)
    }

    /// Routes from a pose to the lane point nearest `goal` along the
    /// shortest lane-graph path; `None` when either end matches no lane or
    /// the goal is unreachable.
    pub fn to_goal(
        index: &LaneIndex,
        x: f32,
        y: f32,
        heading: f32,
        goal: [f32; 2],
    ) -> Option<Route> {
        let (start, _) = index.nearest_lane(x, y, heading)?;
        // Goal lane: nearest centreline to the goal, any direction.
        let mut goal_lane: Option<(f32, usize)> = None;
        for (i, l) in index.lanes.iter().enumerate() {
            if l.path.points().len() < 2 {
                continue;
            }
            let d = l.path.project(goal[0], goal[1], None).lateral.abs();
            if goal_lane.is_none_or(|g| d < g.0) {
                goal_lane = Some((d, i));
            }
        }
        let (_, target) = goal_lane?;
        let chain = lane_chain(index, start, target)?;
        let steps: Vec<Step> = chain.into_iter().map(Step::Follow).collect();
        let mut route = build(index, [x, y], &steps, Some(goal))?;
        route.source = RouteSource::Goal;
        Some(route)
    }

    /// Routes from a pose toward a goal (a predicted endpoint) along the
    /// lane graph: from the lane the pose matches, over the lanes reachable
    /// within `reach_m` of lane length, to the one whose centreline passes
    /// nearest the goal (shortest path first on ties), then on along the
    /// straightest exits for [`EXTENSION_M`], so that a plan that runs
    /// farther than the goal still has lanes under it. `None` when the pose
    /// matches no lane. Reads nothing but the pose, the goal and the map.
    pub fn toward(
        index: &LaneIndex,
        pose: [f32; 3],
        goal: [f32; 2],
        reach_m: f32,
    ) -> Option<Route> {
        let [x, y, heading] = pose;
        let (start, _) = index.nearest_lane(x, y, heading)?;
        let (dist, prev) = lane_distances(index, start, reach_m);
        let mut best: Option<(f32, f32, usize)> = None;
        for (lane, &d) in dist.iter().enumerate() {
            if !d.is_finite() || index.lanes[lane].path.points().len() < 2 {
                continue;
            }
            let path = &index.lanes[lane].path;
            let p = path.at(path.project(goal[0], goal[1], None).s, false);
            let miss = (p.x - goal[0]).hypot(p.y - goal[1]);
            if best.is_none_or(|b| miss < b.0 - 1e-3 || (miss - b.0).abs() <= 1e-3 && d < b.1) {
                best = Some((miss, d, lane));
            }
        }
        let (_, _, target) = best?;
        let mut chain = chain_from(&prev, start, target);
        let extension: Vec<usize> = straightest_extension(index, &chain).collect();
        chain.extend(extension);
        let steps: Vec<Step> = chain.into_iter().map(Step::Follow).collect();
        let mut route = build(index, [x, y], &steps, None)?;
        route.source = RouteSource::Goal;
        Some(route)
    }

    /// A route along a chain of connected lanes (indices), from the
    /// projection of `start` onto the first; `open_end` as on [`Route`].
    pub fn along_lanes(
        index: &LaneIndex,
        lanes: &[usize],
        start: [f32; 2],
        open_end: bool,
    ) -> Option<Route> {
        if lanes.is_empty() {
            return None;
        }
        let steps: Vec<Step> = lanes.iter().map(|&l| Step::Follow(l)).collect();
        let mut r = build(index, start, &steps, None)?;
        r.open_end = open_end;
        Some(r)
    }

    /// A lane change from pose `(x, y, heading)` onto `target` (then its
    /// straightest exits): a cubic curve tangent to the current heading that
    /// joins the target lane `length` metres ahead.
    pub fn lane_change(
        index: &LaneIndex,
        x: f32,
        y: f32,
        heading: f32,
        target: usize,
        length: f32,
        open_end: bool,
    ) -> Option<Route> {
        let lane = &index.lanes[target].path;
        let s_join = (lane.project(x, y, None).s + length).min(lane.length());
        let join = lane.at(s_join, false);
        let d = (join.x - x).hypot(join.y - y);
        let (p0, p3) = ([x, y], [join.x, join.y]);
        let p1 = [x + d / 3.0 * heading.cos(), y + d / 3.0 * heading.sin()];
        let p2 = [
            join.x - d / 3.0 * join.heading.cos(),
            join.y - d / 3.0 * join.heading.sin(),
        ];
        let mut pts = cubic_bezier(p0, p1, p2, p3, (d.ceil() as usize).max(2));
        let curve_len = Path::new(pts.iter().copied())?.length();
        // The curve ends at the join point; the lane continues from there.
        for (p, &s) in lane.points().iter().zip(lane.arc_lengths()) {
            if s > s_join + 1e-3 {
                pts.push(*p);
            }
        }
        let mut lanes_after = vec![target];
        let mut cur = target;
        let mut ext = lane.length() - s_join;
        while ext < EXTENSION_M {
            let Some(e) = index.straightest_exit(cur) else {
                break;
            };
            if lanes_after.contains(&e) {
                break;
            }
            for p in index.lanes[e].path.points() {
                pts.push(*p);
            }
            ext += index.lanes[e].path.length();
            lanes_after.push(e);
            cur = e;
        }
        let path = Path::new(pts)?;
        let mut spans = Vec::new();
        let mut start = curve_len.min(path.length());
        for (k, &l) in lanes_after.iter().enumerate() {
            let len = if k == 0 {
                lane.length() - s_join
            } else {
                index.lanes[l].path.length()
            };
            spans.push(LaneSpan {
                lane: l,
                start,
                end: (start + len).min(path.length()),
            });
            start += len;
        }
        Some(Route {
            path,
            spans,
            source: RouteSource::MapMatched,
            open_end,
            crosswalks: Default::default(),
        })
    }

    /// Where the route runs through each of `polygons` (the map's
    /// crosswalks): `(polygon index, s in, s out)`, sorted by `s in`;
    /// computed once per route (and kept by its clones).
    pub fn crosswalk_ranges(&self, polygons: &[Vec<[f32; 2]>]) -> &[(usize, f32, f32)] {
        self.crosswalks
            .get_or_init(|| crosswalks_on(self, polygons))
    }

    /// The lane span containing arc length `s`.
    pub fn span_at(&self, s: f32) -> Option<&LaneSpan> {
        self.spans.iter().rev().find(|sp| sp.start <= s)
    }
}

/// Non-negative f32 as sortable bits.
fn ordered(v: f32) -> u32 {
    v.max(0.0).to_bits()
}

/// A test that is true only for points [`point_in_polygon`] puts outside
/// `poly`: beside its bounding box in `y` (no edge straddles the point's
/// row), or beside it in `x` by more than the rounding of an edge's
/// crossing (every crossing on one side, an even number of them).
fn polygon_surely_outside(poly: &[[f32; 2]]) -> impl Fn([f32; 2]) -> bool {
    let [x0, y0, x1, y1] = bounding_box(poly);
    let slack = 1e-3 + 1e-5 * x0.abs().max(x1.abs());
    move |p: [f32; 2]| p[1] < y0 || p[1] >= y1 || p[0] < x0 - slack || p[0] > x1 + slack
}

/// Where `route` runs through each crosswalk: `(index, s_in, s_out)`, sampled every 0.5 m.
fn crosswalks_on(route: &Route, crosswalks: &[Vec<[f32; 2]>]) -> Vec<(usize, f32, f32)> {
    let path = &route.path;
    let [x0, y0, x1, y1] = bounding_box(path.points());
    // The samples, taken once for every crosswalk near the route.
    let mut samples: Vec<(f32, [f32; 2])> = Vec::new();
    let mut out = Vec::new();
    for (k, poly) in crosswalks.iter().enumerate() {
        if poly.len() < 3
            || !poly.iter().any(|p| {
                p[0] >= x0 - 20.0 && p[0] <= x1 + 20.0 && p[1] >= y0 - 20.0 && p[1] <= y1 + 20.0
            })
        {
            continue;
        }
        if samples.is_empty() {
            let n = (path.length() / 0.5).ceil() as usize;
            let mut hint = 0;
            samples.extend((0..=n).map(|i| {
                let s = (i as f32 * 0.5).min(path.length());
                (s, path.position_near(s, &mut hint, false))
            }));
        }
        let outside = polygon_surely_outside(poly);
        let mut inside: Option<f32> = None;
        for &(s, p) in &samples {
            let on = !outside(p) && point_in_polygon(p, poly);
            match (on, inside) {
                (true, None) => inside = Some(s),
                (false, Some(a)) => {
                    out.push((k, a, s));
                    inside = None;
                }
                _ => {}
            }
        }
        if let Some(a) = inside {
            out.push((k, a, path.length()));
        }
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn points_surely_outside_a_polygon_are_outside_it() {
        let mut rng = Rng::new(3, 0);
        let (mut outside, mut tested) = (0, 0);
        for k in 0..200 {
            // Crosswalk-like quads and jagged polygons, near and far from the origin.
            let (cx, cy) = if k % 2 == 0 {
                (0.0, 0.0)
            } else {
                (4_000.0, -7_000.0)
            };
            let n = 3 + k % 9;
            let poly: Vec<[f32; 2]> = (0..n)
                .map(|i| {
                    let a = i as f32 / n as f32 * std::f32::consts::TAU;
                    let r = rng.range(1.0, 8.0);
                    [cx + r * a.cos(), cy + r * a.sin()]
                })
                .collect();
            let surely = polygon_surely_outside(&poly);
            for _ in 0..200 {
                let p = [cx + rng.range(-10.0, 10.0), cy + rng.range(-10.0, 10.0)];
                tested += 1;
                if surely(p) {
                    outside += 1;
                    assert!(!point_in_polygon(p, &poly), "{p:?} in {poly:?}");
                }
            }
            // On the box's edges and vertices themselves.
            for v in &poly {
                for p in [*v, [v[0] + 1e-4, v[1]], [v[0], v[1] - 1e-4]] {
                    assert!(!surely(p) || !point_in_polygon(p, &poly), "{p:?}");
                }
            }
        }
        assert!(outside * 4 > tested, "{outside} of {tested} ruled out");
    }
}
