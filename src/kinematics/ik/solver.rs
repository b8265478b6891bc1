//! The Jacobian solve loop: SVD pseudo-inverse, DLS, SDLS and transpose.

use super::IkError;
use super::chain::{Chain, ChainDof};
use super::obstacle::{Contact, Obstacle};
use crate::acclaim::AxisOrder;
use crate::acclaim::Channel;
use crate::kinematics::forward::{BoneWorld, TrigCache, bone_world_cached};
use crate::kinematics::rotation::{euler_angles, mul_axis_rotation};
use crate::kinematics::{Limit, Skeleton};
#[cfg(feature = "bevy")]
use bevy::reflect::std_traits::ReflectDefault;
use glam::{DMat3, DQuat, DVec3};
use nalgebra::{DMatrix, Matrix3};

/// How each iteration turns the task error into joint changes; each method carries its
/// own parameters ([`IkMethod::ALL`] lists them with their defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum IkMethod {
    /// SVD pseudo-inverse; singular values at or below `threshold` are dropped.
    PseudoInverse {
        /// Singular-value cut-off.
        threshold: f64,
    },
    /// Damped least squares with damping λ = `damping`·reach. With `adaptive`, the
    /// damping fades to zero as the smallest singular value grows past `2λ`.
    DampedLeastSquares {
        /// Damping as a fraction of the chain's reach.
        damping: f64,
        /// Adapt λ from the smallest singular value.
        adaptive: bool,
    },
    /// Selectively damped least squares (Buss & Kim 2005).
    SelectivelyDamped {
        /// Largest angle change per iteration, γ_max (radians).
        max_angle: f64,
    },
    /// Jacobian transpose with Buss's step α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩.
    Transpose,
}

impl IkMethod {
    /// Damped least squares with its default damping, 0.01 of the chain's reach.
    pub const DAMPED_LEAST_SQUARES: Self = Self::DampedLeastSquares { damping: 0.01, adaptive: false };
    /// The SVD pseudo-inverse with its default singular-value cut-off, 1e-4.
    pub const PSEUDO_INVERSE: Self = Self::PseudoInverse { threshold: 1e-4 };
    /// SDLS with its default γ_max, π/4.
    pub const SELECTIVELY_DAMPED: Self = Self::SelectivelyDamped { max_angle: std::f64::consts::FRAC_PI_4 };
    /// Every method with its default parameters, the default ([`Self::DAMPED_LEAST_SQUARES`]) first.
    pub const ALL: [Self; 4] =
        [Self::DAMPED_LEAST_SQUARES, Self::PSEUDO_INVERSE, Self::SELECTIVELY_DAMPED, Self::Transpose];

    /// The method's name as used on command lines (`pinv`, `dls`, `sdls`, `transpose`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::PseudoInverse { .. } => "pinv",
            Self::DampedLeastSquares { .. } => "dls",
            Self::SelectivelyDamped { .. } => "sdls",
            Self::Transpose => "transpose",
        }
    }

    /// The method called `name`, with its default parameters.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect), reflect(Default))]
pub struct IkSettings {
    /// Step method.
    pub method: IkMethod,
    /// Position error (and orientation error, in radians) that counts as reached.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Largest change of any dof in one iteration (radians).
    pub max_angle_step: f64,
    /// Far targets are pulled to this fraction of the chain's reach per iteration.
    pub target_clamp: f64,
    /// Keep dofs inside their ASF limits.
    pub respect_limits: bool,
    /// Re-solve without dofs pinned at a limit (the clamping loop); otherwise just clamp.
    pub clamping_loop: bool,
    /// Clearance, as a fraction of the chain's reach, below which obstacles push back.
    pub obstacle_margin: f64,
    /// Iterations of negligible progress before the solve reports a stall.
    pub stall_iterations: u32,
}

impl Default for IkSettings {
    /// Damped least squares (λ = 0.01·reach) with a full step and a backtracking
    /// line search (and, after a stall short of the goal without obstacles, one retry from
    /// the neutral pose). On the 301-target benchmark it converges as often and in as
    /// few iterations as the pseudo-inverse and SDLS, but each iteration needs only
    /// a 3×3 Cholesky solve instead of an eigen-decomposition, so it is the fastest;
    /// the damping also keeps steps bounded next to singular, stretched poses.
    fn default() -> Self {
        Self {
            method: IkMethod::DAMPED_LEAST_SQUARES,
            tolerance: 1e-3,
            max_iterations: 100,
            max_angle_step: 0.5,
            target_clamp: 0.5,
            respect_limits: true,
            clamping_loop: true,
            obstacle_margin: 0.02,
            stall_iterations: 6,
        }
    }
}

/// A goal for a chain's end bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Where the end bone's tip should be.
    pub position: DVec3,
    /// Optional world orientation for the end bone.
    pub orientation: Option<DQuat>,
    /// Weight of this goal in a stacked solve.
    pub weight: f64,
}

impl Target {
    /// A position goal of weight 1.
    pub fn at(position: DVec3) -> Self {
        Self { position, orientation: None, weight: 1.0 }
    }

    /// The goal with the end bone's world orientation to match as well.
    pub fn with_orientation(self, orientation: DQuat) -> Self {
        Self { orientation: Some(orientation), ..self }
    }

    /// The goal with `weight` in a stacked solve.
    pub fn with_weight(self, weight: f64) -> Self {
        Self { weight, ..self }
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum StopReason {
    /// No solve has run (a chain not solved yet, or disabled).
    #[default]
    NotSolved,
    /// Every goal is within tolerance.
    Converged,
    /// The error stopped falling (an unreachable or blocked target).
    Stalled,
    /// The iteration cap was hit.
    IterationCap,
    /// The input was refused (an unknown bone, a NaN target, no target): the pose is unchanged.
    InvalidInput,
}

/// The outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect), reflect(Default))]
pub struct IkStatus {
    /// Whether every goal is within tolerance.
    pub converged: bool,
    /// Why the solve stopped.
    pub reason: StopReason,
    /// Iterations used.
    pub iterations: u32,
    /// Largest remaining goal error.
    pub error: f64,
    /// Smallest signed clearance to any obstacle over all iterates (`inf` with none).
    pub min_clearance: f64,
    /// Clearance of the pose the iterations start from: the input clamped into the
    /// limits (and, for an anchored chain, re-anchored). From a clear start, every
    /// iterate stays clear.
    pub start_clearance: f64,
}

impl Default for IkStatus {
    /// Not solved yet: no error measured, no obstacle seen.
    fn default() -> Self {
        Self {
            converged: false,
            reason: StopReason::NotSolved,
            iterations: 0,
            error: f64::NAN,
            min_clearance: f64::INFINITY,
            start_clearance: f64::INFINITY,
        }
    }
}

impl IkStatus {
    /// A refused solve: the pose was left alone.
    pub const INVALID: Self = Self {
        converged: false,
        reason: StopReason::InvalidInput,
        iterations: 0,
        error: f64::NAN,
        min_clearance: f64::INFINITY,
        start_clearance: f64::INFINITY,
    };

    /// Whether two outcomes are the same, NaN errors included.
    pub fn same_as(&self, other: &Self) -> bool {
        self.converged == other.converged
            && self.reason == other.reason
            && self.iterations == other.iterations
            && self.error.to_bits() == other.error.to_bits()
            && self.min_clearance.to_bits() == other.min_clearance.to_bits()
            && self.start_clearance.to_bits() == other.start_clearance.to_bits()
    }
}

#[derive(Debug, Clone, Copy)]
struct Effector {
    bone: usize,
    target: Target,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PreparedKey {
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

#[derive(Debug, Clone, Copy)]
struct Near {
    bone: usize,
    contact: Contact,
}

/// Reusable IK solver state. Keep one per thread and call [`IkSolver::solve`].
#[derive(Debug, Default, Clone)]
pub struct IkSolver {
    world: Vec<BoneWorld>,
    dofs: Vec<ChainDof>,
    limits: Vec<Limit>,
    effectors: Vec<Effector>,
    fk_bones: Vec<usize>,
    init_bones: Vec<usize>,
    group_of: Vec<u32>,
    mark: Vec<bool>,
    w: Vec<f64>,
    moved: Vec<usize>,
    axes: Vec<DVec3>,
    joints: Vec<DVec3>,
    jac: Vec<DVec3>,
    err: Vec<DVec3>,
    residual: Vec<DVec3>,
    delta: Vec<f64>,
    pinned_delta: Vec<f64>,
    pinned: Vec<bool>,
    saved: Vec<f64>,
    best: Vec<f64>,
    eig_values: Vec<f64>,
    eig_vectors: Vec<f64>,
    jtu: Vec<f64>,
    col_norms: Vec<f64>,
    near: Vec<Near>,
    rows: Vec<f64>,
    rhs: Vec<f64>,
    anchor: Option<Anchor>,
    prepared: Option<PreparedKey>,
    reach: f64,
    root_order: Option<AxisOrder>,
    trig: TrigCache,
}

impl IkSolver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// The sine and cosine cache of the solver's pose (fitted to `dofs` values).
    #[cfg_attr(not(feature = "bevy"), allow(dead_code))]
    pub(crate) fn trig_cache(&mut self, dofs: usize) -> &mut TrigCache {
        self.trig.fit(dofs);
        &mut self.trig
    }

    /// World placement of every bone after the last solve.
    pub fn world(&self) -> &[BoneWorld] {
        &self.world
    }

    /// Moves `chain`'s end towards `target`, changing only the chain's dofs in `pose`
    /// (and, for a chain through a common ancestor, the root's).
    pub fn solve(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        self.solve_stacked(
            skeleton,
            std::slice::from_ref(chain),
            std::slice::from_ref(target),
            pose,
            obstacles,
            settings,
        )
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
        self.validate(skeleton, chains, targets, pose, obstacles)?;
        let first = self.solve_once(skeleton, chains, targets, pose, obstacles, settings);
        // A stall short of the goal is often a local minimum against the limits: try once
        // more from the neutral pose (all chain dofs 0, clamped) and keep the better end.
        // Not with obstacles (the neutral pose may not be clear) or an anchored chain.
        let retry = first.reason == StopReason::Stalled
            && obstacles.is_empty()
            && !chains[0].anchored
            && first.iterations < settings.max_iterations;
        if !retry {
            return Ok(first);
        }
        self.best.clear();
        self.best.extend(self.dofs.iter().map(|d| pose[d.index]));
        for (d, l) in self.dofs.iter().zip(&self.limits) {
            pose[d.index] = l.clamp(0.0);
        }
        let budget = IkSettings { max_iterations: settings.max_iterations - first.iterations, ..*settings };
        let mut second = self.solve_once(skeleton, chains, targets, pose, obstacles, &budget);
        second.iterations += first.iterations;
        if second.error < first.error {
            return Ok(second);
        }
        for (d, v) in self.dofs.iter().zip(&self.best) {
            pose[d.index] = *v;
        }
        self.update_world(skeleton, pose);
        Ok(IkStatus { iterations: second.iterations, ..first })
    }

    fn solve_once(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> IkStatus {
        self.prepare(skeleton, chains, targets, !obstacles.is_empty());
        let reach = chains.iter().map(|c| c.reach).fold(0.0, f64::max).max(1e-12);
        self.reach = reach;
        let margin = settings.obstacle_margin * reach;
        let clamp_len = settings.target_clamp * reach;

        self.world.resize(skeleton.bones.len(), BoneWorld::default());
        self.trig.fit(pose.len());
        for &i in &self.init_bones {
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
            for (d, l) in self.dofs.iter().zip(&self.limits) {
                let v = l.clamp(pose[d.index]);
                changed |= v != pose[d.index];
                pose[d.index] = v;
            }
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
        loop {
            if error <= settings.tolerance {
                status.converged = true;
                status.reason = StopReason::Converged;
                break;
            }
            if iteration >= settings.max_iterations {
                status.reason = StopReason::IterationCap;
                break;
            }
            iteration += 1;
            for (v, d) in self.saved.iter_mut().zip(&self.dofs) {
                *v = pose[d.index];
            }
            let root = skeleton.bones[0].dof_offset..skeleton.bones[0].dof_offset + skeleton.bones[0].dofs.len();
            let saved_root: [f64; 6] = std::array::from_fn(|i| if i < root.len() { pose[root.start + i] } else { 0.0 });
            let mut accepted = false;
            // First the method's step; if no fraction of it helps, a projected gradient step.
            for method in [settings.method, IkMethod::Transpose] {
                self.build_jacobian(skeleton);
                self.clamped_error(clamp_len);
                self.step_with_limits(pose, &IkSettings { method, ..*settings });
                if !obstacles.is_empty() {
                    self.clearance(obstacles, margin, true);
                    self.avoid(skeleton, pose, settings);
                }
                limit_step(&mut self.delta, settings.max_angle_step);
                let mut scale = 1.0;
                for _ in 0..8 {
                    for (k, d) in self.dofs.iter().enumerate() {
                        let mut v = self.saved[k] + scale * self.delta[k];
                        if settings.respect_limits {
                            v = self.limits[k].clamp(v);
                        }
                        pose[d.index] = v;
                    }
                    if self.anchor.is_some() {
                        pose[root.clone()].copy_from_slice(&saved_root[..root.len()]);
                    }
                    self.update_world(skeleton, pose);
                    let (e, m) = self.evaluate();
                    let c = self.clearance(obstacles, margin, false);
                    if m < merit && m.is_finite() && c >= clearance.min(0.0) {
                        // Fallback steps make slow progress: they count towards a stall.
                        let slow = merit - m < 0.1 * settings.tolerance || method != settings.method;
                        stalls = if slow { stalls + 1 } else { 0 };
                        (error, merit, clearance) = (e, m, c);
                        status.min_clearance = status.min_clearance.min(c);
                        accepted = true;
                        break;
                    }
                    scale *= 0.5;
                }
                if accepted {
                    break;
                }
                for (k, d) in self.dofs.iter().enumerate() {
                    pose[d.index] = self.saved[k];
                }
                pose[root.clone()].copy_from_slice(&saved_root[..root.len()]);
                self.update_world(skeleton, pose);
                self.evaluate();
            }
            if !accepted || stalls >= settings.stall_iterations {
                status.reason = StopReason::Stalled;
                break;
            }
        }
        status.iterations = iteration;
        status.error = error;
        status
    }

    fn validate(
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
        if chains.iter().any(|c| c.end >= skeleton.bones.len() || c.dofs.iter().any(|d| d.index >= pose.len())) {
            return Err(IkError::BadProblem("chain does not belong to this skeleton"));
        }
        if pose.len() != skeleton.dof_count {
            return Err(IkError::BadProblem("pose does not belong to this skeleton"));
        }
        for t in targets {
            let q_ok = t.orientation.is_none_or(|q| q.is_finite() && q.length_squared() > 1e-12);
            if !t.position.is_finite()
                || t.position.abs().max_element() > 1e100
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

    fn prepare(&mut self, skeleton: &Skeleton, chains: &[Chain], targets: &[Target], with_obstacles: bool) {
        // Consecutive solves of one chain (a crowd, a chain every frame) reuse the set-up.
        let key = (chains.len() == 1).then(|| PreparedKey {
            skeleton: skeleton.uid(),
            start: chains[0].start,
            end: chains[0].end,
            dofs: chains[0].dofs.len(),
            with_obstacles,
            orientation: targets[0].orientation.is_some(),
        });
        if key.is_some() && key == self.prepared {
            let t = targets[0];
            self.effectors[0].target = Target { orientation: t.orientation.map(|q| q.normalize()), ..t };
            return;
        }
        self.prepared = key;
        self.dofs.clear();
        self.effectors.clear();
        for (c, t) in chains.iter().zip(targets) {
            for d in &c.dofs {
                if chains.len() == 1 || !self.dofs.iter().any(|x| x.index == d.index) {
                    self.dofs.push(*d);
                }
            }
            let orientation = t.orientation.map(|q| q.normalize());
            self.effectors.push(Effector { bone: c.end, target: Target { orientation, ..*t } });
        }
        // Group dofs by bone, each bone's in channel order (the Jacobian walks them so).
        if chains.len() > 1 {
            self.dofs.sort_by_key(|d| (skeleton.bones[d.bone].dof_offset, d.index));
        }
        self.limits.clear();
        self.limits.extend(self.dofs.iter().map(|d| {
            let bone = &skeleton.bones[d.bone];
            bone.limits[d.index - bone.dof_offset]
        }));
        let anchored = chains[0].anchored;
        self.root_order = None;
        if anchored {
            let rot: Vec<usize> = skeleton.bones[0].dofs.iter().filter_map(|c| c.rotation_axis()).collect();
            self.root_order = Some(AxisOrder([rot[0], rot[1], rot[2]]));
        }
        self.fk_bones.clear();
        self.moved.clear();
        self.init_bones.clear();
        self.mark.clear();
        self.mark.resize(skeleton.bones.len(), false);
        for c in chains {
            for &b in &c.bones {
                self.mark[b] = true;
            }
        }
        for &q in &skeleton.order {
            let m = (anchored || with_obstacles) && self.dofs.iter().any(|d| Chain::moves(skeleton, d, q));
            if anchored || self.mark[q] || (with_obstacles && m) {
                self.fk_bones.push(q);
            } else if chains.iter().any(|c| skeleton.is_ancestor_or_self(q, c.bones[c.bones.len() - 1])) {
                // Ancestors of the chain: computed once per solve.
                self.init_bones.push(q);
            }
            if with_obstacles && m && skeleton.bones[q].length > 0.0 {
                self.moved.push(q);
            }
        }
        self.group_of.clear();
        self.group_of.resize(skeleton.bones.len(), u32::MAX);
        for (k, d) in self.dofs.iter().enumerate().rev() {
            self.group_of[d.bone] = k as u32;
        }
        let n = self.dofs.len();
        let blocks = self.effectors.iter().map(|e| 1 + e.target.orientation.is_some() as usize).sum::<usize>();
        self.axes.resize(n, DVec3::ZERO);
        self.joints.resize(n, DVec3::ZERO);
        self.jac.resize(blocks * n, DVec3::ZERO);
        self.err.resize(blocks, DVec3::ZERO);
        self.residual.resize(blocks, DVec3::ZERO);
        self.delta.resize(n, 0.0);
        self.pinned_delta.resize(n, 0.0);
        self.pinned.resize(n, false);
        self.saved.resize(n, 0.0);
        self.col_norms.resize(n, 0.0);
        let m = 3 * blocks;
        self.eig_values.resize(m, 0.0);
        self.w.resize(m, 0.0);
        self.eig_vectors.resize(m * m, 0.0);
        self.jtu.resize(n, 0.0);
    }

    /// Recomputes the bones the chain moves; re-anchors the start bone if needed.
    fn update_world(&mut self, skeleton: &Skeleton, pose: &mut [f64]) {
        self.fk(skeleton, pose);
        let (Some(a), Some(order)) = (self.anchor, self.root_order) else {
            return;
        };
        let cur = self.world[a.bone];
        let r = a.rotation * cur.rotation.transpose();
        let map = |p: DVec3| r * (p - cur.start) + a.position;
        let root = &skeleton.bones[0];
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
                *slot = root_start[axis] - skeleton.root_position[axis];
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

    /// FK of the moving bones; chain bones also get their dof axes and joints.
    fn fk(&mut self, skeleton: &Skeleton, pose: &[f64]) {
        self.trig.fit(pose.len());
        for idx in 0..self.fk_bones.len() {
            let i = self.fk_bones[idx];
            let k0 = self.group_of[i];
            if k0 == u32::MAX {
                self.world[i] = bone_world_cached(skeleton, pose, i, &self.world, &mut self.trig);
                continue;
            }
            let k0 = k0 as usize;
            let bone = &skeleton.bones[i];
            let values = &pose[bone.dof_offset..bone.dof_offset + bone.dofs.len()];
            let mut sincos = [(0.0, 1.0); 3];
            let mut axes = [0usize; 3];
            let mut r = 0;
            let mut t = DVec3::ZERO;
            let mut dl = 0.0;
            for (k, (c, &v)) in bone.dofs.iter().zip(values).enumerate() {
                if let Some(axis) = c.rotation_axis() {
                    sincos[r] = self.trig.sin_cos(bone.dof_offset + k, v);
                    axes[r] = axis;
                    r += 1;
                } else if let Some(axis) = c.translation_axis() {
                    t[axis] += v;
                } else if *c == Channel::L {
                    dl += v;
                }
            }
            let (frame, base) = match bone.parent {
                None => (bone.axis, skeleton.root_position),
                Some(p) => (self.world[p].rotation * bone.axis, self.world[p].end),
            };
            // The root translates in the world; other bones in their parent's axis frame.
            let start = match bone.parent {
                None => base + t,
                Some(_) if t == DVec3::ZERO => base,
                Some(_) => base + frame * t,
            };
            // M = R_r⋯R_1; the axis of angle j is frame·(R_r⋯R_{j+1})·e_j.
            let mut after = frame;
            for j in (0..r).rev() {
                let sign = if self.dofs[k0 + j].reversed { -1.0 } else { 1.0 };
                self.axes[k0 + j] = after.col(axes[j]) * sign;
                self.joints[k0 + j] = start;
                after = mul_axis_rotation(after, axes[j], sincos[j]);
            }
            // `after` is now frame·M.
            self.world[i] = match bone.parent {
                None => BoneWorld { start, end: start, rotation: after },
                Some(_) => {
                    let rotation = after * bone.axis.transpose();
                    BoneWorld { start, end: start + rotation * (bone.direction * (bone.length + dl)), rotation }
                }
            };
        }
    }

    /// Largest goal error and the weighted merit (root of summed squares).
    fn evaluate(&mut self) -> (f64, f64) {
        let mut worst = 0.0f64;
        let mut merit = 0.0;
        let mut b = 0;
        for e in &self.effectors {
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

    fn build_jacobian(&mut self, skeleton: &Skeleton) {
        let n = self.dofs.len();
        let mut block = 0;
        for e in &self.effectors {
            let w = e.target.weight;
            let tip = self.world[e.bone].end;
            for k in 0..n {
                let moves = Chain::moves(skeleton, &self.dofs[k], e.bone);
                self.jac[block * n + k] =
                    if moves { self.axes[k].cross(tip - self.joints[k]) * w } else { DVec3::ZERO };
            }
            block += 1;
            if e.target.orientation.is_some() {
                for k in 0..n {
                    let moves = Chain::moves(skeleton, &self.dofs[k], e.bone);
                    self.jac[block * n + k] = if moves { self.axes[k] * w } else { DVec3::ZERO };
                }
                block += 1;
            }
        }
    }
}

impl IkSolver {
    /// Error per block, each position error clamped to `clamp_len` (Buss's target clamping).
    fn clamped_error(&mut self, clamp_len: f64) {
        let mut b = 0;
        for e in &self.effectors {
            let d = self.err[b];
            let max = clamp_len * e.target.weight;
            self.residual[b] = if d.length() > max { d * (max / d.length()) } else { d };
            b += 1;
            if e.target.orientation.is_some() {
                self.residual[b] = self.err[b];
                b += 1;
            }
        }
    }

    /// Step for the residual with the clamping loop: a dof that would cross its
    /// limit moves to it, leaves the Jacobian, and the rest re-solve.
    fn step_with_limits(&mut self, pose: &[f64], settings: &IkSettings) {
        let n = self.dofs.len();
        self.pinned.iter_mut().for_each(|p| *p = false);
        self.pinned_delta.iter_mut().for_each(|p| *p = 0.0);
        let passes = if settings.respect_limits && settings.clamping_loop { n + 1 } else { 1 };
        for _ in 0..passes {
            self.compute_step(&settings.method);
            if !(settings.respect_limits && settings.clamping_loop) {
                break;
            }
            let mut pinned_any = false;
            for k in 0..n {
                if self.pinned[k] {
                    continue;
                }
                let (theta, d, l) = (pose[self.dofs[k].index], self.delta[k], self.limits[k]);
                let v = theta + d;
                if (v > l.max && d > 0.0) || (v < l.min && d < 0.0) {
                    let moved = l.clamp(v) - theta;
                    self.pinned[k] = true;
                    self.pinned_delta[k] = moved;
                    let blocks = self.err.len();
                    for b in 0..blocks {
                        self.residual[b] -= self.jac[b * n + k] * moved;
                        self.jac[b * n + k] = DVec3::ZERO;
                    }
                    pinned_any = true;
                }
            }
            if !pinned_any {
                break;
            }
        }
        for k in 0..n {
            if self.pinned[k] {
                self.delta[k] = self.pinned_delta[k];
            }
        }
    }

    /// Eigen-decomposes JJᵀ into `eig_values` (σ²) and `eig_vectors` (U, column-major).
    fn decompose(&mut self) {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        if blocks == 1 {
            let mut jjt = Matrix3::zeros();
            for j in &self.jac[..n] {
                let v = nalgebra::Vector3::new(j.x, j.y, j.z);
                jjt += v * v.transpose();
            }
            let eig = jjt.symmetric_eigen();
            for i in 0..3 {
                self.eig_values[i] = eig.eigenvalues[i].max(0.0);
                for r in 0..3 {
                    self.eig_vectors[i * 3 + r] = eig.eigenvectors[(r, i)];
                }
            }
            return;
        }
        // Stacked goals: the general symmetric eigen (allocates its result).
        let mut jjt = DMatrix::<f64>::zeros(m, m);
        for a in 0..blocks {
            for b in a..blocks {
                let mut s = [[0.0; 3]; 3];
                for k in 0..n {
                    let (x, y) = (self.jac[a * n + k], self.jac[b * n + k]);
                    for (r, xr) in x.to_array().iter().enumerate() {
                        for (c, yc) in y.to_array().iter().enumerate() {
                            s[r][c] += xr * yc;
                        }
                    }
                }
                for r in 0..3 {
                    for c in 0..3 {
                        jjt[(3 * a + r, 3 * b + c)] = s[r][c];
                        jjt[(3 * b + c, 3 * a + r)] = s[r][c];
                    }
                }
            }
        }
        let eig = jjt.symmetric_eigen();
        for i in 0..m {
            self.eig_values[i] = eig.eigenvalues[i].max(0.0);
            for r in 0..m {
                self.eig_vectors[i * m + r] = eig.eigenvectors[(r, i)];
            }
        }
    }

    /// `jtu = Jᵀ·u_i`; returns `u_iᵀ·residual`.
    fn project(&mut self, i: usize) -> f64 {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        let u = &self.eig_vectors[i * m..(i + 1) * m];
        let mut ue = 0.0;
        for b in 0..blocks {
            let ub = DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]);
            ue += ub.dot(self.residual[b]);
        }
        for k in 0..n {
            let mut s = 0.0;
            for b in 0..blocks {
                let j = self.jac[b * n + k];
                s += j.x * u[3 * b] + j.y * u[3 * b + 1] + j.z * u[3 * b + 2];
            }
            self.jtu[k] = s;
        }
        ue
    }

    /// Free-dof step for the current residual into `delta`.
    fn compute_step(&mut self, method: &IkMethod) {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        self.delta.iter_mut().for_each(|d| *d = 0.0);
        if let IkMethod::Transpose = method {
            // g = Jᵀe, then α = ⟨e, Jg⟩ / ⟨Jg, Jg⟩.
            for k in 0..n {
                self.delta[k] = (0..blocks).map(|b| self.jac[b * n + k].dot(self.residual[b])).sum();
            }
            let (mut num, mut den) = (0.0, 0.0);
            for b in 0..blocks {
                let jg: DVec3 = (0..n).map(|k| self.jac[b * n + k] * self.delta[k]).sum();
                num += self.residual[b].dot(jg);
                den += jg.length_squared();
            }
            let alpha = if den > 0.0 { num / den } else { 0.0 };
            self.delta.iter_mut().for_each(|d| *d *= alpha);
            return;
        }
        if let IkMethod::DampedLeastSquares { damping, adaptive: false } = *method
            && blocks == 1
        {
            // w = (JJᵀ + λ²I)⁻¹ e by Cholesky: no eigen needed.
            let l = damping * self.reach;
            let mut a = Matrix3::identity() * (l * l);
            for j in &self.jac[..n] {
                let v = nalgebra::Vector3::new(j.x, j.y, j.z);
                a += v * v.transpose();
            }
            let e = self.residual[0];
            let w = a.cholesky().map(|c| c.solve(&nalgebra::Vector3::new(e.x, e.y, e.z)));
            if let Some(w) = w {
                let w = DVec3::new(w.x, w.y, w.z);
                for k in 0..n {
                    self.delta[k] = self.jac[k].dot(w);
                }
            }
            return;
        }
        self.decompose();
        let largest = self.eig_values[..m].iter().fold(0.0f64, |a, b| a.max(*b)).sqrt();
        let smallest = self.eig_values[..m].iter().fold(f64::INFINITY, |a, b| a.min(*b)).sqrt();
        // Column norms per goal block, for SDLS.
        if let IkMethod::SelectivelyDamped { .. } = method {
            for k in 0..n {
                self.col_norms[k] = (0..blocks).map(|b| self.jac[b * n + k].length()).sum();
            }
        }
        if let IkMethod::SelectivelyDamped { max_angle } = *method {
            for i in 0..m {
                let s2 = self.eig_values[i];
                let sigma = s2.sqrt();
                if sigma <= 1e-12 * largest.max(1e-300) {
                    continue;
                }
                let ue = self.project(i);
                // v_i = Jᵀu_i / σ_i.
                let u = &self.eig_vectors[i * m..(i + 1) * m];
                let big_n: f64 = (0..blocks).map(|b| DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]).length()).sum();
                let big_m: f64 = (0..n).map(|k| (self.jtu[k] / sigma).abs() * self.col_norms[k]).sum::<f64>() / sigma;
                let gamma = max_angle * if big_m > 0.0 { (big_n / big_m).min(1.0) } else { 1.0 };
                let f = ue / s2;
                let largest_phi = (0..n).fold(0.0f64, |a, k| a.max((f * self.jtu[k]).abs()));
                let scale = if largest_phi > gamma { gamma / largest_phi } else { 1.0 };
                for k in 0..n {
                    self.delta[k] += f * scale * self.jtu[k];
                }
            }
        } else {
            // Δθ = Jᵀ·w with w = Σ u_i (u_iᵀe) / f(σ_i²): one pass over J.
            let l2 = match *method {
                IkMethod::DampedLeastSquares { damping, adaptive } => {
                    let l = damping * self.reach;
                    let eps = 2.0 * l;
                    if !adaptive {
                        l * l
                    } else if smallest < eps {
                        (1.0 - (smallest / eps).powi(2)) * l * l
                    } else {
                        0.0
                    }
                }
                _ => 0.0,
            };
            let threshold = match *method {
                IkMethod::PseudoInverse { threshold } => threshold,
                _ => 0.0,
            };
            self.w[..m].iter_mut().for_each(|x| *x = 0.0);
            for i in 0..m {
                let s2 = self.eig_values[i];
                let sigma = s2.sqrt();
                if sigma <= threshold || sigma <= 1e-12 * largest.max(1e-300) {
                    continue;
                }
                let u = &self.eig_vectors[i * m..(i + 1) * m];
                let ue: f64 =
                    (0..blocks).map(|b| DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]).dot(self.residual[b])).sum();
                let f = ue / (s2 + l2);
                for (w, u) in self.w[..m].iter_mut().zip(u) {
                    *w += f * u;
                }
            }
            for k in 0..n {
                let mut s = 0.0;
                for b in 0..blocks {
                    s += self.jac[b * n + k].dot(DVec3::new(self.w[3 * b], self.w[3 * b + 1], self.w[3 * b + 2]));
                }
                self.delta[k] = s;
            }
        }
        if let IkMethod::SelectivelyDamped { max_angle } = method {
            limit_step(&mut self.delta, *max_angle);
        }
        if self.delta.iter().any(|d| !d.is_finite()) {
            self.delta.iter_mut().for_each(|d| *d = 0.0);
        }
    }

    /// Smallest signed clearance between moved bones and obstacles; with
    /// `collect`, also records every contact closer than `margin`.
    fn clearance(&mut self, obstacles: &[Obstacle], margin: f64, collect: bool) -> f64 {
        if collect {
            self.near.clear();
        }
        let mut min = f64::INFINITY;
        for o in obstacles {
            let r = o.bounding_radius();
            for &q in &self.moved {
                let (a, b) = (self.world[q].start, self.world[q].end);
                // Cheap cull: the segment's distance to the bounding sphere.
                let d = b - a;
                let t = ((o.center - a).dot(d) / d.length_squared().max(1e-300)).clamp(0.0, 1.0);
                let far = (a + d * t - o.center).length() - r;
                if far > margin {
                    min = min.min(far);
                    continue;
                }
                let contact = o.segment_contact(a, b);
                min = min.min(contact.distance);
                if collect && contact.distance < margin {
                    self.near.push(Near { bone: q, contact });
                }
            }
        }
        min
    }

    /// Deflects `delta` so no near contact closes more than half its gap
    /// (an inequality task above the goal), then re-applies the limits.
    fn avoid(&mut self, skeleton: &Skeleton, pose: &[f64], settings: &IkSettings) {
        let n = self.dofs.len();
        if self.near.is_empty() {
            return;
        }
        self.rows.clear();
        self.rhs.clear();
        for c in &self.near {
            for k in 0..n {
                let moves = Chain::moves(skeleton, &self.dofs[k], c.bone);
                let v = if moves {
                    c.contact.normal.dot(self.axes[k].cross(c.contact.point - self.joints[k]))
                } else {
                    0.0
                };
                self.rows.push(v);
            }
            self.rhs.push(-0.5 * c.contact.distance);
        }
        for _ in 0..10 {
            let mut worst = 0.0f64;
            for (row, rhs) in self.rows.chunks_exact(n).zip(&self.rhs) {
                let dot: f64 = row.iter().zip(&self.delta).map(|(a, d)| a * d).sum();
                let norm2: f64 = row.iter().map(|a| a * a).sum();
                if dot < *rhs && norm2 > 1e-300 {
                    worst = worst.max(rhs - dot);
                    let f = (rhs - dot) / norm2;
                    self.delta.iter_mut().zip(row).for_each(|(d, a)| *d += f * a);
                }
            }
            if settings.respect_limits {
                for k in 0..n {
                    let theta = pose[self.dofs[k].index];
                    self.delta[k] = self.limits[k].clamp(theta + self.delta[k]) - theta;
                }
            }
            if worst < 1e-12 {
                break;
            }
        }
    }
}

/// Scales `delta` so no entry exceeds `max` in size.
fn limit_step(delta: &mut [f64], max: f64) {
    let largest = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if largest > max {
        let s = max / largest;
        delta.iter_mut().for_each(|d| *d *= s);
    }
}

/// Random valid ASF/AMC files of the project's own, for the tests below.
#[cfg(test)]
#[path = "../../../tests/support/random_acclaim.rs"]
mod random_acclaim;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acclaim::{parse_amc, parse_asf};
    use crate::kinematics::{LoadOptions, Motion, forward_kinematics};

    fn load(asf: &str, amc: &str) -> (Skeleton, Motion) {
        let root = env!("CARGO_MANIFEST_DIR");
        load_bytes(&std::fs::read(format!("{root}/{asf}")).unwrap(), &std::fs::read(format!("{root}/{amc}")).unwrap())
    }

    fn load_bytes(asf: &[u8], amc: &[u8]) -> (Skeleton, Motion) {
        let a = parse_asf(asf).unwrap();
        let m = parse_amc(amc, &a).unwrap();
        let o = LoadOptions::default();
        let s = Skeleton::from_asf(&a, &o);
        let motion = Motion::from_amc(&m, &s, &o);
        (s, motion)
    }

    /// A tiny deterministic generator (no dev-dependency needed in unit tests).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn random_pose(s: &Skeleton, base: &[f64], rng: &mut Lcg) -> Vec<f64> {
        let mut p = base.to_vec();
        for b in &s.bones {
            for (k, c) in b.dofs.iter().enumerate() {
                if c.rotation_axis().is_some() {
                    p[b.dof_offset + k] = (rng.next() - 0.5) * 3.0;
                }
            }
        }
        p
    }

    /// Effector position as the solver sees it (anchored for two-branch chains).
    fn tip(solver: &mut IkSolver, s: &Skeleton, pose: &[f64], end: usize) -> DVec3 {
        let mut p = pose.to_vec();
        solver.update_world(s, &mut p);
        solver.world[end].end
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let cases = [
            (
                "assets/mannequin/mannequin.asf",
                "assets/mannequin/idle.amc",
                vec![
                    ("lowerback", "rfingers"),
                    ("lfingers", "rfingers"),
                    ("root", "head"),
                    ("lhipjoint", "ltoes"),
                    ("rtoes", "lthumb"),
                ],
            ),
            ("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc", vec![]),
        ];
        // Random skeletons of our own: any tree, axis order, dof subset and unit.
        let generated: Vec<_> = [3, 11, 29, 47].map(random_acclaim::generate).into();
        let mut rng = Lcg(7);
        let mut checked = 0;
        let files = cases
            .into_iter()
            .map(|(asf, amc, named)| {
                let root = env!("CARGO_MANIFEST_DIR");
                (
                    std::fs::read(format!("{root}/{asf}")).unwrap(),
                    std::fs::read(format!("{root}/{amc}")).unwrap(),
                    named,
                )
            })
            .chain(generated.iter().map(|g| (g.asf.clone().into_bytes(), g.amc.clone().into_bytes(), vec![])));
        for (asf, amc, named) in files {
            let (s, m) = load_bytes(&asf, &amc);
            let mut pairs: Vec<(usize, usize)> =
                named.iter().map(|(a, b)| (s.bone_index(a).unwrap(), s.bone_index(b).unwrap())).collect();
            if pairs.is_empty() {
                // Random bone pairs, both ancestor chains and chains through a common ancestor.
                let n = s.bones.len();
                for _ in 0..6 {
                    pairs.push(((rng.next() * n as f64) as usize, (rng.next() * n as f64) as usize));
                }
            }
            for (start, end) in pairs {
                let Ok(chain) = Chain::new(&s, start, end) else {
                    continue;
                };
                for _ in 0..3 {
                    let pose = random_pose(&s, m.frame(0), &mut rng);
                    let mut solver = IkSolver::new();
                    let target = Target::at(DVec3::ZERO);
                    solver.prepare(&s, std::slice::from_ref(&chain), std::slice::from_ref(&target), false);
                    solver.world.resize(s.bones.len(), BoneWorld::default());
                    forward_kinematics(&s, &pose, &mut solver.world);
                    solver.anchor = chain.anchored.then(|| Anchor {
                        bone: chain.start,
                        rotation: solver.world[chain.start].rotation,
                        position: solver.world[chain.start].start,
                    });
                    let mut p = pose.clone();
                    solver.update_world(&s, &mut p);
                    solver.build_jacobian(&s);
                    let n = solver.dofs.len();
                    let scale = chain.reach.max(1.0);
                    for k in 0..n {
                        let h = 1e-6;
                        let idx = solver.dofs[k].index;
                        let (mut a, mut b) = (pose.clone(), pose.clone());
                        a[idx] += h;
                        b[idx] -= h;
                        let mut probe = solver.clone();
                        let fd = (tip(&mut probe, &s, &a, end) - tip(&mut probe, &s, &b, end)) / (2.0 * h);
                        let col = solver.jac[k];
                        let err = (fd - col).length() / scale;
                        assert!(err <= 1e-6, "{:?} chain {start}->{end} dof {k}: {col} vs {fd}", s.name);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 200, "only {checked} columns checked");
    }

    #[test]
    fn solver_fk_matches_forward_kinematics() {
        let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc");
        let chain = Chain::from_names(&s, "root", "lfingers").unwrap();
        let mut solver = IkSolver::new();
        let mut pose = m.frame(40).to_vec();
        let settings = IkSettings { max_iterations: 0, ..IkSettings::default() };
        solver.solve(&s, &chain, &Target::at(DVec3::ZERO), &mut pose, &[], &settings).unwrap();
        let mut world = Vec::new();
        forward_kinematics(&s, &pose, &mut world);
        // Bit for bit: the solver's placements are the forward pass's.
        for &b in &chain.bones {
            assert_eq!(world[b], solver.world()[b], "{}", s.bones[b].name);
        }
    }
}
