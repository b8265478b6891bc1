//! What the kinematics unit tests share: the project's mannequin and a seeded generator.

use crate::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use crate::kinematics::ik::Chain;
use crate::kinematics::{Limit, LoadOptions, Skeleton};

/// The project's mannequin and its idle clip's frame 0.
pub(crate) fn mannequin_idle() -> (Skeleton, Vec<f64>) {
    let asf = parse_asf(include_bytes!("../../assets/mannequin/mannequin.asf")).unwrap();
    let amc = parse_amc(include_bytes!("../../assets/mannequin/idle.amc"), &asf).unwrap();
    let skeleton = skeleton_from_asf(&asf, &LoadOptions::default()).unwrap();
    let pose = motion_from_amc(&amc, &skeleton, &LoadOptions::default()).frame(0).to_vec();
    (skeleton, pose)
}

/// A tiny deterministic generator (no dev-dependency needed in unit tests).
pub(crate) struct Lcg(pub(crate) u64);

impl Lcg {
    /// The next number in `[0, 1)`.
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A value inside `limit`, and within ±3 rad.
    pub(crate) fn inside(&mut self, limit: Limit) -> f64 {
        let (lo, hi) = (limit.min.max(-3.0), limit.max.min(3.0));
        lo + (hi - lo) * self.next()
    }

    /// `start` with each of `chain`'s dofs at a value inside its limits.
    pub(crate) fn chain_pose(&mut self, skeleton: &Skeleton, chain: &Chain, start: &[f64]) -> Vec<f64> {
        let mut pose = start.to_vec();
        for d in &chain.dofs {
            let bone = &skeleton.bones()[d.bone];
            pose[d.index] = self.inside(bone.limits[d.index - bone.dof_offset]);
        }
        pose
    }
}
