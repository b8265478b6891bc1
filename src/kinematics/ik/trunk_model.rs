//! How much of a reach's turn people give the trunk: a linear model of the trunk's share in
//! the target's place seen from the shoulder, fitted on motion capture.
//!
//! People lean the trunk into a reach as well as swinging the arm (on the trunk's and the
//! arm's coordination in pointing: Kaminski, Bock & Gentile, Exp. Brain Res. 1995). Here
//! the share is the trunk's turn over
//! the turn, about the chain's lowest spine joint, that would carry the hand onto the
//! target, linear in the target's place ([`ArmReach`]) as seen from the shoulder where the
//! reach starts. `examples/reach_fit.rs` fits it on Bandai Namco's motion capture and
//! reports its error on files left out.

use super::reach_model::{ArmReach, ridge_fit};

/// The largest share the model gives (the arm always takes some of the turn).
pub const MAX_TRUNK_SHARE: f64 = 0.9;

/// A linear model of the trunk's share of a reach's turn: `weights · [1, out, up,
/// forward, distance]` of the target's place ([`ArmReach`]), clamped to `[0, MAX_TRUNK_SHARE]`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct TrunkModel {
    /// Weights of the constant, the target's place along out, up and forward, and its distance.
    pub weights: [f64; 5],
}

/// One person's reach, for a fit: where the target is, the share of the turn the person's
/// trunk took, and the sample's weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrunkSample {
    /// Where the target is, seen from the shoulder where the reach starts.
    pub reach: ArmReach,
    /// The trunk's turn over the turn that would carry the hand onto the target.
    pub share: f64,
    /// The sample's weight.
    pub weight: f64,
}

impl TrunkModel {
    /// Fitted by `trunk_fit` (ridge 1e-2) on the people's own reaches in the 98 files of
    /// Bandai Namco's Research Motion Dataset 2 in `../shared/bvh/bandai_more` (1,949
    /// starts): more for a farther target, and for a lower one.
    pub const HUMAN: Self = Self {
        weights: [
            -0.059_528_161_918_815_75,
            -0.064_272_336_997_409_82,
            -0.135_829_897_217_009_94,
            -0.109_037_006_766_802_14,
            0.367_291_734_632_874,
        ],
    };

    /// The trunk's share of the turn for a target at `reach`.
    pub fn share(&self, reach: ArmReach) -> f64 {
        reach.weighed(&self.weights).clamp(0.0, MAX_TRUNK_SHARE)
    }

    /// The model that fits `samples` best in least squares (each weighted), with a ridge of
    /// `ridge` on every weight; `None` where the normal equations are singular.
    pub fn fit(samples: &[TrunkSample], ridge: f64) -> Option<Self> {
        ridge_fit(samples.iter().map(|s| (s.reach, s.share, s.weight)), ridge).map(|weights| Self { weights })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// A fit recovers the model its samples were made by, and the share stays in its range.
    #[test]
    fn a_fit_recovers_the_model_of_its_samples() {
        let truth = TrunkModel { weights: [0.1, -0.05, -0.1, 0.02, 0.08] };
        let samples: Vec<TrunkSample> = (0..100)
            .map(|i| {
                let t = f64::from(i);
                let reach = ArmReach { place: DVec3::new((t * 0.37).sin(), (t * 0.91).cos(), (t * 0.13).sin()) * 0.6 };
                let share = reach.weighed(&truth.weights);
                TrunkSample { reach, share, weight: 1.0 }
            })
            .collect();
        let fit = TrunkModel::fit(&samples, 0.0).unwrap();
        for (a, b) in fit.weights.iter().zip(truth.weights) {
            assert!((a - b).abs() < 1e-9, "{fit:?}");
        }
        let far = ArmReach { place: DVec3::new(0.0, -9.0, 0.0) };
        assert_eq!(TrunkModel { weights: [0.0, 0.0, -1.0, 0.0, 0.0] }.share(far), MAX_TRUNK_SHARE);
        assert_eq!(TrunkModel { weights: [0.0, 0.0, 1.0, 0.0, 0.0] }.share(far), 0.0);
    }
}
