//! The grounder's settings: how it tells planted feet, follows the ground and smooths.

use crate::kinematics::ik::{IkError, IkSettings};

/// How a [`Grounder`](super::Grounder) tells planted feet, follows the ground and keeps its
/// changes smooth.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct GroundSettings {
    /// A foot plants when its ball moves slower than this in the animation, in leg lengths
    /// (hip to ankle) per second.
    pub plant_speed: f64,
    /// A planted foot lifts when its ball moves faster than this (leg lengths per second; at
    /// least [`GroundSettings::plant_speed`]).
    pub lift_speed: f64,
    /// Only a ball at most this high above the animation's floor plants (leg lengths).
    pub plant_height: f64,
    /// Seconds a lifted foot takes to blend from its pin back to the animation.
    pub blend_time: f64,
    /// Time constant, in seconds, of the smoothing of the pelvis's move and of a swinging
    /// foot's lift and sole normal (0 for none).
    pub smoothing: f64,
    /// Fastest the pelvis rises beyond the animation, in leg lengths per second (it drops
    /// at once as far as a leg needs): a step up is climbed, not jumped.
    pub pelvis_rise_speed: f64,
    /// Largest change per frame of any rotation dof beyond the animation's own (radians).
    pub max_turn: f64,
    /// How far the soles turn to the ground's normal: 0 keeps the animation's, 1 turns them
    /// all the way.
    pub align: f64,
    /// The leg solve's settings.
    pub ik: IkSettings,
}

impl Default for GroundSettings {
    /// Plant below 0.25 leg lengths a second (0.21 m/s on a 0.85 m leg), lift above 0.5,
    /// balls within 0.15 leg lengths of the floor; blend back over 0.2 s; smooth over
    /// 0.05 s; the pelvis rising at most a leg length a second; at most 5° per frame beyond
    /// the animation; soles turned fully to the ground.
    fn default() -> Self {
        Self {
            plant_speed: 0.25,
            lift_speed: 0.5,
            plant_height: 0.15,
            blend_time: 0.2,
            smoothing: 0.05,
            pelvis_rise_speed: 1.0,
            max_turn: 5f64.to_radians(),
            align: 1.0,
            ik: IkSettings::default(),
        }
    }
}

impl GroundSettings {
    /// Whether every setting is in its range: speeds, heights and times finite and at
    /// least 0, a lift speed of at least the plant speed, a turn above 0, an alignment in
    /// `[0, 1]`, and valid IK settings.
    pub fn validate(&self) -> Result<(), IkError> {
        let finite = |v: f64| v.is_finite() && v >= 0.0;
        let ok = finite(self.plant_speed)
            && finite(self.lift_speed)
            && self.lift_speed >= self.plant_speed
            && finite(self.plant_height)
            && finite(self.blend_time)
            && finite(self.smoothing)
            && self.pelvis_rise_speed > 0.0
            && self.max_turn > 0.0
            && (0.0..=1.0).contains(&self.align);
        if !ok {
            return Err(IkError::BadSettings("ground settings out of range"));
        }
        self.ik.validate()
    }

    /// Whether a ball `height` above the floor is low enough to plant, for a leg `leg` long.
    pub(super) fn is_low(&self, height: f64, leg: f64) -> bool {
        height <= self.plant_height * leg
    }
}
