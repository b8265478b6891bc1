//! Feet on the ground: a ground query, stance detection from the animation, and a
//! [`Grounder`] that pins a planted foot where it landed, sets each foot on the ground under
//! it with its sole turned to the ground's normal, and moves the pelvis as the lower foot
//! needs. Plain data, no ECS.
//!
//! Heights are along +Y of the skeleton's space, as in Bevy and the CMU files.

mod closed;
mod grounder;
mod profile;
#[cfg(test)]
mod tests;

pub(crate) use grounder::smooth;
pub use grounder::{FootState, GroundSettings, Grounder, Leg, Stance};
pub use profile::Profile;

use glam::DVec3;

/// Where the vertical line through a point meets the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct GroundHit {
    /// The ground's height (its +Y coordinate) on that line.
    pub height: f64,
    /// The ground's upward unit normal there.
    pub normal: DVec3,
}

impl GroundHit {
    /// Flat ground at `height`.
    pub fn flat(height: f64) -> Self {
        Self { height, normal: DVec3::Y }
    }

    /// How far `p` is above this ground, along its normal (negative: below it).
    pub fn clearance(&self, p: DVec3) -> f64 {
        (p.y - self.height) * self.normal.y
    }
}

/// The ground under a point: the surface a foot there would stand on, or `None` where there
/// is none (off the edge of the world).
pub trait GroundQuery {
    /// The ground on the vertical line through `at`: the highest surface at most a leg's
    /// length above `at`, or else the first one below it.
    fn ground(&self, at: DVec3) -> Option<GroundHit>;
}

impl<F: Fn(DVec3) -> Option<GroundHit>> GroundQuery for F {
    fn ground(&self, at: DVec3) -> Option<GroundHit> {
        self(at)
    }
}
