//! Which bones of a skeleton are which humanoid joints: found from their names, with
//! overrides by name for rigs no naming scheme knows.

use super::RetargetError;
use crate::kinematics::ground::Leg;
use crate::kinematics::{HumanJoint, Side, Skeleton};

/// Overrides of the humanoid joint a bone is, by bone name: the way in for rigs whose names
/// [`HumanJoint::from_name`] does not know.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoneMap {
    entries: Vec<(HumanJoint, String)>,
}

impl BoneMap {
    /// No overrides: every joint found by name.
    pub fn new() -> Self {
        Self::default()
    }

    /// The map with bone `bone` as `joint` (for the spine and the neck, add each segment,
    /// in any order).
    pub fn with(mut self, joint: HumanJoint, bone: impl Into<String>) -> Self {
        self.entries.push((joint, bone.into()));
        self
    }

    /// The overrides, in the order given.
    pub fn entries(&self) -> &[(HumanJoint, String)] {
        &self.entries
    }

    /// Reads a map file: one `key = bone` a line (keys as [`HumanJoint::key`] spells them:
    /// `hips`, `spine`, `left_upper_arm`, …), `#` comments and blank lines skipped. An error
    /// names the line.
    pub fn parse(text: &str) -> Result<Self, RetargetError> {
        let mut map = Self::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |message: String| RetargetError::MapFile { line: i + 1, message };
            let Some((key, bone)) = line.split_once('=') else {
                return Err(bad(format!("expected `joint = bone`, found `{line}`")));
            };
            let (key, bone) = (key.trim(), bone.trim());
            let joint = HumanJoint::from_key(key).ok_or_else(|| bad(format!("`{key}` is not a humanoid joint")))?;
            if bone.is_empty() {
                return Err(bad(format!("`{key}` names no bone")));
            }
            map.entries.push((joint, bone.to_string()));
        }
        Ok(map)
    }
}

/// One side's limbs, by bone index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HumanLimbs {
    /// The clavicle, if the skeleton has one.
    pub shoulder: Option<usize>,
    /// The upper arm.
    pub upper_arm: usize,
    /// The forearm.
    pub forearm: usize,
    /// A forearm twist bone between forearm and hand (CMU's `lwrist`).
    pub forearm_twist: Option<usize>,
    /// The hand.
    pub hand: Option<usize>,
    /// The fingers as one bone (CMU's `lfingers`).
    pub fingers: Option<usize>,
    /// The thigh.
    pub thigh: usize,
    /// The shin.
    pub shin: usize,
    /// The foot.
    pub foot: usize,
    /// The toes.
    pub toes: Option<usize>,
}

impl HumanLimbs {
    /// The leg's bones, hip to toes.
    pub fn leg(&self) -> Leg {
        Leg { thigh: self.thigh, shin: self.shin, foot: self.foot, toes: self.toes }
    }
}

/// The humanoid joints of one skeleton, by bone index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Humanoid {
    /// The pelvis.
    pub hips: usize,
    /// The spine's segments from the hips up (may be empty).
    pub spine: Vec<usize>,
    /// The neck's segments from the spine up (may be empty).
    pub neck: Vec<usize>,
    /// The head.
    pub head: Option<usize>,
    /// The left side, then the right.
    pub sides: [HumanLimbs; 2],
}

impl Humanoid {
    /// The humanoid in `skeleton`: each joint from the bone `overrides` name for it, else
    /// from the bones' names (see [`HumanJoint::from_name`]; a bone named `root` is the
    /// hips where none is named as them, as in CMU's skeletons). An error names the joints it could not find, or an override
    /// naming no bone of the skeleton.
    pub fn find(skeleton: &Skeleton, overrides: &BoneMap) -> Result<Self, RetargetError> {
        let bones = skeleton.bones();
        for (joint, bone) in overrides.entries() {
            if skeleton.bone_index(bone).is_none() {
                return Err(RetargetError::UnknownBone { joint: joint.key(), bone: bone.clone() });
            }
        }
        let overridden = |j: HumanJoint| overrides.entries().iter().any(|(o, _)| *o == j);
        let joint_of = |b: usize| {
            let name = &bones[b].name;
            overrides
                .entries()
                .iter()
                .find(|(_, n)| n == name)
                .map(|(j, _)| *j)
                .or_else(|| HumanJoint::from_name(name).filter(|j| !overridden(*j)))
        };
        let joints: Vec<Option<HumanJoint>> = (0..bones.len()).map(joint_of).collect();
        let depth = |mut b: usize| {
            let mut d = 0;
            while let Some(p) = bones[b].parent {
                (b, d) = (p, d + 1);
            }
            d
        };
        // The one bone of a joint: the shallowest of those named so.
        let one =
            |want: HumanJoint| (0..bones.len()).filter(|&b| joints[b] == Some(want)).min_by_key(|&b| (depth(b), b));
        let mut missing = Vec::new();
        let mut need = |j: HumanJoint| {
            let b = one(j);
            if b.is_none() {
                missing.push(j.key());
            }
            b.unwrap_or(0)
        };
        // The pelvis, or CMU's `root` (which is the pelvis there) where no bone is named so.
        let cmu_root = (0..bones.len()).find(|&b| bones[b].name.eq_ignore_ascii_case("root") && joints[b].is_none());
        let hips = match one(HumanJoint::Hips).or(cmu_root) {
            Some(h) => h,
            None => need(HumanJoint::Hips),
        };
        let side = |s: Side, need: &mut dyn FnMut(HumanJoint) -> usize| HumanLimbs {
            shoulder: one(HumanJoint::Shoulder(s)),
            upper_arm: need(HumanJoint::UpperArm(s)),
            forearm: need(HumanJoint::Forearm(s)),
            forearm_twist: one(HumanJoint::ForearmTwist(s)),
            hand: one(HumanJoint::Hand(s)),
            fingers: one(HumanJoint::Fingers(s)),
            thigh: need(HumanJoint::Thigh(s)),
            shin: need(HumanJoint::Shin(s)),
            foot: need(HumanJoint::Foot(s)),
            toes: one(HumanJoint::Toes(s)),
        };
        let sides = [side(Side::Left, &mut need), side(Side::Right, &mut need)];
        if !missing.is_empty() {
            return Err(RetargetError::NotHumanoid { skeleton: skeleton.name().unwrap_or("").to_string(), missing });
        }
        // Chains: the segments named so that stand between the hips and the arms (the spine)
        // or between the spine and the head (the neck), lowest first.
        let above_hips = |b: usize| b != hips && skeleton.is_ancestor_or_self(hips, b);
        let arm = sides[0].upper_arm;
        let chain = |j: HumanJoint, ok: &dyn Fn(usize) -> bool| {
            let mut c: Vec<usize> = (0..bones.len()).filter(|&b| joints[b] == Some(j) && ok(b)).collect();
            c.sort_by_key(|&b| (depth(b), b));
            c
        };
        let spine = chain(HumanJoint::Spine, &|b| above_hips(b) && skeleton.is_ancestor_or_self(b, arm));
        let head = one(HumanJoint::Head);
        let neck =
            chain(HumanJoint::Neck, &|b| above_hips(b) && head.is_none_or(|h| skeleton.is_ancestor_or_self(b, h)));
        let humanoid = Self { hips, spine, neck, head, sides };
        humanoid.check(skeleton)?;
        Ok(humanoid)
    }

    /// Refuses limbs whose bones do not hang one below the other.
    fn check(&self, skeleton: &Skeleton) -> Result<(), RetargetError> {
        let below = |a: usize, b: usize| a != b && skeleton.is_ancestor_or_self(a, b);
        let name = |b: usize| skeleton.bones()[b].name.clone();
        for l in &self.sides {
            for (a, b) in [(l.upper_arm, l.forearm), (l.thigh, l.shin), (l.shin, l.foot), (self.hips, l.thigh)] {
                if !below(a, b) {
                    return Err(RetargetError::Hierarchy { upper: name(a), lower: name(b) });
                }
            }
            if let Some(h) = l.hand.filter(|&h| !below(l.forearm, h)) {
                return Err(RetargetError::Hierarchy { upper: name(l.forearm), lower: name(h) });
            }
        }
        Ok(())
    }

    /// Every mapped bone with its joint, the spine's and the neck's segments included.
    pub fn joints(&self) -> Vec<(HumanJoint, usize)> {
        let mut out = vec![(HumanJoint::Hips, self.hips)];
        out.extend(self.spine.iter().map(|&b| (HumanJoint::Spine, b)));
        out.extend(self.neck.iter().map(|&b| (HumanJoint::Neck, b)));
        out.extend(self.head.map(|b| (HumanJoint::Head, b)));
        for (l, s) in self.sides.iter().zip([Side::Left, Side::Right]) {
            let limbs = [
                (HumanJoint::Shoulder(s), l.shoulder),
                (HumanJoint::UpperArm(s), Some(l.upper_arm)),
                (HumanJoint::Forearm(s), Some(l.forearm)),
                (HumanJoint::ForearmTwist(s), l.forearm_twist),
                (HumanJoint::Hand(s), l.hand),
                (HumanJoint::Fingers(s), l.fingers),
                (HumanJoint::Thigh(s), Some(l.thigh)),
                (HumanJoint::Shin(s), Some(l.shin)),
                (HumanJoint::Foot(s), Some(l.foot)),
                (HumanJoint::Toes(s), l.toes),
            ];
            out.extend(limbs.into_iter().filter_map(|(j, b)| b.map(|b| (j, b))));
        }
        out
    }
}
