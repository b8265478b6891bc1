//! The pins: what the grounder knows of each foot, and where a sole is set down on the
//! ground under it (its lift, and a toe kept back from a step's riser).

use super::Stance;
use crate::kinematics::ground::{GroundHit, GroundQuery};
use glam::DVec3;

/// A rise of the ground under the toe above what the heel and ball stand on, in leg
/// lengths, that counts as a step's riser rather than the ground's slope.
pub(super) const RISER: f64 = 0.02;

/// The ground under each point of a sole whose ball is at `ball` (points `sole` from it).
pub(super) fn sole_hits(ground: &impl GroundQuery, ball: DVec3, sole: &[DVec3; 3]) -> [Option<GroundHit>; 3] {
    sole.map(|r| ground.ground(ball + r))
}

/// How far a sole whose ball is at `ball` (points `sole` from it, the ground under them
/// `hits`) must rise for no point to be nearer the ground than its animated `clearance`; 0
/// where there is no ground.
pub(super) fn sole_lift(hits: &[Option<GroundHit>; 3], ball: DVec3, sole: &[DVec3; 3], clearance: &[f64; 3]) -> f64 {
    let mut lift = f64::NEG_INFINITY;
    for ((r, c), h) in sole.iter().zip(clearance).zip(hits) {
        if let Some(h) = h {
            lift = lift.max(h.height + c.max(0.0) / h.normal.y.max(0.1) - (ball + *r).y);
        }
    }
    if lift.is_finite() { lift } else { 0.0 }
}

/// Where the ground under a sole (as [`sole_lift`]'s) rises more than `riser` above what its
/// heel and ball need (a step's edge under the toes): the part of the toe past it, across
/// the ground, and a margin of a quarter of `riser`; zero when it does not.
pub(super) fn riser_overhang(
    ground: &impl GroundQuery,
    hits: &[Option<GroundHit>; 3],
    ball: DVec3,
    sole: &[DVec3; 3],
    riser: f64,
) -> DVec3 {
    let under = |r: DVec3, h: Option<GroundHit>| h.map(|h| h.height - (ball + r).y);
    let Some(support) = [0, 1].into_iter().filter_map(|k| under(sole[k], hits[k])).reduce(f64::max) else {
        return DVec3::ZERO;
    };
    let rises = |l: Option<f64>| l.is_some_and(|l| l > support + riser);
    if !rises(under(sole[2], hits[2])) {
        return DVec3::ZERO;
    }
    let clear = |t: f64| !rises(under(sole[2] * t, ground.ground(ball + sole[2] * t)));
    // The edge, by bisection along ball → tip.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        if clear(mid) { lo = mid } else { hi = mid }
    }
    let toe = DVec3::new(sole[2].x, 0.0, sole[2].z);
    toe * (1.0 - lo) + toe.normalize_or_zero() * 0.25 * riser
}

/// Smoothstep of `t` in `[0, 1]`.
pub(crate) fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// What a [`Grounder`](super::Grounder) knows of one foot.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct FootState {
    /// Its stance, as the animation shows it.
    pub stance: Stance,
    /// Where its ball is pinned, from its landing until it lifts, in the world (the space
    /// of [`Grounder::ground_placed`](super::Grounder::ground_placed)'s placement).
    pub pin: Option<DVec3>,
    /// Where its ball was sent this frame, in the character's space.
    pub target: DVec3,
    /// The animation's height above its floor of the heel, ball and tip this frame.
    pub clearance: [f64; 3],
    /// The ground's normal under the ball, smoothed.
    pub normal: DVec3,
    /// How far the ball ended from its target after the solve (before the smoothing of
    /// [`GroundSettings::max_turn`](super::GroundSettings::max_turn)).
    pub slip: f64,
    /// How far the ball was raised above the animation's (smoothed while it swings).
    pub(super) lift: f64,
    /// 0 while planted, up to 1 over the blend after a lift.
    pub(super) blend: f64,
    /// The pin's offset from the animation when the foot lifted, faded out by the blend.
    pub(super) lag: DVec3,
}

impl Default for FootState {
    fn default() -> Self {
        Self {
            stance: Stance::default(),
            pin: None,
            target: DVec3::ZERO,
            clearance: [0.0; 3],
            normal: DVec3::Y,
            slip: 0.0,
            lift: 0.0,
            blend: 1.0,
            lag: DVec3::ZERO,
        }
    }
}
