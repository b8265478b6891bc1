//! The Jacobian solve loop: SVD pseudo-inverse, DLS, SDLS and transpose.

use super::IkError;
use super::chain::{Chain, ChainDof};
use super::obstacle::{Contact, Obstacle};
use crate::acclaim::AxisOrder;
use crate::kinematics::forward::{BoneWorld, forward_kinematics_of};
use crate::kinematics::rotation::{axis_rotation, euler_angles, unit_axis};
use crate::kinematics::{Limit, Skeleton};
use glam::{DMat3, DQuat, DVec3};
use nalgebra::{DMatrix, Matrix3};

/// How each iteration turns the task error into joint changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkMethod {
    /// SVD pseudo-inverse; singular values at or below `threshold` are dropped.
    PseudoInverse {
        /// Singular-value cut-off.
        threshold: f64,
    },
    /// Damped least squares with damping `damping`. With `adaptive`, the damping
    /// fades to zero as the smallest singular value grows past `2·damping`.
    DampedLeastSquares {
        /// Damping λ.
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
    /// The method's name as used on command lines (`pinv`, `dls`, `sdls`, `transpose`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::PseudoInverse { .. } => "pinv",
            Self::DampedLeastSquares { .. } => "dls",
            Self::SelectivelyDamped { .. } => "sdls",
            Self::Transpose => "transpose",
        }
    }

    /// The default settings of the method called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "pinv" => Self::PseudoInverse { threshold: 1e-4 },
            "dls" => Self::DampedLeastSquares {
                damping: 0.05,
                adaptive: true,
            },
            "sdls" => Self::SelectivelyDamped {
                max_angle: std::f64::consts::FRAC_PI_4,
            },
            "transpose" => Self::Transpose,
            _ => return None,
        })
    }
}

/// Settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// Pseudo-inverse with a full step and a backtracking line search: on the
    /// benchmark set it converges in the fewest iterations of the four methods.
    fn default() -> Self {
        Self {
            method: IkMethod::PseudoInverse { threshold: 1e-4 },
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
        Self {
            position,
            orientation: None,
            weight: 1.0,
        }
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StopReason {
    /// Every goal is within tolerance.
    Converged,
    /// The error stopped falling (an unreachable or blocked target).
    Stalled,
    /// The iteration cap was hit.
    #[default]
    IterationCap,
    /// The input was refused; the pose is unchanged.
    InvalidInput,
}

/// The outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
}

impl IkStatus {
    /// The status of a refused solve.
    pub fn invalid() -> Self {
        Self {
            converged: false,
            reason: StopReason::InvalidInput,
            iterations: 0,
            error: f64::NAN,
            min_clearance: f64::INFINITY,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Effector {
    bone: usize,
    target: Target,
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
    eig_values: Vec<f64>,
    eig_vectors: Vec<f64>,
    jtu: Vec<f64>,
    col_norms: Vec<f64>,
    near: Vec<Near>,
    rows: Vec<f64>,
    rhs: Vec<f64>,
    anchor: Option<Anchor>,
    root_order: Option<AxisOrder>,
}

impl IkSolver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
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
        self.prepare(skeleton, chains, targets, !obstacles.is_empty());
        let reach = chains
            .iter()
            .map(|c| c.reach)
            .fold(0.0, f64::max)
            .max(1e-12);
        let margin = settings.obstacle_margin * reach;
        let clamp_len = settings.target_clamp * reach;

        crate::kinematics::forward_kinematics(skeleton, pose, &mut self.world);
        self.anchor = chains.first().filter(|c| c.anchored).map(|c| Anchor {
            bone: c.start,
            rotation: self.world[c.start].rotation,
            position: self.world[c.start].start,
        });
        if settings.respect_limits {
            for (d, l) in self.dofs.iter().zip(&self.limits) {
                pose[d.index] = l.clamp(pose[d.index]);
            }
            self.update_world(skeleton, pose, true);
        }
        let (mut error, mut merit) = self.evaluate();
        let mut clearance = self.clearance(obstacles, margin, false);
        let mut status = IkStatus {
            min_clearance: clearance,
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
            self.build_jacobian(skeleton, pose);
            self.clamped_error(clamp_len);
            self.step_with_limits(pose, settings);
            if !obstacles.is_empty() {
                self.clearance(obstacles, margin, true);
                self.avoid(skeleton, pose, settings);
            }
            limit_step(&mut self.delta, settings.max_angle_step);
            for (v, d) in self.saved.iter_mut().zip(&self.dofs) {
                *v = pose[d.index];
            }
            let root = skeleton.bones[0].dof_offset
                ..skeleton.bones[0].dof_offset + skeleton.bones[0].dofs.len();
            let saved_root: [f64; 6] = std::array::from_fn(|i| {
                if i < root.len() {
                    pose[root.start + i]
                } else {
                    0.0
                }
            });
            let mut accepted = false;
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
                self.update_world(skeleton, pose, false);
                let (e, m) = self.evaluate();
                let c = self.clearance(obstacles, margin, false);
                if m < merit && m.is_finite() && c >= clearance.min(0.0) {
                    stalls = if merit - m < 1e-7 * merit {
                        stalls + 1
                    } else {
                        0
                    };
                    (error, merit, clearance) = (e, m, c);
                    status.min_clearance = status.min_clearance.min(c);
                    accepted = true;
                    break;
                }
                scale *= 0.5;
            }
            if !accepted {
                for (k, d) in self.dofs.iter().enumerate() {
                    pose[d.index] = self.saved[k];
                }
                pose[root.clone()].copy_from_slice(&saved_root[..root.len()]);
                self.update_world(skeleton, pose, false);
            }
            if !accepted || stalls >= settings.stall_iterations {
                status.reason = StopReason::Stalled;
                break;
            }
        }
        status.iterations = iteration;
        status.error = error;
        Ok(status)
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
            return Err(IkError::BadProblem(
                "chains through a common ancestor cannot be stacked",
            ));
        }
        if chains.iter().any(|c| c.dofs.is_empty()) {
            return Err(IkError::NoDofs);
        }
        if chains
            .iter()
            .any(|c| c.end >= skeleton.bones.len() || c.dofs.iter().any(|d| d.index >= pose.len()))
        {
            return Err(IkError::BadProblem(
                "chain does not belong to this skeleton",
            ));
        }
        if pose.len() != skeleton.dof_count {
            return Err(IkError::BadProblem("pose does not belong to this skeleton"));
        }
        for t in targets {
            let q_ok = t
                .orientation
                .is_none_or(|q| q.is_finite() && q.length_squared() > 1e-12);
            if !t.position.is_finite() || !q_ok || !t.weight.is_finite() || t.weight < 0.0 {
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

    fn prepare(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        with_obstacles: bool,
    ) {
        self.dofs.clear();
        self.effectors.clear();
        for (c, t) in chains.iter().zip(targets) {
            for d in &c.dofs {
                if !self.dofs.iter().any(|x| x.index == d.index) {
                    self.dofs.push(*d);
                }
            }
            let orientation = t.orientation.map(|q| q.normalize());
            self.effectors.push(Effector {
                bone: c.end,
                target: Target { orientation, ..*t },
            });
        }
        // Group dofs by bone, each bone's in channel order (the Jacobian walks them so).
        self.dofs
            .sort_by_key(|d| (skeleton.bones[d.bone].dof_offset, d.index));
        self.limits.clear();
        self.limits.extend(self.dofs.iter().map(|d| {
            let bone = &skeleton.bones[d.bone];
            bone.limits[d.index - bone.dof_offset]
        }));
        let anchored = chains[0].anchored;
        self.root_order = None;
        if anchored {
            let rot: Vec<usize> = skeleton.bones[0]
                .dofs
                .iter()
                .filter_map(|c| c.rotation_axis())
                .collect();
            self.root_order = Some(AxisOrder([rot[0], rot[1], rot[2]]));
        }
        let moved = |q: usize| self.dofs.iter().any(|d| Chain::moves(skeleton, d, q));
        self.fk_bones.clear();
        self.moved.clear();
        for &q in &skeleton.order {
            let on_chain = chains.iter().any(|c| c.bones.contains(&q));
            let m = moved(q);
            if anchored || on_chain || (with_obstacles && m) {
                self.fk_bones.push(q);
            }
            if with_obstacles && m && skeleton.bones[q].length > 0.0 {
                self.moved.push(q);
            }
        }
        let n = self.dofs.len();
        let blocks = self
            .effectors
            .iter()
            .map(|e| 1 + e.target.orientation.is_some() as usize)
            .sum::<usize>();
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
        self.eig_vectors.resize(m * m, 0.0);
        self.jtu.resize(n, 0.0);
    }

    /// Recomputes the bones the chain moves; re-anchors the start bone if needed.
    fn update_world(&mut self, skeleton: &Skeleton, pose: &mut [f64], _first: bool) {
        forward_kinematics_of(skeleton, pose, &self.fk_bones, &mut self.world);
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
                let rv = if rv.length() > std::f64::consts::PI {
                    (-(q * current.inverse())).to_scaled_axis()
                } else {
                    rv
                };
                self.err[b] = rv * e.target.weight;
                worst = worst.max(rv.length());
                merit += self.err[b].length_squared();
                b += 1;
            }
        }
        (worst, merit.sqrt())
    }

    fn build_jacobian(&mut self, skeleton: &Skeleton, pose: &[f64]) {
        let n = self.dofs.len();
        let mut k = 0;
        while k < n {
            let b = self.dofs[k].bone;
            let bone = &skeleton.bones[b];
            let frame = match bone.parent {
                None => bone.axis,
                Some(p) => self.world[p].rotation * bone.axis,
            };
            let joint = self.world[b].start;
            let group = self.dofs[k..].iter().take_while(|d| d.bone == b).count();
            // M = R_r⋯R_1: the axis of angle j is frame·(R_r⋯R_{j+1})·e_j.
            let mut after = DMat3::IDENTITY;
            let mut j = group;
            for (slot, c) in bone.dofs.iter().enumerate().rev() {
                let Some(axis) = c.rotation_axis() else {
                    continue;
                };
                j -= 1;
                let sign = if self.dofs[k + j].reversed { -1.0 } else { 1.0 };
                self.axes[k + j] = frame * (after * unit_axis(axis)) * sign;
                self.joints[k + j] = joint;
                after = after * axis_rotation(axis, pose[bone.dof_offset + slot]);
            }
            k += group;
        }
        let mut block = 0;
        for e in &self.effectors {
            let w = e.target.weight;
            let tip = self.world[e.bone].end;
            for k in 0..n {
                let moves = Chain::moves(skeleton, &self.dofs[k], e.bone);
                self.jac[block * n + k] = if moves {
                    self.axes[k].cross(tip - self.joints[k]) * w
                } else {
                    DVec3::ZERO
                };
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
            self.residual[b] = if d.length() > max {
                d * (max / d.length())
            } else {
                d
            };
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
        let passes = if settings.respect_limits && settings.clamping_loop {
            4
        } else {
            1
        };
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
                self.delta[k] = (0..blocks)
                    .map(|b| self.jac[b * n + k].dot(self.residual[b]))
                    .sum();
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
        self.decompose();
        let largest = self.eig_values[..m]
            .iter()
            .fold(0.0f64, |a, b| a.max(*b))
            .sqrt();
        let smallest = self.eig_values[..m]
            .iter()
            .fold(f64::INFINITY, |a, b| a.min(*b))
            .sqrt();
        // Column norms per goal block, for SDLS.
        if let IkMethod::SelectivelyDamped { .. } = method {
            for k in 0..n {
                self.col_norms[k] = (0..blocks).map(|b| self.jac[b * n + k].length()).sum();
            }
        }
        for i in 0..m {
            let s2 = self.eig_values[i];
            let sigma = s2.sqrt();
            if sigma <= 1e-12 * largest.max(1e-300) {
                continue;
            }
            match *method {
                IkMethod::PseudoInverse { threshold } => {
                    if sigma <= threshold {
                        continue;
                    }
                    let ue = self.project(i);
                    let f = ue / s2;
                    for k in 0..n {
                        self.delta[k] += f * self.jtu[k];
                    }
                }
                IkMethod::DampedLeastSquares { damping, adaptive } => {
                    let eps = 2.0 * damping;
                    let l2 = if !adaptive {
                        damping * damping
                    } else if smallest < eps {
                        (1.0 - (smallest / eps).powi(2)) * damping * damping
                    } else {
                        0.0
                    };
                    let ue = self.project(i);
                    let f = ue / (s2 + l2);
                    for k in 0..n {
                        self.delta[k] += f * self.jtu[k];
                    }
                }
                IkMethod::SelectivelyDamped { max_angle } => {
                    let ue = self.project(i);
                    // v_i = Jᵀu_i / σ_i.
                    let u = &self.eig_vectors[i * m..(i + 1) * m];
                    let big_n: f64 = (0..blocks)
                        .map(|b| DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]).length())
                        .sum();
                    let big_m: f64 = (0..n)
                        .map(|k| (self.jtu[k] / sigma).abs() * self.col_norms[k])
                        .sum::<f64>()
                        / sigma;
                    let gamma = max_angle
                        * if big_m > 0.0 {
                            (big_n / big_m).min(1.0)
                        } else {
                            1.0
                        };
                    let f = ue / s2;
                    let largest_phi = (0..n).fold(0.0f64, |a, k| a.max((f * self.jtu[k]).abs()));
                    let scale = if largest_phi > gamma {
                        gamma / largest_phi
                    } else {
                        1.0
                    };
                    for k in 0..n {
                        self.delta[k] += f * scale * self.jtu[k];
                    }
                }
                IkMethod::Transpose => unreachable!("handled above"),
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
                    c.contact
                        .normal
                        .dot(self.axes[k].cross(c.contact.point - self.joints[k]))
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
                    self.delta
                        .iter_mut()
                        .zip(row)
                        .for_each(|(d, a)| *d += f * a);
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
