//! Stance detection and the grounder: the legs solved each frame so that the feet stand on
//! the ground under them.

use super::closed::ClosedLeg;
use super::{GroundHit, GroundQuery};
use crate::kinematics::ik::{
    Body, BodySolver, BodyStatus, BodyTracker, Goal, IkError, IkSettings, IkStatus, StopReason, Task,
};
use crate::kinematics::{BoneWorld, HumanJoint, Side, Skeleton, forward_kinematics};
use glam::{DAffine3, DMat3, DQuat, DVec3};

/// Solves again, after the first, that raise a foot whose sole dips below the ground.
const RAISES: usize = 2;

/// A rise of the ground under the toe above what the heel and ball stand on, in leg
/// lengths, that counts as a step's riser rather than the ground's slope.
const RISER: f64 = 0.02;

/// The ground under each point of a sole whose ball is at `ball` (points `sole` from it).
fn sole_hits(ground: &impl GroundQuery, ball: DVec3, sole: &[DVec3; 3]) -> [Option<GroundHit>; 3] {
    sole.map(|r| ground.ground(ball + r))
}

/// How far a sole whose ball is at `ball` (points `sole` from it, the ground under them
/// `hits`) must rise for no point to be nearer the ground than its animated `clearance`; 0
/// where there is no ground.
fn sole_lift(hits: &[Option<GroundHit>; 3], ball: DVec3, sole: &[DVec3; 3], clearance: &[f64; 3]) -> f64 {
    let mut lift = f64::NEG_INFINITY;
    for ((r, c), h) in sole.iter().zip(clearance).zip(hits) {
        if let Some(h) = h {
            lift = lift.max(h.height + c.max(0.0) / h.normal.y.max(0.1) - (ball + *r).y);
        }
    }
    if lift.is_finite() { lift } else { 0.0 }
}

/// Where the ground under a sole (as [`sole_lift`]'s) rises more than `riser` above what its
/// heel and ball need (a step's edge under the toes): the part of the toe past it, across
/// the ground, and a margin of a quarter of `riser`; zero when it does not.
fn riser_overhang(
    ground: &impl GroundQuery,
    hits: &[Option<GroundHit>; 3],
    ball: DVec3,
    sole: &[DVec3; 3],
    riser: f64,
) -> DVec3 {
    let under = |r: DVec3, h: Option<GroundHit>| h.map(|h| h.height - (ball + r).y);
    let Some(support) = [0, 1].into_iter().filter_map(|k| under(sole[k], hits[k])).reduce(f64::max) else {
        return DVec3::ZERO;
    };
    let rises = |l: Option<f64>| l.is_some_and(|l| l > support + riser);
    if !rises(under(sole[2], hits[2])) {
        return DVec3::ZERO;
    }
    let clear = |t: f64| !rises(under(sole[2] * t, ground.ground(ball + sole[2] * t)));
    // The edge, by bisection along ball → tip.
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..10 {
        let mid = 0.5 * (lo + hi);
        if clear(mid) { lo = mid } else { hi = mid }
    }
    let toe = DVec3::new(sole[2].x, 0.0, sole[2].z);
    toe * (1.0 - lo) + toe.normalize_or_zero() * 0.25 * riser
}

/// Smoothstep of `t` in `[0, 1]`.
fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// Whether bone `b` hangs below bone `a` (and is not `a`).
fn below(skeleton: &Skeleton, a: usize, b: usize) -> bool {
    a != b && skeleton.is_ancestor_or_self(a, b)
}

/// One leg's bones, hip to toes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct Leg {
    /// The thigh: its joint is the hip.
    pub thigh: usize,
    /// The shin: its joint is the knee.
    pub shin: usize,
    /// The foot: its joint is the ankle.
    pub foot: usize,
    /// The toes, if the skeleton has them: their joint is the ball of the foot.
    pub toes: Option<usize>,
}

impl Leg {
    /// The leg on `side`, found by its bones' names (see [`HumanJoint::from_name`]): CMU's
    /// `lfemur`…`ltoes`, Mixamo's `LeftUpLeg`…`LeftToeBase`, and the like.
    pub fn find(skeleton: &Skeleton, side: Side) -> Option<Self> {
        let find = |j: HumanJoint| skeleton.bones().iter().position(|b| HumanJoint::from_name(&b.name) == Some(j));
        let leg = Self {
            thigh: find(HumanJoint::Thigh(side))?,
            shin: find(HumanJoint::Shin(side))?,
            foot: find(HumanJoint::Foot(side))?,
            toes: find(HumanJoint::Toes(side)),
        };
        let leg = Self { toes: leg.toes.filter(|&t| below(skeleton, leg.foot, t)), ..leg };
        leg.is_chain(skeleton).then_some(leg)
    }

    /// Whether the bones hang one below the other, thigh to toes.
    pub fn is_chain(&self, skeleton: &Skeleton) -> bool {
        below(skeleton, self.thigh, self.shin)
            && below(skeleton, self.shin, self.foot)
            && self.toes.is_none_or(|t| below(skeleton, self.foot, t))
    }

    /// The sole's three points in a posed skeleton: the heel (the ankle joint), the ball
    /// (the toes' joint, or the foot's tip) and the tip of the toes.
    pub fn sole(&self, world: &[BoneWorld]) -> [DVec3; 3] {
        let ball = self.toes.map_or(world[self.foot].end, |t| world[t].start);
        let tip = self.toes.map_or(ball, |t| world[t].end);
        [world[self.foot].start, ball, tip]
    }
}

/// How a [`Grounder`] tells planted feet, follows the ground and keeps its changes smooth.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct GroundSettings {
    /// A foot plants when its ball moves slower than this in the animation, in leg lengths
    /// (hip to ankle) per second.
    pub plant_speed: f64,
    /// A planted foot lifts when its ball moves faster than this (leg lengths per second; at
    /// least [`GroundSettings::plant_speed`]).
    pub lift_speed: f64,
    /// Only a ball at most this high above the animation's floor plants (leg lengths).
    pub plant_height: f64,
    /// Seconds a lifted foot takes to blend from its pin back to the animation.
    pub blend_time: f64,
    /// Time constant, in seconds, of the smoothing of the pelvis's move and of a swinging
    /// foot's lift and sole normal (0 for none).
    pub smoothing: f64,
    /// Fastest the pelvis rises beyond the animation, in leg lengths per second (it drops
    /// at once as far as a leg needs): a step up is climbed, not jumped.
    pub pelvis_rise_speed: f64,
    /// Largest change per frame of any rotation dof beyond the animation's own (radians).
    pub max_turn: f64,
    /// How far the soles turn to the ground's normal: 0 keeps the animation's, 1 turns them
    /// all the way.
    pub align: f64,
    /// The leg solve's settings.
    pub ik: IkSettings,
}

impl Default for GroundSettings {
    /// Plant below 0.25 leg lengths a second (0.21 m/s on a 0.85 m leg), lift above 0.5,
    /// balls within 0.15 leg lengths of the floor; blend back over 0.2 s; smooth over
    /// 0.05 s; the pelvis rising at most a leg length a second; at most 5° per frame beyond
    /// the animation; soles turned fully to the ground.
    fn default() -> Self {
        Self {
            plant_speed: 0.25,
            lift_speed: 0.5,
            plant_height: 0.15,
            blend_time: 0.2,
            smoothing: 0.05,
            pelvis_rise_speed: 1.0,
            max_turn: 5f64.to_radians(),
            align: 1.0,
            ik: IkSettings::default(),
        }
    }
}

impl GroundSettings {
    /// Whether every setting is in its range: speeds, heights and times finite and at
    /// least 0, a lift speed of at least the plant speed, a turn above 0, an alignment in
    /// `[0, 1]`, and valid IK settings.
    pub fn validate(&self) -> Result<(), IkError> {
        let finite = |v: f64| v.is_finite() && v >= 0.0;
        let ok = finite(self.plant_speed)
            && finite(self.lift_speed)
            && self.lift_speed >= self.plant_speed
            && finite(self.plant_height)
            && finite(self.blend_time)
            && finite(self.smoothing)
            && self.pelvis_rise_speed > 0.0
            && self.max_turn > 0.0
            && (0.0..=1.0).contains(&self.align);
        if !ok {
            return Err(IkError::BadSettings("ground settings out of range"));
        }
        self.ik.validate()
    }

    /// Whether a ball `height` above the floor is low enough to plant, for a leg `leg` long.
    fn is_low(&self, height: f64, leg: f64) -> bool {
        height <= self.plant_height * leg
    }
}

/// Stance detection for one foot, from the animation alone: planted while its ball moves
/// slowly across the ground, near the floor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct Stance {
    planted: bool,
    last: Option<DVec3>,
    velocity: DVec3,
}

impl Stance {
    /// Whether the foot was planted at the last update.
    pub fn planted(&self) -> bool {
        self.planted
    }

    /// The ball's velocity at the last update, in units per second: across the ground as
    /// it moves in the world, and up as its height above the floor changes.
    pub fn velocity(&self) -> DVec3 {
        self.velocity
    }

    /// Forgets the last position: the next update cannot plant.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The point whose motion is the ball's: across the ground in the world, up above the floor.
    fn tracked(at: DVec3, height: f64) -> DVec3 {
        DVec3::new(at.x, height, at.z)
    }

    /// Updates with the ball's place in the world `at` and its animated `height` above the
    /// floor, `dt` seconds after the last update, for a leg `leg` long; returns whether it
    /// is planted. Its speed is its world motion across the ground (+Y is up) and the
    /// change of its height above the floor, so a character raised onto a step does not
    /// lift its feet. A `dt` of 0 (a paused frame) keeps the stance as it was.
    pub fn update(&mut self, at: DVec3, height: f64, dt: f64, leg: f64, settings: &GroundSettings) -> bool {
        if dt == 0.0 && self.last.is_some() {
            return self.planted;
        }
        let at = Self::tracked(at, height);
        self.velocity = match self.last {
            Some(p) if dt > 0.0 => (at - p) / dt,
            _ => DVec3::ZERO,
        };
        let speed = if self.last.is_some() && dt > 0.0 { self.velocity.length() / leg } else { f64::INFINITY };
        self.last = Some(at);
        let low = settings.is_low(height, leg);
        let slow = speed <= if self.planted { settings.lift_speed } else { settings.plant_speed };
        self.planted = low && slow;
        self.planted
    }
}

/// What a [`Grounder`] knows of one foot.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct FootState {
    /// Its stance, as the animation shows it.
    pub stance: Stance,
    /// Where its ball is pinned, from its landing until it lifts, in the world (the space
    /// of [`Grounder::ground_placed`]'s placement).
    pub pin: Option<DVec3>,
    /// Where its ball was sent this frame, in the character's space.
    pub target: DVec3,
    /// The animation's height above its floor of the heel, ball and tip this frame.
    pub clearance: [f64; 3],
    /// The ground's normal under the ball, smoothed.
    pub normal: DVec3,
    /// How far the ball ended from its target after the solve (before the smoothing of
    /// [`GroundSettings::max_turn`]).
    pub slip: f64,
    /// How far the ball was raised above the animation's (smoothed while it swings).
    lift: f64,
    /// 0 while planted, up to 1 over the blend after a lift.
    blend: f64,
    /// The pin's offset from the animation when the foot lifted, faded out by the blend.
    lag: DVec3,
}

impl Default for FootState {
    fn default() -> Self {
        Self {
            stance: Stance::default(),
            pin: None,
            target: DVec3::ZERO,
            clearance: [0.0; 3],
            normal: DVec3::Y,
            slip: 0.0,
            lift: 0.0,
            blend: 1.0,
            lag: DVec3::ZERO,
        }
    }
}

/// Puts a character's feet on the ground, frame after frame, over the animation: a planted
/// foot's ball stays where it landed, each sole keeps the animation's clearance above the
/// ground under it and turns to the ground's normal, and the pelvis moves as the lower foot
/// needs. Each leg has a pin on its ball and its foot's orientation (the animation's,
/// tilted to the ground): a three-dof thigh, a hinged shin and a two-dof foot meet both in
/// closed form; other legs (or all, without [`IkSettings::closed_form_limbs`]) are solved
/// together as one [`Body`], the orientation in what the pins leave free.
#[derive(Debug, Clone)]
pub struct Grounder {
    /// The skeleton it was made for ([`Skeleton::uid`]).
    skeleton: u64,
    legs: Vec<Leg>,
    /// Each leg's length, hip to ankle, at rest.
    lengths: Vec<f64>,
    /// The pelvis's translation dofs, and how much of each one raises it by one unit.
    raise: Vec<(usize, f64)>,
    feet: Vec<FootState>,
    pelvis: f64,
    /// The world height of the animation's floor at the last frame.
    base: Option<f64>,
    body: Body,
    /// Each leg in closed form, where every leg has one (else the legs are solved as a body).
    closed: Option<Vec<ClosedLeg>>,
    /// Each foot's pin before the closed form's raises (scratch).
    pins: Vec<DVec3>,
    solver: BodySolver,
    tracker: BodyTracker,
    world: Vec<BoneWorld>,
    animated: Vec<f64>,
    /// The animated pose with the pelvis moved: the solve's preferred pose.
    placed: Vec<f64>,
    /// Last frame's change of each body dof beyond the animation.
    offsets: Vec<f64>,
    started: bool,
}

impl Grounder {
    /// A grounder for `legs` (one or more). Refused: a leg whose ball is not a bone's tip,
    /// legs without a pelvis above them that has translation dofs, a leg without dofs.
    pub fn new(skeleton: &Skeleton, legs: Vec<Leg>) -> Result<Self, IkError> {
        let bones = skeleton.bones();
        if legs.is_empty() {
            return Err(IkError::BadProblem("a grounder needs a leg"));
        }
        for leg in &legs {
            let toes = leg.toes.unwrap_or(leg.foot);
            if [leg.thigh, leg.shin, leg.foot, toes].iter().any(|&b| b >= bones.len()) {
                return Err(IkError::UnknownBone(format!("index {}", leg.thigh.max(leg.shin).max(leg.foot).max(toes))));
            }
            if !leg.is_chain(skeleton) {
                return Err(IkError::BadProblem("a leg's bones must be a chain, thigh to toes"));
            }
        }
        let rest = vec![0.0; skeleton.dof_count()];
        let mut world = Vec::new();
        forward_kinematics(skeleton, &rest, &mut world);
        let mut balls = Vec::new();
        let mut lengths = Vec::new();
        for leg in &legs {
            let [heel, ball, _] = leg.sole(&world);
            let length = (world[leg.thigh].start - heel).length();
            // The bone whose tip is the ball: an ASF foot, or a glTF rig's toes (its bones
            // have no length, so a foot's tip is its ankle).
            let tip = |b: usize| (world[b].end - ball).length() <= 1e-9 * length.max(1.0);
            let Some(bone) = [Some(leg.foot), leg.toes].into_iter().flatten().find(|&b| tip(b)) else {
                return Err(IkError::UnsupportedJoint(format!(
                    "the ball of `{}` is not a bone's tip",
                    bones[leg.foot].name
                )));
            };
            if !(length > 0.0 && length.is_finite()) {
                return Err(IkError::BadProblem("a leg has no length from hip to ankle"));
            }
            balls.push(bone);
            lengths.push(length);
        }
        let raise = Self::pelvis_raise(skeleton, &legs, &rest, &world)?;
        let mut goals = Vec::new();
        for (leg, &ball) in legs.iter().zip(&balls) {
            // Only the leg moves for its pin (a glTF rig's hips have rotation dofs too).
            goals.push(Goal { from: leg.thigh, ..Goal::pin(ball, DVec3::ZERO) });
            goals.push(Goal::orientation(leg.foot, leg.thigh, DQuat::IDENTITY));
        }
        let body = Body::new(skeleton, goals, false)?;
        let closed = legs.iter().map(|leg| ClosedLeg::new(skeleton, leg, &world)).collect();
        Ok(Self {
            skeleton: skeleton.uid(),
            feet: vec![FootState::default(); legs.len()],
            legs,
            lengths,
            raise,
            pelvis: 0.0,
            base: None,
            body,
            closed,
            pins: Vec::new(),
            solver: BodySolver::new(),
            tracker: BodyTracker::new(),
            world,
            animated: Vec::new(),
            placed: Vec::new(),
            offsets: Vec::new(),
            started: false,
        })
    }

    /// A grounder for a humanoid's two legs, found by name ([`Leg::find`]).
    pub fn humanoid(skeleton: &Skeleton) -> Result<Self, IkError> {
        let leg = |side| Leg::find(skeleton, side).ok_or_else(|| IkError::UnknownBone(format!("the {side:?} leg")));
        Self::new(skeleton, vec![leg(Side::Left)?, leg(Side::Right)?])
    }

    /// The pelvis (the legs' nearest common ancestor with translation dofs): how much of
    /// each translation dof raises it by one unit.
    fn pelvis_raise(
        skeleton: &Skeleton,
        legs: &[Leg],
        rest: &[f64],
        world: &[BoneWorld],
    ) -> Result<Vec<(usize, f64)>, IkError> {
        let bones = skeleton.bones();
        let translations = |b: usize| -> Vec<usize> {
            let bone = &bones[b];
            (0..bone.dofs.len())
                .filter(|&k| bone.dofs[k].translation_axis().is_some())
                .map(|k| bone.dof_offset + k)
                .collect()
        };
        let mut at = bones[legs[0].thigh].parent;
        while let Some(b) = at {
            let dofs = translations(b);
            if dofs.len() == 3 && legs.iter().all(|l| skeleton.is_ancestor_or_self(b, l.thigh)) {
                // The world move of the pelvis's joint per unit of each dof.
                let mut pose = rest.to_vec();
                let mut moved = Vec::new();
                let mut columns = [DVec3::ZERO; 3];
                for (c, &d) in columns.iter_mut().zip(&dofs) {
                    pose[d] += 1.0;
                    forward_kinematics(skeleton, &pose, &mut moved);
                    *c = moved[b].start - world[b].start;
                    pose[d] -= 1.0;
                }
                let m = DMat3::from_cols(columns[0], columns[1], columns[2]);
                if m.determinant().abs() < 1e-12 {
                    break;
                }
                let per = m.inverse() * DVec3::Y;
                return Ok(dofs.into_iter().zip(per.to_array()).collect());
            }
            at = bones[b].parent;
        }
        Err(IkError::BadProblem("the legs need a pelvis above them with three translation dofs"))
    }

    /// The legs, in the order given.
    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// Each leg's length from hip to ankle at rest: the unit of the speeds and heights of
    /// [`GroundSettings`].
    pub fn leg_lengths(&self) -> &[f64] {
        &self.lengths
    }

    /// What it knows of each foot, in the legs' order.
    pub fn feet(&self) -> &[FootState] {
        &self.feet
    }

    /// How far the pelvis was raised (negative: lowered) at the last frame.
    pub fn pelvis_offset(&self) -> f64 {
        self.pelvis
    }

    /// Forgets the past frames: stances, pins and smoothing start afresh (after a cut or a
    /// teleport).
    pub fn reset(&mut self) {
        self.feet.fill(FootState::default());
        self.pelvis = 0.0;
        self.base = None;
        self.tracker.reset();
        self.offsets.clear();
        self.started = false;
    }

    /// Grounds this frame's animated `pose` (changed in place), played on a flat floor at
    /// height `floor`, `dt` seconds after the last frame, on `ground`: as
    /// [`Grounder::ground_placed`] for a character that stays where the world is.
    pub fn ground(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        floor: f64,
        dt: f64,
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Result<BodyStatus, IkError> {
        self.ground_placed(skeleton, pose, DAffine3::IDENTITY, floor, dt, ground, settings)
    }

    /// Grounds this frame's animated `pose` (changed in place) of a character that
    /// `placement` puts in the world (its transform, character space to world: +Y up),
    /// played on a flat floor at height `floor` (character space), `dt` seconds after the
    /// last frame, on `ground` (character space).
    ///
    /// Stances and pins are kept in the world, so a character carried by its transform (an
    /// in-place animation under a character controller) keeps its planted feet where they
    /// landed. A `dt` of 0 (a paused frame) grounds the pose as the last frame left things:
    /// stances, pins and smoothing stay as they were.
    ///
    /// Each foot's stance comes from its ball's animated speed; a planting foot is pinned
    /// where it lands on the ground, and a lifting one blends back to the animation. Each
    /// sole is raised until its heel, ball and tip are as high above the ground under them
    /// as the animation has them above its floor, and turned to the ground's normal; the
    /// pelvis moves as much as the lower foot needs. No rotation dof changes by more than
    /// [`GroundSettings::max_turn`] per frame beyond the animation's own change.
    #[allow(clippy::too_many_arguments)]
    pub fn ground_placed(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        placement: DAffine3,
        floor: f64,
        dt: f64,
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Result<BodyStatus, IkError> {
        settings.validate()?;
        if skeleton.uid() != self.skeleton {
            return Err(IkError::BadProblem("the grounder was made for another skeleton"));
        }
        if pose.len() != skeleton.dof_count() {
            return Err(IkError::BadProblem("the pose does not fit the skeleton"));
        }
        if !(dt.is_finite() && dt >= 0.0 && floor.is_finite()) {
            return Err(IkError::BadProblem("a frame needs a time step of at least 0 and a finite floor"));
        }
        let to_local = placement.inverse();
        if !(placement.is_finite() && to_local.is_finite()) {
            return Err(IkError::BadProblem("the placement must be finite and invertible"));
        }
        if pose.iter().any(|v| !v.is_finite()) {
            return Err(IkError::NonFinitePose);
        }
        self.animated.clear();
        self.animated.extend_from_slice(pose);
        forward_kinematics(skeleton, pose, &mut self.world);
        // A ball that moved more than its leg's length since the last frame was carried (a
        // cut, a teleport, a motion started over): every foot starts afresh.
        let scale = placement.matrix3.determinant().abs().cbrt();
        let jumped = self.legs.iter().zip(&self.feet).zip(&self.lengths).any(|((leg, foot), len)| {
            let ball = leg.sole(&self.world)[1];
            let at = Stance::tracked(placement.transform_point3(ball), (ball.y - floor) * scale);
            foot.stance.last.is_some_and(|last| (at - last).length() > *len * scale)
        });
        if jumped {
            self.reset();
        }
        // The floor's rise since the last frame (a character controller's step, say), in the
        // character's units: the smoothed pelvis and lifts stay where they were in the world.
        let base = placement.transform_point3(DVec3::Y * floor).y;
        let rise = self.base.filter(|_| self.started).map_or(0.0, |b| (base - b) / scale);
        self.base = Some(base);
        self.pelvis -= rise;
        let follow = if !self.started {
            1.0
        } else if dt == 0.0 {
            0.0
        } else if settings.smoothing > 0.0 {
            1.0 - (-dt / settings.smoothing).exp()
        } else {
            1.0
        };
        let mut need = f64::INFINITY;
        for i in 0..self.legs.len() {
            let (leg, len) = (self.legs[i], self.lengths[i]);
            let [heel, ball, tip] = leg.sole(&self.world);
            let foot = &mut self.feet[i];
            let was_planted = foot.stance.planted();
            let at = placement.transform_point3(ball);
            let planted = foot.stance.update(at, (ball.y - floor) * scale, dt, len * scale, settings);
            foot.clearance = [heel.y - floor, ball.y - floor, tip.y - floor];
            // A held pin keeps its place across the ground, and its sole is set down on the
            // ground under it as high as the animation has it (a landing ball may still sink);
            // any other sole is set down under the animation's ball.
            let held = foot.pin.filter(|_| planted && was_planted).map(|p| to_local.transform_point3(p));
            let down = held.map_or(ball, |p| DVec3::new(p.x, ball.y, p.z));
            let under_ball = ground.ground(down);
            let normal = under_ball.map_or(DVec3::Y, |h| h.normal);
            foot.normal = foot.normal.lerp(normal, follow).try_normalize().unwrap_or(DVec3::Y);
            let tilt = DQuat::IDENTITY.slerp(DQuat::from_rotation_arc(DVec3::Y, foot.normal), settings.align);
            // The sole turned about the ball, then raised until no point is nearer the
            // ground than the animation has it above the floor.
            let sole = [tilt * (heel - ball), DVec3::ZERO, tilt * (tip - ball)];
            // (The ball's ground is the normal's; each point is asked once.)
            let hits = [ground.ground(down + sole[0]), under_ball, ground.ground(down + sole[2])];
            // A low foot whose toe is over a step's riser lands back, its toe short of it (a
            // held pin landed clear of it).
            let back = if held.is_none() && settings.is_low(foot.clearance[1], len) {
                riser_overhang(ground, &hits, down, &sole, RISER * len)
            } else {
                DVec3::ZERO
            };
            let lift = if back == DVec3::ZERO {
                sole_lift(&hits, down, &sole, &foot.clearance)
            } else {
                sole_lift(&sole_hits(ground, down - back, &sole), down - back, &sole, &foot.clearance)
            };
            // What is left of the last lift's offset (a foot may plant again before it fades).
            let fading = foot.lag * (1.0 - smooth(foot.blend));
            let target = if planted {
                // (A landing keeps the fading offset across the ground; its height is the ground's.)
                let across = if held.is_some() { DVec3::ZERO } else { DVec3::new(fading.x, 0.0, fading.z) };
                let pin = down - back + DVec3::Y * lift + across;
                foot.pin = Some(placement.transform_point3(pin));
                foot.blend = 0.0;
                foot.lift = pin.y - ball.y;
                pin
            } else {
                foot.lift += (lift - foot.lift + rise) * follow - rise;
                let free = ball - back + DVec3::Y * foot.lift;
                // A lifted foot keeps its pin's offset from the animation at the lift, fading.
                if let Some(pin) = foot.pin.filter(|_| was_planted) {
                    foot.blend = 0.0;
                    foot.lag = to_local.transform_point3(pin) - free;
                    foot.pin = None;
                }
                foot.blend =
                    if settings.blend_time > 0.0 { (foot.blend + dt / settings.blend_time).min(1.0) } else { 1.0 };
                free + foot.lag * (1.0 - smooth(foot.blend))
            };
            foot.target = target;
            let ankle = target + sole[0];
            // The pelvis's move that leaves this leg as extended as the animation has it (or
            // 2 % short of straight, where a knee turns fastest for a little reach): its hip
            // at that distance above the ankle's target.
            let hip = self.world[leg.thigh].start;
            let reach = (hip - heel).length().min(0.98 * len);
            let across = DVec3::new(hip.x - ankle.x, 0.0, hip.z - ankle.z).length_squared();
            need = need.min(ankle.y - hip.y + (reach * reach - across).max(0.0).sqrt());
            // The foot turned as animated, then tilted to the ground about the ball.
            let turn = tilt * DQuat::from_mat3(&self.world[leg.foot].rotation);
            self.body.set_task(2 * i, Task::Pin(target));
            self.body.set_task(2 * i + 1, Task::Orientation(turn));
        }
        let need = if need.is_finite() { need } else { 0.0 };
        // It rises smoothly, no faster than its speed, and drops at once as far as a leg
        // needs to reach.
        let unit = self.lengths.iter().sum::<f64>() / self.lengths.len() as f64;
        let step = ((need - self.pelvis) * follow).min(settings.pelvis_rise_speed * unit * dt);
        self.pelvis = if self.started { (self.pelvis + step).min(need) } else { need };
        for &(d, per) in &self.raise {
            pose[d] += per * self.pelvis;
        }
        self.placed.clear();
        self.placed.extend_from_slice(pose);
        let status = match self.solve_legs(skeleton, pose, ground, settings) {
            Ok(status) => status,
            Err(why) => {
                pose.copy_from_slice(&self.animated);
                self.reset();
                return Err(why);
            }
        };
        // No rotation dof turns faster than `max_turn` beyond the animation.
        let carry = self.started && self.offsets.len() == self.body.dofs().len();
        self.offsets.resize(self.body.dofs().len(), 0.0);
        for (k, d) in self.body.dofs().iter().enumerate() {
            let mut change = pose[d.index] - self.animated[d.index];
            if carry {
                change = change.clamp(self.offsets[k] - settings.max_turn, self.offsets[k] + settings.max_turn);
            }
            pose[d.index] = self.animated[d.index] + change;
            self.offsets[k] = change;
        }
        self.started = true;
        Ok(status)
    }

    /// Solves the legs over the placed pose (in closed form where every leg has one, and
    /// `settings.ik.closed_form_limbs`; else as one body), and sets each foot's slip. A
    /// foot held short of its tilt by its limits may dip a point below the ground: its ball
    /// is raised by as much and the legs solved again, at most [`RAISES`] times.
    fn solve_legs(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Result<BodyStatus, IkError> {
        if settings.ik.closed_form_limbs && self.closed.is_some() {
            self.pins.clear();
            self.pins.extend(self.feet.iter().map(|f| f.target));
            if let Some(status) = self.solve_closed(skeleton, pose, ground, settings) {
                return Ok(status);
            }
            // The body starts afresh: the pins as they were set, not as a raise left them.
            for (i, &pin) in self.pins.iter().enumerate() {
                self.feet[i].target = pin;
                self.body.set_task(2 * i, Task::Pin(pin));
            }
        }
        pose.copy_from_slice(&self.placed);
        let mut status = self.tracker.solve(&mut self.solver, skeleton, &self.body, pose, &[], &settings.ik, 1.0)?;
        for _ in 0..RAISES {
            forward_kinematics(skeleton, pose, &mut self.world);
            if !self.raise_dipped(ground, settings) {
                break;
            }
            status = self.solver.solve(skeleton, &self.body, pose, Some(&self.placed), &[], &settings.ik)?;
        }
        for (foot, e) in self.feet.iter_mut().zip(self.solver.goal_errors().iter().step_by(2)) {
            foot.slip = *e;
        }
        Ok(status)
    }

    /// The legs in closed form, each to its pin and foot turn, then raised as
    /// [`Grounder::solve_legs`] raises them; `None` where a leg has no closed form or cannot
    /// reach (`pose` then holds a partial solve).
    fn solve_closed(
        &mut self,
        skeleton: &Skeleton,
        pose: &mut [f64],
        ground: &impl GroundQuery,
        settings: &GroundSettings,
    ) -> Option<BodyStatus> {
        let legs = self.closed.as_ref()?.len();
        let ik = &settings.ik;
        let mut worst = (0.0f64, 0.0f64);
        for pass in 0..=RAISES {
            // (Each leg's solve left its bones placed in `world`.)
            if pass > 0 && !self.raise_dipped(ground, settings) {
                break;
            }
            worst = (0.0, 0.0);
            for i in 0..legs {
                let leg = self.closed.as_ref()?[i];
                let goals = self.body.goals();
                let (Task::Pin(ball), Task::Orientation(turn)) = (goals[2 * i].task, goals[2 * i + 1].task) else {
                    return None;
                };
                let miss = leg.solve(skeleton, pose, ball, turn, ik, &mut self.world)?;
                self.feet[i].slip = miss.slip;
                worst = (worst.0.max(miss.slip), worst.1.max(miss.turn));
            }
        }
        let error = worst.0.max(worst.1);
        let converged = error <= ik.tolerance;
        let reason = if converged { StopReason::Converged } else { StopReason::Stalled };
        Some(BodyStatus { status: IkStatus { converged, reason, error, ..IkStatus::default() }, slip: worst.0 })
    }

    /// Raises the pin of each foot whose sole, as the legs are placed in `world`, dips below
    /// the ground (a planted or landing sole below the animation's clearance, one high in its
    /// swing into the ground) by the dip; whether any was raised.
    fn raise_dipped(&mut self, ground: &impl GroundQuery, settings: &GroundSettings) -> bool {
        let mut raised = false;
        for i in 0..self.legs.len() {
            let sole = self.legs[i].sole(&self.world);
            let foot = &mut self.feet[i];
            let mut dip = 0.0f64;
            let low = settings.is_low(foot.clearance[1], self.lengths[i]);
            for (p, c) in sole.iter().zip(foot.clearance) {
                if let Some(h) = ground.ground(*p) {
                    let keep = if low { c.max(0.0) } else { 0.0 };
                    dip = dip.max((keep - h.clearance(*p)) / h.normal.y.max(0.1));
                }
            }
            if let Task::Pin(ball) = self.body.goals()[2 * i].task
                && dip > settings.ik.tolerance
            {
                foot.target = ball + DVec3::Y * dip;
                self.body.set_task(2 * i, Task::Pin(foot.target));
                raised = true;
            }
        }
        raised
    }
}
