//! The default swivel of an arm or a leg: where the elbow or the knee points when the reach
//! leaves it free.
//!
//! A reach fixes the shoulder and the hand; the elbow may still swing on a circle about the
//! line between them (the swivel, or elbow elevation angle, of Kim, Kim & Park, "Human-like
//! arm motion generation for humanoid robots using motion capture database", IROS 2006).
//! People keep the elbow low and a little out from the body. So after a reach, the arm turns
//! about the line from its shoulder to the chain's tip, which the turn leaves where it is,
//! until the elbow points along the pole `down + tan(α)·out` (as far as that pole is off the
//! line), `out` being the way from the clavicle's inner end to the shoulder. A leg turns
//! likewise about the line from its hip, until the knee points where the feet face: the
//! foot's way at rest, carried by the pelvis (the knee's flexion follows the foot's long
//! axis). Only the upper bone's three rotation dofs change, and only as far as their limits
//! allow.

use super::reach_model::ArmPlace;
use super::settings::{ARM_SWIVEL, ArmSwivel};
use crate::kinematics::rotation::{EulerBounds, TurnAbout, UnitTurn, angles_inside, sin_cos_near};
use crate::kinematics::{AxisOrder, BoneWorld, HumanJoint, Limit, Side, Skeleton, euler, forward_kinematics};
use glam::{DMat3, DQuat, DVec3};

/// An arm or a leg in a chain: an upper bone (upper arm, thigh) with three rotation dofs
/// about different axes, and its lower bone (forearm, shin), told from their names
/// ([`HumanJoint`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limb {
    /// The upper arm or the thigh, whose joint is the shoulder or the hip.
    pub upper: usize,
    /// The forearm or the shin, whose joint is the elbow or the knee.
    pub lower: usize,
    /// An arm or a leg.
    pub kind: LimbKind,
    /// The upper bone's parent (its clavicle, or the pelvis).
    pub(super) parent: usize,
    /// The upper arm's rotation dofs' pose indices, in channel order.
    pub(crate) dofs: [usize; 3],
    /// Their axes, in the order they are applied.
    pub(super) order: AxisOrder,
    /// The upper arm's axis frame `C`.
    pub(super) axis: DMat3,
    /// Its limits' bounds as the limb was laid out (see [`Limb::upper_bounds`]).
    bounds: EulerBounds,
    /// The body's side, where the upper bone's name tells it.
    pub(super) side: Option<Side>,
    /// The lower bone's first child (the hand, the foot), if it has one.
    pub(super) below: Option<usize>,
}

/// What a [`Limb`] is, and where its middle joint points by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimbKind {
    /// An arm: the elbow where [`IkSettings::arm_swivel`](super::IkSettings::arm_swivel) points it.
    Arm,
    /// A leg: the knee where the feet face, `forward` in the pelvis's frame (the foot's way
    /// at rest, across the ground).
    Leg {
        /// The way the feet face at rest, in the frame of the thigh's parent.
        forward: DVec3,
    },
}

/// The arm of a chain (kept under its old name).
pub type ArmLimb = Limb;

/// How far inside a limit's crossing a swivel is taken, radians: more than rounding.
pub(super) const PAST_CROSSING: f64 = 1e-7;

/// Bisections of the largest turn inside the limits.
const LIMIT_BISECTIONS: u32 = 8;

impl Limb {
    /// The arm of a chain's bones (from its end towards its start), if it has one whose
    /// forearm's parent is the upper arm.
    pub fn find(skeleton: &Skeleton, bones: &[usize]) -> Option<Self> {
        let lower = |j| matches!(j, HumanJoint::Forearm(_));
        let upper = |j| matches!(j, HumanJoint::UpperArm(_));
        Self::of(skeleton, bones, lower, upper, LimbKind::Arm)
    }

    /// The leg of a chain's bones, if it has one whose shin's parent is the thigh and whose
    /// skeleton has a foot below the shin (its way at rest is where the knee points).
    pub fn find_leg(skeleton: &Skeleton, bones: &[usize]) -> Option<Self> {
        let bone = |b: usize| &skeleton.bones()[b];
        let is_shin = |b: usize| matches!(HumanJoint::from_name(&bone(b).name), Some(HumanJoint::Shin(_)));
        let shin = *bones.iter().find(|&&b| is_shin(b))?;
        let is_foot = |b: &&usize| matches!(HumanJoint::from_name(&bone(**b).name), Some(HumanJoint::Foot(_)));
        let foot = *bone(shin).children.iter().find(is_foot)?;
        let thigh = bone(shin).parent?;
        let upper = |j| matches!(j, HumanJoint::Thigh(_));
        if !bones.contains(&thigh) || !HumanJoint::from_name(&bone(thigh).name).is_some_and(upper) {
            return None;
        }
        Self::leg(skeleton, thigh, shin, foot)
    }

    /// The leg of a `thigh`, its `shin` and the `foot` below it, whatever their names; `None`
    /// unless the shin's parent is the thigh, with three rotation dofs about different axes.
    pub fn leg(skeleton: &Skeleton, thigh: usize, shin: usize, foot: usize) -> Option<Self> {
        let bone = |b: usize| &skeleton.bones()[b];
        if bone(shin).parent != Some(thigh) || bone(foot).parent != Some(shin) {
            return None;
        }
        let pelvis = bone(thigh).parent?;
        let mut rest = Vec::new();
        forward_kinematics(skeleton, &vec![0.0; skeleton.dof_count()], &mut rest);
        // The foot's way, or its toes' where the foot has no length (a glTF rig's).
        let tip = if (rest[foot].end - rest[foot].start).length() > 0.0 {
            rest[foot].end
        } else {
            rest[*bone(foot).children.first()?].end
        };
        let way = tip - rest[foot].start;
        let forward = rest[pelvis].rotation.transpose() * DVec3::new(way.x, 0.0, way.z).try_normalize()?;
        Self::of_bones(skeleton, thigh, shin, LimbKind::Leg { forward })
    }

    fn of(
        skeleton: &Skeleton,
        bones: &[usize],
        is_lower: impl Fn(HumanJoint) -> bool,
        is_upper: impl Fn(HumanJoint) -> bool,
        kind: LimbKind,
    ) -> Option<Self> {
        let bone = |b: usize| &skeleton.bones()[b];
        let joint = |b: usize| HumanJoint::from_name(&bone(b).name);
        let lower = *bones.iter().find(|&&b| joint(b).is_some_and(&is_lower))?;
        let upper = bone(lower).parent?;
        if !bones.contains(&upper) || !joint(upper).is_some_and(&is_upper) {
            return None;
        }
        Self::of_bones(skeleton, upper, lower, kind)
    }

    /// The limb of `upper` (three rotation dofs about different axes) and its child `lower`.
    fn of_bones(skeleton: &Skeleton, upper: usize, lower: usize, kind: LimbKind) -> Option<Self> {
        let b = &skeleton.bones()[upper];
        let rotations: Vec<(usize, usize)> = b.rotation_dofs().collect();
        let [(i0, a0), (i1, a1), (i2, a2)] = rotations[..] else { return None };
        if a0 == a1 || a1 == a2 || a0 == a2 {
            return None;
        }
        let parent = b.parent?;
        let dofs = [i0, i1, i2];
        let bounds = EulerBounds::new(dofs.map(|i| b.limits[i - b.dof_offset]));
        let side = match HumanJoint::from_name(&b.name) {
            Some(HumanJoint::UpperArm(s) | HumanJoint::Thigh(s)) => Some(s),
            _ => None,
        };
        let below = skeleton.bones()[lower].children.first().copied();
        Some(Self {
            upper,
            lower,
            kind,
            parent,
            dofs,
            order: AxisOrder([a0, a1, a2]),
            axis: b.axis,
            bounds,
            side,
            below,
        })
    }

    /// Where the middle joint points by default, in the world: an arm's elbow down and
    /// `alpha` out, a leg's knee where the feet face.
    pub fn pole(&self, world: &[BoneWorld], alpha: f64) -> DVec3 {
        // (tan α by the inlined sine and cosine.)
        let (sin, cos) = sin_cos_near(alpha);
        self.pole_by_tan(world, sin / cos)
    }

    /// Where the middle joint points for the lower bone's end at `wrist` (the limb's bones
    /// placed in `world`, the middle joint wherever it is): an arm's elbow as `swivel` says,
    /// a leg's knee where the feet face. A model's pole falls back to the fixed one where
    /// it has none (an arm with no side, or a clavicle straight up).
    pub fn pole_for(&self, world: &[BoneWorld], wrist: DVec3, swivel: ArmSwivel) -> DVec3 {
        self.pole_seen(world, wrist, swivel, None)
    }

    /// [`Limb::pole_for`], a model seeing the wrist from `seen_from`'s clavicle (the upper
    /// bone's parent's start) and shoulder where given: where the pose the solve pulls
    /// towards has them, as [`IkSolver`](super::IkSolver) sees a chain's target.
    pub fn pole_seen(
        &self,
        world: &[BoneWorld],
        wrist: DVec3,
        swivel: ArmSwivel,
        seen_from: Option<[DVec3; 2]>,
    ) -> DVec3 {
        match (swivel, self.arm_place(world, wrist)) {
            (ArmSwivel::Human(model), Some(arm)) => {
                let [clavicle, shoulder] = seen_from.unwrap_or([arm.clavicle, arm.shoulder]);
                let reach = arm.reach_seen_from(clavicle, shoulder, self.length(world));
                reach.and_then(|r| arm.pole_turned(model.swivel(r))).unwrap_or_else(|| self.pole(world, ARM_SWIVEL))
            }
            (ArmSwivel::Human(_), None) => self.pole(world, ARM_SWIVEL),
            (ArmSwivel::Fixed(alpha), _) => self.pole(world, alpha),
        }
    }

    /// The arm's joints as `world` places them, its wrist at `wrist` (a chain's tip, or a
    /// target); `None` for a leg, or an arm whose side its name does not tell.
    pub(super) fn arm_place(&self, world: &[BoneWorld], wrist: DVec3) -> Option<ArmPlace> {
        let side = self.side.filter(|_| self.kind == LimbKind::Arm)?;
        Some(ArmPlace {
            clavicle: world[self.parent].start,
            shoulder: world[self.upper].start,
            elbow: world[self.lower].start,
            wrist,
            side,
        })
    }

    /// The upper and lower bones' lengths together, from the joints' places.
    pub(super) fn length(&self, world: &[BoneWorld]) -> f64 {
        let (upper, lower) = (&world[self.upper], &world[self.lower]);
        let forearm = if lower.end == lower.start {
            self.below.map_or(0.0, |b| (world[b].start - lower.start).length())
        } else {
            (lower.end - lower.start).length()
        };
        (lower.start - upper.start).length() + forearm
    }

    /// [`Limb::pole`] given `tan α`.
    #[inline]
    pub(crate) fn pole_by_tan(&self, world: &[BoneWorld], tan_alpha: f64) -> DVec3 {
        match self.kind {
            LimbKind::Arm => {
                let out = (world[self.upper].start - world[self.parent].start).try_normalize().unwrap_or(DVec3::ZERO);
                DVec3::NEG_Y + out * tan_alpha
            }
            LimbKind::Leg { forward } => world[self.parent].rotation * forward,
        }
    }

    /// [`Limb::pole_by_tan`] times a positive length, without a division: a pole only
    /// swivels toward, whose length does not count.
    #[inline]
    pub(crate) fn pole_way_by_tan(&self, world: &[BoneWorld], tan_alpha: f64) -> DVec3 {
        match self.kind {
            LimbKind::Arm => {
                let out = world[self.upper].start - world[self.parent].start;
                let l = out.length();
                if l > 0.0 && l.is_finite() { DVec3::NEG_Y * l + out * tan_alpha } else { DVec3::NEG_Y }
            }
            LimbKind::Leg { .. } => self.pole_by_tan(world, tan_alpha),
        }
    }

    /// The unit direction of the line the limb turns about (through its upper joint, towards
    /// `tip`) and the turn, radians about it, that brings the middle joint to its pole; `None`
    /// where there is no swivel to choose (a limb held straight, a pole along the line).
    fn turn_to_pole(
        &self,
        world: &[BoneWorld],
        tip: DVec3,
        swivel: ArmSwivel,
        seen_from: Option<[DVec3; 2]>,
    ) -> Option<(DVec3, f64)> {
        let (shoulder, elbow) = (world[self.upper].start, world[self.lower].start);
        let axis = (tip - shoulder).try_normalize()?;
        // (A model sees the tip, which the turn leaves where it is: one turn reaches its pole.)
        let pole = self.pole_seen(world, tip, swivel, seen_from);
        if let LimbKind::Leg { .. } = self.kind {
            return Some((axis, Self::knee_turn(axis, shoulder, elbow, world[self.lower].end, pole)?));
        }
        Some((axis, swivel_angle(axis, elbow - shoulder, pole)?))
    }

    /// The turn about the unit `axis` through the `hip` that points the knee most along the
    /// `pole`, off the line from the hip to the ankle (which the turn moves too, as the line
    /// runs to the toes); `None` for a leg held straight.
    fn knee_turn(axis: DVec3, hip: DVec3, knee: DVec3, ankle: DVec3, pole: DVec3) -> Option<f64> {
        let along = |phi: f64| {
            let r = DQuat::from_axis_angle(axis, phi);
            let line = (r * (ankle - hip)).try_normalize()?;
            let off = |v: DVec3| (v - line * v.dot(line)).try_normalize();
            Some(off(r * (knee - hip))?.dot(off(pole)?))
        };
        along(0.0)?;
        // Sampled round the circle, then narrowed about the best sample.
        let step = std::f64::consts::TAU / 36.0;
        let mut best = (0.0, f64::NEG_INFINITY);
        for k in -18..18 {
            let phi = f64::from(k) * step;
            if let Some(v) = along(phi).filter(|v| *v > best.1) {
                best = (phi, v);
            }
        }
        let (mut lo, mut hi) = (best.0 - step, best.0 + step);
        for _ in 0..30 {
            let (a, b) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if along(a).unwrap_or(f64::NEG_INFINITY) < along(b).unwrap_or(f64::NEG_INFINITY) { lo = a } else { hi = b }
        }
        Some(0.5 * (lo + hi))
    }

    /// The upper bone's limits on its three angles, in channel order.
    pub(super) fn upper_limits(&self, skeleton: &Skeleton) -> [Limit; 3] {
        let upper = &skeleton.bones()[self.upper];
        self.dofs.map(|i| upper.limits[i - upper.dof_offset])
    }

    /// The bounds of the upper bone's limits, for their crossings: as laid out, or made
    /// afresh where the skeleton's limits have changed since.
    pub(super) fn upper_bounds(&self, skeleton: &Skeleton) -> EulerBounds {
        let limits = self.upper_limits(skeleton);
        if self.bounds.limits == limits { self.bounds } else { EulerBounds::new(limits) }
    }

    /// Whether the upper bone has a cone, whose edge is not among its limits' crossings.
    pub(super) fn upper_has_cone(&self, skeleton: &Skeleton) -> bool {
        skeleton.bones()[self.upper].cone.is_some()
    }

    /// The upper bone's angles for its rotation `m`, inside its limits and cone: of the
    /// triples that rebuild `m` (either Euler triple, each angle by whole turns, and at
    /// gimbal lock every split of the first and last angles), the one nearest `near` inside
    /// the limits. `None` where none is inside.
    pub(super) fn upper_angles_inside(&self, skeleton: &Skeleton, m: &DMat3, near: [f64; 3]) -> Option<[f64; 3]> {
        let angles = angles_inside(self.order, *m, near, self.upper_limits(skeleton))?;
        let cone = skeleton.bones()[self.upper].cone.as_ref();
        cone.is_none_or(|c| c.contains(DQuat::from_mat3(m))).then_some(angles)
    }

    /// How fast the upper arm's dofs change as the arm turns about the line from its
    /// shoulder to `tip` (radians per radian), from the world axes its three dofs turn about
    /// (`axes`, in channel order): a direction the reach leaves free, which the pull towards
    /// the animation leaves alone while the swivel is on. `None` at gimbal lock.
    pub(crate) fn turn_rates(&self, world: &[BoneWorld], axes: [DVec3; 3], tip: DVec3) -> Option<[f64; 3]> {
        let line = (tip - world[self.upper].start).try_normalize()?;
        let m = DMat3::from_cols(axes[0], axes[1], axes[2]);
        if m.determinant().abs() < 1e-9 {
            return None;
        }
        Some((m.inverse() * line).to_array())
    }

    /// [`Limb::swivel`] with `world` the pose's FK (at least the arm, its parent and the
    /// tip's bone), and the tip given: the unit axis through the upper joint, the turn about
    /// it and its angle, where it turned.
    pub(crate) fn swivel_placed(
        &self,
        skeleton: &Skeleton,
        world: &[BoneWorld],
        tip: DVec3,
        pose: &mut [f64],
        swivel: ArmSwivel,
        seen_from: Option<[DVec3; 2]>,
    ) -> Option<(DVec3, UnitTurn, f64)> {
        let (axis, turn) = self.turn_to_pole(world, tip, swivel, seen_from)?;
        if turn.abs() < 1e-9 {
            return None;
        }
        let current = self.dofs.map(|i| pose[i]);
        // The upper bone's rotation after a turn by `θ` about the line: `M' = frameᵀ·R·frame·M`
        // turns `W = frame·M·post` by `R`, and is `R(frameᵀ·axis, θ)·M`.
        let frame = world[self.parent].rotation * self.axis;
        let about = TurnAbout::new(frame.transpose() * axis, euler(self.order, current));
        // The angles after the turn `t`, nearest the current ones, where inside.
        let inside = |t: UnitTurn| self.upper_angles_inside(skeleton, &about.at(t), current);
        let (full, dir) = (UnitTurn::new(turn), turn.signum());
        let (unit, angle, angles) = match inside(full) {
            Some(angles) => (full, turn, angles),
            None if inside(UnitTurn::default()).is_none() => return None,
            None => {
                // The turn up to where it first leaves the limits: just before the nearest
                // crossing ahead that it goes on outside past (a crossing on the start may
                // round to just behind it). A cone's edge is not among them.
                let exit = (!self.upper_has_cone(skeleton)).then(|| {
                    let mut crossings = about.euler_crossings(self.order, &self.upper_bounds(skeleton));
                    let ahead = crossings.as_mut_slice();
                    ahead.sort_unstable_by(|a, b| b.cos.total_cmp(&a.cos));
                    let ahead = ahead.iter().filter(|t| t.sin * dir > -PAST_CROSSING && t.cos > full.cos);
                    ahead.copied().find(|t| inside(t.nudged(PAST_CROSSING * dir)).is_none())
                });
                match exit.flatten() {
                    // (Just before it, where it is not behind the start, is inside.)
                    Some(t) => {
                        let before = t.nudged(-PAST_CROSSING * dir);
                        match inside(before).filter(|_| before.sin * dir > 0.0) {
                            Some(angles) => (before, before.angle(), angles),
                            None => return None,
                        }
                    }
                    // (A cone, or outside at the end yet never crossing: rounding.)
                    None => {
                        let (t, angles) = Self::bisected(&|t| inside(UnitTurn::new(turn * t)), current);
                        (UnitTurn::new(turn * t), turn * t, angles)
                    }
                }
            }
        };
        if angle.abs() < 1e-9 {
            return None;
        }
        for (&i, v) in self.dofs.iter().zip(angles) {
            pose[i] = v;
        }
        Some((axis, unit, angle))
    }

    /// The largest part of a turn whose end is outside the limits, `(t, angles)`, by bisection
    /// from its start, `current`, which is inside.
    fn bisected(inside: &impl Fn(f64) -> Option<[f64; 3]>, current: [f64; 3]) -> (f64, [f64; 3]) {
        let (mut lo, mut hi, mut angles) = (0.0, 1.0, current);
        for _ in 0..LIMIT_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            match inside(mid) {
                Some(a) => (lo, angles) = (mid, a),
                None => hi = mid,
            }
        }
        (lo, angles)
    }
}

/// The turn about the unit `axis` that brings `from`'s way off the axis onto `to`'s; `None`
/// where either lies along the axis.
pub(super) fn swivel_angle(axis: DVec3, from: DVec3, to: DVec3) -> Option<f64> {
    swivel_turn(axis, from, to).map(UnitTurn::angle)
}

/// [`swivel_angle`] as a unit turn, without a trigonometric call.
pub(super) fn swivel_turn(axis: DVec3, from: DVec3, to: DVec3) -> Option<UnitTurn> {
    // (Left unnormalised: the turn's cosine and sine are divided by their length anyway.)
    let off_axis = |v: DVec3| {
        let off = v - axis * v.dot(axis);
        let l2 = off.length_squared();
        (l2 > 0.0 && l2.is_finite()).then_some(off)
    };
    let (now, want) = (off_axis(from)?, off_axis(to)?);
    let (cos, sin) = (now.dot(want), axis.dot(now.cross(want)));
    // (No hypot: the lengths are far from overflow.)
    let r = (cos * cos + sin * sin).sqrt();
    (r > 0.0 && r.is_finite()).then(|| {
        let per = 1.0 / r;
        UnitTurn { cos: cos * per, sin: sin * per }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::chain::Chain;

    /// After a reach, the arm turns towards its pole until the first limit it meets: every
    /// turn short of where it stops is inside the limits, and a little further is not.
    #[test]
    fn the_swivel_turns_up_to_the_first_limit_it_meets() {
        use crate::kinematics::test_support::{Lcg, mannequin_idle};
        let (skeleton, start) = mannequin_idle();
        let chain = Chain::from_names(&skeleton, "rhumerus", "rhand").unwrap();
        let limb = chain.arm.unwrap();
        let (mut rng, mut world, mut stopped, mut whole) = (Lcg(13), Vec::new(), 0, 0);
        for _ in 0..300 {
            let mut pose = rng.chain_pose(&skeleton, &chain, &start);
            let alpha = rng.next() * 1.2;
            forward_kinematics(&skeleton, &pose, &mut world);
            let Some((axis, full)) = limb.turn_to_pole(&world, world[chain.end].end, ArmSwivel::Fixed(alpha), None)
            else {
                continue;
            };
            let current = limb.dofs.map(|i| pose[i]);
            let frame = world[limb.parent].rotation * limb.axis;
            let about = TurnAbout::new(frame.transpose() * axis, euler(limb.order, current));
            let inside = |t: f64| limb.upper_angles_inside(&skeleton, &about.at(UnitTurn::new(t)), current).is_some();
            let turned = limb.swivel(&skeleton, &chain, &mut pose, alpha, &mut world);
            let after = limb.dofs.map(|i| pose[i]);
            let limits = limb.upper_limits(&skeleton);
            assert!((0..3).all(|k| limits[k].clamp(after[k]) == after[k]), "{after:?} outside");
            if turned == 0.0 || (turned - full).abs() < 1e-12 {
                whole += usize::from(turned != 0.0);
                continue;
            }
            stopped += 1;
            assert!(turned.signum() == full.signum() && turned.abs() < full.abs(), "{turned} of {full}");
            for k in 0..50 {
                let t = turned * f64::from(k) / 50.0;
                assert!(inside(t), "{t} of {turned} (towards {full}) is outside");
            }
            assert!(!inside(turned + 1e-5 * full.signum()), "{turned} of {full} stopped short of the limit");
        }
        assert!(stopped > 20 && whole > 20, "{stopped} swivels stopped at a limit, {whole} turned all the way");
    }
}
