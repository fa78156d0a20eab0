//! Time to collision with the object in front
//! (`interaction_features.compute_time_to_collision_with_object_in_front`),
//! in `f32` as the official code.
//!
//! For an evaluated object `i` and every sim agent `j` (itself included,
//! which never passes): the heading difference `d = |yaw_j - yaw_i|` (not
//! wrapped), `j`'s centre in `i`'s frame `r`, the longitudinal gap
//! `r.x - L_i / 2 - (L_j / 2 |cos d| + W_j / 2 |sin d|)` and the lateral
//! overlap `|r.y| - W_i / 2 - (L_j / 2 |sin d| + W_j / 2 |cos d|)`. `j` is
//! followed when the gap is positive, `d <= 75 deg`, the overlap negative
//! and either below -0.5 m or `d <= 10 deg`; the nearest followed valid
//! `j` gives `min(gap / (v_i - v_j), 5)` when `i` is faster, else 5 s.

/// The value where nothing is followed or nothing closes in (s).
pub const MAX_TTC: f32 = 5.0;

/// A box with its speed, for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingBox {
    /// Centre x (m).
    pub x: f32,
    /// Centre y (m).
    pub y: f32,
    /// Heading (rad).
    pub heading: f32,
    /// Length (m).
    pub length: f32,
    /// Width (m).
    pub width: f32,
    /// 2-D speed (m/s); NaN at a trajectory's ends.
    pub speed: f32,
}

/// The time to collision of box `i` with the nearest valid box it follows
/// among `boxes` (`valid` per box), at one step (s).
pub fn time_to_collision(i: usize, boxes: &[MovingBox], valid: &[bool]) -> f32 {
    let max_heading = 75.0f64.to_radians() as f32;
    let max_heading_small = 10.0f64.to_radians() as f32;
    let ego = &boxes[i];
    let (sin, cos) = (-ego.heading).sin_cos();
    let (half_l, half_w) = (ego.length / 2.0, ego.width / 2.0);
    let mut best: Option<(f32, usize)> = None;
    for (j, o) in boxes.iter().enumerate() {
        if !valid[j] {
            continue;
        }
        let (dx, dy) = (o.x - ego.x, o.y - ego.y);
        let rx = cos * dx - sin * dy;
        // The gap subtracts a non-negative offset from `rx - L_i / 2`.
        if rx - half_l <= 0.0 {
            continue;
        }
        let ry = sin * dx + cos * dy;
        let d = (o.heading - ego.heading).abs();
        let (ds, dc) = (d.sin(), d.cos());
        let (hl, hw) = (o.length / 2.0, o.width / 2.0);
        let long = rx - half_l - (hl * dc.abs() + hw * ds.abs());
        let lat = ry.abs() - half_w - (hl * ds.abs() + hw * dc.abs());
        let following =
            long > 0.0 && d <= max_heading && lat < 0.0 && (lat < -0.5 || d <= max_heading_small);
        if following && best.is_none_or(|(b, _)| long < b) {
            best = Some((long, j));
        }
    }
    match best {
        Some((gap, j)) => {
            let closing = ego.speed - boxes[j].speed;
            if closing > 0.0 {
                (gap / closing).min(MAX_TTC)
            } else {
                MAX_TTC
            }
        }
        None => MAX_TTC,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(x: f32, y: f32, heading: f32, speed: f32) -> MovingBox {
        MovingBox {
            x,
            y,
            heading,
            length: 4.0,
            width: 2.0,
            speed,
        }
    }

    #[test]
    fn following_a_slower_car_closes_in() {
        // 10 m between centres, 6 m bumper to bumper, closing at 3 m/s: 2 s.
        let boxes = [car(0.0, 0.0, 0.0, 10.0), car(10.0, 0.0, 0.0, 7.0)];
        assert!((time_to_collision(0, &boxes, &[true, true]) - 2.0).abs() < 1e-5);
        // Behind, not ahead, or faster, or invalid, or beside: 5 s.
        assert_eq!(time_to_collision(1, &boxes, &[true, true]), MAX_TTC);
        let faster = [car(0.0, 0.0, 0.0, 5.0), car(10.0, 0.0, 0.0, 7.0)];
        assert_eq!(time_to_collision(0, &faster, &[true, true]), MAX_TTC);
        assert_eq!(time_to_collision(0, &boxes, &[true, false]), MAX_TTC);
        let beside = [car(0.0, 0.0, 0.0, 10.0), car(10.0, 3.0, 0.0, 0.0)];
        assert_eq!(time_to_collision(0, &beside, &[true, true]), MAX_TTC);
        // Crossing at 90 degrees is not following.
        let crossing = [car(0.0, 0.0, 0.0, 10.0), car(10.0, 0.0, 1.57, 0.0)];
        assert_eq!(time_to_collision(0, &crossing, &[true, true]), MAX_TTC);
        // NaN speed (a trajectory's end): 5 s.
        let ends = [car(0.0, 0.0, 0.0, f32::NAN), car(10.0, 0.0, 0.0, 7.0)];
        assert_eq!(time_to_collision(0, &ends, &[true, true]), MAX_TTC);
        // The nearer of two cars ahead counts: 1 s to the one 4 m away.
        let two = [
            car(0.0, 0.0, 0.0, 10.0),
            car(20.0, 0.0, 0.0, 0.0),
            car(8.0, 0.0, 0.0, 6.0),
        ];
        assert!((time_to_collision(0, &two, &[true; 3]) - 1.0).abs() < 1e-5);
    }
}
