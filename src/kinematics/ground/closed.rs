//! A grounded leg in closed form: the ball pinned and the foot turned, without iterating.
//!
//! The foot's turn puts the ankle: the ball's target less the foot's way turned. The limb
//! (thigh and shin) reaches the ankle in closed form, which leaves one freedom, its swivel
//! about the line from hip to ankle. A foot with two rotation dofs cannot turn about its
//! third axis, so the swivel is the one that turns the shin until that axis needs no turn:
//! `(R(to, ψ)·w)·q = 0`, a sine and a cosine. The foot's two dofs then take the rest of the
//! turn. Where a limit holds the foot or the thigh short, the ball misses by a little, and
//! the ankle is moved by as much and the leg solved again.

use super::Leg;
use crate::kinematics::forward::place_bone;
use crate::kinematics::ik::limb::{Fold, TwoBone};
use crate::kinematics::ik::{IkSettings, Limb};
use crate::kinematics::rotation::{UnitTurn, euler_angles_near, nearest_twin};
use crate::kinematics::{AxisOrder, BoneWorld, Skeleton};
use glam::{DMat3, DQuat, DVec3};

/// Solves at most this many times, each with the ankle moved by the ball's miss.
const ROUNDS: usize = 4;

/// A leg whose thigh has three rotation dofs, whose shin has a hinge and whose foot has two
/// rotation dofs (no offsets, translations or cones on the foot).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ClosedLeg {
    two: TwoBone,
    foot: usize,
    toes: Option<usize>,
    /// The foot's two dofs' pose indices, in channel order.
    dofs: [usize; 2],
    /// Their axes, then the axis the foot cannot turn about.
    axes: [usize; 3],
    /// The ball, from the ankle, in the foot's world frame.
    ball: DVec3,
}

/// How far a grounded leg's foot ended from its goals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegMiss {
    /// The ball's distance from its target.
    pub slip: f64,
    /// The foot's angle from its turn (radians).
    pub turn: f64,
}

impl ClosedLeg {
    /// `leg` in closed form, if its bones allow it; `rest` is the skeleton's rest FK.
    pub(crate) fn new(skeleton: &Skeleton, leg: &Leg, rest: &[BoneWorld]) -> Option<Self> {
        let two = TwoBone::new(skeleton, Limb::leg(skeleton, leg.thigh, leg.shin, leg.foot)?)?;
        let foot = &skeleton.bones()[leg.foot];
        let rotations: Vec<(usize, usize)> = foot.rotation_dofs().collect();
        let [(i0, a0), (i1, a1)] = rotations[..] else { return None };
        if a0 == a1 || foot.dofs.len() != 2 || foot.offset != DVec3::ZERO || foot.cone.is_some() {
            return None;
        }
        let ball = leg.sole(rest)[1] - rest[leg.foot].start;
        Some(Self {
            two,
            foot: leg.foot,
            toes: leg.toes,
            dofs: [i0, i1],
            axes: [a0, a1, 3 - a0 - a1],
            ball: rest[leg.foot].rotation.transpose() * ball,
        })
    }

    /// Sets the leg of `pose` so that its ball is at `target` and its foot's world rotation
    /// is `turn`, inside the limits where `settings` respect them, as far as they allow.
    /// `world` is scratch: the leg's bones, toes included, and their ancestors are placed in
    /// it. `None`, and the leg's dofs partly set, where the limb cannot reach in closed form.
    pub(crate) fn solve(
        &self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        target: DVec3,
        turn: DQuat,
        settings: &IkSettings,
        world: &mut Vec<BoneWorld>,
    ) -> Option<LegMiss> {
        let (limits, tolerance) = (settings.respect_limits, settings.tolerance);
        let foot = &skeleton.bones()[self.foot];
        let (shin, turn) = (self.two.limb.lower, DMat3::from_quat(turn));
        // The foot's frame `C` and `post`, as the FK applies them: W = S·C·M·post.
        let (axis, post) = (foot.axis, foot.post().unwrap_or(DMat3::IDENTITY));
        let wanted = turn * post.transpose();
        let q = wanted * DVec3::AXES[self.axes[0]];
        let order = AxisOrder([self.axes[0], self.axes[2], self.axes[1]]);
        let now = self.dofs.map(|i| pose[i]);
        let mut ankle = target - turn * self.ball;
        self.two.place(skeleton, pose, world, true);
        let mut miss = LegMiss { slip: f64::INFINITY, turn: f64::INFINITY };
        for _ in 0..ROUNDS {
            let bend = self.two.bend(skeleton, ankle, pose, limits, world, Fold::Nearer)?;
            // The swivel that leaves the foot's missing axis unturned: f(ψ) = c + A·cos ψ + B·sin ψ = 0.
            let w = bend.lower_rotation(UnitTurn::default(), world[shin].rotation) * axis * DVec3::AXES[self.axes[1]];
            let w_across = w - bend.to * w.dot(bend.to);
            let (a, b, c) = (w_across.dot(q), bend.to.cross(w).dot(q), w.dot(bend.to) * bend.to.dot(q));
            // (The root nearest the animation's swivel, or the nearest to a root where none is.)
            let root = UnitTurn::roots(a, b, -c)
                .filter(|_| a.hypot(b) > 1e-12)
                .map_or(UnitTurn::default(), |[x, y]| if y.cos > x.cos { y } else { x });
            let swivel = self.two.settle(skeleton, &bend, root, limits)?;
            let s = bend.lower_rotation(swivel.turn, world[shin].rotation);
            self.two.apply(pose, &bend, &swivel);
            // The foot's two angles: M = (S·C)ᵀ·turn·postᵀ, its third angle dropped.
            let m = (s * axis).transpose() * wanted;
            let [first, _, second] = nearest_twin(euler_angles_near(order, m), [now[0], 0.0, now[1]]);
            for (k, value) in [first, second].into_iter().enumerate() {
                let limit = foot.limits[self.dofs[k] - foot.dof_offset];
                pose[self.dofs[k]] = if limits { limit.clamp(value) } else { value };
            }
            self.two.place(skeleton, pose, world, false);
            place_bone(skeleton, pose, world, self.foot);
            let f = world[self.foot];
            let ball = f.start + f.rotation * self.ball;
            let angle = DQuat::from_mat3(&(f.rotation * turn.transpose())).normalize().angle_between(DQuat::IDENTITY);
            miss = LegMiss { slip: (ball - target).length(), turn: angle };
            if !(miss.slip.is_finite() && miss.turn.is_finite()) {
                return None;
            }
            if miss.slip <= 0.01 * tolerance {
                break;
            }
            ankle += target - ball;
        }
        if let Some(toes) = self.toes {
            place_bone(skeleton, pose, world, toes);
        }
        Some(miss)
    }
}
