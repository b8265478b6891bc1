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

/// The mannequin with a ball-jointed elbow (`rradius` turning about x, y and z, as a BVH's
/// or a glTF rig's forearm does), standing in its idle pose: no closed form for its arm.
pub(crate) fn ball_elbow_mannequin() -> (Skeleton, Vec<f64>) {
    let (hinged, idle) = mannequin_idle();
    let text = std::str::from_utf8(include_bytes!("../../assets/mannequin/mannequin.asf")).unwrap();
    let (head, tail) = text.split_at(text.find("name rradius").unwrap());
    let tail = tail.replacen(
        "dof ry\n    limits (0.0 150.0)",
        "dof rx ry rz\n    limits (-20 20)\n (0.0 150.0)\n (-20 20)",
        1,
    );
    let s =
        skeleton_from_asf(&parse_asf(format!("{head}{tail}").as_bytes()).unwrap(), &LoadOptions::default()).unwrap();
    let mut pose = vec![0.0; s.dof_count()];
    for (b, bone) in s.bones().iter().enumerate() {
        let was = &hinged.bones()[b];
        for (k, d) in bone.dofs.iter().enumerate() {
            let same = was.dofs.iter().position(|w| w == d);
            pose[bone.dof_offset + k] = same.map_or(0.0, |j| idle[was.dof_offset + j]);
        }
    }
    (s, pose)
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
