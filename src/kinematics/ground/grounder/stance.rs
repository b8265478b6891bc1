//! Stance detection for one foot, from the animation alone.

use super::GroundSettings;
use glam::DVec3;

/// Stance detection for one foot, from the animation alone: planted while its ball moves
/// slowly across the ground, near the floor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct Stance {
    planted: bool,
    pub(super) last: Option<DVec3>,
    velocity: DVec3,
}

impl Stance {
    /// Whether the foot was planted at the last update.
    pub fn planted(&self) -> bool {
        self.planted
    }

    /// The ball's velocity at the last update, in units per second: across the ground as
    /// it moves in the world, and up as its height above the floor changes.
    pub fn velocity(&self) -> DVec3 {
        self.velocity
    }

    /// Whether it has seen a position since it was made or reset (an update of `dt` 0 then
    /// keeps the stance as it was).
    pub fn tracking(&self) -> bool {
        self.last.is_some()
    }

    /// Forgets the last position: the next update cannot plant.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The point whose motion is the ball's: across the ground in the world, up above the floor.
    pub(super) fn tracked(at: DVec3, height: f64) -> DVec3 {
        DVec3::new(at.x, height, at.z)
    }

    /// Updates with the ball's place in the world `at` and its animated `height` above the
    /// floor, `dt` seconds after the last update, for a leg `leg` long; returns whether it
    /// is planted. Its speed is its world motion across the ground (+Y is up) and the
    /// change of its height above the floor, so a character raised onto a step does not
    /// lift its feet. A `dt` of 0 (a paused frame) keeps the stance as it was.
    pub fn update(&mut self, at: DVec3, height: f64, dt: f64, leg: f64, settings: &GroundSettings) -> bool {
        if dt == 0.0 && self.last.is_some() {
            return self.planted;
        }
        let at = Self::tracked(at, height);
        self.velocity = match self.last {
            Some(p) if dt > 0.0 => (at - p) / dt,
            _ => DVec3::ZERO,
        };
        let speed = if self.last.is_some() && dt > 0.0 { self.velocity.length() / leg } else { f64::INFINITY };
        self.last = Some(at);
        let low = settings.is_low(height, leg);
        let slow = speed <= if self.planted { settings.lift_speed } else { settings.plant_speed };
        self.planted = low && slow;
        self.planted
    }
}
