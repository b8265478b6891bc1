//! The Jacobian solve loop: SVD pseudo-inverse, DLS, SDLS and transpose.

use super::IkError;
use super::chain::Chain;
use super::limb::{HeldStart, SwivelAim, TwoBone};
use super::obstacle::{Contact, Obstacle};
use super::settings::{IkMethod, IkSettings, IkStatus, StopReason, Target};
use super::stiffness::{freedom, trunk_factor};
use super::swivel::{Limb, LimbKind};
use crate::kinematics::forward::{BoneWorld, TrigCache, bone_world_cached};
use crate::kinematics::rotation::{euler_angles, sin_cos_near};
use crate::kinematics::{Skeleton, euler_zyx_near};
use glam::{DMat3, DQuat, DVec3};

mod avoid;
mod chain_fk;
mod iterate;
mod prepare;
use super::step::{StepScratch, limit_step};
use prepare::Plan;
#[cfg(test)]
mod tests;

/// Seeds a stalled solve restarts from, while iterations are left: the neutral pose, then
/// poses spread over the limits.
const RESTARTS: usize = 8;

/// Iterations that must at least halve the merit short of the goal, or the solve stalls.
const CRAWL_SPAN: u32 = 15;

use super::RELAX_BELOW;

/// Iterations a solve that starts within tolerance (a frame of a tracked chain) spends
/// pulling towards the preferred pose.
const POLISH_ITERATIONS: u32 = 1;

/// A polish step that moves no dof by more than this (radians) leaves the pose settled.
const SETTLED_STEP: f64 = 1e-6;

/// Against a target out of reach, a step closing less than this fraction of the error above
/// its lower bound counts towards a stall.
const HOPELESS_PROGRESS: f64 = 0.04;

/// Fractions of a step the line search tries (halving from the first) before it gives the
/// step up.
const LINE_SEARCH_TRIES: u32 = 8;

/// Against a target out of reach, the fractions of the method's own step (any method) the
/// line search tries before the transpose step.
const HOPELESS_TRIES: u32 = 4;

/// Against a target out of reach, a DLS step that no fraction of helps multiplies the
/// damping by this for the steps that follow, and a full step accepted divides it back
/// (never below the set damping, never above [`MAX_DAMPING_BOOST`] times it): the
/// Levenberg–Marquardt rule, for the stretched poses whose linear model misleads. (On
/// reachable goals it costs success: the fox's neck.)
const DAMPING_BOOST: f64 = 10.0;

/// The largest factor on the DLS damping (λ² stays far from overflow).
const MAX_DAMPING_BOOST: f64 = 1e6;

#[derive(Debug, Clone, Copy)]
pub(super) struct Effector {
    bone: usize,
    target: Target,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct PreparedKey {
    skeleton: u64,
    start: usize,
    end: usize,
    dofs: usize,
    with_obstacles: bool,
    orientation: bool,
}

#[derive(Debug, Clone, Copy)]
struct Anchor {
    bone: usize,
    rotation: DMat3,
    position: DVec3,
}

/// The pose a solve pulls towards.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Preferred<'a> {
    /// The pose it starts from.
    Start,
    /// A whole pose.
    Pose(&'a [f64]),
    /// A value per dof of the (single) chain.
    Chain(&'a [f64]),
}

/// A ball joint whose three dofs the solver steps as one rotation near the triple's
/// singularity (see [`Bone::ball`](crate::kinematics::Bone::ball)): there the step's `δ` for
/// them is an angular velocity in the bone's own frame, composed as `M·exp(δ)`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ball {
    /// Its `rx` among the solver's dofs (`ry` and `rz` follow).
    pub first: usize,
    /// Its bone.
    pub bone: usize,
    /// Whether the last forward pass found it near the singularity (`|cos ry|` below
    /// [`NEAR_LOCK`]), so that its axes there are its own frame's.
    pub near_lock: bool,
    /// `near_lock` as the current iteration started: how this iteration steps it.
    pub turning: bool,
}

/// A ball joint steps as one rotation while `|cos ry|` is below this (`ry` within 30° of
/// ±90°); elsewhere its three angles step one by one, as cheaply as any dof (the rotation
/// costs about four sines and three arctangents a trial).
pub(super) const NEAR_LOCK: f64 = 0.5;

#[derive(Debug, Clone, Copy)]
struct Near {
    bone: usize,
    contact: Contact,
}

/// A closed-form limb (or that there is none), with what made it: the skeleton's uid and
/// the limb's bones and kind, which set the rest of a [`Limb`].
type KeptTwoBone = ((u64, usize, usize, LimbKind), Option<TwoBone>);

/// Reusable IK solver state. Keep one per thread and call [`IkSolver::solve`].
#[derive(Debug, Default, Clone)]
pub struct IkSolver {
    world: Vec<BoneWorld>,
    /// The arm whose turn the pull leaves alone, during a single chain's solve with the
    /// swivel on.
    swivel_arm: Option<Limb>,
    /// Which limb start `world` holds from the last closed-form solve (an iterative
    /// solve forgets it).
    limb_start: HeldStart,
    /// What the set-up laid out for the solves of one problem.
    plan: Plan,
    /// `preferred − θ` per dof (a ball joint's as a rotation vector), see `preference_offsets`.
    offsets: Vec<f64>,
    axes: Vec<DVec3>,
    joints: Vec<DVec3>,
    jac: Vec<DVec3>,
    /// Whether dof `k` moves effector `e`'s bone, at `e * n + k`.
    moves: Vec<bool>,
    err: Vec<DVec3>,
    residual: Vec<DVec3>,
    delta: Vec<f64>,
    pinned_delta: Vec<f64>,
    pinned: Vec<bool>,
    saved: Vec<f64>,
    best: Vec<f64>,
    near: Vec<Near>,
    scratch: StepScratch,
    /// Each dof's stiffness, and `1 − stiffness·relax`: the step is solved in coordinates
    /// scaled by the latter.
    stiffness: Vec<f64>,
    scale: Vec<f64>,
    relax_factor: f64,
    /// The factor on the DLS damping for this step (see [`DAMPING_BOOST`]).
    damping_boost: f64,
    /// The Jacobian with its columns scaled by `scale`.
    jac_scaled: Vec<DVec3>,
    /// The pose the solve is pulled towards in the task's null space, per dof.
    preferred: Vec<f64>,
    pull: Vec<f64>,
    pull_task: Vec<DVec3>,
    /// Whether this iteration's step carries a pull (see `set_pull`).
    pulling: bool,
    rows: Vec<f64>,
    rhs: Vec<f64>,
    anchor: Option<Anchor>,
    reach: f64,
    trig: TrigCache,
    /// See [`IkSolver::chain_sin_cos`]. Every entry is a value with its `sin_cos_near` (or
    /// NaN with NaNs), so a pass may take any entry whose value matches.
    chain_trig: Vec<(f64, (f64, f64))>,
    /// See [`IkSolver::unsettled`].
    unsettled: bool,
    /// The last arm swivel angle's bits and its tangent (the default, `(0, 0.0)`, is +0's).
    swivel_tan: (u64, f64),
    /// The last closed-form limb, kept with what made it: the skeleton's uid and the limb's
    /// bones and kind (which set the rest of a [`Limb`]).
    two_bone: Option<KeptTwoBone>,
    /// Arms the swivel turned after an iterated solve (for the tests).
    #[cfg(test)]
    swivels_turned: usize,
}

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
    /// [`SETTLED_STEP`].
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
        self.solve_chain(skeleton, chain, target, pose, Preferred::Start, obstacles, settings)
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
        self.solve_chain(skeleton, chain, target, pose, Preferred::Pose(preferred), obstacles, settings)
    }

    /// `tan α` of an arm's swivel angle, kept while the angle is the same.
    fn swivel_tan(&mut self, alpha: f64) -> f64 {
        if self.swivel_tan.0 != alpha.to_bits() {
            self.swivel_tan = (alpha.to_bits(), alpha.tan());
        }
        self.swivel_tan.1
    }

    /// One chain's solve, pulled towards `preferred`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve_chain(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        preferred: Preferred,
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        let (chains, targets) = (std::slice::from_ref(chain), std::slice::from_ref(target));
        // With the swivel on, the pull leaves the arm's turn about its shoulder–tip line to it.
        let free = obstacles.is_empty() && target.orientation.is_none();
        // The chain's limb and its swivel's angle, where the swivel is on.
        let limb = match (&chain.arm, &chain.leg) {
            (Some(arm), _) => settings.arm_swivel.map(|alpha| (arm, alpha)),
            (None, Some(leg)) => settings.knee_swivel.then_some((leg, 0.0)),
            (None, None) => None,
        };
        let limb = limb.filter(|_| free);
        // A limb alone is solved in closed form (the iterations are for what it cannot reach).
        let sound = settings.closed_form_limbs
            && target.weight == 1.0
            && target.position.is_finite()
            && pose.len() == skeleton.dof_count()
            && chain.stiffness.iter().all(|&s| s < 1.0);
        let aim = limb.map(|(_, alpha)| SwivelAim::Default(self.swivel_tan(alpha)));
        if free
            && sound
            && let Some(two) = kept_two_bone(&mut self.two_bone, skeleton, chain)
            && all_finite(pose)
        {
            two.place_cached(skeleton, pose, &mut self.world, &mut self.trig, &mut self.limb_start);
            if let Some(error) =
                two.solve(skeleton, target.position, pose, aim, settings.respect_limits, &mut self.world)
                && error <= settings.tolerance
            {
                return Ok(IkStatus { converged: true, reason: StopReason::Converged, error, ..IkStatus::default() });
            }
        }
        // (The pull leaves an arm's turn alone; a leg's it may take back until the swivel.)
        self.swivel_arm = limb.map(|(l, _)| *l).filter(|l| l.kind == LimbKind::Arm);
        let status = self.solve_inner(skeleton, chains, targets, pose, preferred, obstacles, settings);
        self.swivel_arm = None;
        let status = status?;
        if let Some((limb, alpha)) = limb
            && status.converged
            && let Some((axis, turn, _)) =
                limb.swivel_placed(skeleton, &self.world, self.world[chain.end].end, pose, alpha)
        {
            if self.anchor.is_none() {
                // Only the chain's bones from the upper limb down moved: turned as one about
                // the line through the upper joint (the FK of the angles written, to their
                // rounding).
                let (r, pivot) = (turn.about(axis), self.world[limb.upper].start);
                #[cfg(test)]
                {
                    self.swivels_turned += 1;
                }
                for &b in chain.bones.iter().rev().skip_while(|&&b| b != limb.upper) {
                    let w = &mut self.world[b];
                    *w = BoneWorld {
                        rotation: r * w.rotation,
                        start: pivot + r * (w.start - pivot),
                        end: pivot + r * (w.end - pivot),
                    };
                }
            } else {
                self.update_world(skeleton, pose);
            }
        }
        Ok(status)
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

    #[allow(clippy::too_many_arguments)]
    fn solve_inner(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        pose: &mut [f64],
        preferred: Preferred,
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        match preferred {
            Preferred::Start => {}
            Preferred::Pose(p) if p.len() != pose.len() || p.iter().any(|v| !v.is_finite()) => {
                return Err(IkError::BadProblem("the preferred pose does not match the pose"));
            }
            Preferred::Pose(_) => {}
            Preferred::Chain(p) if chains.len() != 1 || p.len() != chains[0].dofs.len() => {
                return Err(IkError::BadProblem("the preferred values do not match the chain"));
            }
            // (The tracker's preferred values are the pose's own.)
            Preferred::Chain(p) if p.iter().any(|v| !v.is_finite()) => return Err(IkError::NonFinitePose),
            Preferred::Chain(_) => {}
        }
        settings.validate()?;
        self.validate(skeleton, chains, targets, pose, obstacles)?;
        // (The iterations place `world` their own way.)
        self.limb_start.forget();
        self.prepare(skeleton, chains, targets, !obstacles.is_empty());
        self.preferred.clear();
        match preferred {
            Preferred::Start => self.preferred.extend(self.plan.dofs.iter().map(|d| pose[d.index])),
            Preferred::Pose(p) => self.preferred.extend(self.plan.dofs.iter().map(|d| p[d.index])),
            // (One chain: the solver's dofs are the chain's, in its order.)
            Preferred::Chain(p) => self.preferred.extend_from_slice(p),
        }
        let first = self.solve_once(skeleton, chains, pose, obstacles, settings);
        // A stall short of a target within reach is often a local minimum against the
        // limits: try again from other seeds (the neutral pose, all chain dofs 0 clamped,
        // then poses spread over the limits) while iterations are left, and keep the best
        // end. Not with obstacles (a seed may not be clear) or an anchored chain.
        let within_reach =
            targets.iter().zip(chains).all(|(t, c)| (t.position - self.world[c.start].start).length() <= c.reach);
        let restart = |s: &IkStatus| {
            s.reason == StopReason::Stalled && obstacles.is_empty() && !chains[0].anchored && within_reach
        };
        if !restart(&first) || first.iterations >= settings.max_iterations {
            return Ok(first);
        }
        self.best.clear();
        self.best.extend(self.plan.dofs.iter().map(|d| pose[d.index]));
        let (mut best, mut used, mut best_is_last) = (first, first.iterations, true);
        for seed in 0..RESTARTS {
            if used >= settings.max_iterations {
                break;
            }
            for (k, (d, l)) in self.plan.dofs.iter().zip(&self.plan.limits).enumerate() {
                pose[d.index] = if seed == 0 {
                    l.clamp(0.0)
                } else {
                    // (A low-discrepancy spread: each seed and dof its own fraction of the range.)
                    let f = (0.5 + seed as f64 * 0.618_033_988_75 + k as f64 * 0.754_877_666_2).fract();
                    let (lo, hi) = (l.min.max(-std::f64::consts::PI), l.max.min(std::f64::consts::PI));
                    lo + (hi - lo) * f
                };
            }
            let budget = IkSettings { max_iterations: settings.max_iterations - used, ..*settings };
            let next = self.solve_once(skeleton, chains, pose, obstacles, &budget);
            used += next.iterations;
            best_is_last = next.error < best.error;
            if best_is_last {
                best = next;
                self.best.clear();
                self.best.extend(self.plan.dofs.iter().map(|d| pose[d.index]));
            }
            if next.converged || !restart(&next) {
                break;
            }
        }
        if !best_is_last {
            for (d, v) in self.plan.dofs.iter().zip(&self.best) {
                pose[d.index] = *v;
            }
            self.update_world(skeleton, pose);
            // An answer that stalled short of the goal: nothing to polish.
            self.unsettled = false;
        }
        Ok(IkStatus { iterations: used, ..best })
    }

    fn solve_once(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> IkStatus {
        let reach = chains.iter().map(|c| c.reach).fold(0.0, f64::max).max(1e-12);
        self.reach = reach;
        let margin = settings.obstacle_margin * reach;
        let clamp_len = settings.target_clamp * reach;

        self.world.resize(skeleton.bones().len(), BoneWorld::default());
        self.trig.fit(pose.len());
        for &i in &self.plan.init_bones {
            self.world[i] = bone_world_cached(skeleton, pose, i, &self.world, &mut self.trig);
        }
        self.fk(skeleton, pose);
        self.anchor = chains.first().filter(|c| c.anchored).map(|c| Anchor {
            bone: c.start,
            rotation: self.world[c.start].rotation,
            position: self.world[c.start].start,
        });
        if settings.respect_limits {
            let mut changed = false;
            for (d, l) in self.plan.dofs.iter().zip(&self.plan.limits) {
                let v = l.clamp(pose[d.index]);
                changed |= v != pose[d.index];
                pose[d.index] = v;
            }
            changed |= self.clamp_cones(pose);
            if changed {
                self.update_world(skeleton, pose);
            }
        }
        let (mut error, mut merit) = self.evaluate();
        let mut clearance = self.clearance(obstacles, margin, false);
        let mut status = IkStatus {
            min_clearance: clearance,
            start_clearance: clearance,
            reason: StopReason::IterationCap,
            ..IkStatus::default()
        };
        let mut stalls = 0;
        let mut iteration = 0;
        // The merit `CRAWL_SPAN` iterations ago, and where that span began.
        let (mut span_merit, mut span_start) = (merit, 0);
        // Against a target provably out of reach, a step that closes little of what is left
        // above the lower bound counts as slow (the last part of such a creep moves the hand
        // by less than the creep costs).
        let floor = chains.first().map_or(0.0, |c| self.unreachable_by(skeleton, chains.len(), c));
        let hopeless = floor > settings.tolerance;
        // The first fraction of a step the line search tries: twice the last accepted one.
        let mut first_scale = 1.0f64;
        // A reach near the arm's full stretch brings the trunk in.
        let stretch = chains.first().map_or(0.0, |c| self.arm_stretch(skeleton, chains.len(), c));
        self.relax(trunk_factor(stretch));
        self.damping_boost = 1.0;
        let pulling = settings.pull > 0.0;
        // Once within tolerance, steps that only pull towards the preferred pose: each must
        // bring the pose closer to it than `gap`, measured when the polish starts.
        let mut polish = 0;
        let mut gap = 0.0;
        self.unsettled = false;
        loop {
            let reached = error <= settings.tolerance;
            if reached {
                status.converged = true;
                status.reason = StopReason::Converged;
                // (Only a solve that starts within tolerance polishes.)
                let polishing = pulling && iteration == polish && polish < POLISH_ITERATIONS;
                if !polishing || iteration >= settings.max_iterations {
                    // (A polished solve has said whether it settled; one without iterations
                    // to spare would end the same way again.)
                    self.unsettled |= pulling && polish == 0 && iteration > 0;
                    break;
                }
                for b in &mut self.plan.balls {
                    b.turning = b.near_lock;
                }
                gap = self.preference_gap(pose);
                if gap <= 1e-12 {
                    break;
                }
                polish += 1;
            } else if iteration >= settings.max_iterations {
                status.reason = StopReason::IterationCap;
                break;
            }
            iteration += 1;
            for (v, d) in self.saved.iter_mut().zip(&self.plan.dofs) {
                *v = pose[d.index];
            }
            for b in &mut self.plan.balls {
                b.turning = b.near_lock;
            }
            let root = skeleton.bones()[0].dof_offset..skeleton.bones()[0].dof_offset + skeleton.bones()[0].dofs.len();
            let saved_root: [f64; 6] = std::array::from_fn(|i| if i < root.len() { pose[root.start + i] } else { 0.0 });
            let mut accepted = false;
            // First the method's step; if no fraction of it helps, a projected gradient step.
            let methods = [settings.method, IkMethod::Transpose];
            for &method in if reached { &methods[..1] } else { &methods[..] } {
                self.build_jacobian();
                self.clamped_error(clamp_len);
                // The transpose's small steps would lose to the pull: it pulls only at the goal.
                let pull = if method == IkMethod::Transpose && !reached { 0.0 } else { settings.pull };
                self.set_pull(pose, pull, reached);
                self.step_with_limits(&IkSettings { method, ..*settings });
                if !obstacles.is_empty() {
                    self.clearance(obstacles, margin, true);
                    self.avoid(skeleton, pose, settings);
                }
                limit_step(&mut self.delta, settings.max_angle_step);
                let mut scale = if method == settings.method { first_scale } else { 1.0 };
                let tries = if hopeless && method == settings.method { HOPELESS_TRIES } else { LINE_SEARCH_TRIES };
                for _ in 0..tries {
                    let trial = self.plan.dofs.iter().zip(&self.saved).zip(&self.delta).zip(&self.plan.limits);
                    for (((d, saved), delta), limit) in trial {
                        let v = saved + scale * delta;
                        pose[d.index] = if settings.respect_limits { limit.clamp(v) } else { v };
                    }
                    self.compose_balls(pose, scale);
                    if settings.respect_limits {
                        self.clamp_cones(pose);
                    }
                    if self.anchor.is_some() {
                        pose[root.clone()].copy_from_slice(&saved_root[..root.len()]);
                    }
                    self.update_world(skeleton, pose);
                    let (e, m) = self.evaluate();
                    let c = self.clearance(obstacles, margin, false);
                    // Short of the goal a step must bring it closer; at the goal it must stay
                    // there and come closer to the preferred pose.
                    let better =
                        if reached { e <= settings.tolerance && self.preference_gap(pose) < gap } else { m < merit };
                    if better && m.is_finite() && c >= clearance.min(0.0) {
                        // Fallback steps make slow progress: they count towards a stall.
                        let little = if hopeless { HOPELESS_PROGRESS * (merit - floor).max(0.0) } else { 0.0 };
                        let slow = merit - m < (0.1 * settings.tolerance).max(little) || method != settings.method;
                        stalls = if reached {
                            0
                        } else if slow {
                            stalls + 1
                        } else {
                            0
                        };
                        // Free dofs that no longer get far: the stiff ones take over more.
                        if !reached && m > RELAX_BELOW * merit {
                            self.relax(0.5 * self.relax_factor);
                        }
                        if method == settings.method {
                            first_scale = (2.0 * scale).min(1.0);
                        }
                        if reached {
                            let moved = self
                                .plan
                                .dofs
                                .iter()
                                .zip(&self.saved)
                                .any(|(d, v)| (pose[d.index] - v).abs() > SETTLED_STEP);
                            self.unsettled = moved;
                        }
                        (error, merit, clearance) = (e, m, c);
                        status.min_clearance = status.min_clearance.min(c);
                        accepted = true;
                        break;
                    }
                    scale *= 0.5;
                }
                // (Only the method's own step can be DLS: the fallback is the transpose.)
                if hopeless && matches!(method, IkMethod::DampedLeastSquares { .. }) {
                    if !accepted {
                        self.damping_boost = (self.damping_boost * DAMPING_BOOST).min(MAX_DAMPING_BOOST);
                    } else if scale == 1.0 {
                        self.damping_boost = (self.damping_boost / DAMPING_BOOST).max(1.0);
                    }
                }
                if accepted {
                    break;
                }
                for (k, d) in self.plan.dofs.iter().enumerate() {
                    pose[d.index] = self.saved[k];
                }
                pose[root.clone()].copy_from_slice(&saved_root[..root.len()]);
                self.update_world(skeleton, pose);
                self.evaluate();
            }
            if reached && !accepted {
                break;
            }
            if !accepted || stalls >= settings.stall_iterations {
                status.reason = StopReason::Stalled;
                break;
            }
            // A crawl (a span of iterations that does not halve the merit, along a limit
            // say) is a stall too: the iterations left are better spent on a restart.
            if iteration - span_start >= CRAWL_SPAN {
                if !reached && merit > 0.5 * span_merit {
                    status.reason = StopReason::Stalled;
                    break;
                }
                (span_merit, span_start) = (merit, iteration);
            }
        }
        status.iterations = iteration;
        status.error = error;
        status
    }

    /// A lower bound on the position error of `chain` (the only chain of `count`), from the
    /// current world: how far its target lies beyond the longest reach of its joints about
    /// the start bone's fixed joint (0 for a stacked, anchored, oriented or weighted goal).
    fn unreachable_by(&self, skeleton: &Skeleton, count: usize, chain: &Chain) -> f64 {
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
    fn span(&self, skeleton: &Skeleton, bones: impl Iterator<Item = usize>, first: usize) -> f64 {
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
    fn arm_stretch(&self, skeleton: &Skeleton, count: usize, chain: &Chain) -> f64 {
        let Some(arm) = chain.arm.filter(|_| count == 1) else {
            return 0.0;
        };
        let arm_bones = chain.bones.iter().copied().filter(|&b| skeleton.is_ancestor_or_self(arm.upper, b));
        let span = self.span(skeleton, arm_bones, arm.upper);
        let shoulder = self.world[arm.upper].start;
        let target = self.plan.effectors[0].target.position;
        if span > 0.0 { (target - shoulder).length() / span } else { 0.0 }
    }

    /// Each ball joint's triple after `scale` of the step from the saved pose: `M·exp(s·δ)`,
    /// as the Euler triple nearest the saved one.
    fn compose_balls(&self, pose: &mut [f64], scale: f64) {
        for b in self.plan.balls.iter().filter(|b| b.turning) {
            let k = b.first;
            let saved = [self.saved[k], self.saved[k + 1], self.saved[k + 2]];
            let turn = DVec3::new(self.delta[k], self.delta[k + 1], self.delta[k + 2]) * scale;
            let q = ball_rotation(saved) * DQuat::from_scaled_axis(turn);
            let i = self.plan.dofs[k].index;
            pose[i..i + 3].copy_from_slice(&euler_zyx_near(q, saved));
        }
    }

    /// Moves each cone-limited ball joint of the chain into its cone; whether any moved.
    fn clamp_cones(&self, pose: &mut [f64]) -> bool {
        let mut changed = false;
        for &(rx, cone) in &self.plan.cones {
            changed |= cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
        changed
    }

    /// Scales the stiffness by `factor` (1 = as set, 0 = none) for the steps that follow; a
    /// dof of stiffness 1 stays locked.
    fn relax(&mut self, factor: f64) {
        self.relax_factor = factor;
        self.scale.clear();
        self.scale.extend(self.stiffness.iter().map(|&s| freedom(s, factor)));
    }

    /// Recomputes the bones the chain moves; re-anchors the start bone if needed.
    fn update_world(&mut self, skeleton: &Skeleton, pose: &mut [f64]) {
        self.fk(skeleton, pose);
        let (Some(a), Some(order)) = (self.anchor, self.plan.root_order) else {
            return;
        };
        let cur = self.world[a.bone];
        let r = a.rotation * cur.rotation.transpose();
        let map = |p: DVec3| r * (p - cur.start) + a.position;
        let root = &skeleton.bones()[0];
        let w_root = r * self.world[0].rotation;
        let m = root.axis.transpose() * w_root;
        let angles = euler_angles(order, m);
        let root_start = map(self.world[0].start);
        let mut rot = 0;
        for (k, c) in root.dofs.iter().enumerate() {
            let slot = &mut pose[root.dof_offset + k];
            if c.rotation_axis().is_some() {
                *slot = angles[rot];
                rot += 1;
            } else if let Some(axis) = c.translation_axis() {
                *slot = root_start[axis] - skeleton.root_position()[axis];
            }
        }
        for w in self.world.iter_mut() {
            w.rotation = r * w.rotation;
            w.start = map(w.start);
            w.end = map(w.end);
        }
        for (a, j) in self.axes.iter_mut().zip(self.joints.iter_mut()) {
            *a = r * *a;
            *j = map(*j);
        }
    }

    /// Largest goal error and the weighted merit (root of summed squares).
    fn evaluate(&mut self) -> (f64, f64) {
        let mut worst = 0.0f64;
        let mut merit = 0.0;
        let mut b = 0;
        for e in &self.plan.effectors {
            let w = self.world[e.bone];
            let d = e.target.position - w.end;
            self.err[b] = d * e.target.weight;
            worst = worst.max(d.length());
            merit += self.err[b].length_squared();
            b += 1;
            if let Some(q) = e.target.orientation {
                let current = DQuat::from_mat3(&w.rotation);
                let rv = (q * current.inverse()).to_scaled_axis();
                // Shortest way round.
                let rv =
                    if rv.length() > std::f64::consts::PI { (-(q * current.inverse())).to_scaled_axis() } else { rv };
                self.err[b] = rv * e.target.weight;
                worst = worst.max(rv.length());
                merit += self.err[b].length_squared();
                b += 1;
            }
        }
        (worst, merit.sqrt())
    }

    fn build_jacobian(&mut self) {
        let n = self.plan.dofs.len();
        let mut block = 0;
        for (e, moves) in self.plan.effectors.iter().zip(self.moves.chunks_exact(n)) {
            let w = e.target.weight;
            let tip = self.world[e.bone].end;
            let position = &mut self.jac[block * n..(block + 1) * n];
            for ((c, m), (a, j)) in position.iter_mut().zip(moves).zip(self.axes.iter().zip(&self.joints)) {
                *c = if *m { a.cross(tip - *j) * w } else { DVec3::ZERO };
            }
            block += 1;
            if e.target.orientation.is_some() {
                let rotation = &mut self.jac[block * n..(block + 1) * n];
                for ((c, m), a) in rotation.iter_mut().zip(moves).zip(&self.axes) {
                    *c = if *m { *a * w } else { DVec3::ZERO };
                }
                block += 1;
            }
        }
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

/// A ball joint's `M = Rz·Ry·Rx` from its triple `[x, y, z]`.
#[inline]
pub(super) fn ball_rotation([x, y, z]: [f64; 3]) -> DQuat {
    DQuat::from_euler(glam::EulerRot::ZYX, z, y, x)
}

/// The closed-form limb `chain` is, if it is one ([`TwoBone::limb_of`], [`TwoBone::new`]),
/// from `kept` while the skeleton and the limb are those it was made for (a copy made for
/// each solve cost 3 % of a limb's).
fn kept_two_bone<'a>(kept: &'a mut Option<KeptTwoBone>, skeleton: &Skeleton, chain: &Chain) -> Option<&'a TwoBone> {
    let limb = TwoBone::limb_of(chain)?;
    let key = (skeleton.uid(), limb.upper, limb.lower, limb.kind);
    if kept.as_ref().is_none_or(|k| k.0 != key) {
        *kept = Some((key, TwoBone::new(skeleton, *limb)));
    }
    kept.as_ref()?.1.as_ref()
}

/// Whether every value is finite: `0·v` is 0 for a finite `v` and NaN otherwise, summed
/// four lanes at a time without a branch.
fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0f64; 4];
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            lanes[k] += 0.0 * c[k];
        }
    }
    let rest: f64 = chunks.remainder().iter().map(|v| 0.0 * v).sum();
    lanes.iter().sum::<f64>() + rest == 0.0
}
