//! The layout of a body's goals and dofs over the solver's buffers, laid out once per body,
//! and the checks of a problem before its solve.

use super::state::{BodySolver, LEVELS};
use crate::kinematics::forward::BoneWorld;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::body::{Body, Task};
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::{COORDINATE_LIMIT, Skeleton};
use glam::DVec3;

impl BodySolver {
    /// Lays out the solver's buffers for `body` (with `obstacles` or without): each pose
    /// index's column, each bone's, the bones the iterations place and those the dofs move.
    pub(super) fn lay_out(&mut self, skeleton: &Skeleton, body: &Body, dofs: usize, obstacles: bool) {
        let n = body.dofs.len();
        self.column.clear();
        self.column.resize(dofs, u32::MAX);
        for (k, d) in body.dofs.iter().enumerate() {
            self.column[d.index] = k as u32;
        }
        self.axes.resize(n, DVec3::ZERO);
        self.joints.resize(n, DVec3::ZERO);
        let goals = body.goals.len();
        self.errors.resize(goals, 0.0);
        self.err.resize(goals, DVec3::ZERO);
        self.jac.clear();
        self.jac.resize(goals * n, DVec3::ZERO);
        self.world.resize(skeleton.bones().len(), BoneWorld::default());
        self.trig.fit(dofs);
        self.bone_columns.clear();
        for bone in skeleton.bones() {
            let mut cols = [u32::MAX; 8];
            let mut r = 0;
            for (k, c) in bone.dofs.iter().enumerate() {
                if c.rotation_axis().is_some() && r < cols.len() {
                    cols[r] = self.column[bone.dof_offset + k];
                    r += 1;
                }
            }
            let mine = (bone.dof_offset..bone.dof_offset + bone.dofs.len()).any(|i| self.column[i] != u32::MAX);
            self.bone_columns.push(mine.then_some(cols));
        }
        // The bones the goals (and obstacles) read: the passes of the iterations place only
        // these, and the last pass every bone.
        self.needed.clear();
        self.needed.resize(skeleton.bones().len(), obstacles);
        for (g, goal) in body.goals.iter().enumerate() {
            let mut b = body.limb_ends[g].unwrap_or(goal.bone);
            loop {
                self.needed[b] = true;
                match skeleton.bones()[b].parent {
                    Some(p) => b = p,
                    None => break,
                }
            }
        }
        self.moved.clear();
        for (b, _) in skeleton.bones().iter().enumerate() {
            if body.dofs.iter().any(|d| skeleton.is_ancestor_or_self(d.bone, b)) {
                self.moved.push(b);
            }
        }
    }

    pub(super) fn validate(
        &self,
        skeleton: &Skeleton,
        body: &Body,
        pose: &[f64],
        preferred: Option<&[f64]>,
        obstacles: &[Obstacle],
    ) -> Result<(), IkError> {
        if body.skeleton != skeleton.uid() || pose.len() != skeleton.dof_count() {
            return Err(IkError::BadProblem("the body or pose does not belong to this skeleton"));
        }
        if pose.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinitePose);
        }
        if let Some(p) = preferred
            && (p.len() != pose.len() || p.iter().any(|v| !v.is_finite()))
        {
            return Err(IkError::BadProblem("the preferred pose does not match the pose"));
        }
        for g in &body.goals {
            let point_ok = g.task.point().is_none_or(|p| p.is_finite() && p.abs().max_element() <= COORDINATE_LIMIT);
            let task_ok = match g.task {
                Task::Orientation(q) => q.is_finite() && q.length_squared() > 1e-12,
                Task::Aim { axis, .. } => axis.is_finite() && axis.length_squared() > 1e-24,
                _ => true,
            };
            if !(point_ok && task_ok && g.weight.is_finite() && g.weight >= 0.0) {
                return Err(IkError::NonFiniteTarget);
            }
        }
        if let Some(i) = obstacles.iter().position(|o| !o.is_valid()) {
            return Err(IkError::InvalidObstacle(i));
        }
        Ok(())
    }

    /// Which dofs may move for each goal's rows, in [`BodySolver::lay_out_ranks`]'s row order
    /// (`served`), and whether each level has a row some moving dof does not serve
    /// (`masked`): a dof another goal brought in moves its bone (its row has the column) but
    /// takes no part in its own step. Once per solve: it depends on the body alone.
    pub(super) fn lay_out_service(&mut self, body: &Body) {
        let n = body.dofs.len();
        self.served.clear();
        self.masked.clear();
        for level in 0..LEVELS {
            self.masked.push(false);
            for (g, _) in body.goals.iter().enumerate().filter(|(_, g)| g.task.level() == level) {
                for _ in 0..3 {
                    self.served.extend((0..n).map(|k| body.serves(g, k)));
                }
                self.masked[level] |= (0..n).any(|k| body.moves(g, k) && !body.serves(g, k));
            }
        }
    }
}
