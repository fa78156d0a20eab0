//! The kinematic features (`trajectory_features.py`), in `f32` as the
//! official code: on a 91-step trajectory, central differences
//! `cd(f)[t] = (f[t+1] - f[t-1]) / 2` (NaN at both ends), then
//!
//! - linear speed `|cd(x, y, z)| / 0.1` (3-D),
//! - linear acceleration `cd(speed) / 0.1`,
//! - angular speed `dh / 0.1` with `dh = wrap(2 cd(heading)) / 2`,
//! - angular acceleration `(wrap(2 cd(dh)) / 2) / 0.01`,
//!
//! where `wrap(a) = (a + pi) mod 2 pi - pi` (floor modulo).

/// Seconds per step.
const DT: f32 = 0.1;

fn cd(f: &[f32]) -> Vec<f32> {
    let n = f.len();
    (0..n)
        .map(|t| {
            if t == 0 || t + 1 >= n {
                f32::NAN
            } else {
                (f[t + 1] - f[t - 1]) / 2.0
            }
        })
        .collect()
}

/// `(a + pi) mod 2 pi - pi` with a floor modulo, in `f32`.
pub fn wrap(a: f32) -> f32 {
    let pi = std::f32::consts::PI;
    let two_pi = 2.0 * pi;
    let m = a + pi;
    let r = m - two_pi * (m / two_pi).floor();
    // A floor modulo lies in [0, 2 pi) (rounding can land on 2 pi).
    let r = if r >= two_pi { r - two_pi } else { r };
    r - pi
}

/// The four kinematic features of one trajectory, `[steps]` each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Kinematics {
    /// Linear speed (m/s).
    pub linear_speed: Vec<f32>,
    /// Linear acceleration (m/s^2).
    pub linear_acceleration: Vec<f32>,
    /// Angular speed (rad/s).
    pub angular_speed: Vec<f32>,
    /// Angular acceleration (rad/s^2).
    pub angular_acceleration: Vec<f32>,
}

/// The features of a trajectory of positions and headings, `[steps]` each.
pub fn kinematics(x: &[f32], y: &[f32], z: &[f32], heading: &[f32]) -> Kinematics {
    let (dx, dy, dz) = (cd(x), cd(y), cd(z));
    let speed: Vec<f32> = (0..x.len())
        .map(|t| (dx[t] * dx[t] + dy[t] * dy[t] + dz[t] * dz[t]).sqrt() / DT)
        .collect();
    let accel: Vec<f32> = cd(&speed).into_iter().map(|a| a / DT).collect();
    let dh: Vec<f32> = cd(heading)
        .into_iter()
        .map(|d| wrap(2.0 * d) / 2.0)
        .collect();
    let angular_speed: Vec<f32> = dh.iter().map(|d| d / DT).collect();
    let angular_acceleration: Vec<f32> = cd(&dh)
        .into_iter()
        .map(|d| (wrap(2.0 * d) / 2.0) / (DT * DT))
        .collect();
    Kinematics {
        linear_speed: speed,
        linear_acceleration: accel,
        angular_speed,
        angular_acceleration,
    }
}

/// The official validity masks of the speeds and accelerations from the
/// log's validity `v` over the scored steps: a speed needs both
/// neighbours valid, an acceleration both neighbouring speeds.
pub fn kinematic_validity(v: &[bool]) -> (Vec<bool>, Vec<bool>) {
    let step = |v: &[bool]| -> Vec<bool> {
        let n = v.len();
        (0..n)
            .map(|t| t > 0 && t + 1 < n && v[t - 1] && v[t + 1])
            .collect()
    };
    let speed = step(v);
    let accel = step(&speed);
    (speed, accel)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences on a hand-made track: speeds at the inner
    /// steps, NaN at the ends, and the floor-modulo wrap.
    #[test]
    fn central_differences_as_the_official_tests() {
        let x = [0.0, 0.15, 0.3, 0.35, 0.35];
        let zero = [0.0; 5];
        let k = kinematics(&x, &zero, &zero, &zero);
        assert!(k.linear_speed[0].is_nan() && k.linear_speed[4].is_nan());
        for (got, want) in k.linear_speed[1..4].iter().zip([1.5, 1.0, 0.25]) {
            assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        }
        assert!((k.linear_acceleration[2] - (0.25 - 1.5) / 2.0 / 0.1).abs() < 1e-4);
        assert!(
            wrap(3.5).abs() < 3.15 && (wrap(3.5) - (3.5 - 2.0 * std::f32::consts::PI)).abs() < 1e-6
        );
    }

    #[test]
    fn validity_needs_both_neighbours() {
        let v = [true, true, true, false, true, true];
        let (s, a) = kinematic_validity(&v);
        assert_eq!(s, [false, true, false, true, false, false]);
        assert_eq!(a, [false, false, true, false, false, false]);
    }
}
