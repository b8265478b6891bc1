//! Stance detection and the grounder: the legs solved each frame so that the feet stand on
//! the ground under them.

mod foot;
mod leg;
mod pelvis;
mod settings;
mod solve;
mod stance;

pub use foot::FootState;
pub use leg::Leg;
pub use settings::GroundSettings;
pub use stance::Stance;

use super::GroundQuery;
use super::closed::ClosedLeg;
use crate::kinematics::ik::{Body, BodySolver, BodyStatus, BodyTracker, Goal, IkError, Task};
use crate::kinematics::{BoneWorld, Side, Skeleton, forward_kinematics};
pub(crate) use foot::smooth;
use foot::{RISER, riser_overhang, sole_hits, sole_lift};
use glam::{DAffine3, DQuat, DVec3};

/// Puts a character's feet on the ground, frame after frame, over the animation: a planted
/// foot's ball stays where it landed, each sole keeps the animation's clearance above the
/// ground under it and turns to the ground's normal, and the pelvis moves as the lower foot
/// needs. Each leg has a pin on its ball and its foot's orientation (the animation's,
/// tilted to the ground): a three-dof thigh, a hinged shin and a two-dof foot meet both in
/// closed form; other legs (or all, without [`IkSettings::closed_form_limbs`]) are solved
/// together as one [`Body`], the orientation in what the pins leave free.
///
/// [`IkSettings::closed_form_limbs`]: crate::kinematics::ik::IkSettings::closed_form_limbs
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
        let raise = pelvis::pelvis_raise(skeleton, &legs, &rest, &world)?;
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
}
