//! nuPlan's `no_ego_at_fault_collisions`: every track the ego touches
//! counts once, classified at first contact:
//!
//! - the ego stopped (speed <= 0.005 m/s): not at fault;
//! - the track stopped (<= 0.05 m/s): at fault;
//! - the track behind the ego's rear axle (more than 150 degrees off its
//!   heading): a rear collision, not at fault;
//! - the track ahead (within 25 degrees): a front collision, at fault;
//! - otherwise lateral: at fault only when the ego is in several lanes or
//!   off the lanes ([`super::lanes::LanePlace::common_or_connected`] false).
//!
//! The score is 1 with no at-fault collision, else the product over
//! categories (vulnerable road users, vehicles, objects) of
//! `max(0, 1 - n / (threshold + 1))` with thresholds 0, 0 and 1.

use super::lanes::LanePlace;
use crate::geometry::{boxes_overlap, norm, wrap_angle};
use crate::scenario::{ObjectType, TrackState};

/// The ego counts as stopped at or below this speed (m/s).
pub const EGO_STOPPED_MPS: f32 = 5e-3;
/// A track counts as stopped at or below this speed (m/s).
pub const TRACK_STOPPED_MPS: f32 = 5e-2;
/// Where the rear axle sits behind the centre, as a share of the length
/// (nuPlan's vehicle: 1.46 m of 5.18 m).
pub const REAR_AXLE_FRACTION: f32 = 0.28;

/// How a first contact looks from the ego.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKind {
    /// The ego was stopped.
    StoppedEgo,
    /// The track was stopped.
    StoppedTrack,
    /// The track hit the ego from behind.
    ActiveRear,
    /// The ego drove into the track ahead.
    ActiveFront,
    /// Side by side.
    ActiveLateral,
}

/// Categories of the at-fault count: vulnerable road users, vehicles, objects.
pub fn category(t: ObjectType) -> usize {
    match t {
        ObjectType::Pedestrian | ObjectType::Cyclist => 0,
        ObjectType::Vehicle => 1,
        ObjectType::Other => 2,
    }
}

/// nuPlan's violation thresholds per category.
pub const AT_FAULT_THRESHOLDS: [usize; 3] = [0, 0, 1];

/// The ego's collisions over an episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Collisions {
    /// Tracks touched, each once: `(step, track, kind, at fault)`.
    pub contacts: Vec<(usize, usize, ContactKind, bool)>,
    /// At-fault contacts per category.
    pub at_fault: [usize; 3],
}

impl Collisions {
    /// The score in [0, 1] (see the module docs).
    pub fn score(&self) -> f32 {
        if self.at_fault.iter().sum::<usize>() == 0 {
            return 1.0;
        }
        self.at_fault
            .iter()
            .zip(AT_FAULT_THRESHOLDS)
            .map(|(&n, thr)| (1.0 - n as f32 / (thr + 1) as f32).max(0.0))
            .product()
    }

    /// Steps with an at-fault contact.
    pub fn at_fault_steps(&self) -> impl Iterator<Item = usize> + '_ {
        self.contacts.iter().filter(|c| c.3).map(|c| c.0)
    }
}

/// Classifies the contact of the ego `e` with track `o`.
pub fn contact_kind(e: &TrackState, o: &TrackState) -> ContactKind {
    if norm(e.vx, e.vy) <= EGO_STOPPED_MPS {
        return ContactKind::StoppedEgo;
    }
    if norm(o.vx, o.vy) <= TRACK_STOPPED_MPS {
        return ContactKind::StoppedTrack;
    }
    let angle = bearing_from_rear_axle(e, o.x, o.y).abs();
    if angle > 150f32.to_radians() {
        ContactKind::ActiveRear
    } else if angle < 25f32.to_radians() {
        ContactKind::ActiveFront
    } else {
        ContactKind::ActiveLateral
    }
}

/// Angle (rad, in [-pi, pi]) of point `(x, y)` seen from the ego's rear
/// axle, relative to its heading.
pub fn bearing_from_rear_axle(e: &TrackState, x: f32, y: f32) -> f32 {
    let (sin, cos) = e.heading.sin_cos();
    let back = REAR_AXLE_FRACTION * e.length;
    let (ax, ay) = (e.x - back * cos, e.y - back * sin);
    wrap_angle((y - ay).atan2(x - ax) - e.heading)
}

/// The ego's collisions: `states` is `[steps][tracks]`, `places` the ego's
/// [`LanePlace`] per step, `types` `[tracks]`.
pub fn ego_collisions(
    ego: usize,
    states: &[Vec<TrackState>],
    places: &[LanePlace],
    types: &[ObjectType],
) -> Collisions {
    let mut out = Collisions::default();
    let mut touched = vec![false; types.len()];
    for (t, row) in states.iter().enumerate() {
        let e = &row[ego];
        if !e.valid {
            continue;
        }
        let eb = [e.x, e.y, e.heading, e.length, e.width];
        let reach = 0.5 * norm(e.length, e.width);
        for (j, o) in row.iter().enumerate() {
            if j == ego || !o.valid || touched[j] {
                continue;
            }
            if norm(o.x - e.x, o.y - e.y) > reach + 0.5 * norm(o.length, o.width) {
                continue;
            }
            if !boxes_overlap(eb, [o.x, o.y, o.heading, o.length, o.width]) {
                continue;
            }
            touched[j] = true;
            let kind = contact_kind(e, o);
            let at_fault = match kind {
                ContactKind::ActiveFront | ContactKind::StoppedTrack => true,
                ContactKind::ActiveLateral => !places[t].common_or_connected,
                ContactKind::StoppedEgo | ContactKind::ActiveRear => false,
            };
            if at_fault {
                out.at_fault[category(types[j])] += 1;
            }
            out.contacts.push((t, j, kind, at_fault));
        }
    }
    out
}
