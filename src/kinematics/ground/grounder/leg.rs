//! One leg's bones, hip to toes, and how they are found in a skeleton.

use crate::kinematics::{BoneWorld, HumanJoint, Side, Skeleton};
use glam::DVec3;

/// Whether bone `b` hangs below bone `a` (and is not `a`).
fn below(skeleton: &Skeleton, a: usize, b: usize) -> bool {
    a != b && skeleton.is_ancestor_or_self(a, b)
}

/// One leg's bones, hip to toes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct Leg {
    /// The thigh: its joint is the hip.
    pub thigh: usize,
    /// The shin: its joint is the knee.
    pub shin: usize,
    /// The foot: its joint is the ankle.
    pub foot: usize,
    /// The toes, if the skeleton has them: their joint is the ball of the foot.
    pub toes: Option<usize>,
}

impl Leg {
    /// The leg on `side`, found by its bones' names (see [`HumanJoint::from_name`]): CMU's
    /// `lfemur`…`ltoes`, Mixamo's `LeftUpLeg`…`LeftToeBase`, and the like.
    pub fn find(skeleton: &Skeleton, side: Side) -> Option<Self> {
        let find = |j: HumanJoint| skeleton.bones().iter().position(|b| HumanJoint::from_name(&b.name) == Some(j));
        let leg = Self {
            thigh: find(HumanJoint::Thigh(side))?,
            shin: find(HumanJoint::Shin(side))?,
            foot: find(HumanJoint::Foot(side))?,
            toes: find(HumanJoint::Toes(side)),
        };
        let leg = Self { toes: leg.toes.filter(|&t| below(skeleton, leg.foot, t)), ..leg };
        leg.is_chain(skeleton).then_some(leg)
    }

    /// Whether the bones hang one below the other, thigh to toes.
    pub fn is_chain(&self, skeleton: &Skeleton) -> bool {
        below(skeleton, self.thigh, self.shin)
            && below(skeleton, self.shin, self.foot)
            && self.toes.is_none_or(|t| below(skeleton, self.foot, t))
    }

    /// The sole's three points in a posed skeleton: the heel (the ankle joint), the ball
    /// (the toes' joint, or the foot's tip) and the tip of the toes.
    pub fn sole(&self, world: &[BoneWorld]) -> [DVec3; 3] {
        let ball = self.ball(world);
        let tip = self.toes.map_or(ball, |t| world[t].end);
        [world[self.foot].start, ball, tip]
    }

    /// The ball of the foot in a posed skeleton: the toes' joint, or the foot's tip.
    pub fn ball(&self, world: &[BoneWorld]) -> DVec3 {
        self.toes.map_or(world[self.foot].end, |t| world[t].start)
    }
}
