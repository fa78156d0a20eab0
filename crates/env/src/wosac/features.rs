//! The per-step features of one joint scene (`metric_features.py`), for
//! the evaluated objects over the 80 scored steps: kinematics, distance to
//! the nearest object, collisions, time to collision, distance to the road
//! edge, off-road and red-light violations.

use super::interaction::{RoundedBox, nearest_object_distance};
use super::kinematics::kinematics;
use super::road_edges::{INVALID_ROAD_EDGE_DISTANCE, RoadEdges, bottom_corners};
use super::scene::{HISTORY_STEPS, LogScene, STEPS, Sample};
use super::traffic_lights::{Fence, Lanes};
use super::ttc::{MovingBox, time_to_collision};

/// A scene's map, prepared once for every sample.
#[derive(Clone, Debug)]
pub struct PreparedMap {
    edges: RoadEdges,
    lanes: Lanes,
    fences: Vec<Vec<(i64, Fence)>>,
}

impl PreparedMap {
    /// Prepares the road edges and lanes of `scene`.
    pub fn new(scene: &LogScene) -> Self {
        let lanes = Lanes::new(&scene.lanes);
        Self {
            edges: RoadEdges::new(&scene.road_edges),
            fences: lanes.fences(&scene.signals),
            lanes,
        }
    }
}

/// One evaluated object's features over the scored steps, `[80]` each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectFeatures {
    /// Linear speed (m/s); NaN at the last step.
    pub linear_speed: Vec<f32>,
    /// Linear acceleration (m/s^2); NaN at the last two steps.
    pub linear_acceleration: Vec<f32>,
    /// Angular speed (rad/s).
    pub angular_speed: Vec<f32>,
    /// Angular acceleration (rad/s^2).
    pub angular_acceleration: Vec<f32>,
    /// Distance to the nearest object (m; 1e10 where invalid).
    pub distance_to_nearest_object: Vec<f32>,
    /// Time to collision (s).
    pub time_to_collision: Vec<f32>,
    /// Signed distance to the road edge (m; -1e10 where invalid).
    pub distance_to_road_edge: Vec<f32>,
    /// Red-light violation per step.
    pub traffic_light_violation: Vec<bool>,
}

/// The features of `sample` for every evaluated object of `scene`.
pub fn sample_features(
    scene: &LogScene,
    map: &PreparedMap,
    sample: &Sample,
) -> Vec<ObjectFeatures> {
    let agents = &scene.agents;
    let n = agents.len();
    // 2-D speeds of every agent (z = 0), for the time to collision.
    let speeds: Vec<Vec<f32>> = sample
        .traj
        .iter()
        .map(|t| kinematics(&t.x, &t.y, &vec![0.0; STEPS], &t.heading).linear_speed)
        .collect();
    let mut out: Vec<ObjectFeatures> = scene
        .eval
        .iter()
        .map(|&row| {
            let t = &sample.traj[row];
            let k = kinematics(&t.x, &t.y, &t.z, &t.heading);
            let tl = map
                .lanes
                .violations(&t.x, &t.y, &sample.valid[row], &map.fences);
            ObjectFeatures {
                linear_speed: k.linear_speed[HISTORY_STEPS..].to_vec(),
                linear_acceleration: k.linear_acceleration[HISTORY_STEPS..].to_vec(),
                angular_speed: k.angular_speed[HISTORY_STEPS..].to_vec(),
                angular_acceleration: k.angular_acceleration[HISTORY_STEPS..].to_vec(),
                traffic_light_violation: tl[HISTORY_STEPS..].to_vec(),
                ..Default::default()
            }
        })
        .collect();
    let mut boxes = Vec::with_capacity(n);
    let mut moving = Vec::with_capacity(n);
    let mut valid = Vec::with_capacity(n);
    let mut hints: Vec<[Option<(usize, usize)>; 4]> = vec![[None; 4]; scene.eval.len()];
    for step in HISTORY_STEPS..STEPS {
        boxes.clear();
        moving.clear();
        valid.clear();
        for (a, (t, v)) in agents.iter().zip(sample.traj.iter().zip(&sample.valid)) {
            let (x, y, heading) = (t.x[step], t.y[step], t.heading[step]);
            boxes.push(RoundedBox {
                x,
                y,
                heading,
                length: a.length,
                width: a.width,
            });
            valid.push(v[step]);
        }
        for (i, b) in boxes.iter().enumerate() {
            moving.push(MovingBox {
                x: b.x,
                y: b.y,
                heading: b.heading,
                length: b.length,
                width: b.width,
                speed: speeds[i][step],
            });
        }
        for (e, &row) in scene.eval.iter().enumerate() {
            let f = &mut out[e];
            f.distance_to_nearest_object
                .push(nearest_object_distance(row, &boxes, &valid));
            f.time_to_collision
                .push(time_to_collision(row, &moving, &valid));
            let road = if valid[row] && !map.edges.is_empty() {
                let a = &agents[row];
                let t = &sample.traj[row];
                let corners = bottom_corners(
                    t.x[step],
                    t.y[step],
                    t.z[step],
                    t.heading[step],
                    a.length,
                    a.width,
                    a.height,
                );
                let mut worst = f32::NEG_INFINITY;
                for (c, corner) in corners.iter().enumerate() {
                    let (d, seg) = map.edges.signed_distance(*corner, hints[e][c]);
                    hints[e][c] = Some(seg);
                    // tf.reduce_max propagates NaN.
                    worst = if d.is_nan() || worst.is_nan() {
                        f32::NAN
                    } else {
                        worst.max(d)
                    };
                }
                worst
            } else {
                INVALID_ROAD_EDGE_DISTANCE
            };
            f.distance_to_road_edge.push(road);
        }
    }
    out
}
