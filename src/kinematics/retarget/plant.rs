//! Planted feet on the target: a foot the source plants lands where the turns put it and
//! then moves only as the source's does, scaled; its height above the floor is kept the
//! source's, scaled; and the leg is solved in closed form for it (a two-bone solve in the
//! knee's plane, the foot keeping its retargeted turn).

use super::rests::{arc, tip};
use super::{CharacterFrame, Humanoid, Retarget, RetargetPose, RetargetSettings, RetargetState};
use crate::kinematics::ground::{Leg, Stance, smooth};
use crate::kinematics::{BoneWorld, Skeleton};
use glam::{DQuat, DVec3};

/// One foot's leg in the source and the target, and their rest heights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FootPlant {
    /// The source's leg.
    source: Leg,
    /// The target's leg.
    target: Leg,
    /// The target's ball in its foot's frame, where its leg has no toes and its foot's
    /// joint is its only point (a glTF foot with no child): the child's place if the foot
    /// has one off its joint, else the source's ankle-to-ball at rest, faced and scaled
    /// the target's way. `None` where the target's own ball serves ([`Leg::ball`]).
    target_ball: Option<DVec3>,
    /// The ball's height above the floor at rest: the source's, the target's.
    rest_height: [f64; 2],
    /// The target's leg, hip to ankle at rest.
    leg: f64,
    /// The parents of the target's thigh, shin and foot.
    parents: [Option<usize>; 3],
    /// 0 for the left foot, 1 for the right.
    side: usize,
}

/// How fast a planted foot's height gives (see [`RetargetSettings::height_give`]): the
/// whole give in an eighth of a second.
const GIVE_RATE: f64 = 8.0;

/// What one foot's planting remembers from frame to frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FootMemory {
    /// Its stance, as the source shows it.
    pub(super) stance: Stance,
    /// Its ball's pin while planted, and the source's ball (in the target's space) when it landed.
    pin: Option<(DVec3, DVec3)>,
    /// The pin's offset from the turns' place at the lift, and how far it has faded (0 to 1).
    lag: DVec3,
    blend: f64,
    /// The side its knee bent to last.
    pub(super) pole: Option<DVec3>,
    /// How far its height gives from the source's, scaled, towards the turns' place.
    give: f64,
}

impl Default for FootMemory {
    /// Nothing planted, nothing fading.
    fn default() -> Self {
        Self { stance: Stance::default(), pin: None, lag: DVec3::ZERO, blend: 1.0, pole: None, give: 0.0 }
    }
}

impl FootMemory {
    /// A planted ball's goal, the turns putting it at `here` and the source's at `source_at`:
    /// it lands where it is (its fade back from the last pin included), then moves as the
    /// source's ball does, scaled (the source's own slide and roll, no more).
    fn planted(&mut self, here: DVec3, source_at: DVec3) -> DVec3 {
        let landed = here + self.lag * (1.0 - smooth(self.blend));
        self.blend = 0.0;
        self.lag = DVec3::ZERO;
        let (pin, from) = *self.pin.get_or_insert((landed, source_at));
        pin + (source_at - from)
    }

    /// A lifted ball's goal: the turns' place, `dt` seconds further into the fade (over
    /// `blend_time`, the grounder's smoothstep) from the pin it left.
    fn lifted(&mut self, here: DVec3, source_at: DVec3, dt: f64, blend_time: f64) -> DVec3 {
        if let Some((pin, from)) = self.pin.take() {
            self.lag = pin + (source_at - from) - here;
            self.blend = 0.0;
        }
        self.blend = if blend_time > 0.0 { (self.blend + dt / blend_time).min(1.0) } else { 1.0 };
        here + self.lag * (1.0 - smooth(self.blend))
    }
}

impl FootPlant {
    /// Side `side`'s foot (0 left, 1 right) of the two humanoids in their rests (the second
    /// of `target`), `align` facing the source's space the target's way.
    pub(super) fn new(
        humans: &[Humanoid; 2],
        side: usize,
        rests: [&[BoneWorld]; 2],
        frames: &[CharacterFrame; 2],
        target: &Skeleton,
        align: DQuat,
    ) -> Self {
        let (s, t) = (humans[0].sides[side].leg(), humans[1].sides[side].leg());
        let ankle = rests[1][t.foot];
        let near = |p: DVec3| (p - ankle.start).length() <= 1e-9 * frames[1].leg_length.max(1e-9);
        let target_ball = near(t.ball(rests[1])).then(|| {
            let child = tip(target, rests[1], t.foot, None);
            let way = if near(child) {
                let scale = frames[1].leg_length / frames[0].leg_length.max(1e-12);
                align * (s.ball(rests[0]) - rests[0][s.foot].start) * scale
            } else {
                child - ankle.start
            };
            ankle.rotation.transpose() * way
        });
        let plant = Self {
            source: s,
            target: t,
            target_ball,
            rest_height: [0.0; 2],
            leg: (rests[1][t.foot].start - rests[1][t.thigh].start).length().max(1e-9),
            parents: [t.thigh, t.shin, t.foot].map(|b| target.bones()[b].parent),
            side,
        };
        let height = (plant.target_ball(rests[1]) - frames[1].origin).dot(frames[1].up);
        Self {
            // (The source's until a motion tells it: the target's, scaled.)
            rest_height: [height * frames[0].hip_height / frames[1].hip_height, height],
            ..plant
        }
    }

    /// The target's ball in a target placement (see `target_ball`).
    pub(super) fn target_ball(&self, world: &[BoneWorld]) -> DVec3 {
        match self.target_ball {
            Some(v) => world[self.target.foot].start + world[self.target.foot].rotation * v,
            None => self.target.ball(world),
        }
    }

    /// The ball's height above the floor when it stands on it: the source's, the target's.
    pub(super) fn standing_heights(&self) -> [f64; 2] {
        self.rest_height
    }

    /// Sets the source's ball's height above the floor when it stands on it.
    pub(super) fn set_source_rest_height(&mut self, height: f64) {
        self.rest_height[0] = height;
    }

    /// How straight the source's leg is in a source placement: hip to ankle over thigh and
    /// shin.
    pub(super) fn source_straightness(&self, world: &[BoneWorld]) -> f64 {
        let Leg { thigh, shin, foot, .. } = self.source;
        let (hip, knee, ankle) = (world[thigh].start, world[shin].start, world[foot].start);
        (ankle - hip).length() / ((knee - hip).length() + (ankle - knee).length()).max(1e-12)
    }

    /// The source's ankle and ball in a source placement.
    pub(super) fn source_sole(&self, world: &[BoneWorld]) -> [DVec3; 2] {
        [world[self.source.foot].start, self.source.ball(world)]
    }

    /// Where the foot of `out` (placed, its root motion less `drift`) goes this frame: its
    /// ankle's goal, and whether the source plants it. A planted ball lands where the turns
    /// put it and then moves as the source's does, scaled ([`FootMemory`]); a lifted one
    /// fades back to the turns' place; either is kept at the source's height above the
    /// floor, scaled (giving up to `height_give` of the leg towards the turns' place, unless
    /// it is the one foot planted: `other_planted` is the other's stance at the last frame),
    /// until the source lifts it above the planting band.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn goal(
        &self,
        r: &Retarget,
        drift: DVec3,
        dt: f64,
        settings: &RetargetSettings,
        state: &mut RetargetState,
        out: &RetargetPose,
        other_planted: bool,
    ) -> (DVec3, bool) {
        let source_ball = self.source_sole(&state.source_world)[1];
        let source_at = r.to_target(source_ball);
        // Heights along the source space's up, and the target's +Y.
        let source_height = (source_ball - r.source_origin).dot(r.source_up) * r.scale;
        let memory = &mut state.feet[self.side];
        // (Whether an earlier frame set it: a frame of `dt` 0 then holds it as it was.)
        let seen = memory.stance.tracking();
        let planted = memory.stance.update(source_at, source_height, dt, self.leg, &settings.stance);
        // The target's ball as the turns alone put it, and with root motion.
        let turned = self.target_ball(&out.world);
        let here = turned + drift;
        let goal = if planted {
            memory.planted(here, source_at)
        } else {
            memory.lifted(here, source_at, dt, settings.stance.blend_time)
        };
        // Its height above the floor: the source's over its standing height, scaled, over
        // the target's.
        let lift = source_height - self.rest_height[0] * r.scale;
        let held = r.target_origin.y + lift + self.rest_height[1];
        // Lifted above the planting band, a foot is let go to the turns' place over one more
        // band's height, so a leg in the air (a jump, a kick) plays as the source's.
        let band = settings.stance.plant_height * self.leg;
        let free = if planted || band <= 0.0 { 0.0 } else { smooth(((lift - band) / band).clamp(0.0, 1.0)) };
        let across = goal.lerp(here, free);
        // A foot's height gives up to `height_give` of the leg towards the turns' place
        // (softly, eased in and out), standing on both feet or not planted (above the band
        // `free` lets it go to the turns' place anyway):
        // near straight, a millimetre of reach turns the knee by degrees, so a leg keeps the
        // source's bend where the two legs' proportions differ by a few millimetres. (Not
        // the one foot standing: the pelvis comes down for the other leg's reach, and a give
        // there passed on to it as a pop.)
        // (A give that is not a positive finite number gives nothing.)
        let most = settings.height_give * self.leg;
        let most = if most.is_finite() && most > 0.0 { most } else { 0.0 };
        let gives = !planted || other_planted;
        let wanted = if gives && most > 0.0 { most * ((here.y - held) / most).tanh() } else { 0.0 };
        let rate = GIVE_RATE * most * dt;
        // (A first frame has no last height to ease from; a frame of `dt` 0, a paused one,
        // holds it.)
        memory.give = match (dt > 0.0 && rate.is_finite(), seen) {
            (true, _) => memory.give + (wanted - memory.give).clamp(-rate, rate),
            (false, true) => memory.give,
            (false, false) => wanted,
        };
        let held = held + memory.give;
        let goal = DVec3::new(across.x, held + (here.y - held) * free, across.z);
        (goal - drift - (turned - out.world[self.target.foot].start), planted)
    }

    /// How far the hips of `out` must come down (along -Y) for the leg to reach `ankle` at
    /// `straightness` of its length, at most 99.7 % (away from the straight knee, where the
    /// knee's angle turns fast for a small change of reach): 0 where it reaches already.
    pub(super) fn drop_to_reach(&self, ankle: DVec3, out: &RetargetPose, straightness: f64) -> f64 {
        let (w, t) = (&out.world, &self.target);
        let (hip, knee, at) = (w[t.thigh].start, w[t.shin].start, w[t.foot].start);
        let length = ((knee - hip).length() + (at - knee).length()) * straightness.min(1.0 - 0.003);
        let v = ankle - hip;
        if v.length() <= length {
            return 0.0;
        }
        // |v + δ·Y| = length, the smaller δ.
        let b = v.y;
        let disc = b * b - v.length_squared() + length * length;
        if disc < 0.0 { -b } else { -b - disc.sqrt() }.max(0.0)
    }

    /// Turns the thigh and the shin of `out` so that the ankle reaches `ankle` (or as near as
    /// the leg's length allows), the knee staying in its plane and the foot keeping its turn;
    /// `last_pole` is the side the knee bent to last, kept for the next frame.
    pub(super) fn reach(&self, ankle: DVec3, forward: DVec3, last_pole: &mut Option<DVec3>, out: &mut RetargetPose) {
        let (w, t) = (&out.world, self.target);
        let (hip, knee, at) = (w[t.thigh].start, w[t.shin].start, w[t.foot].start);
        let (upper, lower) = ((knee - hip).length(), (at - knee).length());
        let reach = ankle - hip;
        let Some(u) = reach.try_normalize() else { return };
        if upper < 1e-9 || lower < 1e-9 {
            return;
        }
        // (`max` then `min`, not `clamp`: for a shin a billionth of the thigh the bounds cross.)
        let d = reach.length().max((upper - lower).abs() * (1.0 + 1e-9)).min((upper + lower) * (1.0 - 1e-9));
        // The knee's side: as the turns bend it, off their own hip-to-ankle line (not the
        // goal's, which a pinned foot moves: a straight thigh would cross it); for a leg near
        // straight, the side it bent to last (so a knee the capture shows a little past
        // straight does not flip), or over the toes, or forward.
        let across = |v: DVec3| v - u * v.dot(u);
        let own = (at - hip).try_normalize().unwrap_or(u);
        let bent = (knee - hip) - own * (knee - hip).dot(own);
        let kept = last_pole.map(across).and_then(DVec3::try_normalize);
        let toes = across(self.target_ball(w) - at).try_normalize();
        let pole = if bent.length() > 0.05 * upper {
            across(bent).try_normalize()
        } else {
            kept.or(toes).or(across(forward).try_normalize())
        };
        *last_pole = pole.or(*last_pole);
        let Some(v) = pole else { return };
        let cos = ((upper * upper + d * d - lower * lower) / (2.0 * upper * d)).clamp(-1.0, 1.0);
        let new_knee = hip + upper * (cos * u + (1.0 - cos * cos).sqrt() * v);
        let r1 = arc(knee - hip, new_knee - hip);
        let r2 = arc(r1 * (at - knee), hip + d * u - new_knee);
        let rot = |b: usize| DQuat::from_mat3(&out.world[b].rotation).normalize();
        let parent = |b: usize| self.parents[b].map_or(DQuat::IDENTITY, &rot);
        // World turns: the thigh by r1, the shin by r2·r1, the foot kept. The shin's parent
        // (the thigh, or a twist bone below it) turns by r1, the foot's by r2·r1.
        let (thigh, shin, foot) = (rot(t.thigh), rot(t.shin), rot(t.foot));
        let (pt, ps, pf) = (parent(0), r1 * parent(1), r2 * r1 * parent(2));
        out.local[t.thigh] = (pt.inverse() * r1 * thigh).normalize();
        out.local[t.shin] = (ps.inverse() * r2 * r1 * shin).normalize();
        out.local[t.foot] = (pf.inverse() * foot).normalize();
    }
}
