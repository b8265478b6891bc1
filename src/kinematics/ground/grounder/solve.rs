//! The legs' solve each frame: in closed form or as one body, raising a sole that dips
//! below the ground.

use super::{GroundSettings, Grounder};
use crate::kinematics::ground::GroundQuery;
use crate::kinematics::ik::{BodyStatus, IkError, IkStatus, StopReason, Task};
use crate::kinematics::{Skeleton, forward_kinematics};
use glam::DVec3;

/// Solves again, after the first, that raise a foot whose sole dips below the ground.
const RAISES: usize = 2;

impl Grounder {
    /// Solves the legs over the placed pose (in closed form where every leg has one, and
    /// `settings.ik.closed_form_limbs`; else as one body), and sets each foot's slip. A
    /// foot held short of its tilt by its limits may dip a point below the ground: its ball
    /// is raised by as much and the legs solved again, at most [`RAISES`] times.
    pub(super) fn solve_legs(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Result<BodyStatus, IkError> {
        if settings.ik.closed_form_limbs && self.closed.is_some() {
            self.pins.clear();
            self.pins.extend(self.feet.iter().map(|f| f.target));
            if let Some(status) = self.solve_closed(skeleton, pose, ground, settings) {
                // (The body's warm start would be from the last frame it solved, however
                // long ago: the next fallback starts afresh.)
                self.tracker.reset();
                return Ok(status);
            }
            // The body starts afresh: the pins as they were set, not as a raise left them.
            for (i, &pin) in self.pins.iter().enumerate() {
                self.feet[i].target = pin;
                self.body.set_task(2 * i, Task::Pin(pin));
            }
        }
        pose.copy_from_slice(&self.placed);
        let mut status = self.tracker.solve(&mut self.solver, skeleton, &self.body, pose, &[], &settings.ik, 1.0)?;
        for _ in 0..RAISES {
            forward_kinematics(skeleton, pose, &mut self.world);
            if !self.raise_dipped(ground, settings) {
                break;
            }
            status = self.solver.solve(skeleton, &self.body, pose, Some(&self.placed), &[], &settings.ik)?;
        }
        for (foot, e) in self.feet.iter_mut().zip(self.solver.goal_errors().iter().step_by(2)) {
            foot.slip = *e;
        }
        Ok(status)
    }

    /// The legs in closed form, each to its pin and foot turn, then raised as
    /// [`Grounder::solve_legs`] raises them; `None` where a leg has no closed form or cannot
    /// reach (`pose` then holds a partial solve).
    pub(super) fn solve_closed(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Option<BodyStatus> {
        let legs = self.closed.as_ref()?.len();
        let ik = &settings.ik;
        let mut worst = (0.0f64, 0.0f64);
        for pass in 0..=RAISES {
            // (Each leg's solve left its bones placed in `world`.)
            if pass > 0 && !self.raise_dipped(ground, settings) {
                break;
            }
            worst = (0.0, 0.0);
            for i in 0..legs {
                let leg = self.closed.as_ref()?[i];
                let goals = self.body.goals();
                let (Task::Pin(ball), Task::Orientation(turn)) = (goals[2 * i].task, goals[2 * i + 1].task) else {
                    return None;
                };
                let miss = leg.solve(skeleton, pose, ball, turn, ik, &mut self.world)?;
                self.feet[i].slip = miss.slip;
                worst = (worst.0.max(miss.slip), worst.1.max(miss.turn));
            }
        }
        let error = worst.0.max(worst.1);
        let converged = error <= ik.tolerance;
        let reason = if converged { StopReason::Converged } else { StopReason::Stalled };
        Some(BodyStatus { status: IkStatus { converged, reason, error, ..IkStatus::default() }, slip: worst.0 })
    }

    /// Raises the pin of each foot whose sole, as the legs are placed in `world`, dips below
    /// the ground (a planted or landing sole below the animation's clearance, one high in its
    /// swing into the ground) by the dip; whether any was raised.
    pub(super) fn raise_dipped(&mut self, ground: &impl GroundQuery, settings: &GroundSettings) -> bool {
        let mut raised = false;
        for i in 0..self.legs.len() {
            let sole = self.legs[i].sole(&self.world);
            let foot = &mut self.feet[i];
            let mut dip = 0.0f64;
            let low = settings.is_low(foot.clearance[1], self.lengths[i]);
            for (p, c) in sole.iter().zip(foot.clearance) {
                if let Some(h) = ground.ground(*p) {
                    let keep = if low { c.max(0.0) } else { 0.0 };
                    dip = dip.max((keep - h.clearance(*p)) / h.normal.y.max(0.1));
                }
            }
            if let Task::Pin(ball) = self.body.goals()[2 * i].task
                && dip > settings.ik.tolerance
            {
                foot.target = ball + DVec3::Y * dip;
                self.body.set_task(2 * i, Task::Pin(foot.target));
                raised = true;
            }
        }
        raised
    }
}
