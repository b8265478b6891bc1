//! How people swivel the elbow for a target: a linear model of the swivel angle in the
//! target's place in shoulder coordinates, fitted on motion capture.
//!
//! The swivel (elbow elevation) angle of Kim, Kim & Park (IROS 2006) is the turn of the
//! elbow about the line from the shoulder to the wrist. Soechting & Flanders (J.
//! Neurophysiol. 1989) found the arm's angles near-linear in the target's place in shoulder
//! coordinates; Koga et al. (SIGGRAPH 1994) animated reaches with their model. Here the
//! swivel, measured from the fixed pole `down + tan(ARM_SWIVEL)·out`, is linear in the
//! wrist's place seen from the shoulder, in arm lengths, along the body's `out`, up and
//! forward, and in its distance. A solve takes the chain's tip for the wrist (the turn
//! leaves it in place) and the shoulder of the pose it pulls towards. `examples/reach_fit.rs`
//! fits the model on Bandai Namco's motion capture and reports its error on files left out.

use crate::kinematics::Side;
use crate::kinematics::rotation::sin_cos_near;
use glam::DVec3;

/// The fixed swivel's angle: the elbow 25° out from straight down (the median of the seven
/// raises of `human_reach`'s motion capture), and the pole [`SwivelModel`] turns from.
pub const ARM_SWIVEL: f64 = 25.0 * std::f64::consts::PI / 180.0;

/// A linear model of the arm's swivel: the turn (radians) from the fixed pole
/// ([`ARM_SWIVEL`]) about the line from the shoulder to the wrist is
/// `weights · [1, out, up, forward, distance]` of the wrist's place ([`ArmReach`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct SwivelModel {
    /// Weights of the constant, the wrist's place along out, up and forward, and its distance.
    pub weights: [f64; 5],
}

impl SwivelModel {
    /// Fitted by `reach_fit` (ridge 1e-2) on the IK's reaches for the 98 files of Bandai
    /// Namco's Research Motion Dataset 2 in `../shared/bvh/bandai_more` (raises of either
    /// hand and both, waves, walks), on their skeleton and on it with hinged forearms (as
    /// CMU-style files have them) together.
    pub const HUMAN: Self = Self {
        weights: [
            0.530_349_919_914_131_5,
            0.276_243_702_089_904_6,
            0.035_377_195_326_708_924,
            -0.261_878_714_340_497_2,
            -0.682_167_273_023_397_3,
        ],
    };

    /// The swivel's turn from the fixed pole for a wrist at `reach`, in radians, positive
    /// away from the body as seen from the shoulder along the line to the wrist.
    pub fn swivel(&self, reach: ArmReach) -> f64 {
        reach.weighed(&self.weights)
    }

    /// The model that fits `samples` best in least squares (each weighted), with a ridge
    /// of `ridge` on every weight; `None` where the normal equations are singular.
    pub fn fit(samples: &[SwivelSample], ridge: f64) -> Option<Self> {
        ridge_fit(samples.iter().map(|s| (s.reach, s.swivel, s.weight)), ridge).map(|weights| Self { weights })
    }
}

/// The weights of `[1, out, up, forward, distance]` that fit `(reach, value, weight)` rows
/// best in weighted least squares, with a ridge of `ridge` on every weight; `None` where
/// the normal equations are singular.
pub(crate) fn ridge_fit(rows: impl Iterator<Item = (ArmReach, f64, f64)>, ridge: f64) -> Option<[f64; 5]> {
    let mut a = nalgebra::SMatrix::<f64, 5, 5>::identity() * ridge;
    let mut b = nalgebra::SVector::<f64, 5>::zeros();
    for (reach, value, weight) in rows {
        let f = nalgebra::SVector::<f64, 5>::from(reach.features());
        a += f * f.transpose() * weight;
        b += f * (value * weight);
    }
    let x = a.cholesky()?.solve(&b);
    x.iter().all(|v| v.is_finite()).then(|| [x[0], x[1], x[2], x[3], x[4]])
}

/// Where an arm's wrist is, seen from its shoulder: in arm lengths (upper arm plus
/// forearm), along the body's `out` (the horizontal way from the clavicle's inner end to the
/// shoulder), up, and forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmReach {
    /// The wrist's place: `x` out, `y` up, `z` forward.
    pub place: DVec3,
}

impl ArmReach {
    /// The models' inputs: 1, the place's three parts, its distance.
    pub(crate) fn features(&self) -> [f64; 5] {
        let d = self.place;
        [1.0, d.x, d.y, d.z, d.length()]
    }

    /// `weights · features`: a linear model's value here.
    pub(crate) fn weighed(&self, weights: &[f64; 5]) -> f64 {
        weights.iter().zip(self.features()).map(|(w, f)| w * f).sum()
    }
}

/// An arm's joints, in the world (y up), and what follows from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPlace {
    /// The clavicle's inner end.
    pub clavicle: DVec3,
    /// The shoulder (the upper arm's joint).
    pub shoulder: DVec3,
    /// The elbow.
    pub elbow: DVec3,
    /// The wrist.
    pub wrist: DVec3,
    /// Which arm.
    pub side: Side,
}

/// One person's arm, for a fit: where the wrist is, the swivel the person chose, and the
/// sample's weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwivelSample {
    /// Where the wrist is.
    pub reach: ArmReach,
    /// The person's swivel from the fixed pole, radians.
    pub swivel: f64,
    /// The sample's weight.
    pub weight: f64,
}

/// The fixed pole's `tan α`.
fn fixed_tan() -> f64 {
    let (sin, cos) = sin_cos_near(ARM_SWIVEL);
    sin / cos
}

impl ArmPlace {
    fn mirror(&self) -> f64 {
        match self.side {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }

    /// The upper arm's and the forearm's lengths together, as the elbow and wrist lie.
    pub fn length(&self) -> f64 {
        (self.elbow - self.shoulder).length() + (self.wrist - self.elbow).length()
    }

    /// The wrist's place seen from the shoulder; `None` where the body's `out` is vertical
    /// or the arm has no length.
    pub fn reach(&self) -> Option<ArmReach> {
        self.reach_seen_from(self.clavicle, self.shoulder, self.length())
    }

    /// The wrist's place seen from a `shoulder` and `clavicle` elsewhere (where the
    /// animation has them, before the solve moves the trunk), for an arm `length` long.
    pub fn reach_seen_from(&self, clavicle: DVec3, shoulder: DVec3, length: f64) -> Option<ArmReach> {
        let out = shoulder - clavicle;
        let lateral = DVec3::new(out.x, 0.0, out.z).try_normalize()?;
        let forward = DVec3::Y.cross(lateral) * self.mirror();
        let d = (self.wrist - shoulder) / length;
        d.is_finite().then(|| ArmReach { place: DVec3::new(d.dot(lateral), d.y, d.dot(forward)) })
    }

    /// The fixed pole's part off the line from the shoulder to the wrist, and that line's
    /// unit way.
    fn fixed_pole_off_line(&self) -> Option<(DVec3, DVec3)> {
        let line = (self.wrist - self.shoulder).try_normalize()?;
        let out = (self.shoulder - self.clavicle).try_normalize().unwrap_or(DVec3::ZERO);
        let pole = DVec3::NEG_Y + out * fixed_tan();
        let off = pole - line * pole.dot(line);
        (off.length_squared() > 1e-24).then_some((line, off))
    }

    /// The person's swivel from the fixed pole, radians, and the elbow's distance from the
    /// line (the swivel's lever); `None` where the pole or the elbow lies on the line.
    pub fn swivel(&self) -> Option<(f64, f64)> {
        let (line, pole) = self.fixed_pole_off_line()?;
        let e = self.elbow - self.shoulder;
        let elbow = e - line * e.dot(line);
        let lever = elbow.length();
        if lever < 1e-12 {
            return None;
        }
        let (p, q) = (pole.normalize(), elbow / lever);
        Some((line.dot(p.cross(q)).atan2(p.dot(q)) * self.mirror(), lever))
    }

    /// The way the model points the elbow for this wrist (off the line to it): the fixed
    /// pole turned about the line by the model's swivel. `None` as [`ArmPlace::reach`].
    pub fn pole(&self, model: &SwivelModel) -> Option<DVec3> {
        self.pole_turned(model.swivel(self.reach()?))
    }

    /// The fixed pole's way off the line to the wrist, turned about it by `swivel` radians
    /// (away from the body, for either arm); `None` where the pole lies on the line.
    pub fn pole_turned(&self, swivel: f64) -> Option<DVec3> {
        let (line, pole) = self.fixed_pole_off_line()?;
        let (sin, cos) = sin_cos_near(swivel * self.mirror());
        Some(pole * cos + line.cross(pole) * sin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(side: Side, elbow: DVec3, wrist: DVec3) -> ArmPlace {
        let x = if side == Side::Right { -1.0 } else { 1.0 };
        let shoulder = DVec3::new(0.2 * x, 1.4, 0.0);
        ArmPlace {
            clavicle: DVec3::new(0.03 * x, 1.4, 0.0),
            shoulder,
            elbow: shoulder + elbow,
            wrist: shoulder + wrist,
            side,
        }
    }

    /// The pole the model gives points the elbow where the model's swivel says: the
    /// person's swivel of an elbow placed on it is the model's, mirrored alike for either arm.
    #[test]
    fn the_pole_carries_the_models_swivel() {
        let model = SwivelModel::HUMAN;
        for side in [Side::Right, Side::Left] {
            let x = if side == Side::Right { -1.0 } else { 1.0 };
            for wrist in [DVec3::new(0.1 * x, 0.5, 0.3), DVec3::new(0.0, -0.3, 0.45), DVec3::new(0.4 * x, 0.1, 0.2)] {
                let a = arm(side, DVec3::new(0.0, -0.3, 0.0), wrist);
                let pole = a.pole(&model).unwrap();
                let placed = ArmPlace { elbow: a.shoulder + pole.normalize() * 0.1 + wrist * 0.4, ..a };
                let (swivel, _) = placed.swivel().unwrap();
                let want = model.swivel(a.reach().unwrap());
                assert!((swivel - want).abs() < 1e-9, "{side:?} {wrist}: {swivel} against {want}");
            }
            // Mirrored arms see the same place.
            let r = arm(Side::Right, DVec3::NEG_Y, DVec3::new(-0.2, 0.3, 0.4)).reach().unwrap();
            let l = arm(Side::Left, DVec3::NEG_Y, DVec3::new(0.2, 0.3, 0.4)).reach().unwrap();
            assert!((r.place - l.place).length() < 1e-12, "{r:?} {l:?}");
        }
    }

    /// A fit recovers the model its samples were made by.
    #[test]
    fn a_fit_recovers_the_model_of_its_samples() {
        let truth = SwivelModel { weights: [0.3, -0.1, 0.4, -0.8, 0.2] };
        let mut samples = Vec::new();
        for i in 0..200 {
            let t = f64::from(i);
            let place = DVec3::new((t * 0.37).sin(), (t * 0.91).cos(), (t * 0.13).sin()) * 0.8;
            let reach = ArmReach { place };
            samples.push(SwivelSample { reach, swivel: truth.swivel(reach), weight: 1.0 + (t * 0.5).sin().abs() });
        }
        let fit = SwivelModel::fit(&samples, 0.0).unwrap();
        for (a, b) in fit.weights.iter().zip(truth.weights) {
            assert!((a - b).abs() < 1e-9, "{fit:?}");
        }
        assert!(SwivelModel::fit(&[], 0.0).is_none(), "no samples, no model");
    }
}
