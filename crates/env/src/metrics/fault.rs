//! Who is at fault in a collision, following nuPlan's classification: a
//! stopped agent never is; an agent hit from behind is not; an agent that
//! drives into what is in front of it is; in a lateral collision the agent
//! moving towards the other faster is.

use crate::geometry::norm;
use crate::scenario::TrackState;

/// How a collision looks from one agent's side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionKind {
    /// The agent was (nearly) stopped.
    Stopped,
    /// The other agent is in front of it.
    Front,
    /// The other agent hit it from behind.
    Rear,
    /// Side by side.
    Lateral,
}

/// Classifies the collision of `a` with `b` from `a`'s side; returns the kind
/// and whether `a` is at fault.
pub fn classify(a: &TrackState, b: &TrackState) -> (CollisionKind, bool) {
    let va = norm(a.vx, a.vy);
    if va < 0.05 {
        return (CollisionKind::Stopped, false);
    }
    let (sin, cos) = a.heading.sin_cos();
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let along = dx * cos + dy * sin;
    let lat = -dx * sin + dy * cos;
    if along > 0.25 * a.length && lat.abs() < 0.5 * (a.width + b.width) {
        return (CollisionKind::Front, true);
    }
    if along < -0.25 * a.length && lat.abs() < 0.5 * (a.width + b.width) {
        return (CollisionKind::Rear, false);
    }
    // Lateral: compare how fast each closes on the other along the line between them.
    let d = norm(dx, dy).max(1e-6);
    let (ux, uy) = (dx / d, dy / d);
    let a_towards = a.vx * ux + a.vy * uy;
    let b_towards = -(b.vx * ux + b.vy * uy);
    (CollisionKind::Lateral, a_towards > b_towards)
}
