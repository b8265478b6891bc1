//! Set-up of a solve: the problem's checks, and the plan of dofs, limits, cones,
//! effectors and forward passes that consecutive solves of one chain reuse.

use super::plan::{Ball, Effector, PreparedKey};
use super::state::IkSolver;
use crate::kinematics::channel::AxisOrder;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::Target;
use crate::kinematics::{COORDINATE_LIMIT, Limit, Skeleton};
use glam::DVec3;

impl IkSolver {
    pub(super) fn validate(
        &self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        pose: &[f64],
        obstacles: &[Obstacle],
    ) -> Result<(), IkError> {
        if chains.len() != targets.len() || chains.is_empty() {
            return Err(IkError::BadProblem("need one target per chain"));
        }
        if chains.len() > 1 && chains.iter().any(|c| c.anchored) {
            return Err(IkError::BadProblem("chains through a common ancestor cannot be stacked"));
        }
        if chains.iter().any(|c| c.dofs.is_empty()) {
            return Err(IkError::NoDofs);
        }
        if chains.iter().any(|c| c.end >= skeleton.bones().len() || c.dofs.iter().any(|d| d.index >= pose.len())) {
            return Err(IkError::BadProblem("chain does not belong to this skeleton"));
        }
        if pose.len() != skeleton.dof_count() {
            return Err(IkError::BadProblem("pose does not belong to this skeleton"));
        }
        for t in targets {
            let q_ok = t.orientation.is_none_or(|q| q.is_finite() && q.length_squared() > 1e-12);
            if !t.position.is_finite()
                || t.position.abs().max_element() > COORDINATE_LIMIT
                || !q_ok
                || !t.weight.is_finite()
                || t.weight < 0.0
            {
                return Err(IkError::NonFiniteTarget);
            }
        }
        if pose.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinitePose);
        }
        if let Some(i) = obstacles.iter().position(|o| !o.is_valid()) {
            return Err(IkError::InvalidObstacle(i));
        }
        Ok(())
    }

    pub(super) fn prepare(&mut self, skeleton: &Skeleton, chains: &[Chain], targets: &[Target], with_obstacles: bool) {
        // Consecutive solves of one chain (a crowd, a chain every frame) reuse the set-up.
        let key = (chains.len() == 1).then(|| PreparedKey {
            skeleton: skeleton.uid(),
            start: chains[0].start,
            end: chains[0].end,
            dofs: chains[0].dofs.len(),
            with_obstacles,
            orientation: targets[0].orientation.is_some(),
        });
        if key.is_some() && key == self.plan.prepared {
            let t = targets[0];
            self.plan.effectors[0].target = Target { orientation: t.orientation.map(|q| q.normalize()), ..t };
            self.set_stiffness(chains);
            return;
        }
        self.plan.prepared = key;
        self.plan.dofs.clear();
        self.plan.effectors.clear();
        for (c, t) in chains.iter().zip(targets) {
            for d in &c.dofs {
                if chains.len() == 1 || !self.plan.dofs.iter().any(|x| x.index == d.index) {
                    self.plan.dofs.push(*d);
                }
            }
            let orientation = t.orientation.map(|q| q.normalize());
            self.plan.effectors.push(Effector { bone: c.end, target: Target { orientation, ..*t } });
        }
        // Group dofs by bone, each bone's in channel order (the Jacobian walks them so).
        if chains.len() > 1 {
            self.plan.dofs.sort_by_key(|d| (skeleton.bones()[d.bone].dof_offset, d.index));
        }
        self.set_stiffness(chains);

        self.plan.limits.clear();
        self.plan.limits.extend(self.plan.dofs.iter().map(|d| {
            let bone = &skeleton.bones()[d.bone];
            bone.limits[d.index - bone.dof_offset]
        }));
        self.plan.cones.clear();
        for &b in chains.iter().flat_map(|c| &c.bones) {
            let bone = &skeleton.bones()[b];
            if let (Some(cone), Some(k)) = (bone.cone, crate::kinematics::skeleton::ball_rotations(&bone.dofs)) {
                let rx = bone.dof_offset + k;
                let all = (rx..rx + 3).all(|i| self.plan.dofs.iter().any(|d| d.index == i));
                if all && !self.plan.cones.iter().any(|c| c.0 == rx) {
                    self.plan.cones.push((rx, cone));
                }
            }
        }
        // Ball joints without per-axis limits, their dofs consecutive and turned from the
        // near end, step as one rotation.
        self.plan.balls.clear();
        for (k, d) in self.plan.dofs.iter().enumerate() {
            let bone = &skeleton.bones()[d.bone];
            let Some(r) = crate::kinematics::skeleton::ball_rotations(&bone.dofs) else { continue };
            let rx = bone.dof_offset + r;
            let three = self.plan.dofs.get(k..k + 3).is_some_and(|t| {
                t.iter().enumerate().all(|(i, x)| x.index == rx + i && x.bone == d.bone && !x.reversed)
            });
            let free = self.plan.limits.get(k..k + 3).is_some_and(|l| l.iter().all(|l| *l == Limit::FREE));
            if bone.ball && bone.post().is_none() && d.index == rx && three && free {
                self.plan.balls.push(Ball { first: k, bone: d.bone, near_lock: false, turning: false });
            }
        }
        let anchored = chains[0].anchored;
        self.plan.root_order = None;
        if anchored {
            let rot: Vec<usize> = skeleton.bones()[0].dofs.iter().filter_map(|c| c.rotation_axis()).collect();
            self.plan.root_order = Some(AxisOrder([rot[0], rot[1], rot[2]]));
        }
        self.plan.fk_bones.clear();
        self.plan.moved.clear();
        self.plan.moved_offsets.clear();
        self.plan.init_bones.clear();
        self.plan.mark.clear();
        self.plan.mark.resize(skeleton.bones().len(), false);
        for c in chains {
            for &b in &c.bones {
                self.plan.mark[b] = true;
            }
        }
        for &q in skeleton.order() {
            let m = (anchored || with_obstacles) && self.plan.dofs.iter().any(|d| Chain::moves(skeleton, d, q));
            if anchored || self.plan.mark[q] || (with_obstacles && m) {
                self.plan.fk_bones.push(q);
            } else if chains.iter().any(|c| skeleton.is_ancestor_or_self(q, c.bones[c.bones.len() - 1])) {
                // Ancestors of the chain: computed once per solve.
                self.plan.init_bones.push(q);
            }
            if with_obstacles && m && skeleton.bones()[q].length > 0.0 {
                self.plan.moved.push(q);
            }
            let bone = &skeleton.bones()[q];
            let offset = bone.offset != DVec3::ZERO || bone.dofs.iter().any(|c| c.translation_axis().is_some());
            if let Some(p) = bone.parent.filter(|_| with_obstacles && offset)
                && self.plan.dofs.iter().any(|d| Chain::moves(skeleton, d, p))
            {
                self.plan.moved_offsets.push((p, q));
            }
        }
        self.plan.group_of.clear();
        self.plan.group_of.resize(skeleton.bones().len(), u32::MAX);
        for (k, d) in self.plan.dofs.iter().enumerate().rev() {
            self.plan.group_of[d.bone] = k as u32;
        }
        self.prepare_fk(skeleton);
        let n = self.plan.dofs.len();
        let blocks = self.plan.effectors.iter().map(|e| 1 + e.target.orientation.is_some() as usize).sum::<usize>();
        self.axes.resize(n, DVec3::ZERO);
        self.joints.resize(n, DVec3::ZERO);
        self.jac.resize(blocks * n, DVec3::ZERO);
        self.moves.clear();
        for e in &self.plan.effectors {
            self.moves.extend(self.plan.dofs.iter().map(|d| Chain::moves(skeleton, d, e.bone)));
        }
        self.err.resize(blocks, DVec3::ZERO);
        self.residual.resize(blocks, DVec3::ZERO);
        self.delta.resize(n, 0.0);
        self.pinned_delta.resize(n, 0.0);
        self.pinned.resize(n, false);
        self.chain_trig.resize(n, (f64::NAN, (f64::NAN, f64::NAN)));
        self.saved.resize(n, 0.0);
        self.jac_scaled.resize(blocks * n, DVec3::ZERO);
        self.pull.resize(n, 0.0);
        self.pull_task.resize(blocks, DVec3::ZERO);
    }

    /// Each of the solver's dofs' stiffness, from its chain's list, clamped to [0, 1]; a dof
    /// past the end of its chain's list has none. A trunk held (`hold_trunk`) is locked.
    pub(super) fn set_stiffness(&mut self, chains: &[Chain]) {
        let of = |c: &Chain, k: usize| c.stiffness.get(k).copied().unwrap_or(0.0).clamp(0.0, 1.0);
        self.stiffness.clear();
        if let [chain] = chains {
            // (One chain: the solver's dofs are the chain's, in its order.)
            let held = if self.holding_trunk { &self.held_mask[..] } else { &[] };
            self.stiffness
                .extend((0..chain.dofs.len()).map(|k| if held.get(k) == Some(&true) { 1.0 } else { of(chain, k) }));
            return;
        }
        self.stiffness.extend(self.plan.dofs.iter().map(|d| {
            let (c, k) = chains
                .iter()
                .find_map(|c| c.dofs.iter().position(|x| x.index == d.index).map(|k| (c, k)))
                .expect("every dof comes from a chain");
            of(c, k)
        }));
    }
}
