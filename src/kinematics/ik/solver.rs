//! The Jacobian solve loop: SVD pseudo-inverse, DLS, SDLS and transpose.

use super::IkError;
use super::chain::Chain;
use super::obstacle::Obstacle;
use super::settings::{IkSettings, IkStatus, Target};
use crate::kinematics::Skeleton;
use crate::kinematics::forward::BoneWorld;
use crate::kinematics::rotation::sin_cos_near;

mod avoid;
mod chain_fk;
mod closed;
mod held;
mod iterate;
mod line_search;
mod measure;
mod plan;
mod prepare;
mod reach;
mod restart;
mod single;
mod state;
#[cfg(test)]
mod tests;
mod trunk;

pub use state::IkSolver;
pub(crate) use state::Preferred;

impl IkSolver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Each chain dof's value in the last forward pass (after a solve, the solved pose's),
    /// with the `sin_cos_near` of it, in the order of the solver's dofs (one chain's: its
    /// own order).
    pub(crate) fn chain_sin_cos(&self) -> &[(f64, (f64, f64))] {
        &self.chain_trig
    }

    /// Offers `known` (values with their `sin_cos_near`, as [`IkSolver::chain_sin_cos`]
    /// gives them; nothing else may be offered) to the next solve's forward passes, which
    /// take an entry while its dof's value matches it bit for bit. Entries past the last
    /// set-up's dof count are dropped: a seed only speeds a solve up.
    pub(crate) fn seed_chain_sin_cos(&mut self, known: &[(f64, (f64, f64))]) {
        debug_assert!(known.iter().all(|&(v, sc)| v.is_nan() || sc == sin_cos_near(v)), "a seed of other sines");
        for (e, k) in self.chain_trig.iter_mut().zip(known) {
            *e = *k;
        }
    }

    /// Whether the last solve reached its goal but another solve from its answer would
    /// bring the pose closer to the preferred one: it converged by moving (with the
    /// stiffness perhaps relaxed), or its polish step still moved a dof by more than
    /// [`SETTLED_STEP`](state::SETTLED_STEP).
    pub(crate) fn unsettled(&self) -> bool {
        self.unsettled
    }

    /// World placement of the chain's bones and their ancestors after the last solve
    /// (within about 1e-12 of [`forward_kinematics`](crate::kinematics::forward_kinematics)
    /// of the pose: sines within 2 ulps of libm's, and the arm's swivel applied as one turn);
    /// other bones hold what earlier solves left.
    pub fn world(&self) -> &[BoneWorld] {
        &self.world
    }

    /// Moves `chain`'s end towards `target`, changing only the chain's dofs in `pose`
    /// (and, for a chain through a common ancestor, the root's).
    ///
    /// With [`IkSettings::pull`] above 0, the redundant dofs are pulled back towards the
    /// pose the solve started from; [`IkSolver::solve_towards`] names another pose.
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        self.solve_chain(skeleton, chain, target, pose, Preferred::Start, obstacles, settings, None)
    }

    /// [`IkSolver::solve`] starting from `pose` (a warm start, say) while the redundant dofs
    /// are pulled towards `preferred` (this frame's animation, say), a whole pose.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_towards(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        preferred: &[f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        self.solve_chain(skeleton, chain, target, pose, Preferred::Pose(preferred), obstacles, settings, None)
    }

    /// Solves several chains at once in one stacked Jacobian: `targets[i]` is for
    /// `chains[i].end`. Chains through a common ancestor cannot be stacked.
    pub fn solve_stacked(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        self.solve_inner(skeleton, chains, targets, pose, Preferred::Start, obstacles, settings)
    }
}

/// Random valid ASF/AMC files of the project's own, for the tests below.
#[cfg(test)]
#[path = "../../../tests/support/random_acclaim.rs"]
mod random_acclaim;

/// Random glTF hierarchies of the project's own, for the tests below.
#[cfg(all(test, feature = "gltf"))]
#[path = "../../../tests/support/random_gltf.rs"]
mod random_gltf;
