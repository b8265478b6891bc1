//! Whole-body problems: several goals on one skeleton, solved together over the union of
//! their dofs, ranked so that pins hold while the hands reach and a look-at or a pole
//! target takes only what is left.
//!
//! A [`Body`] lays out the goals once (their bones and dofs); a [`BodySolver`] solves it as
//! often as the targets move.

use super::IkError;
use super::limb::LimbReach;
use super::stiffness::BodyRegion;
use super::swivel::Limb;
use crate::kinematics::{ConeLimit, Limit, Skeleton};
use glam::{DQuat, DVec3};

mod dense;
mod solver;
#[cfg(test)]
mod tests;
mod tracker;

pub use solver::{BodySolver, BodyStatus};
pub use tracker::BodyTracker;

/// The free root's stiffness: its translation's, then its rotation's. Low reaches then split
/// between the knees and the trunk as people's do (see the README's whole body).
pub const FREE_ROOT_STIFFNESS: (f64, f64) = (0.9, 0.7);

/// What a goal asks of its bone.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum Task {
    /// The bone's tip at a point (a hand reaching).
    Position(DVec3),
    /// The bone's world rotation.
    Orientation(DQuat),
    /// The bone's tip held at a point (a foot on its ball, free to roll). Pins outrank every
    /// other goal: the rest are solved in what the pins leave free.
    Pin(DVec3),
    /// The bone's tip held at a point and its joint held where the solve's preferred pose
    /// (the animation's; else the start) puts it from the tip (a planted foot, flat: it turns only about the line from its joint to
    /// its tip). A bone of no length (a glTF rig's foot) holds its first child's joint
    /// instead; the root, with no joint of its own, only its tip. It ranks with the pins,
    /// and its error is its tip's or its joint's, the larger.
    Plant(DVec3),
    /// The bone's `axis` (in the bone's own frame) pointing at a point from the bone's
    /// joint: a head looking at what it reaches for.
    Aim {
        /// The axis, in the bone's frame (the head's forward, say).
        axis: DVec3,
        /// The point to look at.
        at: DVec3,
    },
    /// The joint at the bone's start (an elbow, a knee) swung towards a point about the line
    /// from the parent's joint to the bone's end. It turns only the parent (the upper arm or
    /// thigh), in what the other goals leave free, so it costs no reach.
    Pole(DVec3),
}

impl Task {
    /// Its rank: 0 for pins, 1 for positions and orientations, 2 for aims and poles. A lower
    /// rank is solved first, and a higher one only in what the lower ones leave free.
    pub fn level(&self) -> usize {
        match self {
            Self::Pin(_) | Self::Plant(_) => 0,
            Self::Position(_) | Self::Orientation(_) => 1,
            Self::Aim { .. } | Self::Pole(_) => 2,
        }
    }

    /// Whether the solve must meet it to converge (pins, positions, orientations); aims and
    /// poles are met as far as the rest allows.
    pub fn is_hard(&self) -> bool {
        self.level() < 2
    }

    /// Its point, if it has one (an orientation has none).
    pub fn point(&self) -> Option<DVec3> {
        match *self {
            Self::Position(p) | Self::Pin(p) | Self::Plant(p) | Self::Pole(p) | Self::Aim { at: p, .. } => Some(p),
            Self::Orientation(_) => None,
        }
    }

    /// The task with its point moved to `p` (an orientation is left as it is).
    pub fn with_point(self, p: DVec3) -> Self {
        match self {
            Self::Position(_) => Self::Position(p),
            Self::Pin(_) => Self::Pin(p),
            Self::Plant(_) => Self::Plant(p),
            Self::Pole(_) => Self::Pole(p),
            Self::Aim { axis, .. } => Self::Aim { axis, at: p },
            Self::Orientation(q) => Self::Orientation(q),
        }
    }
}

/// One goal of a [`Body`]: a task for a bone, met by turning the bones from `from` down to
/// it (and the root, if the body's root is free).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The bone the task is for.
    pub bone: usize,
    /// The highest bone that may move for it: an ancestor of `bone`, or `bone` itself. (For
    /// a pole, the bone's parent, whatever is set.)
    pub from: usize,
    /// What is asked.
    pub task: Task,
    /// How much it counts against the other goals of its rank.
    pub weight: f64,
}

impl Goal {
    /// `bone`'s tip at `at`, turning the bones from `from` down.
    pub fn position(bone: usize, from: usize, at: DVec3) -> Self {
        Self { bone, from, task: Task::Position(at), weight: 1.0 }
    }

    /// `bone`'s world rotation `rotation`, turning the bones from `from` down.
    pub fn orientation(bone: usize, from: usize, rotation: DQuat) -> Self {
        Self { bone, from, task: Task::Orientation(rotation), weight: 1.0 }
    }

    /// `bone`'s tip held at `at`, by the bones from the root down (the root's own dofs only
    /// if the body's root is free).
    pub fn pin(bone: usize, at: DVec3) -> Self {
        Self { bone, from: 0, task: Task::Pin(at), weight: 1.0 }
    }

    /// `bone`'s tip held at `at` and the bone kept turned as the preferred pose has it (a
    /// planted foot), by the bones from the root down (the root's own dofs only if the
    /// body's root is free).
    pub fn plant(bone: usize, at: DVec3) -> Self {
        Self { bone, from: 0, task: Task::Plant(at), weight: 1.0 }
    }

    /// `bone`'s `axis` (in its own frame) pointing at `at`, turning the bones from `from` down.
    pub fn aim(bone: usize, from: usize, axis: DVec3, at: DVec3) -> Self {
        Self { bone, from, task: Task::Aim { axis, at }, weight: 1.0 }
    }

    /// The joint at `bone`'s start (an elbow: `bone` is the forearm) swung towards `at`.
    pub fn pole(bone: usize, at: DVec3) -> Self {
        Self { bone, from: bone, task: Task::Pole(at), weight: 1.0 }
    }

    /// The goal with `weight` against the others of its rank.
    pub fn with_weight(self, weight: f64) -> Self {
        Self { weight, ..self }
    }
}

/// One dof of a [`Body`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyDof {
    /// Index in the pose.
    pub index: usize,
    /// Bone that owns it.
    pub bone: usize,
    /// For the free root's translation dofs, the axis (0, 1, 2) of its frame it moves along.
    pub translation: Option<usize>,
}

/// Goals on one skeleton laid out for a [`BodySolver`]: each goal's dofs, their union, and
/// each dof's stiffness and limits. Move the targets with [`Body::set_task`].
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The goals given, then one for each plant's joint.
    goals: Vec<Goal>,
    /// How many goals were given.
    pub(super) given: usize,
    /// For each goal, the plant whose joint it holds (at its bone's joint, not its tip).
    pub(super) anchors: Vec<Option<usize>>,
    /// The free root's bone, if the root is free.
    free: Option<usize>,
    skeleton: u64,
    /// This layout's id (a clone shares it: same bones, dofs and goal order).
    pub(super) layout: u64,
    dofs: Vec<BodyDof>,
    limits: Vec<Limit>,
    stiffness: Vec<f64>,
    /// Whether dof `k` serves goal `g` (may move for it), at `g * n + k`.
    columns: Vec<bool>,
    /// Whether dof `k` moves goal `g`'s bone (its Jacobian column is not zero), at `g * n + k`.
    moves: Vec<bool>,
    /// Cone limits of ball joints whose three rotations are all dofs: the pose index of
    /// each one's `rx`.
    pub(super) cones: Vec<(usize, ConeLimit)>,
    /// For each goal, the bone whose joint ends a pole's limb when its own bone has no
    /// length (a glTF forearm ends where the hand starts).
    pub(super) limb_ends: Vec<Option<usize>>,
    /// The position goals reached through a two-bone limb, which a solve starts in closed form.
    pub(super) limbs: Vec<LimbSeed>,
    reach: f64,
}

/// A position goal whose bones include an arm or a leg in closed form: a solve sets the limb
/// for the goal before it iterates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LimbSeed {
    /// The goal.
    pub(super) goal: usize,
    /// Its limb.
    pub(super) reach: LimbReach,
    /// The body's columns of the limb's four dofs (the upper bone's, then the hinge).
    pub(super) columns: [usize; 4],
    /// A pole goal on the limb's lower bone.
    pub(super) pole: Option<usize>,
}

impl Body {
    /// Lays out `goals` on `skeleton`. With `free_root`, the root's translation and rotation
    /// dofs serve the pins, positions and orientations (the pelvis may move; a look or a pole is the limb's own); otherwise the root stays where the pose
    /// has it. The root is the goals' lowest common ancestor with translation dofs (a glTF
    /// rig's hips), or else the skeleton's root.
    ///
    /// Refused: a bone out of range, a `from` that is not an ancestor of its bone (or the
    /// bone), a pole on the root, a goal without dofs, a weight that is negative or not
    /// finite.
    pub fn new(skeleton: &Skeleton, goals: Vec<Goal>, free_root: bool) -> Result<Self, IkError> {
        let bones = skeleton.bones();
        let mut goals = goals;
        for g in &mut goals {
            if g.bone >= bones.len() || g.from >= bones.len() {
                return Err(IkError::UnknownBone(format!("index {}", g.bone.max(g.from))));
            }
            if let Task::Pole(_) = g.task {
                g.from = bones[g.bone].parent.ok_or(IkError::BadProblem("a pole needs a bone with a parent"))?;
            }
            if !skeleton.is_ancestor_or_self(g.from, g.bone) {
                return Err(IkError::BadProblem("a goal's `from` must be an ancestor of its bone"));
            }
            if !(g.weight.is_finite() && g.weight >= 0.0) {
                return Err(IkError::NonFiniteTarget);
            }
        }
        // Each plant's joint, held as a pin of its own after the goals given.
        let given = goals.len();
        let mut anchors = vec![None; given];
        for g in 0..given {
            if let (Task::Plant(_), Some(_)) = (goals[g].task, bones[goals[g].bone].parent) {
                goals.push(Goal { task: Task::Pin(DVec3::ZERO), ..goals[g] });
                anchors.push(Some(g));
            }
        }
        // Each goal's bones: from its bone up to `from` (a pole: the parent alone).
        let chain_bones = |g: &Goal| -> Vec<usize> {
            if let Task::Pole(_) = g.task {
                return vec![g.from];
            }
            let mut out = vec![g.bone];
            let mut b = g.bone;
            while b != g.from {
                b = bones[b].parent.expect("from is an ancestor");
                out.push(b);
            }
            out
        };
        // The free root: the goals' lowest common ancestor with translation dofs (a glTF
        // rig's hips), or else the skeleton's root.
        let free = free_root.then(|| {
            let mut common = goals.first().map_or(0, |g| g.bone);
            for g in &goals {
                while !skeleton.is_ancestor_or_self(common, g.bone) {
                    common = bones[common].parent.unwrap_or(0);
                }
            }
            let mut b = Some(common);
            while let Some(i) = b {
                if bones[i].dofs.iter().any(|c| c.translation_axis().is_some()) {
                    return i;
                }
                b = bones[i].parent;
            }
            0
        });
        let mut wanted = vec![false; skeleton.dof_count()];
        let mut per_goal = Vec::with_capacity(goals.len());
        for g in &goals {
            let mut mine = Vec::new();
            for b in chain_bones(g) {
                // The root's dofs only with a free root (`from` the root holds it); with one,
                // nothing above it moves (a glTF scene's nodes above the hips place the scene).
                let held = match free {
                    Some(f) => b == f || !skeleton.is_ancestor_or_self(f, b),
                    None => b == 0,
                };
                if held {
                    continue;
                }
                let bone = &bones[b];
                for (k, c) in bone.dofs.iter().enumerate() {
                    if c.rotation_axis().is_some() {
                        mine.push(bone.dof_offset + k);
                    }
                }
            }
            // The free root serves the hard goals only: its moves carry a whole limb, so they
            // swing no pole, and a look is the neck's to make (a pelvis that moved for it
            // would crouch for a glance).
            if let Some(f) = free.filter(|f| g.task.is_hard() && skeleton.is_ancestor_or_self(*f, g.bone)) {
                let root = &bones[f];
                mine.extend(root.dof_offset..root.dof_offset + root.dofs.len());
            }
            mine.retain(|&i| {
                let (b, k) = owner(skeleton, i);
                let c = bones[b].dofs[k];
                c.rotation_axis().is_some() || (Some(b) == free && c.translation_axis().is_some())
            });
            mine.sort_unstable();
            mine.dedup();
            if mine.is_empty() {
                return Err(IkError::NoDofs);
            }
            for &i in &mine {
                wanted[i] = true;
            }
            per_goal.push(mine);
        }
        let mut dofs = Vec::new();
        for (i, _) in wanted.iter().enumerate().filter(|(_, w)| **w) {
            let (b, k) = owner(skeleton, i);
            let translation = bones[b].dofs[k].translation_axis();
            dofs.push(BodyDof { index: i, bone: b, translation });
        }
        let n = dofs.len();
        let mut columns = vec![false; goals.len() * n];
        let mut moves = vec![false; goals.len() * n];
        for (g, mine) in per_goal.iter().enumerate() {
            for (k, d) in dofs.iter().enumerate() {
                columns[g * n + k] = mine.contains(&d.index);
                // (A dof another goal brought in may move this one's bone too.)
                moves[g * n + k] = skeleton.is_ancestor_or_self(d.bone, goals[g].bone);
            }
        }
        let limits = dofs.iter().map(|d| bones[d.bone].limits[d.index - bones[d.bone].dof_offset]).collect();
        let stiffness = dofs
            .iter()
            .map(|d| match (Some(d.bone) == free, d.translation) {
                (true, Some(_)) => FREE_ROOT_STIFFNESS.0,
                (true, None) => FREE_ROOT_STIFFNESS.1,
                (false, _) => BodyRegion::of(&bones[d.bone].name).stiffness(),
            })
            .collect();
        let mut cones = Vec::new();
        for (b, bone) in bones.iter().enumerate() {
            if let (Some(cone), Some(k)) = (bone.cone, crate::kinematics::skeleton::ball_rotations(&bone.dofs)) {
                let rx = bone.dof_offset + k;
                if (rx..rx + 3).all(|i| wanted[i]) && b != 0 {
                    cones.push((rx, cone));
                }
            }
        }
        // The longest reach of a goal: its bones' lengths and joint offsets.
        let reach = goals
            .iter()
            .map(|g| {
                chain_bones(g).iter().map(|&b| bones[b].length + bones[b].offset.length()).sum::<f64>()
                    + free.map_or(0.0, |f| bones[f].length)
            })
            .fold(0.0, f64::max)
            .max(1e-12);
        let limb_ends = goals
            .iter()
            .map(|g| match g.task {
                Task::Pole(_) if bones[g.bone].length == 0.0 => bones[g.bone].children.first().copied(),
                _ => None,
            })
            .collect();
        // (Set up for every goal: one that is a position when solved is seeded.)
        let limbs = goals
            .iter()
            .enumerate()
            .filter(|(goal, g)| !matches!(g.task, Task::Pole(_)) && anchors[*goal].is_none())
            .filter_map(|(goal, g)| {
                let mine = chain_bones(g);
                let limb = Limb::find(skeleton, &mine).or_else(|| Limb::find_leg(skeleton, &mine))?;
                // (Out of the limb's reach, a free root follows the limb stretched towards the
                // goal; a held one does better from the pose as it is.)
                let reach = LimbReach::new(skeleton, limb, g.bone, free.is_some())?;
                let column = |i: usize| dofs.iter().position(|d| d.index == i);
                let [a, b, c, d] = reach.two.dofs().map(column);
                let columns = [a?, b?, c?, d?];
                let pole = goals.iter().position(|p| matches!(p.task, Task::Pole(_)) && p.bone == limb.lower);
                Some(LimbSeed { goal, reach, columns, pole })
            })
            .collect();
        // (Each layout its own id, so a solver keeps its set-up while one body is solved.)
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        let layout = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let skeleton = skeleton.uid();
        Ok(Self {
            goals,
            given,
            anchors,
            free,
            skeleton,
            layout,
            dofs,
            limits,
            stiffness,
            columns,
            moves,
            cones,
            limb_ends,
            limbs,
            reach,
        })
    }

    /// The goals, in the order given.
    pub fn goals(&self) -> &[Goal] {
        &self.goals[..self.given]
    }

    /// Sets goal `goal`'s task (its target moved, say); its bone and dofs stay. A task of
    /// another rank is allowed (a position goal become a pin; a plant's joint is held only
    /// where the body was laid out with a plant). What [`Body::new`] laid out for the first
    /// task stays too: a pole's limb, and whether the free root serves the goal (a goal
    /// laid out as an aim moves no pelvis); to switch a goal to or from a pole, lay out a
    /// new body.
    pub fn set_task(&mut self, goal: usize, task: Task) {
        self.goals[..self.given][goal].task = task;
    }

    /// Sets goal `goal`'s weight (a plant's joint's too).
    pub fn set_weight(&mut self, goal: usize, weight: f64) {
        self.goals[..self.given][goal].weight = weight;
        for g in self.given..self.goals.len() {
            if self.anchors[g] == Some(goal) {
                self.goals[g].weight = weight;
            }
        }
    }

    /// Whether the root's translation and rotation are dofs.
    pub fn free_root(&self) -> bool {
        self.free.is_some()
    }

    /// The bone whose translation and rotation are free, if the root is free: the goals'
    /// lowest common ancestor with translation dofs (a glTF rig's hips), or the root.
    pub fn free_bone(&self) -> Option<usize> {
        self.free
    }

    /// The dofs the goals move, in pose order.
    pub fn dofs(&self) -> &[BodyDof] {
        &self.dofs
    }

    /// Each dof's stiffness, in `[0, 1]`: from [`BodyRegion`] by bone name, and
    /// [`FREE_ROOT_STIFFNESS`] for a free root's.
    pub fn stiffness(&self) -> &[f64] {
        &self.stiffness
    }

    /// The longest reach of any goal's bones.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// The body with every dof of bone `bone` at `stiffness` (in `[0, 1]`; the root's
    /// translation counts as the root's).
    pub fn with_stiffness(mut self, skeleton: &Skeleton, bone: &str, stiffness: f64) -> Result<Self, IkError> {
        let index = skeleton.bone_index(bone);
        let bad = || IkError::BadStiffness { bone: bone.to_string(), stiffness };
        if !(0.0..=1.0).contains(&stiffness) || index.is_none_or(|b| !self.dofs.iter().any(|d| d.bone == b)) {
            return Err(bad());
        }
        for (d, s) in self.dofs.iter().zip(&mut self.stiffness) {
            if Some(d.bone) == index {
                *s = stiffness;
            }
        }
        Ok(self)
    }

    /// The body with the root's translation at stiffness `translation` and its rotation at
    /// `rotation` (both in `[0, 1]`, for a free root).
    pub fn with_root_stiffness(mut self, translation: f64, rotation: f64) -> Result<Self, IkError> {
        for (s, name) in [(translation, "root translation"), (rotation, "root rotation")] {
            if !(0.0..=1.0).contains(&s) {
                return Err(IkError::BadStiffness { bone: name.into(), stiffness: s });
            }
        }
        for (d, s) in self.dofs.iter().zip(&mut self.stiffness) {
            if Some(d.bone) == self.free {
                *s = if d.translation.is_some() { translation } else { rotation };
            }
        }
        Ok(self)
    }

    /// Sets the stiffness of the dof at pose index `index` (clamped to `[0, 1]`), if it is
    /// one of the body's (a NaN leaves it as it was).
    pub fn set_dof_stiffness(&mut self, index: usize, stiffness: f64) {
        if stiffness.is_nan() {
            return;
        }
        if let Some(k) = self.dofs.iter().position(|d| d.index == index) {
            self.stiffness[k] = stiffness.clamp(0.0, 1.0);
        }
    }

    /// Whether goal `g` holds a plant's joint whose plant is still a [`Task::Plant`] (a task
    /// set to another leaves the joint free).
    #[inline]
    pub(crate) fn holds(&self, g: usize) -> bool {
        self.anchors[g].is_some_and(|p| matches!(self.goals[p].task, Task::Plant(_)))
    }

    /// Whether dof `k` moves goal `g`'s bone (a superset of the dofs that serve it).
    #[inline]
    pub(crate) fn moves(&self, g: usize, k: usize) -> bool {
        self.moves[g * self.dofs.len() + k]
    }

    /// Whether dof `k` serves goal `g`.
    #[inline]
    pub(crate) fn serves(&self, g: usize, k: usize) -> bool {
        self.columns[g * self.dofs.len() + k]
    }
}

/// The bone owning pose index `i`, and the dof's place among the bone's.
fn owner(skeleton: &Skeleton, i: usize) -> (usize, usize) {
    let b = skeleton
        .bones()
        .iter()
        .rposition(|b| b.dof_offset <= i && !b.dofs.is_empty())
        .expect("a pose index belongs to a bone");
    (b, i - skeleton.bones()[b].dof_offset)
}
