//! Retargeting: a motion of one humanoid skeleton played on another, whatever their bone
//! names, rests, bone axes and proportions. Plain data, no ECS.
//!
//! Each mapped bone turns, in the character's space, as the source's bone turns from its
//! rest; the rests are first aligned so that each target bone points the way the source's
//! does. Chains of other lengths (spine, neck) spread the source chain's turn over their
//! segments. The pelvis's translation is scaled by the ratio of hip heights, and feet the
//! source plants are held where they land while the legs are solved in closed form.

mod map;
mod plant;
mod rests;
#[cfg(test)]
mod tests;

pub use map::{BoneMap, HumanLimbs, Humanoid};
pub use rests::CharacterFrame;

use super::ground::GroundSettings;
use super::{BoneWorld, HumanJoint, Motion, Skeleton, forward_kinematics};
use glam::{DMat3, DQuat, DVec3};
use plant::{FootMemory, FootPlant};

/// Why two skeletons cannot be retargeted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// The skeleton lacks joints a humanoid needs (their map keys).
    #[error("skeleton `{skeleton}` is not a humanoid: no bone for {}", missing.join(", "))]
    NotHumanoid {
        /// The skeleton's name (empty when it has none).
        skeleton: String,
        /// The missing joints' keys.
        missing: Vec<String>,
    },
    /// A bone map names a bone the skeleton does not have.
    #[error("the bone map gives `{joint}` as `{bone}`, which is not a bone of the skeleton")]
    UnknownBone {
        /// The joint's key.
        joint: String,
        /// The bone named.
        bone: String,
    },
    /// Two bones mapped as one limb do not hang one below the other.
    #[error("`{lower}` does not hang below `{upper}`")]
    Hierarchy {
        /// The upper bone.
        upper: String,
        /// The bone that should be below it.
        lower: String,
    },
    /// A line of a bone map file cannot be read.
    #[error("bone map line {line}: {message}")]
    MapFile {
        /// The line, from 1.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A pose has the wrong number of values.
    #[error("a source pose has {got} values where the skeleton has {want} dofs")]
    PoseSize {
        /// The values given.
        got: usize,
        /// The dofs of the source skeleton.
        want: usize,
    },
}

/// How a [`Retarget`] plays the motion.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub struct RetargetSettings {
    /// No horizontal root motion: the pelvis stays over the target's origin (for a
    /// character controller), and planted feet slide back as on a treadmill.
    pub in_place: bool,
    /// Hold the feet the source plants where they land, and keep each foot's height above
    /// the floor the source's, scaled.
    pub plant_feet: bool,
    /// How stances are told from the source's feet (plant and lift speeds, heights, the
    /// blend back after a lift).
    pub stance: GroundSettings,
    /// How far a foot's height may give from the source's, scaled, towards where the pose
    /// carried over puts it, as a share of the leg's length (eased in and out), unless it is
    /// the one foot planted (above the planting band a foot follows the pose carried over
    /// anyway): a leg then keeps the
    /// source's bend where the two legs' proportions differ by a few millimetres. 0: the
    /// source's height exactly.
    pub height_give: f64,
}

impl Default for RetargetSettings {
    /// Root motion kept, feet planted, stances as [`GroundSettings::default`] tells them,
    /// heights giving 1 % of the leg (under 10 mm for a human leg).
    fn default() -> Self {
        Self { in_place: false, plant_feet: true, stance: GroundSettings::default(), height_give: 0.01 }
    }
}

/// What drives a target bone's turn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drive {
    /// It keeps its rest under its parent.
    Rest,
    /// It turns as the source's turns blend: source bones `from` and `to` at `t`, in the
    /// target's space; `rest` is its aligned rest, its world rotation at rest turned to point
    /// the way the source's bone does.
    Turn { from: usize, to: usize, t: f64, rest: DQuat },
}

/// What the map did with each bone of the target.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RetargetReport {
    /// Target bones driven by the source: the target bone, its joint, the source bone (or
    /// bones, for a spread chain) it follows.
    pub mapped: Vec<(String, HumanJoint, String)>,
    /// Target bones that keep their rest (twist bones, fingers, a tail, the nodes above the
    /// hips).
    pub unmapped: Vec<String>,
}

/// A target pose: each target bone's rotation relative to its parent (the node's local
/// rotation, its rest included), and where the hips start, from their parent's end in the
/// parent's frame (model units).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RetargetPose {
    /// Per target bone, its rotation relative to its parent (`W_parentᵀ·W`).
    pub local: Vec<DQuat>,
    /// The hips' offset from their parent's end, in the parent's frame.
    pub hips_offset: DVec3,
    /// Each target bone's placement in the target's model space.
    pub world: Vec<BoneWorld>,
    /// Per foot (left, right): whether it is planted this frame.
    pub planted: [bool; 2],
}

/// The plan that turns poses of a source skeleton into poses of a target skeleton.
#[derive(Debug, Clone)]
pub struct Retarget {
    source: Skeleton,
    target: Skeleton,
    humans: [Humanoid; 2],
    drives: Vec<Drive>,
    /// Source space to target space (the characters' frames).
    align: DQuat,
    frames: [CharacterFrame; 2],
    /// Target hip height over source hip height.
    scale: f64,
    /// The source's floor under the hips, where the motion stands.
    source_origin: DVec3,
    /// The source space's up (+Y, or +Z for a Z-up source), which `align` turns onto the
    /// target's +Y.
    source_up: DVec3,
    /// The target's floor under its hips at rest.
    target_origin: DVec3,
    target_rest: Vec<BoneWorld>,
    rest_local: Vec<DQuat>,
    /// Each source bone's world rotation in the reference pose the two characters share.
    source_ref: Vec<DQuat>,
    report: RetargetReport,
    feet: [FootPlant; 2],
    chords: Vec<rests::Chord>,
}

/// What a [`Retarget`] remembers from frame to frame (the stances and pins), with its
/// scratch space.
#[derive(Debug, Clone, Default)]
pub struct RetargetState {
    /// Each foot's stance, pin, fade and knee side.
    feet: [FootMemory; 2],
    /// How far the pelvis is brought down for the legs to reach.
    drop: f64,
    source_world: Vec<BoneWorld>,
    deltas: Vec<DQuat>,
    world: Vec<DQuat>,
}

impl RetargetState {
    /// Forgets the stances and pins (after a jump in time).
    pub fn reset(&mut self) {
        self.feet = Default::default();
        self.drop = 0.0;
    }
}

impl Retarget {
    /// The plan from `source` to `target`, each found as a humanoid with its own overrides.
    /// The source's floor is taken from its rest, and its space stands on +Y, until
    /// [`Retarget::with_motion_floor`] takes both from a motion.
    pub fn new(
        source: &Skeleton,
        source_map: &BoneMap,
        target: &Skeleton,
        target_map: &BoneMap,
    ) -> Result<Self, RetargetError> {
        let humans = [Humanoid::find(source, source_map)?, Humanoid::find(target, target_map)?];
        Ok(Self::planned(source, target, humans, DVec3::Y))
    }

    /// The plan between two humanoids found, the source's space standing on `source_up`.
    fn planned(source: &Skeleton, target: &Skeleton, humans: [Humanoid; 2], source_up: DVec3) -> Self {
        let rest = |s: &Skeleton| {
            let mut w = Vec::new();
            forward_kinematics(s, &vec![0.0; s.dof_count()], &mut w);
            w
        };
        let (source_rest, target_rest) = (rest(source), rest(target));
        let frames = [
            CharacterFrame::new(&humans[0], source, &source_rest),
            CharacterFrame::new(&humans[1], target, &target_rest),
        ];
        // Source space to target space: the source's up axis (its space's: +Y, or +Z from a
        // Z-up exporter) stood on the target's +Y, then a turn about +Y that faces the
        // source's rest forward the target's way. The rests' other differences (an A-pose,
        // a rest lying on its back) go into each bone's aligned rest.
        let stand = DQuat::from_rotation_arc(source_up, DVec3::Y);
        let flat = |v: DVec3| DVec3::new(v.x, 0.0, v.z).try_normalize();
        let align = match (flat(stand * frames[0].forward), flat(frames[1].forward)) {
            (Some(a), Some(b)) => DQuat::from_rotation_arc(a, b) * stand,
            _ => stand,
        };
        // The turn of the target's rest body onto the source's, faced the target's way.
        let body = (align * frames[0].rotation * frames[1].rotation.inverse()).normalize();
        let (drives, source_ref) =
            rests::drives(&humans, [&source_rest, &target_rest], [source, target], &frames, align, body);
        // The hip heights standing in the reference pose (legs straight down, whatever the
        // rests' poses): the source's from its reference turns, the target's from its drives.
        let mut used = vec![None; source.bones().len()];
        for d in &drives {
            if let Drive::Turn { from, to, .. } = *d {
                used[from] = Some(source_ref[from]);
                used[to] = Some(source_ref[to]);
            }
        }
        let target_ref: Vec<Option<DQuat>> =
            drives.iter().map(|d| if let Drive::Turn { rest, .. } = *d { Some(rest) } else { None }).collect();
        let heights = [
            rests::reference_hip_height(&humans[0], source, &source_rest, &used, frames[0].up, frames[0].sole),
            rests::reference_hip_height(
                &humans[1],
                target,
                &target_rest,
                &target_ref,
                align * frames[0].up,
                frames[1].sole,
            ),
        ];
        let scale = heights[1] / heights[0];
        let rest_local = target
            .bones()
            .iter()
            .map(|b| DQuat::from_mat3(&(b.axis * b.axis.transpose() * b.rest)).normalize())
            .collect();
        let report = report(source, target, &humans[1], &drives);
        let rests = [&source_rest[..], &target_rest[..]];
        let feet = [0, 1].map(|s| FootPlant::new(&humans, s, rests, &frames, target, align));
        Self {
            source: source.clone(),
            target: target.clone(),
            source_origin: rests::floor_under(&humans[0], source, &source_rest, frames[0].hip_height, source_up),
            source_up,
            target_origin: rests::floor_under(&humans[1], target, &target_rest, frames[1].hip_height, DVec3::Y),
            chords: rests::Chord::of(&humans, [&source_rest, &target_rest]),
            humans,
            drives,
            align,
            frames,
            scale,
            rest_local,
            source_ref,
            target_rest,
            report,
            feet,
        }
    }

    /// The plan with the source's space, floor and starting place taken from `motion`: its
    /// up is +Z where its rest and the motion's hips-to-neck both point near +Z (a Z-up
    /// exporter's; [`Retarget::with_source_up`] sets any other), else +Y; the floor is the
    /// lowest the source's soles reach in it, each ball's standing height the lowest it
    /// reaches above that, and the root motion is counted from where its pelvis starts.
    pub fn with_motion_floor(mut self, motion: &Motion) -> Self {
        let mut world = Vec::new();
        let mut way = DVec3::ZERO;
        let h = &self.humans[0];
        let top = h.neck.first().or(h.head.as_ref()).or(h.spine.last()).copied();
        if let Some(top) = top {
            for f in 0..motion.frame_count() {
                forward_kinematics(&self.source, motion.frame(f), &mut world);
                way += (world[top].start - world[self.humans[0].hips].start).normalize_or_zero();
            }
        }
        let z_up = way.try_normalize().is_some_and(|way| rests::stands_on_z(self.frames[0].up, way));
        if z_up && self.source_up != DVec3::Z {
            self = self.with_source_up(DVec3::Z);
        }
        let mut low = f64::INFINITY;
        let (mut start, mut balls) = (None, [f64::INFINITY; 2]);
        for f in 0..motion.frame_count() {
            forward_kinematics(&self.source, motion.frame(f), &mut world);
            // (A leaf foot's sole lies below its joint: `CharacterFrame::sole`.)
            for ((foot, ball), sole) in self.feet.iter().zip(&mut balls).zip(self.frames[0].sole) {
                let [ankle, b] = foot.source_sole(&world);
                let (ankle, b) = (ankle.dot(self.source_up), b.dot(self.source_up));
                low = low.min(ankle - sole).min(b - sole);
                *ball = ball.min(b);
            }
            start.get_or_insert(world[self.humans[0].hips].start);
        }
        if let Some(start) = start.filter(|_| low.is_finite()) {
            let up = self.source_up;
            self.source_origin = start - up * (start.dot(up) - low);
            for (foot, ball) in self.feet.iter_mut().zip(balls) {
                foot.set_source_rest_height(ball - low);
            }
        }
        self
    }

    /// The plan made again with the source's space standing on `up` (a unit vector: +Y,
    /// the default, or +Z for a Z-up exporter's files), stood on the target's +Y. The
    /// source's floor is its rest's again until [`Retarget::with_motion_floor`].
    pub fn with_source_up(self, up: DVec3) -> Self {
        let up = up.try_normalize().unwrap_or(DVec3::Y);
        Self::planned(&self.source, &self.target, self.humans.clone(), up)
    }

    /// The source space's up (see [`Retarget::with_source_up`]).
    pub fn source_up(&self) -> DVec3 {
        self.source_up
    }

    /// The source skeleton.
    pub fn source(&self) -> &Skeleton {
        &self.source
    }

    /// The target skeleton.
    pub fn target(&self) -> &Skeleton {
        &self.target
    }

    /// The humanoid joints found in the source, then in the target.
    pub fn humanoids(&self) -> &[Humanoid; 2] {
        &self.humans
    }

    /// The characters' frames (source, then target), from their rests.
    pub fn frames(&self) -> &[CharacterFrame; 2] {
        &self.frames
    }

    /// Target hip height over source hip height, standing in the reference pose both share
    /// (legs straight down): how root motion and feet are scaled.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// What was mapped, and what was not.
    pub fn report(&self) -> &RetargetReport {
        &self.report
    }

    /// A point of the source's space (a source FK position) where it stands in the target's
    /// space, scaled, root motion kept.
    pub fn to_target(&self, p: DVec3) -> DVec3 {
        self.target_origin + self.align * ((p - self.source_origin) * self.scale)
    }

    /// Retargets the source pose `source_pose` into `out`, `dt` seconds after the last frame
    /// retargeted with `state`. A `dt` of 0 (or less) holds the feet's stances, pins and
    /// the pelvis's drop as they were (a paused clip); after a jump (a seek, a new clip)
    /// call [`RetargetState::reset`] first, so that nothing stays planted where it was.
    pub fn retarget(
        &self,
        source_pose: &[f64],
        dt: f64,
        settings: &RetargetSettings,
        state: &mut RetargetState,
        out: &mut RetargetPose,
    ) -> Result<(), RetargetError> {
        if source_pose.len() != self.source.dof_count() {
            return Err(RetargetError::PoseSize { got: source_pose.len(), want: self.source.dof_count() });
        }
        let n = self.target.bones().len();
        // (Time runs one way: a negative or NaN step is none.)
        let dt = dt.max(0.0);
        forward_kinematics(&self.source, source_pose, &mut state.source_world);
        // Each source bone's turn from its rest, in the target's space.
        state.deltas.clear();
        state.deltas.extend(state.source_world.iter().zip(&self.source_ref).map(|(w, r)| {
            let turn = DQuat::from_mat3(&w.rotation).normalize() * r.inverse();
            self.align * turn * self.align.inverse()
        }));
        // The driven bones' world rotations, the chains' chords pointed along the source's,
        // then every bone's rotation under its parent (the others at their rest).
        state.world.clear();
        state.world.extend(self.drives.iter().map(|d| match *d {
            Drive::Rest => DQuat::IDENTITY,
            Drive::Turn { from, to, t, rest } => {
                let (a, mut b) = (state.deltas[from], state.deltas[to]);
                if a.dot(b) < 0.0 {
                    b = -b;
                }
                ((if t == 0.0 { a } else { a.slerp(b, t) }) * rest).normalize()
            }
        }));
        for chord in &self.chords {
            chord.straighten(&mut state.world, &state.source_world, self.align);
        }
        // (Parents first: a skeleton's bones need not be listed so.)
        out.local.clear();
        out.local.resize(n, DQuat::IDENTITY);
        let bones = self.target.bones();
        for &j in self.target.order() {
            let parent = bones[j].parent.map_or(DQuat::IDENTITY, |p| state.world[p]);
            if self.drives[j] == Drive::Rest {
                state.world[j] = (parent * self.rest_local[j]).normalize();
            }
            out.local[j] = (parent.inverse() * state.world[j]).normalize();
        }
        let mut hips = self.to_target(state.source_world[self.humans[0].hips].start);
        let drift = self.drift(hips, settings);
        hips -= drift;
        self.place(hips, out, &mut state.world);
        out.planted = [false; 2];
        if settings.plant_feet {
            let mut goals = [DVec3::ZERO; 2];
            // (Each foot sees the other's stance as it was at the last frame.)
            let was = [state.feet[0].stance.planted(), state.feet[1].stance.planted()];
            for (side, goal) in goals.iter_mut().enumerate() {
                (*goal, out.planted[side]) = self.feet[side].goal(self, drift, dt, settings, state, out, was[1 - side]);
            }
            // The pelvis comes down as far as the farther leg needs to reach its goal no
            // straighter than the source's leg is (at once), and rises back over the stance
            // settings' blend time: a leg shorter than the source's, scaled, does not snap
            // straight where the source's reaches near it.
            let need = self
                .feet
                .iter()
                .zip(goals)
                .map(|(f, g)| f.drop_to_reach(g, out, f.source_straightness(&state.source_world)))
                .fold(0.0, f64::max);
            let time = settings.stance.blend_time;
            // (A paused frame holds the drop; no blend time lets it go at once.)
            let rise = if dt == 0.0 {
                1.0
            } else if time > 0.0 {
                (-dt / time).exp()
            } else {
                0.0
            };
            state.drop = need.max(state.drop * rise);
            if state.drop > 0.0 {
                hips.y -= state.drop;
                self.place(hips, out, &mut state.world);
            }
            for ((foot, goal), memory) in self.feet.iter().zip(goals).zip(&mut state.feet) {
                foot.reach(goal, self.frames[1].forward, &mut memory.pole, out);
            }
            self.place(hips, out, &mut state.world);
        } else if state.drop != 0.0 || state.feet.iter().any(|f| f.stance.tracking()) {
            // (Planting off forgets it: turned on again, it starts afresh.)
            state.reset();
        }
        Ok(())
    }

    /// The horizontal root motion that in place removes.
    fn drift(&self, hips: DVec3, settings: &RetargetSettings) -> DVec3 {
        if !settings.in_place {
            return DVec3::ZERO;
        }
        let (up, d) = (DVec3::Y, hips - self.target_origin);
        d - up * d.dot(up)
    }

    /// Places the target's bones from `out.local`, the hips starting at `hips`; `rotations`
    /// is scratch (each bone's world rotation).
    fn place(&self, hips: DVec3, out: &mut RetargetPose, rotations: &mut Vec<DQuat>) {
        let bones = self.target.bones();
        out.world.resize(bones.len(), BoneWorld::default());
        // (Parents first: a skeleton's bones need not be listed so.)
        rotations.clear();
        rotations.resize(bones.len(), DQuat::IDENTITY);
        for &j in self.target.order() {
            let bone = &bones[j];
            let (parent, end) = match bone.parent {
                None => (DQuat::IDENTITY, DVec3::ZERO),
                Some(p) => (rotations[p], out.world[p].end),
            };
            let start = if j == self.humans[1].hips {
                out.hips_offset = parent.inverse() * (hips - end);
                hips
            } else if bone.parent.is_none() {
                bone.offset
            } else {
                end + parent * bone.offset
            };
            let q = (parent * out.local[j]).normalize();
            rotations[j] = q;
            let w = DMat3::from_quat(q);
            out.world[j] = BoneWorld { start, end: start + w * bone.direction * bone.length, rotation: w };
        }
    }

    /// The source bones whose turns drive target bone `bone` (one, or the two a spread
    /// chain blends between); `None` for a bone that keeps its rest.
    pub fn followed(&self, bone: usize) -> Option<[usize; 2]> {
        match self.drives.get(bone)? {
            Drive::Rest => None,
            Drive::Turn { from, to, .. } => Some([*from, *to]),
        }
    }

    /// The source's floor under its hips, where its motion stands (see
    /// [`Retarget::with_motion_floor`]).
    pub fn source_origin(&self) -> DVec3 {
        self.source_origin
    }

    /// Each foot's ball (left, right) when it stands on the floor: its height above the
    /// floor in the source (from [`Retarget::with_motion_floor`]), then in the target's rest.
    /// A planted ball is held at the target's, raised by the source's lift scaled.
    pub fn standing_ball_heights(&self) -> [[f64; 2]; 2] {
        [self.feet[0].standing_heights(), self.feet[1].standing_heights()]
    }

    /// The target's floor under its hips at rest.
    pub fn target_origin(&self) -> DVec3 {
        self.target_origin
    }

    /// The target's rest placement.
    pub fn target_rest(&self) -> &[BoneWorld] {
        &self.target_rest
    }
}

/// What each target bone follows.
fn report(source: &Skeleton, target: &Skeleton, human: &Humanoid, drives: &[Drive]) -> RetargetReport {
    let mut r = RetargetReport::default();
    let joints = human.joints();
    for (j, d) in drives.iter().enumerate() {
        let name = target.bones()[j].name.clone();
        match (*d, joints.iter().find(|(_, b)| *b == j)) {
            (Drive::Turn { from, to, t, .. }, Some(&(joint, _))) => {
                let s = |b: usize| source.bones()[b].name.clone();
                let from = if from == to || t == 0.0 { s(from) } else { format!("{}..{}", s(from), s(to)) };
                r.mapped.push((name, joint, from));
            }
            _ => r.unmapped.push(name),
        }
    }
    r
}
