//! The ranked solve of a [`Body`]: one stacked, damped least-squares step per rank, each in
//! what the ranks above leave free, with limits, cones, stiffness, a pull towards a
//! preferred pose and obstacles over every dof.

use super::{Body, Task};
use crate::kinematics::Skeleton;
use crate::kinematics::forward::BoneWorld;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::limb::SwivelAim;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::ArmSwivel;
use crate::kinematics::ik::settings::{IkMethod, IkSettings, IkStatus, StopReason};
use crate::kinematics::ik::swivel::LimbKind;

mod clamping;
mod layout;
mod measure;
mod pull;
mod ranks;
mod state;

pub use state::BodySolver;
use state::{LEVELS, Measure};

// The fraction of the hard goals' error that, left by an accepted step, halves the
// stiffness is the chains'.
use super::super::RELAX_BELOW;

/// Fractions of a step the line search tries, halving from 1.
const LINE_SEARCH_TRIES: u32 = 10;

/// A step that lowers the aims' and poles' merit by less than this (radians) counts towards
/// their stall once the hard goals are met; two such steps end the solve.
const SOFT_PROGRESS: f64 = 1e-4;

/// How much more a pin's slip counts than a hand's miss in the line search.
const PIN_WEIGHT: f64 = 10.0;

/// Steps a solve that ends short of its goals may take to put slipped pins back.
const REPAIR_ITERATIONS: u32 = 10;

/// How far a solve got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyStatus {
    /// The solve's outcome: `converged` once every pin, position and orientation goal is
    /// within tolerance; `error` is the largest of their errors.
    pub status: IkStatus,
    /// The largest distance of a pinned tip from its pin, or of a planted joint from where
    /// it is held.
    pub slip: f64,
}

impl BodySolver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Each goal's error after the last solve, in the body's goal order: a distance for
    /// positions and pins (a pin's slip), an angle for orientations, aims and poles (the
    /// pole's swing still to make).
    pub fn goal_errors(&self) -> &[f64] {
        &self.errors[..self.given.min(self.errors.len())]
    }

    /// World placement of every bone after the last solve.
    pub fn world(&self) -> &[BoneWorld] {
        &self.world
    }

    /// Moves `pose`'s body dofs so that its goals are met: the pins first, then the
    /// positions and orientations in what the pins leave free, then the aims and poles in
    /// what is left. With [`IkSettings::pull`] above 0, what is still free is pulled towards
    /// `preferred` (`pose` as given, if `None`). With [`IkSettings::closed_form_limbs`], a
    /// limb that serves a position goal alone starts in closed form.
    ///
    /// Each rank is stepped by damped least squares (the damping of
    /// [`IkMethod::DampedLeastSquares`], or its default for another method).
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        body: &Body,
        pose: &mut [f64],
        preferred: Option<&[f64]>,
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<BodyStatus, IkError> {
        settings.validate()?;
        self.validate(skeleton, body, pose, preferred, obstacles)?;
        let n = body.dofs.len();
        // The layout of the body's dofs over the skeleton, kept while one body is solved.
        let layout = (body.layout, !obstacles.is_empty());
        if self.laid_out != Some(layout) {
            self.lay_out(skeleton, body, pose.len(), layout.1);
            self.laid_out = Some(layout);
        }
        self.preferred.clear();
        self.preferred.extend(body.dofs.iter().map(|d| preferred.map_or(pose[d.index], |p| p[d.index])));
        for v in [&mut self.saved, &mut self.delta, &mut self.pull, &mut self.fixed_delta] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.fixed.clear();
        self.fixed.resize(n, false);
        self.lay_out_service(body);
        self.place_all = false;
        self.given = body.given;
        self.hold_plants(skeleton, body, preferred.unwrap_or(pose));
        let damping = match settings.method {
            IkMethod::DampedLeastSquares { damping, .. } => damping,
            _ => 0.01,
        };
        let lambda = damping * body.reach;
        let clamp_len = settings.target_clamp * body.reach;
        let margin = settings.obstacle_margin * body.reach;

        if settings.respect_limits {
            self.clamp(body, pose);
        }
        if settings.closed_form_limbs && obstacles.is_empty() {
            self.seed_limbs(skeleton, body, pose, settings);
        }
        self.fk(skeleton, pose);
        let mut now = self.evaluate(body);
        let mut clearance = self.clearance(skeleton, obstacles, margin);
        let mut status = IkStatus {
            min_clearance: clearance,
            start_clearance: clearance,
            reason: StopReason::IterationCap,
            ..IkStatus::default()
        };
        self.set_relax(body, 1.0);
        let pulling = settings.pull > 0.0;
        let (mut iteration, mut stalls, mut soft_stalls, mut polished) = (0, 0, 0, false);
        let mut first_scale = 1.0f64;
        let soft = body.goals.iter().any(|g| !g.task.is_hard());
        loop {
            let reached = now.worst <= settings.tolerance;
            if reached {
                status.converged = true;
                status.reason = StopReason::Converged;
                let soft_done = !soft || now.merit[2] <= settings.tolerance || soft_stalls >= 2;
                // A solve that starts at its goals (a tracked frame) takes one step towards
                // the preferred pose.
                let polish = pulling && iteration == 0 && !polished;
                if (soft_done && !polish) || iteration >= settings.max_iterations {
                    break;
                }
            } else if iteration >= settings.max_iterations {
                status.reason = StopReason::IterationCap;
                break;
            }
            iteration += 1;
            let polishing = reached && pulling && !polished && iteration == 1;
            polished |= polishing;
            self.saved.iter_mut().zip(&body.dofs).for_each(|(s, d)| *s = pose[d.index]);
            self.jacobian(skeleton, body);
            let gap = self.preference_gap(pose);
            self.set_pull(pose, if pulling { settings.pull } else { 0.0 }, polishing);
            self.step(body, settings, lambda, clamp_len, LEVELS - 1);
            // The line search starts from twice the fraction last accepted (a full step at
            // most): where the linear model misleads, it goes on misleading.
            let mut scale = first_scale;
            let mut accepted = false;
            for _ in 0..LINE_SEARCH_TRIES {
                let next = self.trial(skeleton, body, pose, scale, settings.respect_limits);
                let c = self.clearance(skeleton, obstacles, margin);
                let clear = c >= clearance.min(0.0);
                let better = if polishing {
                    next.worst <= settings.tolerance && self.preference_gap(pose) < gap
                } else {
                    better(&now, &next, settings.tolerance, reached)
                };
                if better && clear && next.merit.iter().all(|m| m.is_finite()) {
                    let hard = |m: &Measure| ((PIN_WEIGHT * m.merit[0]).powi(2) + m.merit[1].powi(2)).sqrt();
                    let (before, after) = (hard(&now), hard(&next));
                    if !reached && !polishing {
                        stalls = if before - after < 0.1 * settings.tolerance { stalls + 1 } else { 0 };
                        if after > RELAX_BELOW * before && body.free.is_none() {
                            self.set_relax(body, 0.5 * self.relax);
                        }
                    }
                    if reached && !polishing {
                        soft_stalls = if now.merit[2] - next.merit[2] < SOFT_PROGRESS { soft_stalls + 1 } else { 0 };
                    }
                    now = next;
                    clearance = c;
                    status.min_clearance = status.min_clearance.min(c);
                    first_scale = (2.0 * scale).min(1.0);
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                now = self.restore(skeleton, body, pose);
                if polishing {
                    continue;
                }
                if !reached {
                    status.reason = StopReason::Stalled;
                }
                break;
            }
            if stalls >= settings.stall_iterations {
                status.reason = StopReason::Stalled;
                break;
            }
        }
        if !status.converged || now.worst > settings.tolerance {
            let obstacles = (obstacles, margin);
            now = self.repair_pins(skeleton, body, pose, settings, (lambda, clamp_len), obstacles, now);
        }
        self.place_all = true;
        self.fk(skeleton, pose);
        status.iterations = iteration;
        status.error = now.worst;
        status.converged = now.worst <= settings.tolerance;
        if status.converged {
            status.reason = StopReason::Converged;
        }
        Ok(BodyStatus { status, slip: self.slip(body) })
    }

    /// The largest error of a pin or plant that is on (of weight above 0), as last measured.
    fn slip(&self, body: &Body) -> f64 {
        let pins = body.goals.iter().zip(&self.errors).filter(|(g, _)| g.task.level() == 0 && g.weight != 0.0);
        pins.fold(0.0f64, |m, (_, e)| m.max(*e))
    }

    /// Where each plant's joint is held: where `pose` (the preferred pose, else the start)
    /// puts it from the plant's tip, carried to the plant's point. (A bone of no length, a
    /// glTF rig's foot, holds its first child's joint instead, which turns with it.)
    fn hold_plants(&mut self, skeleton: &Skeleton, body: &Body, pose: &[f64]) {
        for v in [&mut self.anchor_points, &mut self.anchor_local] {
            v.clear();
            v.resize(body.goals.len(), glam::DVec3::ZERO);
        }
        if body.goals.len() == body.given {
            return;
        }
        self.fk(skeleton, pose);
        for (g, plant) in body.anchors.iter().enumerate() {
            let Some(p) = *plant else { continue };
            let b = body.goals[g].bone;
            let w = self.world[b];
            let mut held = w.start;
            if (w.end - w.start).length_squared() <= 1e-24
                && let Some(&child) = skeleton.bones()[b].children.first()
            {
                crate::kinematics::forward::place_bone(skeleton, pose, &mut self.world, child);
                held = self.world[child].start;
            }
            let at = body.goals[p].task.point().unwrap_or(w.end);
            self.anchor_points[g] = at + (held - w.end);
            self.anchor_local[g] = w.rotation.transpose() * (held - w.end);
        }
    }

    /// Sets each limb that serves a position goal ([`Body::limbs`]) for it in closed form,
    /// from the pose's spine ([`LimbReach::reach`]), swung to the limb's pole goal or else
    /// as little as the reach needs. Skipped with obstacles (the iterations keep a clear
    /// start clear), and for a goal of weight 0, a limb with a locked dof, or a limb whose
    /// dofs serve another pin, position or orientation.
    fn seed_limbs(&mut self, skeleton: &Skeleton, body: &Body, pose: &mut [f64], settings: &IkSettings) {
        for seed in &body.limbs {
            let Task::Position(goal) = body.goals[seed.goal].task else { continue };
            let shared = |k: usize| {
                (0..body.goals.len()).any(|g| {
                    let hard = body.goals[g].task.is_hard() && (body.anchors[g].is_none() || body.holds(g));
                    g != seed.goal && hard && body.serves(g, k)
                })
            };
            if body.goals[seed.goal].weight == 0.0
                || seed.columns.iter().any(|&k| body.stiffness[k] >= 1.0 || shared(k))
            {
                continue;
            }
            // (An arm with no pole goal swings where people swing it, with the swivel model on.)
            let aim = match (seed.pole.map(|p| body.goals[p].task), settings.arm_swivel) {
                (Some(Task::Pole(at)), _) => Some(SwivelAim::Point(at)),
                (_, Some(ArmSwivel::Human(model))) if seed.reach.two.limb.kind == LimbKind::Arm => {
                    Some(SwivelAim::Human(model))
                }
                _ => None,
            };
            seed.reach.reach(skeleton, goal, pose, aim, settings.respect_limits, &mut self.seed_world);
        }
    }

    /// Steps on the pins alone while they have slipped (a solve that ends short of its goals
    /// may have dragged them): the pose is put back on its pins as far as they allow.
    #[allow(clippy::too_many_arguments)]
    fn repair_pins(
        &mut self,
        skeleton: &Skeleton,
        body: &Body,
        pose: &mut [f64],
        settings: &IkSettings,
        (lambda, clamp_len): (f64, f64),
        (obstacles, margin): (&[Obstacle], f64),
        mut now: Measure,
    ) -> Measure {
        self.pull.fill(0.0);
        let clearance = self.clearance(skeleton, obstacles, margin).min(0.0);
        for _ in 0..REPAIR_ITERATIONS {
            if self.slip(body) <= 0.5 * settings.tolerance {
                break;
            }
            self.saved.iter_mut().zip(&body.dofs).for_each(|(s, d)| *s = pose[d.index]);
            self.jacobian(skeleton, body);
            self.step(body, settings, lambda, clamp_len, 0);
            let mut scale = 1.0;
            let mut accepted = false;
            for _ in 0..LINE_SEARCH_TRIES {
                let next = self.trial(skeleton, body, pose, scale, settings.respect_limits);
                if next.merit[0] < now.merit[0] && self.clearance(skeleton, obstacles, margin) >= clearance {
                    now = next;
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                return self.restore(skeleton, body, pose);
            }
        }
        now
    }

    /// The pose `scale` of the way along the step from the saved one (clamped into the
    /// limits and cones with `respect_limits`), placed and measured.
    fn trial(
        &mut self,
        skeleton: &Skeleton,
        body: &Body,
        pose: &mut [f64],
        scale: f64,
        respect_limits: bool,
    ) -> Measure {
        for (k, d) in body.dofs.iter().enumerate() {
            pose[d.index] = self.saved[k] + scale * self.delta[k];
        }
        if respect_limits {
            self.clamp(body, pose);
        }
        self.fk(skeleton, pose);
        self.evaluate(body)
    }

    /// The saved pose put back (a step no fraction of which helped), placed and measured.
    fn restore(&mut self, skeleton: &Skeleton, body: &Body, pose: &mut [f64]) -> Measure {
        body.dofs.iter().zip(&self.saved).for_each(|(d, s)| pose[d.index] = *s);
        self.fk(skeleton, pose);
        self.evaluate(body)
    }
}

/// Whether `next` is better than `now`. Short of the hard goals: their merit, the pins'
/// counting [`PIN_WEIGHT`] times, falls (so a step may let the pins slip by its curvature,
/// which the next step's pin rank takes back), or holds within half the tolerance while
/// the aims' and poles' merit falls. At them: they stay met, and the aims and poles come
/// closer.
fn better(now: &Measure, next: &Measure, tolerance: f64, reached: bool) -> bool {
    let [p0, h0, s0] = now.merit;
    let [p1, h1, s1] = next.merit;
    if reached {
        return next.worst <= tolerance && s1 < s0;
    }
    let hard = |p: f64, h: f64| ((PIN_WEIGHT * p).powi(2) + h * h).sqrt();
    let (before, after) = (hard(p0, h0), hard(p1, h1));
    after < before || (after <= before.max(0.5 * tolerance) && s1 < s0)
}
