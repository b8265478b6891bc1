//! Humanoid joints told from their names (CMU, Mixamo, Unreal's mannequin, VRM), and
//! anatomical limits for rigs whose joints are ball joints about their rest.

use super::{BoneWorld, ConeLimit, Skeleton};
use glam::DVec3;

/// A side of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The character's left.
    Left,
    /// The character's right.
    Right,
}

/// A humanoid joint, told from a bone's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HumanJoint {
    /// The pelvis (`Hips`, `pelvis`, `hips`).
    Hips,
    /// A spine segment (`Spine1`, `spine_02`, `chest`, `thorax`, …).
    Spine,
    /// A neck segment.
    Neck,
    /// The head.
    Head,
    /// A clavicle (`LeftShoulder`, `clavicle_l`, `leftShoulder`, `lclavicle`).
    Shoulder(Side),
    /// The upper arm.
    UpperArm(Side),
    /// The forearm: its joint is the elbow, a hinge.
    Forearm(Side),
    /// A forearm's twist joint (CMU's `lwrist`).
    ForearmTwist(Side),
    /// The hand: its joint is the wrist.
    Hand(Side),
    /// The fingers as one bone (CMU's `lfingers`).
    Fingers(Side),
    /// The thigh: its joint is the hip.
    Thigh(Side),
    /// The shin: its joint is the knee, a hinge.
    Shin(Side),
    /// The foot: its joint is the ankle.
    Foot(Side),
    /// The toes.
    Toes(Side),
}

impl HumanJoint {
    /// The joint a bone called `name` is, in any case and after any `prefix:` (Mixamo's
    /// `mixamorig:`): CMU (`lhumerus`, `rtibia`, `lowerback`), Mixamo (`LeftForeArm`,
    /// `RightUpLeg`, `Spine2`), Unreal's mannequin (`upperarm_l`, `calf_r`, `spine_03`) and
    /// VRM humanoid bones (`leftLowerArm`, `rightUpperLeg`, `upperChest`). `None` for a
    /// name it does not know.
    pub fn from_name(name: &str) -> Option<Self> {
        use HumanJoint::*;
        let n = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
        let central = match n.as_str() {
            "hips" | "pelvis" => Some(Hips),
            "spine" | "spine1" | "spine2" | "spine3" | "chest" | "upperchest" | "lowerback" | "upperback"
            | "thorax" => Some(Spine),
            "neck" | "neck1" | "lowerneck" | "upperneck" => Some(Neck),
            "head" => Some(Head),
            _ if n.starts_with("spine_0") && n.len() == 8 => Some(Spine),
            _ if n.len() > 5 && n.starts_with("spine") && n[5..].bytes().all(|c| c.is_ascii_digit()) => Some(Spine),
            _ if n.starts_with("neck_0") && n.len() == 7 => Some(Neck),
            _ => None,
        };
        if central.is_some() {
            return central;
        }
        type Part = fn(Side) -> HumanJoint;
        let sided = |rest: &str, table: &[(&str, Part)], side: Side| {
            table.iter().find(|(word, _)| *word == rest).map(|(_, joint)| joint(side))
        };
        // Mixamo and VRM: `Left…` / `left…`.
        const WORDS: &[(&str, Part)] = &[
            ("shoulder", Shoulder),
            ("arm", UpperArm),
            ("upperarm", UpperArm),
            ("forearm", Forearm),
            ("lowerarm", Forearm),
            ("hand", Hand),
            ("upleg", Thigh),
            ("upperleg", Thigh),
            ("leg", Shin),
            ("lowerleg", Shin),
            ("foot", Foot),
            ("toebase", Toes),
            ("toes", Toes),
        ];
        // Unreal: `…_l` / `…_r`; Bandai Namco's capture: `UpperLeg_L`, `Toes_R`.
        const UNREAL: &[(&str, Part)] = &[
            ("clavicle", Shoulder),
            ("shoulder", Shoulder),
            ("upperarm", UpperArm),
            ("lowerarm", Forearm),
            ("hand", Hand),
            ("thigh", Thigh),
            ("upperleg", Thigh),
            ("calf", Shin),
            ("lowerleg", Shin),
            ("foot", Foot),
            ("ball", Toes),
            ("toes", Toes),
        ];
        // CMU: `l…` / `r…`.
        const CMU: &[(&str, Part)] = &[
            ("clavicle", Shoulder),
            ("humerus", UpperArm),
            ("radius", Forearm),
            ("wrist", ForearmTwist),
            ("hand", Hand),
            ("fingers", Fingers),
            ("femur", Thigh),
            ("tibia", Shin),
            ("foot", Foot),
            ("toes", Toes),
        ];
        let side_of = |c: &str| match c {
            "l" | "left" => Some(Side::Left),
            "r" | "right" => Some(Side::Right),
            _ => None,
        };
        for word in ["left", "right"] {
            if let Some(rest) = n.strip_prefix(word) {
                return sided(rest, WORDS, side_of(word)?);
            }
        }
        if let Some((base, s)) = n.rsplit_once('_')
            && let Some(side) = side_of(s)
            && let Some(j) = sided(base, UNREAL, side)
        {
            return Some(j);
        }
        let (first, rest) = n.split_at_checked(1)?;
        sided(rest, CMU, side_of(first)?)
    }

    /// Every joint, central ones first, then the left side's and the right side's.
    pub const ALL: [HumanJoint; 24] = {
        use HumanJoint::*;
        use Side::{Left as L, Right as R};
        [
            Hips,
            Spine,
            Neck,
            Head,
            Shoulder(L),
            UpperArm(L),
            Forearm(L),
            ForearmTwist(L),
            Hand(L),
            Fingers(L),
            Thigh(L),
            Shin(L),
            Foot(L),
            Toes(L),
            Shoulder(R),
            UpperArm(R),
            Forearm(R),
            ForearmTwist(R),
            Hand(R),
            Fingers(R),
            Thigh(R),
            Shin(R),
            Foot(R),
            Toes(R),
        ]
    };

    /// The joint's key in a bone map file: `hips`, `spine`, `left_upper_arm`, `right_shin`, …
    pub fn key(self) -> String {
        use HumanJoint::*;
        let part = match self {
            Hips => return "hips".into(),
            Spine => return "spine".into(),
            Neck => return "neck".into(),
            Head => return "head".into(),
            Shoulder(_) => "shoulder",
            UpperArm(_) => "upper_arm",
            Forearm(_) => "forearm",
            ForearmTwist(_) => "forearm_twist",
            Hand(_) => "hand",
            Fingers(_) => "fingers",
            Thigh(_) => "thigh",
            Shin(_) => "shin",
            Foot(_) => "foot",
            Toes(_) => "toes",
        };
        let side = if self.side() == Some(Side::Left) { "left" } else { "right" };
        format!("{side}_{part}")
    }

    /// The joint a bone map key names (see [`HumanJoint::key`]), in any case.
    pub fn from_key(key: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|j| j.key().eq_ignore_ascii_case(key))
    }

    /// The joint's side, if it has one.
    pub fn side(self) -> Option<Side> {
        use HumanJoint::*;
        match self {
            Hips | Spine | Neck | Head => None,
            Shoulder(s) | UpperArm(s) | Forearm(s) | ForearmTwist(s) | Hand(s) | Fingers(s) | Thigh(s) | Shin(s)
            | Foot(s) | Toes(s) => Some(s),
        }
    }

    /// The joint's range in degrees: a ball joint's largest swing of the bone and its twist
    /// about the bone either way, or a hinge's (elbow, knee) bend and its slack off the hinge.
    /// `None` for the hips, which carry the body (a rig's pelvis stays free).
    fn range(self) -> Option<Range> {
        use HumanJoint::*;
        Some(match self {
            Hips => return None,
            Spine => Range::Ball { swing: 25.0, twist: 25.0 },
            Neck => Range::Ball { swing: 40.0, twist: 50.0 },
            Head => Range::Ball { swing: 35.0, twist: 45.0 },
            Shoulder(_) => Range::Ball { swing: 25.0, twist: 15.0 },
            UpperArm(_) => Range::Ball { swing: 110.0, twist: 80.0 },
            Forearm(_) => Range::Hinge { bend: 145.0, slack: 15.0 },
            ForearmTwist(_) => Range::Ball { swing: 5.0, twist: 80.0 },
            Hand(_) => Range::Ball { swing: 70.0, twist: 25.0 },
            Fingers(_) => Range::Ball { swing: 90.0, twist: 5.0 },
            Thigh(_) => Range::Ball { swing: 100.0, twist: 40.0 },
            Shin(_) => Range::Hinge { bend: 145.0, slack: 5.0 },
            Foot(_) => Range::Ball { swing: 40.0, twist: 20.0 },
            Toes(_) => Range::Ball { swing: 35.0, twist: 5.0 },
        })
    }
}

#[derive(Debug, Clone, Copy)]
enum Range {
    Ball { swing: f64, twist: f64 },
    Hinge { bend: f64, slack: f64 },
}

/// Anatomical limits for the humanoid joints of `skeleton`, whose bones are ball joints
/// about their rest frames (as [`BoneSpec::ball`](super::BoneSpec::ball) lays them out),
/// from `rest`, its placements with every dof at 0.
///
/// A ball joint's cone twists about its bone (towards its first child) and swings it at
/// most its range from where it points at rest. The elbows and knees are hinges that bend
/// one way: the knees so the shin goes back, the elbows so the forearm comes forward, the
/// character's front and left found from its rest (head above hips, left limbs on the
/// left); without a left and right arm or leg to tell the sides, they get no hinge. Bones
/// whose names it does not know, and bones without a child to point at, get nothing.
pub fn humanoid_cones(skeleton: &Skeleton, rest: &[BoneWorld]) -> Vec<(usize, ConeLimit)> {
    let joints: Vec<Option<HumanJoint>> = skeleton.bones().iter().map(|b| HumanJoint::from_name(&b.name)).collect();
    let find = |want: HumanJoint| joints.iter().position(|j| *j == Some(want));
    let up = match (find(HumanJoint::Hips), find(HumanJoint::Head)) {
        (Some(h), Some(d)) => (rest[d].start - rest[h].start).try_normalize(),
        _ => None,
    }
    .unwrap_or(DVec3::Y);
    let pair = |part: fn(Side) -> HumanJoint| {
        let (l, r) = (find(part(Side::Left))?, find(part(Side::Right))?);
        let across = rest[l].start - rest[r].start;
        (across - across.dot(up) * up).try_normalize()
    };
    let left = pair(HumanJoint::UpperArm).or_else(|| pair(HumanJoint::Thigh));
    let mut out = Vec::new();
    for (b, joint) in joints.iter().enumerate() {
        let (Some(joint), Some(range)) = (*joint, joint.and_then(HumanJoint::range)) else { continue };
        let bone = &skeleton.bones()[b];
        if crate::kinematics::skeleton::ball_rotations(&bone.dofs).is_none() {
            continue;
        }
        // The bone's direction in its rest frame: towards its first child with an offset.
        let Some(along) = bone.children.iter().find_map(|&c| skeleton.bones()[c].offset.try_normalize()) else {
            continue;
        };
        let frame = rest[b].rotation;
        let cone = match range {
            Range::Ball { swing, twist } => {
                ConeLimit::new(along, swing.to_radians(), (-twist.to_radians(), twist.to_radians()))
            }
            Range::Hinge { bend, slack } => {
                let Some(left) = left else { continue };
                let forward = left.cross(up);
                // Bending turns the bone about the hinge by a positive angle: the knee about
                // the character's left (the shin goes back), the elbow about the upper arm
                // crossed with the front (the forearm comes forward).
                let parent_along = bone.parent.map_or(DVec3::ZERO, |p| rest[b].start - rest[p].start);
                let hinge = match joint {
                    HumanJoint::Shin(_) => Some(left),
                    _ => parent_along.cross(forward).try_normalize(),
                };
                let Some(hinge) = hinge else { continue };
                ConeLimit::new(frame.transpose() * hinge, slack.to_radians(), (0.0, bend.to_radians()))
            }
        };
        out.push((b, cone));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::HumanJoint::{self, *};
    use super::Side::*;

    #[test]
    fn joints_from_the_four_naming_schemes() {
        let cases = [
            ("mixamorig:LeftForeArm", Some(Forearm(Left))),
            ("mixamorig:RightUpLeg", Some(Thigh(Right))),
            ("mixamorig:RightLeg", Some(Shin(Right))),
            ("mixamorig:LeftToeBase", Some(Toes(Left))),
            ("mixamorig:Spine2", Some(Spine)),
            ("Spine4", Some(Spine)),
            ("mixamorig:Hips", Some(Hips)),
            ("upperarm_l", Some(UpperArm(Left))),
            ("calf_r", Some(Shin(Right))),
            ("clavicle_r", Some(Shoulder(Right))),
            ("spine_03", Some(Spine)),
            ("neck_01", Some(Neck)),
            ("leftLowerArm", Some(Forearm(Left))),
            ("rightUpperLeg", Some(Thigh(Right))),
            ("upperChest", Some(Spine)),
            ("lhumerus", Some(UpperArm(Left))),
            ("rtibia", Some(Shin(Right))),
            ("lowerback", Some(Spine)),
            ("rwrist", Some(ForearmTwist(Right))),
            ("UpperLeg_L", Some(Thigh(Left))),
            ("LowerLeg_R", Some(Shin(Right))),
            ("Shoulder_L", Some(Shoulder(Left))),
            ("Toes_R", Some(Toes(Right))),
            // Names it does not know stay free: the fox's, a prop, a thumb.
            ("b_LeftLeg01_015", None),
            ("b_Spine01_02", None),
            ("sword", None),
            ("lthumb", None),
            ("left", None),
            ("", None),
        ];
        for (name, joint) in cases {
            assert_eq!(HumanJoint::from_name(name), joint, "{name}");
        }
    }

    #[test]
    fn keys_name_each_joint_once() {
        for joint in HumanJoint::ALL {
            assert_eq!(HumanJoint::from_key(&joint.key()), Some(joint));
            assert_eq!(HumanJoint::from_key(&joint.key().to_uppercase()), Some(joint));
        }
        assert_eq!(HumanJoint::from_key("left_upper_arm"), Some(UpperArm(Left)));
        assert_eq!(HumanJoint::from_key("tail"), None);
    }
}
