//! The ranked solve of a [`Body`]: one stacked, damped least-squares step per rank, each in
//! what the ranks above leave free, with limits, cones, stiffness, a pull towards a
//! preferred pose and obstacles over every dof.

use super::dense::{damped_solve, dot, extend_basis, project_out};
use super::{Body, Task};
use crate::kinematics::forward::{BoneWorld, FkStep, TrigCache, bone_world, bone_world_cached};
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::limb::SwivelAim;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{IkMethod, IkSettings, IkStatus, StopReason};
use crate::kinematics::{COORDINATE_LIMIT, Skeleton};
use glam::{DQuat, DVec3};

/// Ranks of a body: pins, then positions and orientations, then aims and poles.
const LEVELS: usize = 3;

// The pull's largest change of a dof per step is the chains' (radians, or reaches for the
// root's translation), and so is the fraction of the hard goals' error that, left by an
// accepted step, halves the stiffness.
use super::super::stiffness::freedom;
use super::super::{PULL_STEP, RELAX_BELOW};

/// Fractions of a step the line search tries, halving from 1.
const LINE_SEARCH_TRIES: u32 = 10;

/// A step that lowers the aims' and poles' merit by less than this (radians) counts towards
/// their stall once the hard goals are met; two such steps end the solve.
const SOFT_PROGRESS: f64 = 1e-4;

/// How much more a pin's slip counts than a hand's miss in the line search.
const PIN_WEIGHT: f64 = 10.0;

/// Steps a solve that ends short of its goals may take to put slipped pins back.
const REPAIR_ITERATIONS: u32 = 10;

/// Halvings that find where a step leaves a ball joint's cone.
const CONE_BISECTIONS: u32 = 8;

/// The pins' damping, as a fraction of the method's: they are held nearly exactly.
const PIN_DAMPING: f64 = 0.1;

/// How far a solve got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyStatus {
    /// The solve's outcome: `converged` once every pin, position and orientation goal is
    /// within tolerance; `error` is the largest of their errors.
    pub status: IkStatus,
    /// The largest distance of a pinned tip from its pin.
    pub slip: f64,
}

/// Reusable state of whole-body solves. Keep one per thread and call [`BodySolver::solve`].
#[derive(Debug, Default, Clone)]
pub struct BodySolver {
    world: Vec<BoneWorld>,
    /// Each pose index's column among the body's dofs (`u32::MAX` for none).
    column: Vec<u32>,
    axes: Vec<DVec3>,
    joints: Vec<DVec3>,
    /// Each goal's error (distance or angle, unweighted), see [`BodySolver::goal_errors`].
    errors: Vec<f64>,
    /// Each goal's weighted 3-vector error, and its Jacobian (3 rows per goal, unscaled).
    pub(super) err: Vec<DVec3>,
    pub(super) jac: Vec<DVec3>,
    /// Each dof's scale: `1 − stiffness·relax`, times the reach for a translation.
    scale: Vec<f64>,
    relax: f64,
    preferred: Vec<f64>,
    saved: Vec<f64>,
    delta: Vec<f64>,
    pull: Vec<f64>,
    fixed: Vec<bool>,
    fixed_delta: Vec<f64>,
    /// The fixed dofs' columns, listed for a pass of the clamping loop.
    fixed_cols: Vec<usize>,
    /// This step's scaled Jacobian and errors, rank by rank (see `lay_out_ranks`).
    scaled: Vec<f64>,
    scaled_err: Vec<f64>,
    ranks: Vec<usize>,
    tiny: f64,
    /// Whether each entry of `scaled` is a dof serving its goal, and whether each rank has a
    /// goal with a column that does not serve it (then solved over `solve_rows` into `step`).
    served: Vec<bool>,
    masked: Vec<bool>,
    solve_rows: Vec<f64>,
    step: Vec<f64>,
    /// The pins' rank's part of the last pass's step, and its rows' basis.
    pin_step: Vec<f64>,
    pin_basis: Vec<f64>,
    rows: Vec<f64>,
    rhs: Vec<f64>,
    w: Vec<f64>,
    basis: Vec<f64>,
    gram: Vec<f64>,
    scratch: Vec<f64>,
    moved: Vec<usize>,
    /// The bones the goals and obstacles read, and whether a pass places every bone.
    needed: Vec<bool>,
    place_all: bool,
    /// Each bone's rotation dofs' columns (`None`: a bone without body dofs).
    bone_columns: Vec<Option<[u32; 8]>>,
    trig: TrigCache,
    /// The body layout ([`Body`]'s own id) and obstacle presence the buffers are laid out for.
    laid_out: Option<(u64, bool)>,
    /// Scratch for the limbs' closed form.
    seed_world: Vec<BoneWorld>,
}

/// What [`BodySolver::evaluate`] measures: each rank's merit, and the hard goals' worst error.
#[derive(Debug, Clone, Copy)]
pub(super) struct Measure {
    merit: [f64; LEVELS],
    worst: f64,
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
        &self.errors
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
        let slip = body
            .goals
            .iter()
            .zip(&self.errors)
            .filter(|(g, _)| matches!(g.task, Task::Pin(_)))
            .fold(0.0f64, |m, (_, e)| m.max(*e));
        Ok(BodyStatus { status, slip })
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
                (0..body.goals.len()).any(|g| g != seed.goal && body.goals[g].task.is_hard() && body.serves(g, k))
            };
            if body.goals[seed.goal].weight == 0.0
                || seed.columns.iter().any(|&k| body.stiffness[k] >= 1.0 || shared(k))
            {
                continue;
            }
            let aim = match seed.pole.map(|p| body.goals[p].task) {
                Some(Task::Pole(at)) => Some(SwivelAim::Point(at)),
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
            let slip = body.goals.iter().zip(&self.errors).filter(|(g, _)| g.task.level() == 0).map(|(_, e)| *e);
            if slip.fold(0.0, f64::max) <= 0.5 * settings.tolerance {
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

    /// Lays out the solver's buffers for `body` (with `obstacles` or without): each pose
    /// index's column, each bone's, the bones the iterations place and those the dofs move.
    fn lay_out(&mut self, skeleton: &Skeleton, body: &Body, dofs: usize, obstacles: bool) {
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

    fn validate(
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

    /// Clamps the body's dofs into their limits and cones.
    fn clamp(&self, body: &Body, pose: &mut [f64]) {
        for (d, l) in body.dofs.iter().zip(&body.limits) {
            pose[d.index] = l.clamp(pose[d.index]);
        }
        for &(rx, cone) in &body.cones {
            cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
    }

    /// FK of every bone, with each rotation dof's world axis and joint.
    pub(super) fn fk(&mut self, skeleton: &Skeleton, pose: &[f64]) {
        let Self { world, bone_columns, column, axes, joints, trig, needed, place_all, .. } = self;
        let plan = skeleton.fk_plan();
        for &i in skeleton.order() {
            if !*place_all && !needed[i] {
                continue;
            }
            let Some(cols) = bone_columns[i] else {
                world[i] = bone_world_cached(skeleton, pose, i, world, trig);
                continue;
            };
            world[i] = match plan.step(i) {
                // (The skeleton's plan of a bone of rotations only: its constants read once.)
                FkStep::Turns(turns) => {
                    turns.place(plan.turns(turns), pose, world, &mut |t, v| trig.sin_cos(t.index, v), &mut |t, a, p| {
                        let c = column[t.index];
                        if c != u32::MAX {
                            axes[c as usize] = a;
                            joints[c as usize] = p;
                        }
                    })
                }
                FkStep::General => {
                    // A translation dof moves the bone along its frame's axis (the root's: the
                    // world's).
                    let bone = &skeleton.bones()[i];
                    let frame = match bone.parent {
                        None => glam::DMat3::IDENTITY,
                        Some(p) if bone.plain_axis() => world[p].rotation,
                        Some(p) => world[p].rotation * bone.axis,
                    };
                    for (k, c) in bone.dofs.iter().enumerate() {
                        let col = column[bone.dof_offset + k];
                        if let Some(axis) = c.translation_axis().filter(|_| col != u32::MAX) {
                            axes[col as usize] = frame.col(axis);
                        }
                    }
                    bone_world(skeleton, pose, i, world, &mut |k, v| trig.sin_cos(k, v), &mut |j, a, p| {
                        if let Some(&c) = cols.get(j).filter(|c| **c != u32::MAX) {
                            axes[c as usize] = a;
                            joints[c as usize] = p;
                        }
                    })
                }
            };
        }
    }

    /// Each goal's error into `errors` and `err` (weighted), and the ranks' merits.
    pub(super) fn evaluate(&mut self, body: &Body) -> Measure {
        let mut merit = [0.0; LEVELS];
        let mut worst = 0.0f64;
        for (g, goal) in body.goals.iter().enumerate() {
            let w = self.world[goal.bone];
            let (vector, error) = match goal.task {
                Task::Position(p) | Task::Pin(p) => {
                    let d = p - w.end;
                    (d, d.length())
                }
                Task::Orientation(q) => {
                    let current = DQuat::from_mat3(&w.rotation);
                    let mut turn = q.normalize() * current.inverse();
                    if turn.w < 0.0 {
                        turn = -turn;
                    }
                    let v = turn.to_scaled_axis();
                    (v, v.length())
                }
                Task::Aim { axis, at } => {
                    let (a, d) = ((w.rotation * axis).normalize(), (at - w.start).normalize_or_zero());
                    let v = aim_turn(a, d);
                    (v, v.length())
                }
                Task::Pole(at) => {
                    let (v, angle) = self.pole_error(self.limb(body, g), at);
                    (v, angle.abs())
                }
            };
            self.err[g] = vector * goal.weight;
            self.errors[g] = error;
            merit[goal.task.level()] += self.err[g].length_squared();
            if goal.task.is_hard() {
                worst = worst.max(error);
            }
        }
        Measure { merit: merit.map(f64::sqrt), worst }
    }

    /// A pole's error: the swing still to make, as an angle along the elbow's circle's
    /// tangent, and the signed angle.
    fn pole_error(&self, (shoulder, elbow, wrist): (DVec3, DVec3, DVec3), pole: DVec3) -> (DVec3, f64) {
        swing(shoulder, elbow, wrist, pole).map_or((DVec3::ZERO, 0.0), |(angle, tangent)| (tangent * angle, angle))
    }

    /// A pole's limb: the parent's joint, the bone's joint, and the bone's end (its tip, or
    /// its first child's joint for a bone of no length).
    fn limb(&self, body: &Body, goal: usize) -> (DVec3, DVec3, DVec3) {
        let g = &body.goals[goal];
        let w = self.world[g.bone];
        let end = body.limb_ends[goal].map_or(w.end, |c| self.world[c].start);
        (self.world[g.from].start, w.start, end)
    }

    /// The unscaled Jacobian, three rows per goal.
    pub(super) fn jacobian(&mut self, skeleton: &Skeleton, body: &Body) {
        let n = body.dofs.len();
        for (g, goal) in body.goals.iter().enumerate() {
            let w = self.world[goal.bone];
            let limb = self.limb(body, g);
            let cols = &mut self.jac[g * n..(g + 1) * n];
            for (k, (c, d)) in cols.iter_mut().zip(&body.dofs).enumerate() {
                *c = DVec3::ZERO;
                if !body.moves(g, k) {
                    continue;
                }
                let (a, j) = (self.axes[k], self.joints[k]);
                // (A translation's axis is its frame's, see `fk`.)
                let unit = d.translation.map(|_| a);
                // How dof k moves a point p rigid with the bone.
                let velocity = |p: DVec3| unit.unwrap_or_else(|| a.cross(p - j));
                *c = match goal.task {
                    Task::Position(_) | Task::Pin(_) => velocity(w.end),
                    Task::Orientation(_) => unit.map_or(a, |_| DVec3::ZERO),
                    Task::Aim { axis, at } => {
                        let big_a = (w.rotation * axis).normalize();
                        let to = at - w.start;
                        let dist = to.length().max(1e-9);
                        let dir = to / dist;
                        let turn = unit.map_or(a - a.dot(big_a) * big_a, |_| DVec3::ZERO);
                        turn + dir.cross(velocity(w.start)) / dist
                    }
                    Task::Pole(pole) => {
                        // The swing's rate, by a central difference of the limb's points turned
                        // (or moved) by the dof: the shoulder by the parent's ancestors, the
                        // elbow by the parent and above, the wrist by the bone and above.
                        let (shoulder, elbow, wrist) = limb;
                        if swing(shoulder, elbow, wrist, pole).is_none() {
                            continue;
                        }
                        let (parent, bone) = (goal.from, goal.bone);
                        let strictly_above = |x: usize| d.bone != x && skeleton.is_ancestor_or_self(d.bone, x);
                        let moved = match unit {
                            Some(_) => [true, true, true],
                            None => [strictly_above(parent), strictly_above(bone), true],
                        };
                        let h = 1e-5;
                        let angle_at = |t: f64| {
                            let q = DQuat::from_axis_angle(a, t);
                            let shift = |p: DVec3, m: bool| match (m, unit) {
                                (false, _) => p,
                                (true, Some(u)) => p + u * t,
                                (true, None) => j + q * (p - j),
                            };
                            let (s, e, w) = (shift(shoulder, moved[0]), shift(elbow, moved[1]), shift(wrist, moved[2]));
                            swing(s, e, w, pole).map_or(0.0, |s| s.0)
                        };
                        let Some((_, tangent)) = swing(shoulder, elbow, wrist, pole) else { continue };
                        -tangent * (angle_at(h) - angle_at(-h)) / (2.0 * h)
                    }
                };
            }
        }
    }

    /// Sets each dof's scale from its stiffness relaxed by `relax` (one of stiffness 1 stays
    /// locked).
    fn set_relax(&mut self, body: &Body, relax: f64) {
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
    fn preference_gap(&self, pose: &[f64]) -> f64 {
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
    fn set_pull(&mut self, pose: &[f64], pull: f64, each_dof: bool) {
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

    /// The ranked step into `delta`, with the clamping loop: a dof whose step would cross
    /// its limit moves to it, leaves every rank's Jacobian, and the step is solved again.
    fn step(&mut self, body: &Body, settings: &IkSettings, lambda: f64, clamp_len: f64, top: usize) {
        let n = body.dofs.len();
        self.fixed.fill(false);
        self.fixed_delta.fill(0.0);
        self.lay_out_ranks(body, clamp_len, top);
        let clamping = settings.respect_limits && settings.clamping_loop;
        let mut reuse_pins = false;
        for _ in 0..if clamping { n + 1 } else { 1 } {
            self.ranked_step(n, lambda, reuse_pins);
            if !clamping {
                break;
            }
            let Some(pins_touched) = self.fix_crossing(body) else { break };
            // Dofs the pins do not use leave the pins' rank as it was.
            reuse_pins = !pins_touched;
        }
        for k in 0..n {
            if self.fixed[k] {
                self.delta[k] = self.fixed_delta[k];
            }
        }
        // The largest step: `max_angle_step` radians, or that many reaches of translation.
        let largest = (0..n)
            .map(|k| self.delta[k].abs() / if body.dofs[k].translation.is_some() { body.reach } else { 1.0 })
            .fold(0.0f64, f64::max);
        if largest > settings.max_angle_step {
            let s = settings.max_angle_step / largest;
            self.delta.iter_mut().for_each(|d| *d *= s);
        }
        if self.delta.iter().any(|d| !d.is_finite()) {
            self.delta.fill(0.0);
        }
    }

    /// Fixes each free dof whose step crosses its limit at the limit, and each ball joint
    /// whose step leaves its cone at the cone's edge. `None` if none did, else whether any of
    /// them has a column in the pins' rank.
    fn fix_crossing(&mut self, body: &Body) -> Option<bool> {
        let n = body.dofs.len();
        let pin_rows = &self.scaled[..self.ranks[1].min(self.ranks[self.ranks.len() - 1]) * n];
        let mut any = None;
        for (k, l) in body.limits.iter().enumerate() {
            let (theta, d) = (self.saved[k], self.delta[k]);
            let v = theta + d;
            if !self.fixed[k] && ((v > l.max && d > 0.0) || (v < l.min && d < 0.0)) {
                self.fixed[k] = true;
                self.fixed_delta[k] = l.clamp(v) - theta;
                let touched = pin_rows.chunks_exact(n).any(|row| row[k] != 0.0);
                any = Some(any.unwrap_or(false) || touched);
            }
        }
        // A ball joint whose step leaves its cone moves along the step to the cone's edge and
        // is held there, its three dofs out of the Jacobian, as a dof at its limit.
        for &(rx, cone) in &body.cones {
            let k = self.column[rx] as usize;
            if self.fixed[k..k + 3].iter().any(|f| *f) {
                continue;
            }
            let inside = |t: f64| {
                let [x, y, z]: [f64; 3] = std::array::from_fn(|i| self.saved[k + i] + t * self.delta[k + i]);
                cone.contains(DQuat::from_euler(glam::EulerRot::ZYX, z, y, x))
            };
            if !inside(1.0) {
                // The last fraction of the step inside (bisection; 0 for a joint at the edge).
                let (mut lo, mut hi) = (0.0, 1.0);
                if inside(0.0) {
                    for _ in 0..CONE_BISECTIONS {
                        let mid = 0.5 * (lo + hi);
                        if inside(mid) { lo = mid } else { hi = mid }
                    }
                }
                for i in 0..3 {
                    self.fixed[k + i] = true;
                    self.fixed_delta[k + i] = lo * self.delta[k + i];
                }
                let touched = pin_rows.chunks_exact(n).any(|row| row[k..k + 3].iter().any(|c| *c != 0.0));
                any = Some(any.unwrap_or(false) || touched);
            }
        }
        any
    }

    /// Lays out this step's ranks for [`BodySolver::ranked_step`]: the scaled Jacobian
    /// `J̃ = J·W·S` of the goals up to rank `top`, rank by rank, three rows each, into
    /// `scaled`; their errors (position errors clamped, Buss) into `scaled_err`; where each
    /// rank starts into `ranks`; and the rank cut-off `tiny`.
    fn lay_out_ranks(&mut self, body: &Body, clamp_len: f64, top: usize) {
        let n = body.dofs.len();
        let Self { jac, err, scale, scaled, scaled_err, ranks, tiny, .. } = self;
        scaled.clear();
        scaled_err.clear();
        ranks.clear();
        let mut largest = 0.0f64;
        for level in 0..=top.min(LEVELS - 1) {
            ranks.push(scaled_err.len());
            for (g, goal) in body.goals.iter().enumerate().filter(|(_, g)| g.task.level() == level) {
                let cols = &jac[g * n..(g + 1) * n];
                let mut e = err[g];
                if matches!(goal.task, Task::Position(_) | Task::Pin(_)) && e.length() > clamp_len * goal.weight {
                    e *= clamp_len * goal.weight / e.length();
                }
                let start = scaled.len();
                scaled.resize(start + 3 * n, 0.0);
                let (x, rest) = scaled[start..].split_at_mut(n);
                let (y, z) = rest.split_at_mut(n);
                for k in 0..n {
                    let v = cols[k] * (goal.weight * scale[k]);
                    largest = largest.max(v.abs().max_element());
                    (x[k], y[k], z[k]) = (v.x, v.y, v.z);
                }
                scaled_err.extend_from_slice(&e.to_array());
            }
        }
        ranks.push(scaled_err.len());
        *tiny = 1e-9 * largest.max(1e-300);
    }

    /// Which dofs may move for each goal's rows, in [`BodySolver::lay_out_ranks`]'s row order
    /// (`served`), and whether each level has a row some moving dof does not serve
    /// (`masked`): a dof another goal brought in moves its bone (its row has the column) but
    /// takes no part in its own step. Once per solve: it depends on the body alone.
    fn lay_out_service(&mut self, body: &Body) {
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

    /// One ranked step for the free dofs, in coordinates scaled by `scale`: from the pull
    /// `z`, each rank adds the damped least-squares step for what is left of its error, in
    /// the directions the ranks above leave free: `δ += Aᵀ(AAᵀ + λ²I)⁻¹(e − J̃δ)` with
    /// `A = J̃·N`, `N` projecting out the rows of the ranks above. Then `Δθ = S·δ`.
    ///
    /// With `reuse_pins`, the pins' rank is as the last pass left it (no dof fixed since has a
    /// column in it): its step and its rows' basis are taken from then.
    fn ranked_step(&mut self, n: usize, lambda: f64, reuse_pins: bool) {
        let Self {
            scaled,
            scaled_err,
            ranks,
            tiny,
            scale,
            fixed,
            fixed_delta,
            fixed_cols,
            pull,
            delta,
            rows,
            rhs,
            w,
            basis,
            gram,
            scratch,
            pin_step,
            pin_basis,
            served,
            masked,
            solve_rows,
            step,
            ..
        } = self;
        fixed_cols.clear();
        for k in 0..n {
            delta[k] = if fixed[k] { 0.0 } else { pull[k] };
            if fixed[k] {
                fixed_cols.push(k);
            }
        }
        basis.clear();
        let levels = ranks.len() - 1;
        let last = (0..levels).rev().find(|&l| ranks[l + 1] > ranks[l]).unwrap_or(0);
        let first = if reuse_pins && last > 0 && ranks[1] > ranks[0] {
            for ((d, p), f) in delta.iter_mut().zip(pin_step.iter()).zip(fixed.iter()) {
                *d += if *f { 0.0 } else { *p };
            }
            basis.extend_from_slice(pin_basis);
            1
        } else {
            0
        };
        for level in first..=last {
            let (from, to) = (ranks[level], ranks[level + 1]);
            let m = to - from;
            if m == 0 {
                continue;
            }
            rows.clear();
            rows.extend_from_slice(&scaled[from * n..to * n]);
            rhs.clear();
            rhs.extend_from_slice(&scaled_err[from..to]);
            for (row, r) in rows.chunks_exact_mut(n).zip(rhs.iter_mut()) {
                // What the fixed dofs do leaves the error; the rest is still to do.
                for &k in fixed_cols.iter() {
                    if scale[k] > 0.0 {
                        *r -= row[k] * fixed_delta[k] / scale[k];
                    }
                    row[k] = 0.0;
                }
                // (A fixed dof's `delta` is 0.)
                *r -= dot(row, delta);
                project_out(basis, n, row);
            }
            let l = if level == 0 { PIN_DAMPING * lambda } else { lambda };
            w.resize(m, 0.0);
            if masked[level] {
                // Only the dofs that serve each goal move for it: `A = J̃·N·S`, and the step
                // `N·Aᵀw` stays in what the ranks above leave free.
                solve_rows.clear();
                solve_rows.extend(rows.iter().zip(&served[from * n..to * n]).map(|(r, s)| if *s { *r } else { 0.0 }));
                if damped_solve(solve_rows, n, rhs, l * l, gram, w) {
                    step.clear();
                    step.resize(n, 0.0);
                    for (row, wi) in solve_rows.chunks_exact(n).zip(w.iter()) {
                        for (d, r) in step.iter_mut().zip(row) {
                            *d += r * wi;
                        }
                    }
                    project_out(basis, n, step);
                    for (d, st) in delta.iter_mut().zip(step.iter()) {
                        *d += st;
                    }
                }
            } else if damped_solve(rows, n, rhs, l * l, gram, w) {
                for (row, wi) in rows.chunks_exact(n).zip(w.iter()) {
                    for (d, r) in delta.iter_mut().zip(row) {
                        *d += r * wi;
                    }
                }
            }
            if level < last {
                extend_basis(basis, n, rows, *tiny, scratch);
            }
            if level == 0 && last > 0 {
                // Kept for a pass that reuses the pins' rank: its own part of the step.
                pin_step.clear();
                pin_step.extend(delta.iter().zip(pull.iter()).zip(fixed.iter()).map(
                    |((d, p), f)| {
                        if *f { *d } else { d - p }
                    },
                ));
                pin_basis.clone_from(basis);
            }
        }
        for (d, s) in delta.iter_mut().zip(scale.iter()) {
            *d *= s;
        }
    }

    /// The smallest signed clearance of the moving bones (and the joint offsets between
    /// them) to any obstacle, less `margin`; `inf` with none.
    fn clearance(&self, skeleton: &Skeleton, obstacles: &[Obstacle], margin: f64) -> f64 {
        let mut c = f64::INFINITY;
        if obstacles.is_empty() {
            return c;
        }
        for &b in &self.moved {
            let w = self.world[b];
            let mut segments = [(w.start, w.end), (w.start, w.start)];
            if let Some(p) = skeleton.bones()[b].parent {
                segments[1] = (self.world[p].end, w.start);
            }
            for (a, e) in segments {
                if a == e && segments[0].0 != segments[0].1 {
                    continue;
                }
                for o in obstacles {
                    c = c.min(o.segment_contact(a, e).distance - margin);
                }
            }
        }
        c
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

/// The signed angle that swings the elbow about the line from the shoulder to the wrist
/// towards the side of `pole`, and the unit tangent of the elbow's circle there; `None`
/// for a straight limb or a pole on its line.
fn swing(shoulder: DVec3, elbow: DVec3, wrist: DVec3, pole: DVec3) -> Option<(f64, DVec3)> {
    let u = (wrist - shoulder).try_normalize()?;
    let r = (elbow - shoulder) - (elbow - shoulder).dot(u) * u;
    let to = (pole - shoulder) - (pole - shoulder).dot(u) * u;
    if r.length() < 1e-9 || to.length() < 1e-9 {
        return None;
    }
    Some((u.dot(r.cross(to)).atan2(r.dot(to)), u.cross(r).normalize()))
}

/// The rotation vector that turns unit `a` onto unit `d` the short way (about any axis
/// across `a` when they are opposite; zero for a zero `d`).
fn aim_turn(a: DVec3, d: DVec3) -> DVec3 {
    if d == DVec3::ZERO {
        return DVec3::ZERO;
    }
    let cross = a.cross(d);
    let angle = cross.length().atan2(a.dot(d));
    match cross.try_normalize() {
        Some(axis) => axis * angle,
        None if angle > 1.0 => a.any_orthonormal_vector() * angle,
        None => DVec3::ZERO,
    }
}
