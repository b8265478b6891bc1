//! A trial pose placed and measured: ball joints composed, cones clamped, the world updated
//! (and re-anchored), the goals' errors and merit, and the weighted Jacobian.

use super::state::{IkSolver, ball_rotation};
use crate::kinematics::euler_zyx_near;
use crate::kinematics::rotation::euler_angles;
use crate::kinematics::{ConeLimit, Limit, Skeleton};
use glam::{DQuat, DVec3};

impl IkSolver {
    /// Each ball joint's triple after `scale` of the step from the saved pose: `M·exp(s·δ)`,
    /// as the Euler triple nearest the saved one.
    pub(super) fn compose_balls(&self, pose: &mut [f64], scale: f64) {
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
    pub(super) fn clamp_cones(&self, pose: &mut [f64]) -> bool {
        clamp_into(pose, [], self.plan.cones.iter().copied())
    }

    /// Recomputes the bones the chain moves; re-anchors the start bone if needed.
    pub(super) fn update_world(&mut self, skeleton: &Skeleton, pose: &mut [f64]) {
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
    pub(super) fn evaluate(&mut self) -> (f64, f64) {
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

    pub(super) fn build_jacobian(&mut self) {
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

/// Moves each dof of `limits` (pose index, limit) in `pose` into its limit, then each ball
/// joint of `cones` (the pose index of its `rx`, its cone) into its cone; whether any moved.
pub(super) fn clamp_into(
    pose: &mut [f64],
    limits: impl IntoIterator<Item = (usize, Limit)>,
    cones: impl IntoIterator<Item = (usize, ConeLimit)>,
) -> bool {
    let mut changed = false;
    for (i, l) in limits {
        let v = l.clamp(pose[i]);
        changed |= v != pose[i];
        pose[i] = v;
    }
    for (rx, cone) in cones {
        changed |= cone.clamp_angles(&mut pose[rx..rx + 3]);
    }
    changed
}
