//! One solve from one seed: the method's step (the transpose's as fallback) under a line
//! search, until the goal, a stall, a crawl or the iteration cap; then the polish.

use super::measure::clamp_into;
use super::state::{Anchor, DAMPING_BOOST, IkSolver, MAX_DAMPING_BOOST, SETTLED_STEP};
use crate::kinematics::Skeleton;
use crate::kinematics::forward::{BoneWorld, bone_world_cached};
use crate::kinematics::ik::RELAX_BELOW;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{IkMethod, IkSettings, IkStatus, StopReason};
use crate::kinematics::ik::step::limit_step;
use crate::kinematics::ik::stiffness::trunk_factor;

/// Iterations that must at least halve the merit short of the goal, or the solve stalls.
const CRAWL_SPAN: u32 = 15;

/// Iterations a solve that starts within tolerance (a frame of a tracked chain) spends
/// pulling towards the preferred pose.
const POLISH_ITERATIONS: u32 = 1;

/// Against a target out of reach, a step closing less than this fraction of the error above
/// its lower bound counts towards a stall.
const HOPELESS_PROGRESS: f64 = 0.04;

/// Fractions of a step the line search tries (halving from the first) before it gives the
/// step up.
const LINE_SEARCH_TRIES: u32 = 8;

/// Against a target out of reach, the fractions of the method's own step (any method) the
/// line search tries before the transpose step.
const HOPELESS_TRIES: u32 = 4;

impl IkSolver {
    pub(super) fn solve_once(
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
        if let (Some(arm), None) = (self.swivel_arm, self.swivel_seen_from) {
            self.swivel_seen_from = Some([self.world[arm.parent].start, self.world[arm.upper].start]);
        }
        self.anchor = chains.first().filter(|c| c.anchored).map(|c| Anchor {
            bone: c.start,
            rotation: self.world[c.start].rotation,
            position: self.world[c.start].start,
        });
        if settings.respect_limits {
            let limits = self.plan.dofs.iter().zip(&self.plan.limits).map(|(d, l)| (d.index, *l));
            if clamp_into(pose, limits, self.plan.cones.iter().copied()) {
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
}
