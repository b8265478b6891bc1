//! Stiffness and the pull towards the preferred pose: each dof's scale, the pose's distance
//! from the preferred one, and the pull's step in scaled coordinates.

use super::state::BodySolver;
use crate::kinematics::ik::body::Body;

// The pull's largest change of a dof per step is the chains' (radians, or reaches for the
// root's translation).
use crate::kinematics::ik::PULL_STEP;
use crate::kinematics::ik::stiffness::freedom;

impl BodySolver {
    /// Sets each dof's scale from its stiffness relaxed by `relax` (one of stiffness 1 stays
    /// locked).
    pub(super) fn set_relax(&mut self, body: &Body, relax: f64) {
        self.relax = relax;
        self.scale.clear();
        self.scale.extend(
            body.stiffness
                .iter()
                .zip(&body.dofs)
                .map(|(&s, d)| freedom(s, relax) * if d.translation.is_some() { body.reach } else { 1.0 }),
        );
    }

    /// `Σ ((θ − preferred)/scale)²`: how far the pose is from the preferred one.
    pub(super) fn preference_gap(&self, pose: &[f64]) -> f64 {
        let mut g = 0.0;
        for (k, &c) in self.column.iter().enumerate().filter(|(_, c)| **c != u32::MAX) {
            let (k2, s) = (c as usize, self.scale[c as usize]);
            if s > 0.0 {
                g += ((pose[k] - self.preferred[k2]) / s).powi(2);
            }
        }
        g
    }

    /// The pull `z` towards the preferred pose, in scaled coordinates, at most
    /// [`PULL_STEP`] long (`each_dof`: at most that for each dof).
    pub(super) fn set_pull(&mut self, pose: &[f64], pull: f64, each_dof: bool) {
        let mut norm = 0.0;
        for (k, &c) in self.column.iter().enumerate().filter(|(_, c)| **c != u32::MAX) {
            let c = c as usize;
            let s = self.scale[c];
            let gap = pull * (self.preferred[c] - pose[k]);
            let gap = if each_dof { gap.clamp(-PULL_STEP, PULL_STEP) } else { gap };
            self.pull[c] = if s > 0.0 { gap / s } else { 0.0 };
            norm += self.pull[c] * self.pull[c];
        }
        let norm = norm.sqrt();
        if !each_dof && norm > PULL_STEP {
            self.pull.iter_mut().for_each(|z| *z *= PULL_STEP / norm);
        }
        if !norm.is_finite() {
            self.pull.fill(0.0);
        }
    }
}
