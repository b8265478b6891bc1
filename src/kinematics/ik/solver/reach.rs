//! How far a chain reaches, and how stiff its steps are: its span held straight, a lower
//! bound on an unreachable target's error, an arm's stretch, and the stiffness relaxed.

use super::state::IkSolver;
use crate::kinematics::Skeleton;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::stiffness::freedom;

impl IkSolver {
    /// A lower bound on the position error of `chain` (the only chain of `count`), from the
    /// current world: how far its target lies beyond the longest reach of its joints about
    /// the start bone's fixed joint (0 for a stacked, anchored, oriented or weighted goal).
    pub(super) fn unreachable_by(&self, skeleton: &Skeleton, count: usize, chain: &Chain) -> f64 {
        let e = &self.plan.effectors[0];
        if count != 1 || chain.anchored || e.target.orientation.is_some() || e.target.weight != 1.0 {
            return 0.0;
        }
        let span = self.span(skeleton, chain.bones.iter().copied(), chain.start);
        let base = self.world[chain.start].start;
        ((e.target.position - base).length() - span).max(0.0)
    }

    /// The length of `bones` (a chain's, from `first`) held straight: each bone's length, and
    /// after the first the offset to its joint from its parent's end (rigid under the turns).
    pub(super) fn span(&self, skeleton: &Skeleton, bones: impl Iterator<Item = usize>, first: usize) -> f64 {
        let mut span = 0.0;
        for b in bones {
            let w = &self.world[b];
            span += (w.end - w.start).length();
            if b != first
                && let Some(p) = skeleton.bones()[b].parent
            {
                span += (w.start - self.world[p].end).length();
            }
        }
        span
    }

    /// How far a single chain's target is from its arm's shoulder, over the arm's span from
    /// the shoulder to the chain's end (1: the arm straight at it); 0 without an arm.
    pub(super) fn arm_stretch(&self, skeleton: &Skeleton, count: usize, chain: &Chain) -> f64 {
        let Some(arm) = chain.arm.filter(|_| count == 1) else {
            return 0.0;
        };
        let arm_bones = chain.bones.iter().copied().filter(|&b| skeleton.is_ancestor_or_self(arm.upper, b));
        let span = self.span(skeleton, arm_bones, arm.upper);
        let shoulder = self.world[arm.upper].start;
        let target = self.plan.effectors[0].target.position;
        if span > 0.0 { (target - shoulder).length() / span } else { 0.0 }
    }
    /// Scales the stiffness by `factor` (1 = as set, 0 = none) for the steps that follow; a
    /// dof of stiffness 1 stays locked.
    pub(super) fn relax(&mut self, factor: f64) {
        self.relax_factor = factor;
        self.scale.clear();
        self.scale.extend(self.stiffness.iter().map(|&s| freedom(s, factor)));
    }
}
