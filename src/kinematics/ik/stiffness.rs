//! How readily each joint moves in a reach: default stiffness by body region.

/// A region of a humanoid body, told from a bone's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyRegion {
    /// The pelvis or hips (a character's root).
    Pelvis,
    /// Lower back to thorax.
    Spine,
    /// Neck and head.
    Neck,
    /// A clavicle (a rig's "shoulder" bone).
    Clavicle,
    /// Upper arm and forearm.
    Arm,
    /// Wrist, hand, fingers and thumb.
    Hand,
    /// Thigh, shin, foot and toes.
    Leg,
    /// A name this does not know.
    Other,
}

impl BodyRegion {
    /// The region of a bone called `name`: CMU names (`lowerback`, `rhumerus`, `lfemur`, …)
    /// and common rig words (`Spine1`, `mixamorig:LeftForeArm`, `neck_01`, …), in any case.
    pub fn of(name: &str) -> Self {
        let n = name.rsplit(':').next().unwrap_or(name).to_ascii_lowercase();
        let has = |words: &[&str]| words.iter().any(|w| n.contains(w));
        if has(&["clavicle", "collar", "shoulder"]) {
            Self::Clavicle
        } else if has(&["neck", "head"]) {
            Self::Neck
        } else if has(&["lowerback", "upperback", "thorax", "spine", "chest", "torso", "abdomen"]) {
            Self::Spine
        } else if n == "root" || has(&["pelvis", "hips"]) {
            Self::Pelvis
        } else if has(&["wrist", "hand", "finger", "thumb"]) {
            Self::Hand
        } else if has(&["humerus", "radius", "arm", "elbow"]) {
            Self::Arm
        } else if has(&["femur", "tibia", "foot", "toe", "leg", "thigh", "knee", "ankle", "shin", "calf"]) {
            Self::Leg
        } else {
            Self::Other
        }
    }

    /// The default stiffness of the region's joints, in `[0, 1]`: 0 moves freely, 1 not at
    /// all. A stiff spine and neck, a free arm, a wrist a little stiffer (as a hand steadies
    /// itself), and 0 for names this does not know.
    pub fn stiffness(self) -> f64 {
        match self {
            Self::Pelvis => 0.9,
            Self::Spine => 0.9,
            Self::Neck => 0.9,
            Self::Clavicle => 0.3,
            Self::Hand => 0.3,
            Self::Arm | Self::Leg | Self::Other => 0.0,
        }
    }
}

/// How freely a dof of stiffness `s` moves with the stiffness relaxed by `relax` (1: as
/// set, 0: none): `1 − s·relax`, and 0 for a locked dof (stiffness 1), however relaxed.
pub(crate) fn freedom(s: f64, relax: f64) -> f64 {
    if s >= 1.0 { 0.0 } else { 1.0 - s * relax }
}

/// The share of the arm's span (shoulder to hand) beyond which a reach brings the trunk in:
/// people reach with the arm alone well inside its span and bend the trunk as the target
/// nears its end (the "preferred critical boundary" of reaching; Mark et al., 1997).
const TRUNK_FROM: f64 = 0.7;

/// The stiffness's factor at a full stretch of the arm (0.9 becomes 0.54). With
/// [`TRUNK_FROM`], fitted to people's reaches (`human_reach`: the spine's share 0.051
/// against the people's 0.081) under the natural-reach bound (at most 15 %: 14.2 %).
const TRUNK_AT_FULL: f64 = 0.6;

/// The stiffness's factor for a reach `stretch` of the arm's span: 1 up to [`TRUNK_FROM`],
/// then easing linearly to [`TRUNK_AT_FULL`] at a full stretch and beyond.
pub(crate) fn trunk_factor(stretch: f64) -> f64 {
    if stretch <= TRUNK_FROM {
        return 1.0;
    }
    let t = ((stretch - TRUNK_FROM) / (1.0 - TRUNK_FROM)).min(1.0);
    1.0 - (1.0 - TRUNK_AT_FULL) * t
}

#[cfg(test)]
mod tests {
    use super::BodyRegion::{self, *};

    #[test]
    fn regions_from_cmu_and_rig_names() {
        for (name, region) in [
            ("lowerback", Spine),
            ("thorax", Spine),
            ("upperneck", Neck),
            ("head", Neck),
            ("rclavicle", Clavicle),
            ("rhumerus", Arm),
            ("lradius", Arm),
            ("rfingers", Hand),
            ("lthumb", Hand),
            ("rwrist", Hand),
            ("rfemur", Leg),
            ("ltoes", Leg),
            ("root", Pelvis),
            ("mixamorig:Hips", Pelvis),
            ("mixamorig:Spine1", Spine),
            ("mixamorig:LeftShoulder", Clavicle),
            ("mixamorig:LeftArm", Arm),
            ("mixamorig:LeftForeArm", Arm),
            ("neck_01", Neck),
            ("b_Tail01_012", Other),
        ] {
            assert_eq!(BodyRegion::of(name), region, "{name}");
        }
        assert_eq!(Other.stiffness(), 0.0, "unknown names are neutral");
        assert!(Spine.stiffness() > Clavicle.stiffness() && Clavicle.stiffness() > Arm.stiffness());
    }
}
