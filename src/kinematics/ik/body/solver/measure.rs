//! Placing the bones and measuring the goals: the forward pass with each dof's world axis
//! and joint, each goal's error and Jacobian, and the clearance to obstacles.

use super::state::{BodySolver, LEVELS, Measure};
use crate::kinematics::Skeleton;
use crate::kinematics::forward::{BoneWorld, FkStep, bone_world, bone_world_cached};
use crate::kinematics::ik::body::{Body, Task};
use crate::kinematics::ik::obstacle::Obstacle;
use glam::{DQuat, DVec3};

impl BodySolver {
    /// FK of every bone, with each rotation dof's world axis and joint.
    pub(in crate::kinematics::ik::body) fn fk(&mut self, skeleton: &Skeleton, pose: &[f64]) {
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
    pub(in crate::kinematics::ik::body) fn evaluate(&mut self, body: &Body) -> Measure {
        let mut merit = [0.0; LEVELS];
        let mut worst = 0.0f64;
        for (g, goal) in body.goals.iter().enumerate() {
            let w = self.world[goal.bone];
            let (vector, error) = match goal.task {
                Task::Position(p) | Task::Pin(p) | Task::Plant(p) => {
                    // (A plant's joint is held where `hold_plants` put it, and not at all once
                    // its plant's task is another.)
                    let d = match body.anchors[g] {
                        None => p - w.end,
                        Some(_) if body.holds(g) => self.anchor_points[g] - self.anchor_on(g, &w),
                        Some(_) => DVec3::ZERO,
                    };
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
            // (A plant's error is its tip's or its joint's, the larger.)
            if let Some(p) = body.anchors[g] {
                self.errors[p] = self.errors[p].max(error);
            }
            merit[goal.task.level()] += self.err[g].length_squared();
            // (A goal of weight 0 is off: it neither moves the pose nor holds the solve.)
            if goal.task.is_hard() && goal.weight != 0.0 {
                worst = worst.max(error);
            }
        }
        Measure { merit: merit.map(f64::sqrt), worst }
    }

    /// Where goal `g` holds a plant's bone, placed at `w`: the point rigid with it that the
    /// solve's start put where it holds it (its joint, or its first child's for a bone of
    /// no length); its tip for other goals.
    #[inline]
    fn anchor_on(&self, g: usize, w: &BoneWorld) -> DVec3 {
        w.end + w.rotation * self.anchor_local.get(g).copied().unwrap_or(DVec3::ZERO)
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
    pub(in crate::kinematics::ik::body) fn jacobian(&mut self, skeleton: &Skeleton, body: &Body) {
        let n = body.dofs.len();
        for (g, goal) in body.goals.iter().enumerate() {
            let w = self.world[goal.bone];
            let limb = self.limb(body, g);
            // (The point a position, pin or plant holds: the tip, or a plant's joint.)
            let held = match body.anchors[g] {
                None => Some(w.end),
                Some(_) => body.holds(g).then(|| self.anchor_on(g, &w)),
            };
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
                    Task::Position(_) | Task::Pin(_) | Task::Plant(_) => held.map_or(DVec3::ZERO, velocity),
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

    /// The smallest signed clearance of the moving bones (and the joint offsets between
    /// them) to any obstacle, less `margin`; `inf` with none.
    pub(super) fn clearance(&self, skeleton: &Skeleton, obstacles: &[Obstacle], margin: f64) -> f64 {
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
