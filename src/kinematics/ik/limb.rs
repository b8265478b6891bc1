//! Two-bone limbs in closed form: the hinge by the law of cosines, then the upper joint by
//! the turn that carries the limb's end onto the target, swung about the line to the target
//! until the middle joint points at its pole, as far as the limits allow.

use super::Chain;
use super::reach_model::SwivelModel;
use super::settings::ArmSwivel;
use super::swivel::{Limb, PAST_CROSSING, swivel_turn};
use crate::kinematics::forward::{
    MAX_LINE, TrigCache, bone_world_cached, bone_world_rotated, forward_kinematics_cached, line_to_root, place_bone,
    place_bone_near, place_line,
};
use crate::kinematics::rotation::{TurnAbout, UnitTurn, euler_angles_near, mat_mul, nearest_twin, rotation_arc};
use crate::kinematics::{BoneWorld, Skeleton};
use glam::{DMat3, DVec3};

mod reach;
pub(crate) use reach::LimbReach;

/// Samples each way round the line to the target when the pole's swivel breaks a limit.
const SWIVEL_SAMPLES: i32 = 12;

/// Bisections towards the pole from the nearest sample inside the limits.
const SWIVEL_BISECTIONS: u32 = 6;

/// Deepest limb whose ancestors are placed one by one (deeper: a whole FK).
const MAX_DEPTH: usize = MAX_LINE;

/// A chain that is a limb alone: the upper bone (three rotation dofs) and the lower bone,
/// whose one dof is a hinge; the target is for the lower bone's end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TwoBone {
    pub(crate) limb: Limb,
    /// The hinge's pose index, and its axis in the upper bone's frame (`C·e`, with `C` the
    /// lower bone's axis frame).
    hinge: usize,
    hinge_axis: DVec3,
    /// Whether a target out of reach is reached for as far as the hinge allows.
    stretch: bool,
}

/// What a world of [`TwoBone::place_cached`] holds: the placements of a limb's ancestors,
/// of which skeleton and limb, from which values of their dofs.
#[derive(Debug, Clone, Default)]
pub(crate) struct HeldStart {
    skeleton: Option<u64>,
    upper: usize,
    /// The ancestors' dofs as runs of pose indices (start, length), adjacent runs merged.
    runs: Vec<(usize, usize)>,
    /// Their values, run by run.
    values: Vec<f64>,
}

impl HeldStart {
    /// Says the world holds no limb start (another pass placed it).
    pub(crate) fn forget(&mut self) {
        self.skeleton = None;
    }

    /// Whether it holds the start of `upper`'s limb on `skeleton` from these values of the
    /// ancestors' dofs in `pose`, bit for bit.
    #[inline]
    fn holds(&self, skeleton: &Skeleton, upper: usize, pose: &[f64]) -> bool {
        if self.skeleton != Some(skeleton.uid()) || self.upper != upper {
            return false;
        }
        let mut at = 0;
        for &(start, len) in &self.runs {
            let (Some(now), Some(was)) = (pose.get(start..start + len), self.values.get(at..at + len)) else {
                return false;
            };
            if now.iter().zip(was).any(|(v, w)| v.to_bits() != w.to_bits()) {
                return false;
            }
            at += len;
        }
        true
    }

    /// Records that the world holds the start of `upper`'s limb, whose ancestors are
    /// `path`, from their dofs' values in `pose`.
    fn hold(&mut self, skeleton: &Skeleton, upper: usize, path: &[usize], pose: &[f64]) {
        let bones = skeleton.bones();
        self.runs.clear();
        self.values.clear();
        for &b in path.iter().rev() {
            let (start, len) = (bones[b].dof_offset, bones[b].dofs.len());
            match self.runs.last_mut() {
                Some((s, l)) if *s + *l == start => *l += len,
                _ if len > 0 => self.runs.push((start, len)),
                _ => {}
            }
            self.values.extend_from_slice(&pose[start..start + len]);
        }
        self.skeleton = Some(skeleton.uid());
        self.upper = upper;
    }
}

/// Where a limb's middle joint is swung to after a bend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum SwivelAim {
    /// Its default pole ([`Limb::pole`]), given the tangent of the arm's angle out from down.
    Default(f64),
    /// The pole people choose for the target ([`Limb::pole_for`]).
    Human(SwivelModel),
    /// Towards a point.
    Point(DVec3),
}

/// Which of the hinge's changes that give a reach, of those inside its limits: the smaller,
/// or the other (the limb folded the other way about the line to the target). A change is
/// taken within half a turn or, where only that is inside the limits (a range wider than
/// half a turn, or a hinge that starts outside its range), the same change the long way
/// round.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fold {
    /// The smaller change inside the limits (for a stretching limb out of reach, the hinge
    /// as open as its limits allow).
    Nearer,
    /// The other, where both are inside the limits and the target is in reach.
    Farther,
}

/// A limb bent for a target (its hinge set by the law of cosines) and turned onto it the
/// least way: what its swivel is chosen from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bend {
    /// The hinge's value before, and its change.
    current: f64,
    delta: f64,
    /// The unit way from the upper joint to the target: the swivel's axis.
    pub(crate) to: DVec3,
    /// The upper bone's world turn at swivel 0 (the least turn onto the target).
    onto: DMat3,
    /// The hinge's change, as a unit turn of the lower bone about the hinge's world axis.
    hinge_turn: UnitTurn,
    hinge_world: DVec3,
    /// The upper bone's angles before.
    now: [f64; 3],
    /// The upper bone's parent's world rotation times its axis frame `C`.
    frame: DMat3,
    /// The upper bone's rotation `M` after the swing at ψ is `frameᵀ·swing·frame·M`, which is
    /// `R(n, ψ)·M₀`, with `n = frameᵀ·to` and `M₀` the rotation at ψ = 0.
    n: DVec3,
    m0: DMat3,
}

/// A swivel chosen for a bend, and the upper bone's rotation and angles there.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Swivel {
    /// The turn about the line to the target.
    pub(crate) turn: UnitTurn,
    rotation: DMat3,
    angles: [f64; 3],
}

impl Bend {
    /// The upper bone's rotation `M` at swivel `turn`.
    #[inline]
    pub(crate) fn upper_at(&self, turn: UnitTurn) -> DMat3 {
        mat_mul(&turn.about(self.n), &self.m0)
    }

    /// The lower bone's world rotation at swivel `turn`, from its rotation `before` the bend.
    pub(crate) fn lower_rotation(&self, turn: UnitTurn, before: DMat3) -> DMat3 {
        turn.about(self.to) * self.onto * self.hinge_turn.about(self.hinge_world) * before
    }
}

impl TwoBone {
    /// The two-bone limb `chain` is, if it is one: its arm or leg, and nothing else.
    #[cfg(test)]
    pub(crate) fn of(skeleton: &Skeleton, chain: &Chain) -> Option<Self> {
        Self::new(skeleton, *Self::limb_of(chain)?)
    }

    /// The limb that `chain` is alone, if it is one ([`TwoBone::new`] says whether it is
    /// solved in closed form).
    pub(crate) fn limb_of(chain: &Chain) -> Option<&Limb> {
        let limb = chain.arm.as_ref().or(chain.leg.as_ref())?;
        let alone = chain.bones.len() == 2 && chain.end == limb.lower && chain.bones.contains(&limb.upper);
        alone.then_some(limb)
    }

    /// `limb` in closed form, if its lower bone's one dof is a rotation (the hinge).
    pub(crate) fn new(skeleton: &Skeleton, limb: Limb) -> Option<Self> {
        let lower = &skeleton.bones()[limb.lower];
        let [dof] = lower.dofs[..] else { return None };
        let axis = dof.rotation_axis()?;
        Some(Self { limb, hinge: lower.dof_offset, hinge_axis: lower.axis * DVec3::AXES[axis], stretch: false })
    }

    /// The pose indices of its four dofs: the upper bone's three, then the hinge.
    pub(crate) fn dofs(&self) -> [usize; 4] {
        let [a, b, c] = self.limb.dofs;
        [a, b, c, self.hinge]
    }

    /// The limb reaching for a target out of its reach as far as its hinge allows, pointed
    /// at it, instead of giving up (a start for iterations that move what is above it).
    pub(crate) fn stretching(self) -> Self {
        Self { stretch: true, ..self }
    }

    /// Writes the upper bone's ancestors into `path`, leaf first, and returns how many;
    /// `None` for a limb deeper than [`MAX_DEPTH`].
    #[inline(always)]
    fn ancestors(&self, skeleton: &Skeleton, path: &mut [usize; MAX_DEPTH]) -> Option<usize> {
        line_to_root(skeleton, skeleton.bones()[self.limb.upper].parent, path)
    }

    /// Places the limb's two bones in `world`, and first their ancestors when `ancestors`
    /// (root first; the other bones are left as they were).
    pub(crate) fn place(&self, skeleton: &Skeleton, pose: &[f64], world: &mut Vec<BoneWorld>, ancestors: bool) {
        if ancestors {
            place_line(skeleton, pose, world, self.limb.parent);
        }
        place_bone(skeleton, pose, world, self.limb.upper);
        place_bone(skeleton, pose, world, self.limb.lower);
    }

    /// [`TwoBone::place`] with its ancestors, taking each sine and cosine from `trig` while
    /// its dof's value is unchanged (the same placement, bit for bit): a limb solved again
    /// from a body that has not moved computes none. `held` says what `world` holds (keep
    /// the two together): where the ancestors' dofs are as it last placed them, bit for
    /// bit, their placements are kept.
    pub(crate) fn place_cached(
        &self,
        skeleton: &Skeleton,
        pose: &[f64],
        world: &mut Vec<BoneWorld>,
        trig: &mut TrigCache,
        held: &mut HeldStart,
    ) {
        trig.fit(pose.len());
        world.resize(skeleton.bones().len(), BoneWorld::default());
        if !held.holds(skeleton, self.limb.upper, pose) {
            let mut path = [0; MAX_DEPTH];
            let Some(depth) = self.ancestors(skeleton, &mut path) else {
                held.skeleton = None;
                forward_kinematics_cached(skeleton, pose, trig, world);
                return;
            };
            let path = &path[..depth];
            for &b in path.iter().rev() {
                world[b] = bone_world_cached(skeleton, pose, b, world, trig);
            }
            held.hold(skeleton, self.limb.upper, path, pose);
        }
        for b in [self.limb.upper, self.limb.lower] {
            world[b] = bone_world_cached(skeleton, pose, b, world, trig);
        }
    }

    /// Bends the limb of `pose`, placed in `world` (at least its bones and the upper bone's
    /// parent), for its end at `target`: the hinge's change that gives the reach (of the two
    /// inside its limits when `limits`, the smaller or the other, by `fold`), and the least
    /// turn of the upper bone onto the target. `None` where there is no such change, or the
    /// target is out of the hinge's reach (unless the limb is [`TwoBone::stretching`]).
    pub(crate) fn bend(
        &self,
        skeleton: &Skeleton,
        target: DVec3,
        pose: &[f64],
        limits: bool,
        world: &[BoneWorld],
        fold: Fold,
    ) -> Option<Bend> {
        self.bend_from(skeleton, world[self.limb.lower].end, target, pose, limits, world, fold)
    }

    /// [`TwoBone::bend`] for a point `end` that turns with the lower bone (its end, or a
    /// hand's tip below it held as it is): exact for it, not only for the lower bone's end.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn bend_from(
        &self,
        skeleton: &Skeleton,
        end: DVec3,
        target: DVec3,
        pose: &[f64],
        limits: bool,
        world: &[BoneWorld],
        fold: Fold,
    ) -> Option<Bend> {
        let bones = skeleton.bones();
        let (upper, lower) = (self.limb.upper, self.limb.lower);
        let (hip, knee, ankle) = (world[upper].start, world[lower].start, end);
        // The hinge: |u + R(a, Δ)·v| = |target − hip|, with u and v the two bones' vectors.
        // (A unit axis turned by a rotation: unit to rounding.)
        let a = world[upper].rotation * self.hinge_axis;
        if !a.is_finite() {
            return None;
        }
        let (u, v) = (knee - hip, ankle - knee);
        let (along, across) = (a * v.dot(a), v - a * v.dot(a));
        let (big_a, big_b) = (u.dot(across), u.dot(a.cross(across)));
        let reach = (target - hip).length();
        let per_reach = 1.0 / reach;
        let to = (target - hip) * per_reach;
        let k = 0.5 * (reach * reach - u.length_squared() - v.length_squared()) - u.dot(along);
        // (No hypot: the lengths are far from overflow.)
        let out_of_reach = k * k > big_a * big_a + big_b * big_b;
        if out_of_reach && !self.stretch {
            return None;
        }
        let current = pose[self.hinge];
        let hinge_limits = bones[lower].limits[0];
        // (Out of reach: the hinge at its most open or most closed, both roots the same.)
        let mut roots = UnitTurn::roots(big_a, big_b, k)?;
        if roots[1].cos > roots[0].cos {
            roots.swap(0, 1);
        }
        // A root's change, or where only that is inside the limits (a range wider than half
        // a turn, or a hinge that starts outside its range), the same change the long way round.
        let inside = |t: UnitTurn| {
            let d = t.angle();
            let fits = |d: f64| !limits || hinge_limits.contains(current + d);
            let round = std::f64::consts::TAU.copysign(d);
            [d, d - round].into_iter().find(|&d| fits(d)).map(|d| (d, t))
        };
        // Both roots' changes inside the limits, the smaller first.
        let first = inside(roots[0]);
        let fitting = || {
            let mut both = [first, inside(roots[1])];
            if let [Some(a), Some(b)] = both
                && b.0.abs() < a.0.abs()
            {
                both.swap(0, 1);
            }
            both.into_iter().flatten()
        };
        let (delta, turn) = match fold {
            Fold::Nearer if out_of_reach && limits => {
                let d = hinge_limits.clamp(current + roots[0].angle()) - current;
                (d, UnitTurn::new(d))
            }
            // (The first root inside without going round is the smaller change.)
            Fold::Nearer => match first {
                Some(f) if f.0.abs() <= std::f64::consts::PI => f,
                _ => fitting().next()?,
            },
            Fold::Farther if out_of_reach => return None,
            Fold::Farther => fitting().nth(1)?,
        };
        // The upper joint: the end's new way from the hip turned onto the target's.
        // (v turned about a: its part along a stays.)
        let bent = u + along + across * turn.cos + a.cross(across) * turn.sin;
        if !(reach > 0.0 && to.is_finite()) {
            return None;
        }
        // (In reach, the bent end is as far from the hip as the target: the law of cosines.)
        let from = if out_of_reach { bent.try_normalize()? } else { bent * per_reach };
        let onto = rotation_arc(from, to);
        let frame = mat_mul(&world[self.limb.parent].rotation, &self.limb.axis);
        let now = self.limb.dofs.map(|i| pose[i]);
        let back = frame.transpose();
        // frame·M = W·postᵀ, from the upper bone's world rotation W = frame·M·post.
        let w = world[upper].rotation;
        let placed = match bones[upper].post() {
            // (W·postᵀ column by column: W times each row of post.)
            Some(post) => DMat3::from_cols(w * post.row(0), w * post.row(1), w * post.row(2)),
            None => w,
        };
        let m0 = mat_mul(&mat_mul(&back, &onto), &placed);
        Some(Bend { current, delta, to, onto, hinge_turn: turn, hinge_world: a, now, frame, n: back * to, m0 })
    }

    /// The upper bone's angles for its rotation `m` after a bend, nearest its angles before.
    fn angles(&self, bend: &Bend, m: DMat3) -> [f64; 3] {
        nearest_twin(euler_angles_near(self.limb.order, m), bend.now)
    }

    /// The swivel nearest `wanted` whose upper-bone angles are inside the limits (`wanted`
    /// itself where it is, or without `limits`): just past the nearest crossing of a bound
    /// that leads inside, or, for an upper bone with a cone, sampled each way and bisected
    /// towards `wanted`. `None` where none is inside.
    pub(crate) fn settle(&self, skeleton: &Skeleton, bend: &Bend, wanted: UnitTurn, limits: bool) -> Option<Swivel> {
        // The upper bone's angles at a swivel, where they are inside the limits (decomposed
        // only where the five elements that give them may be).
        let about = TurnAbout::new(bend.n, bend.m0).euler_elements(self.limb.order);
        let bounds = if limits { Some(self.limb.upper_bounds(skeleton)) } else { None };
        let inside_at = |turn: UnitTurn| {
            if let Some(b) = &bounds
                && !about.may_hold(b, turn)
            {
                return None;
            }
            let m = bend.upper_at(turn);
            let angles =
                if limits { self.limb.upper_angles_inside(skeleton, &m, bend.now)? } else { self.angles(bend, m) };
            Some(Swivel { turn, rotation: m, angles })
        };
        if let Some(swivel) = inside_at(wanted) {
            return Some(swivel);
        }
        if !self.limb.upper_has_cone(skeleton) {
            // Inside turns to outside only where an angle crosses a bound: the nearest swivel
            // inside is just past the crossing nearest `wanted` that leads inside.
            let bounds = bounds.unwrap_or_else(|| self.limb.upper_bounds(skeleton));
            let mut crossings = about.crossings(&bounds);
            let near = crossings.as_mut_slice();
            near.sort_unstable_by(|a, b| b.less(wanted).cos.total_cmp(&a.less(wanted).cos));
            // (A crossing on `wanted` itself, both ways.)
            let past = |t: &UnitTurn| {
                let away = PAST_CROSSING.copysign(t.less(wanted).sin);
                [Some(t.nudged(away)), (t.less(wanted).sin.abs() < PAST_CROSSING).then(|| t.nudged(-away))]
            };
            let mut candidates = near.iter().flat_map(past).flatten();
            return candidates.find_map(inside_at);
        }
        // (A cone's edge is not among the crossings: sampled.)
        let inside = |psi: f64| Some((psi, inside_at(UnitTurn::new(psi))?));
        let psi = wanted.angle();
        let step = std::f64::consts::PI / f64::from(SWIVEL_SAMPLES);
        let mut ok = (1..=SWIVEL_SAMPLES)
            .flat_map(|k| [psi + f64::from(k) * step, psi - f64::from(k) * step])
            .find_map(inside)?;
        let mut out = psi;
        for _ in 0..SWIVEL_BISECTIONS {
            let mid = 0.5 * (out + ok.0);
            match inside(mid) {
                Some(at) => ok = at,
                None => out = mid,
            }
        }
        Some(ok.1)
    }

    /// Writes the bend at `swivel` into the limb's four dofs.
    pub(crate) fn apply(&self, pose: &mut [f64], bend: &Bend, swivel: &Swivel) {
        self.write(pose, swivel.angles, bend.current + bend.delta);
    }

    fn write(&self, pose: &mut [f64], upper: [f64; 3], hinge: f64) {
        for (&i, value) in self.limb.dofs.iter().zip(upper) {
            pose[i] = value;
        }
        pose[self.hinge] = hinge;
    }

    /// Solves for the lower bone's end at `target` from `pose`, the middle joint towards
    /// `aim` where it is given, else swung no more than the reach needs; inside the limits
    /// when `limits`, folded the other way where the smaller fold has no swivel inside them.
    /// Writes the four dofs and returns the end's distance from the target (more than 0 only
    /// for a [`TwoBone::stretching`] limb out of reach), or leaves `pose` alone and returns
    /// `None` where no pose inside the limits reaches it in closed form. `world` holds the
    /// limb and its ancestors placed ([`TwoBone::place`]) and is left with the limb placed
    /// again for what it writes (the upper bone by the rotation its angles rebuild, the
    /// lower by `sin_cos_near`: the FK's placement to rounding).
    pub(crate) fn solve(
        &self,
        skeleton: &Skeleton,
        target: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        limits: bool,
        world: &mut [BoneWorld],
    ) -> Option<f64> {
        self.solve_from(skeleton, world[self.limb.lower].end, target, pose, aim, limits, world)
    }

    /// [`TwoBone::solve`] for a point `end` that turns with the lower bone ([`TwoBone::bend_from`]);
    /// the distance returned is that point's.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve_from(
        &self,
        skeleton: &Skeleton,
        end: DVec3,
        target: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        limits: bool,
        world: &mut [BoneWorld],
    ) -> Option<f64> {
        let (lower_was, lower_end) = (world[self.limb.lower].rotation, world[self.limb.lower].end);
        // The swivel that points the middle joint at the pole (0: as little as the reach needs),
        // inside the limits; folded the other way where the smaller fold has none.
        let (shoulder, elbow) = (world[self.limb.upper].start, world[self.limb.lower].start);
        let pole = aim.map(|aim| match aim {
            SwivelAim::Default(tan_alpha) => self.limb.pole_way_by_tan(world, tan_alpha),
            SwivelAim::Human(model) => self.limb.pole_for(world, target, ArmSwivel::Human(model)),
            SwivelAim::Point(p) => p - shoulder,
        });
        let settled = |bend: &Bend| {
            let turn = pole.and_then(|pole| swivel_turn(bend.to, bend.onto * (elbow - shoulder), pole));
            self.settle(skeleton, bend, turn.unwrap_or_default(), limits)
        };
        let mut bend = self.bend_from(skeleton, end, target, pose, limits, world, Fold::Nearer);
        let mut swivel = bend.as_ref().and_then(settled);
        // (Where the nearer fold has no bend, neither has the other.)
        if swivel.is_none() && bend.is_some() {
            bend = self.bend_from(skeleton, end, target, pose, limits, world, Fold::Farther);
            swivel = bend.as_ref().and_then(settled);
        }
        let (Some(bend), Some(swivel)) = (bend.as_ref(), swivel) else { return None };
        let before = self.limb.dofs.map(|i| pose[i]);
        self.apply(pose, bend, &swivel);
        // (The check reads the upper bone by the rotation its written angles rebuild, and
        // the hinge by sines within 2 ulps of the FK's.)
        let upper = self.limb.upper;
        match bone_world_rotated(skeleton, world, upper, bend.frame, swivel.rotation) {
            Some(placed) => world[upper] = placed,
            None => place_bone_near(skeleton, pose, world, upper),
        }
        place_bone_near(skeleton, pose, world, self.limb.lower);
        let lower = &world[self.limb.lower];
        let error = (lower.end + lower.rotation * (lower_was.transpose() * (end - lower_end)) - target).length();
        if !error.is_finite() {
            self.write(pose, before, bend.current);
            return None;
        }
        Some(error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Limit;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::test_support::{Lcg, mannequin_idle};

    /// Every target of a pose inside the limits is reached in closed form, inside them, and
    /// where the pole's swivel breaks a limit, no swivel nearer it is inside.
    #[test]
    fn the_swivel_inside_the_limits_is_the_nearest_to_the_pole() {
        let (skeleton, start) = mannequin_idle();
        let mut rng = Lcg(7);
        let (mut world, mut aim_world, mut moved) = (Vec::new(), Vec::new(), 0);
        for (upper, lower) in [("rhumerus", "rradius"), ("lfemur", "ltibia")] {
            let chain = Chain::from_names(&skeleton, upper, lower).unwrap();
            let two = TwoBone::of(&skeleton, &chain).unwrap();
            for _ in 0..100 {
                let aim = rng.chain_pose(&skeleton, &chain, &start);
                forward_kinematics(&skeleton, &aim, &mut aim_world);
                let target = aim_world[chain.end].end;
                two.place(&skeleton, &start, &mut world, true);
                let bend = two.bend(&skeleton, target, &start, true, &world, Fold::Nearer).unwrap();
                let psi = 0.4;
                let Some(swivel) = two.settle(&skeleton, &bend, UnitTurn::new(psi), true) else { continue };
                let limits = two.limb.upper_limits(&skeleton);
                assert!((0..3).all(|k| limits[k].clamp(swivel.angles[k]) == swivel.angles[k]), "{upper}: {swivel:?}");
                let inside =
                    |t: f64| two.limb.upper_angles_inside(&skeleton, &bend.upper_at(UnitTurn::new(t)), bend.now);
                let gap =
                    |a: f64| (a - psi + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                if gap(swivel.turn.angle()).abs() > 1e-6 {
                    moved += 1;
                    // Sampled finely, nothing nearer the pole's swivel is inside.
                    for k in 0..400 {
                        let d = (gap(swivel.turn.angle()).abs() - 1e-7) * f64::from(k) / 400.0;
                        for t in [psi + d, psi - d] {
                            assert!(inside(t).is_none(), "{upper}: {t} is inside, nearer {psi} than {:?}", swivel.turn);
                        }
                    }
                }
                let mut pose = start.clone();
                two.place(&skeleton, &pose, &mut world, true);
                let error = two.solve(&skeleton, target, &mut pose, None, true, &mut world).unwrap();
                assert!(error < 1e-9, "{upper}: missed by {error}");
            }
        }
        assert!(moved > 20, "only {moved} swivels broke a limit: too few to tell");
    }

    /// A hinge whose range spans more than half a turn takes its change a whole turn round
    /// where only that is inside the limits.
    #[test]
    fn a_wide_hinge_turns_the_long_way_round_when_it_must() {
        let (mut skeleton, start) = mannequin_idle();
        let chain = Chain::from_names(&skeleton, "rhumerus", "rradius").unwrap();
        let lower = chain.end;
        assert!(skeleton.set_limit(lower, 0, Limit { min: 1.0, max: 5.0 }));
        let two = TwoBone::of(&skeleton, &chain).unwrap();
        let hinge = skeleton.bones()[lower].dof_offset;
        let mut rng = Lcg(11);
        let mut solved = 0;
        for _ in 0..40 {
            // The target of a pose whose hinge is at 1.2: its other fold (−1.2, or 5.08) is
            // outside, and from 4.8 the short way to 1.2 (+2.68) leaves the range.
            let mut aim = start.clone();
            let upper = &skeleton.bones()[two.limb.upper];
            for &i in &two.limb.dofs {
                aim[i] = rng.inside(upper.limits[i - upper.dof_offset]);
            }
            aim[hinge] = 1.2;
            let mut aim_world = Vec::new();
            forward_kinematics(&skeleton, &aim, &mut aim_world);
            let target = aim_world[lower].end;
            let mut pose = start.clone();
            pose[hinge] = 4.8;
            let mut world = Vec::new();
            two.place(&skeleton, &pose, &mut world, true);
            let Some(error) = two.solve(&skeleton, target, &mut pose, None, true, &mut world) else { continue };
            assert!(error < 1e-9, "missed by {error}");
            assert!((1.0..=5.0).contains(&pose[hinge]), "the hinge left its range: {}", pose[hinge]);
            assert!((pose[hinge] - 1.2).abs() < 1e-9, "the hinge at {}", pose[hinge]);
            solved += 1;
        }
        assert!(solved >= 30, "only {solved} of 40 solved in closed form");
    }

    /// The cached placement is the plain one bit for bit: from nothing, again with the
    /// start kept, and after an ancestor's and the limb's own dofs change.
    #[test]
    fn the_cached_placement_is_the_plain_one() {
        let (skeleton, start) = mannequin_idle();
        let chain = Chain::from_names(&skeleton, "rhumerus", "rradius").unwrap();
        let two = TwoBone::of(&skeleton, &chain).unwrap();
        let mut placed = two.dofs().to_vec();
        let mut at = skeleton.bones()[two.limb.upper].parent;
        while let Some(b) = at {
            let bone = &skeleton.bones()[b];
            placed.extend(bone.dof_offset..bone.dof_offset + bone.dofs.len());
            at = bone.parent;
        }
        let (mut trig, mut held, mut rng) = (TrigCache::default(), HeldStart::default(), Lcg(3));
        let mut pose = start.clone();
        let mut cached: Vec<BoneWorld> = Vec::new();
        let parent = skeleton.bones()[two.limb.upper].parent.unwrap();
        for round in 0..24 {
            // (Rounds 0 and 1 alike, then one dof of the limb or an ancestor changed.)
            if round >= 2 {
                let k = placed[(rng.next() * placed.len() as f64) as usize % placed.len()];
                pose[k] += 0.5 * (rng.next() - 0.5);
            }
            if round == 1 {
                // A start placed from the same values is kept, not placed again.
                let placement = cached[parent];
                cached[parent].end.x += 1.0;
                two.place_cached(&skeleton, &pose, &mut cached, &mut trig, &mut held);
                assert_ne!(cached[parent], placement, "the start was placed again");
                cached[parent] = placement;
            }
            let mut plain = Vec::new();
            two.place(&skeleton, &pose, &mut plain, true);
            two.place_cached(&skeleton, &pose, &mut cached, &mut trig, &mut held);
            let mut bones = vec![two.limb.upper, two.limb.lower];
            let mut at = skeleton.bones()[two.limb.upper].parent;
            while let Some(b) = at {
                bones.push(b);
                at = skeleton.bones()[b].parent;
            }
            for b in bones {
                assert_eq!(plain[b], cached[b], "round {round}, bone {b}");
            }
        }
    }
}
