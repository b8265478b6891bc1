//! The solver's forward pass over the bones its chains move, prepared once per set-up.

use super::plan::{ChainTurn, NEAR_LOCK, Placement, Plan};
use super::state::IkSolver;
use crate::kinematics::Skeleton;
use crate::kinematics::forward::FkStep;
use crate::kinematics::forward::{BoneWorld, bone_world, bone_world_cached};
use crate::kinematics::ik::chain::ChainDof;
use crate::kinematics::rotation::sin_cos_near_cached;
use glam::DVec3;

impl IkSolver {
    /// Prepares [`IkSolver::fk`] for `fk_bones` (after `group_of` and `dofs`).
    pub(super) fn prepare_fk(&mut self, skeleton: &Skeleton) {
        self.plan.placements.clear();
        self.plan.chain_turns.clear();
        let plan = skeleton.fk_plan();
        for &bone in &self.plan.fk_bones {
            let first = self.plan.group_of[bone];
            let placement = match plan.step(bone) {
                _ if first == u32::MAX => Placement::Cached(bone),
                FkStep::Turns(turns) => {
                    let start = self.plan.chain_turns.len();
                    for t in plan.turns(turns) {
                        // (Rotations only: a channel is its rotation's place among the bone's.)
                        let dof = first as usize + t.channel;
                        let sign = if self.plan.dofs[dof].reversed { -1.0 } else { 1.0 };
                        self.plan.chain_turns.push(ChainTurn { turn: *t, dof, sign });
                    }
                    Placement::Turns { turns: *turns, range: (start, self.plan.chain_turns.len()) }
                }
                FkStep::General => Placement::General { bone, first: first as usize },
            };
            self.plan.placements.push(placement);
        }
    }

    /// FK of the moving bones; chain bones also get their dof axes and joints, and each
    /// chain dof's value with its `sin_cos_near` (see [`IkSolver::chain_sin_cos`]), kept from
    /// the pass before while the value matches.
    pub(super) fn fk(&mut self, skeleton: &Skeleton, pose: &[f64]) {
        self.trig.fit(pose.len());
        let Self { plan, world, trig, chain_trig, axes, joints, .. } = self;
        let Plan { placements, chain_turns, dofs, balls, .. } = plan;
        for placement in placements.iter() {
            match placement {
                Placement::Cached(i) => world[*i] = bone_world_cached(skeleton, pose, *i, world, trig),
                Placement::General { bone, first } => {
                    world[*bone] = general_step(skeleton, pose, *bone, *first, world, dofs, axes, joints, chain_trig);
                }
                Placement::Turns { turns, range } => {
                    world[turns.bone] = turns.place(
                        &chain_turns[range.0..range.1],
                        pose,
                        world,
                        &mut |t, v| sin_cos_near_cached(&mut chain_trig[t.dof], v),
                        &mut |t, a, p| {
                            axes[t.dof] = a * t.sign;
                            joints[t.dof] = p;
                        },
                    );
                }
            }
        }
        // Near the singularity a ball joint turns by `M·exp(δ)`: about its own frame's axes,
        // `W`'s columns. (The pass has just taken `ry`'s cosine.)
        for b in balls.iter_mut() {
            b.near_lock = chain_trig[b.first + 1].1.1.abs() < NEAR_LOCK;
            if b.near_lock {
                let w = &world[b.bone];
                for i in 0..3 {
                    axes[b.first + i] = w.rotation.col(i);
                    joints[b.first + i] = w.start;
                }
            }
        }
    }
}

/// Chain bone `bone`'s placement by [`bone_world`], whose rotation dofs are the solver's
/// from `first` on: their world axes (turned by `reversed`) and joints into `axes` and
/// `joints`, their values with `sin_cos_near` into `trig`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn general_step(
    skeleton: &Skeleton,
    pose: &[f64],
    bone: usize,
    first: usize,
    world: &[BoneWorld],
    dofs: &[ChainDof],
    axes: &mut [DVec3],
    joints: &mut [DVec3],
    trig: &mut [(f64, (f64, f64))],
) -> BoneWorld {
    // The rotation being placed: `axis` names it just before `sincos` is asked.
    let j = std::cell::Cell::new(0);
    bone_world(
        skeleton,
        pose,
        bone,
        world,
        &mut |_, v| sin_cos_near_cached(&mut trig[first + j.get()], v),
        &mut |r, a, p| {
            j.set(r);
            let sign = if dofs[first + r].reversed { -1.0 } else { 1.0 };
            axes[first + r] = a * sign;
            joints[first + r] = p;
        },
    )
}
