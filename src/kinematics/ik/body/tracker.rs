//! A body solved frame after frame: warm start, pull towards the animation, blend.

use super::Body;
use super::solver::{BodySolver, BodyStatus};
use crate::kinematics::Skeleton;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{IkSettings, IkStatus};

/// One [`Body`] followed across frames, as a game solves it. Each [`BodyTracker::solve`]
/// starts from the last solution, moved along by the animation's own change of each dof
/// since then; pulls what the goals leave free towards this frame's animation; and blends
/// the answer into the pose by `weight` (0 = the pose as it came, 1 = the solve).
#[derive(Debug, Clone, Default)]
pub struct BodyTracker {
    /// The last solution of each body dof, and the animated value it was solved from.
    warm: Vec<f64>,
    warm_from: Vec<f64>,
    /// The skeleton's uid and the pose index of each of those dofs: a warm start carries
    /// only to the same dofs of the same skeleton.
    warm_for: (u64, Vec<usize>),
    /// This frame's animated pose, the solve's preferred one.
    animated: Vec<f64>,
    errors: Vec<f64>,
    status: Option<BodyStatus>,
    solves: u64,
}

impl BodyTracker {
    /// A tracker with nothing solved yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the last solution: the next solve starts afresh from the pose it is given.
    pub fn reset(&mut self) {
        self.warm.clear();
    }

    /// The outcome of the last solve, if one ran.
    pub fn status(&self) -> Option<BodyStatus> {
        self.status
    }

    /// Each goal's error after the last solve (see [`BodySolver::goal_errors`]).
    pub fn goal_errors(&self) -> &[f64] {
        &self.errors
    }

    /// How many solves ran.
    pub fn solve_count(&self) -> u64 {
        self.solves
    }

    /// Solves `body` in `pose`, which holds this frame's animated pose and gets the blended
    /// answer. The warm start carries over only to the same dofs of the same skeleton (else
    /// the solve starts afresh). The status and goal errors are the solve's, before the
    /// blend.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        solver: &mut BodySolver,
        skeleton: &Skeleton,
        body: &Body,
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
        weight: f64,
    ) -> Result<BodyStatus, IkError> {
        if !(0.0..=1.0).contains(&weight) {
            self.reset();
            self.status = Some(BodyStatus { status: IkStatus::INVALID, slip: f64::NAN });
            return Err(IkError::BadProblem("the weight is not a number in [0, 1]"));
        }
        self.animated.clear();
        self.animated.extend_from_slice(pose);
        let carry = self.warm.len() == body.dofs.len()
            && self.warm_for.0 == skeleton.uid()
            && self.warm_for.1.iter().copied().eq(body.dofs.iter().map(|d| d.index));
        self.warm_from.resize(body.dofs.len(), 0.0);
        for (k, d) in body.dofs.iter().enumerate() {
            if carry && d.index < pose.len() {
                pose[d.index] = self.warm[k] + (pose[d.index] - self.warm_from[k]);
            }
        }
        self.solves += 1;
        // (A warm start is near its goals already: the limbs' closed form is for a cold one.)
        let settings = &IkSettings { closed_form_limbs: settings.closed_form_limbs && !carry, ..*settings };
        let solved = solver.solve(skeleton, body, pose, Some(&self.animated), obstacles, settings);
        let status = match solved {
            Ok(s) => s,
            Err(e) => {
                pose.copy_from_slice(&self.animated);
                self.reset();
                self.errors.clear();
                self.status = Some(BodyStatus { status: IkStatus::INVALID, slip: f64::NAN });
                return Err(e);
            }
        };
        self.warm.clear();
        self.warm.extend(body.dofs.iter().map(|d| pose[d.index]));
        self.warm_for.0 = skeleton.uid();
        self.warm_for.1.clear();
        self.warm_for.1.extend(body.dofs.iter().map(|d| d.index));
        self.warm_from.clear();
        self.warm_from.extend(body.dofs.iter().map(|d| self.animated[d.index]));
        if weight != 1.0 {
            for d in &body.dofs {
                let a = self.animated[d.index];
                pose[d.index] = a + (pose[d.index] - a) * weight;
            }
        }
        self.errors.clear();
        self.errors.extend_from_slice(solver.goal_errors());
        self.status = Some(status);
        Ok(status)
    }
}
