//! Forward kinematics, root to leaves.

pub(crate) use super::bone::BoneWorld;
use super::channel::Channel;
pub(crate) use super::plan::{FkStep, Turn, Turns};
use super::rotation::{mul_axis_rotation, sin_cos_near};
use super::skeleton::Skeleton;
use glam::{DMat3, DVec3};

/// Computes every bone's start, end and world rotation for `pose`.
///
/// Conventions (see [`Bone`](super::Bone)): `W = W_parent·C·M·Cᵀ·R`; a bone starts at its
/// parent's end plus `W_parent·offset`, plus any `tx ty tz` values taken in the frame
/// `W_parent·C` (the root: at its offset plus its translation, in the world); it ends at
/// `start + W·direction·(length + l)`. `out` is resized to the bone count.
pub fn forward_kinematics(skeleton: &Skeleton, pose: &[f64], out: &mut Vec<BoneWorld>) {
    out.resize(skeleton.bones().len(), BoneWorld::default());
    for &i in skeleton.order() {
        out[i] = bone_world_planned(skeleton, pose, i, out);
    }
}

/// Places bone `b` of `pose` in `world`, from its parent's place there (as
/// [`forward_kinematics`] places each bone).
pub(crate) fn place_bone(skeleton: &Skeleton, pose: &[f64], world: &mut [BoneWorld], b: usize) {
    world[b] = bone_world_planned(skeleton, pose, b, world);
}

/// Deepest line of bones placed one by one from the root (deeper: a whole FK).
pub(crate) const MAX_LINE: usize = 32;

/// Writes `from` and its ancestors into `line`, `from` first, and returns how many; `None`
/// for a line deeper than [`MAX_LINE`].
#[inline(always)]
pub(crate) fn line_to_root(skeleton: &Skeleton, from: Option<usize>, line: &mut [usize; MAX_LINE]) -> Option<usize> {
    let bones = skeleton.bones();
    let (mut depth, mut at) = (0, from);
    while let Some(b) = at {
        if depth == MAX_LINE {
            return None;
        }
        line[depth] = b;
        depth += 1;
        at = bones[b].parent;
    }
    Some(depth)
}

/// Places bone `b` of `pose` and its ancestors in `world`, root first (the whole pose where
/// the line is deeper than [`MAX_LINE`]); the other bones are left as they were.
pub(crate) fn place_line(skeleton: &Skeleton, pose: &[f64], world: &mut Vec<BoneWorld>, b: usize) {
    world.resize(skeleton.bones().len(), BoneWorld::default());
    let mut line = [0; MAX_LINE];
    let Some(depth) = line_to_root(skeleton, Some(b), &mut line) else {
        forward_kinematics(skeleton, pose, world);
        return;
    };
    for &b in line[..depth].iter().rev() {
        place_bone(skeleton, pose, world, b);
    }
}

/// [`place_bone`] with sines and cosines by `sin_cos_near` (within 2 ulps of `f64::sin_cos`),
/// for the solver's own placements.
#[inline]
pub(crate) fn place_bone_near(skeleton: &Skeleton, pose: &[f64], world: &mut [BoneWorld], b: usize) {
    world[b] = bone_world_planned_by(skeleton, pose, b, world, sin_cos_near);
}

/// Bone `b`'s placement with `m` as the product of its rotation dofs' turns (`M`, in the
/// order [`euler`](crate::kinematics::euler) composes them) and `frame` as its parent's
/// world rotation times its axis frame `C`, its start as `world` has it (its parent
/// unmoved): `W = frame·M·Cᵀ·R`. The FK of dofs that rebuild `m`, to their rounding, with
/// no sine or cosine; `None` for a bone with dofs other than rotations.
#[inline]
pub(crate) fn bone_world_rotated(
    skeleton: &Skeleton,
    world: &[BoneWorld],
    b: usize,
    frame: DMat3,
    m: DMat3,
) -> Option<BoneWorld> {
    let FkStep::Turns(turns) = skeleton.fk_plan().step(b) else { return None };
    Some(turns.finish(frame * m, world[b].start))
}

/// [`bone_world`] by the skeleton's [`FkPlan`] (its constants read once; bit for bit the same).
///
/// [`FkPlan`]: super::plan::FkPlan
#[inline(always)]
fn bone_world_planned(skeleton: &Skeleton, pose: &[f64], i: usize, out: &[BoneWorld]) -> BoneWorld {
    bone_world_planned_by(skeleton, pose, i, out, f64::sin_cos)
}

/// [`bone_world_planned`] with each sine and cosine from `sin_cos`.
#[inline(always)]
fn bone_world_planned_by(
    skeleton: &Skeleton,
    pose: &[f64],
    i: usize,
    out: &[BoneWorld],
    sin_cos: fn(f64) -> (f64, f64),
) -> BoneWorld {
    match skeleton.fk_plan().step(i) {
        FkStep::Turns(turns) => {
            let plan = skeleton.fk_plan();
            turns.place(plan.turns(turns), pose, out, &mut |_, v| sin_cos(v), &mut |_, _, _| {})
        }
        FkStep::General => bone_world(skeleton, pose, i, out, &mut |_, v| sin_cos(v), &mut |_, _, _| {}),
    }
}

/// One bone's placement from its parent's (already in `out`): the one forward step that
/// every pass uses. `sincos(pose index, value)` supplies each rotation's sine and cosine,
/// and `axis(j, world axis, joint)` receives the world axis of the bone's `j`-th rotation
/// dof (in channel order) and the point it turns about.
#[inline(always)]
pub(crate) fn bone_world(
    skeleton: &Skeleton,
    pose: &[f64],
    i: usize,
    out: &[BoneWorld],
    sincos: &mut impl FnMut(usize, f64) -> (f64, f64),
    axis: &mut impl FnMut(usize, DVec3, DVec3),
) -> BoneWorld {
    let bone = &skeleton.bones()[i];
    let values = &pose[bone.dof_offset..bone.dof_offset + bone.dofs.len()];
    let mut t = DVec3::ZERO;
    let mut dl = 0.0;
    let mut rotations = 0;
    for (c, &v) in bone.dofs.iter().zip(values) {
        match c {
            Channel::Rx | Channel::Ry | Channel::Rz => rotations += 1,
            Channel::Tx | Channel::Ty | Channel::Tz => t[*c as usize] += v,
            Channel::L => dl += v,
        }
    }
    let (frame, start) = match bone.parent {
        // The root translates in the world.
        None => (bone.axis, bone.offset + t),
        Some(p) => {
            let parent = &out[p];
            let frame = if bone.plain_axis() { parent.rotation } else { parent.rotation * bone.axis };
            let mut start = parent.end;
            if bone.offset != DVec3::ZERO {
                start += parent.rotation * bone.offset;
            }
            if t != DVec3::ZERO {
                start += frame * t;
            }
            (frame, start)
        }
    };
    // frame·M with M = R_r⋯R_1: multiply the rotations on in reverse channel order; the
    // axis of rotation j is then frame·(R_r⋯R_{j+1})·e_j.
    let mut rotation = frame;
    for (k, (c, &v)) in bone.dofs.iter().zip(values).enumerate().rev() {
        if let Some(a) = c.rotation_axis() {
            rotations -= 1;
            axis(rotations, rotation.col(a), start);
            rotation = mul_axis_rotation(rotation, a, sincos(bone.dof_offset + k, v));
        }
    }
    if let Some(post) = bone.post() {
        rotation *= post;
    }
    let reach = bone.length + dl;
    let end = if reach != 0.0 { start + rotation * (bone.direction * reach) } else { start };
    BoneWorld { start, end, rotation }
}

/// Sines and cosines of a pose's dofs, each kept with the value it belongs to.
///
/// An entry is used only when its value matches bit for bit, so results are identical
/// to computing afresh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrigCache {
    entries: Vec<(u64, f64, f64)>,
    /// Computes with `sin_cos_near` (within 2 ulps) instead of `f64::sin_cos`: for passes
    /// whose output is `f32` (the ECS's `BonePlacements`).
    near: bool,
}

impl TrigCache {
    /// A cache that computes each sine and cosine with `sin_cos_near`.
    #[cfg_attr(not(feature = "bevy"), allow(dead_code))]
    pub(crate) fn near() -> Self {
        Self { entries: Vec::new(), near: true }
    }

    /// Makes room for a pose of `dofs` values (new entries match no finite value, and a
    /// NaN gets NaN back, as from `sin_cos`).
    #[inline]
    pub(crate) fn fit(&mut self, dofs: usize) {
        if self.entries.len() != dofs {
            self.entries.clear();
            self.entries.resize(dofs, (f64::NAN.to_bits(), f64::NAN, f64::NAN));
        }
    }

    /// Records `sin_cos`, which must be what this cache computes for `v`, for dof `k`.
    #[inline]
    #[cfg_attr(not(feature = "bevy"), allow(dead_code))]
    pub(crate) fn seed(&mut self, k: usize, v: f64, sin_cos: (f64, f64)) {
        if let Some(e) = self.entries.get_mut(k) {
            *e = (v.to_bits(), sin_cos.0, sin_cos.1);
        }
    }

    /// `v.sin_cos()` (in [`TrigCache::near`] mode `sin_cos_near(v)`) for dof `k`, from the
    /// cache when `v` is unchanged.
    #[inline]
    pub(crate) fn sin_cos(&mut self, k: usize, v: f64) -> (f64, f64) {
        let e = &mut self.entries[k];
        if e.0 != v.to_bits() {
            let (s, c) = if self.near { sin_cos_near(v) } else { v.sin_cos() };
            *e = (v.to_bits(), s, c);
        }
        (e.1, e.2)
    }
}

/// [`forward_kinematics`] that reuses the sine and cosine of every dof whose value did
/// not change since `cache` last saw it (results are identical).
pub fn forward_kinematics_cached(skeleton: &Skeleton, pose: &[f64], cache: &mut TrigCache, out: &mut Vec<BoneWorld>) {
    cache.fit(pose.len());
    out.resize(skeleton.bones().len(), BoneWorld::default());
    for &i in skeleton.order() {
        out[i] = bone_world_cached(skeleton, pose, i, out, cache);
    }
}

/// [`bone_world`] with sines and cosines from `cache` (fitted to `pose`), by the
/// skeleton's [`FkPlan`].
///
/// [`FkPlan`]: super::plan::FkPlan
#[inline(always)]
pub(crate) fn bone_world_cached(
    skeleton: &Skeleton,
    pose: &[f64],
    i: usize,
    out: &[BoneWorld],
    cache: &mut TrigCache,
) -> BoneWorld {
    match skeleton.fk_plan().step(i) {
        FkStep::Turns(turns) => {
            let plan = skeleton.fk_plan();
            turns.place(plan.turns(turns), pose, out, &mut |t, v| cache.sin_cos(t.index, v), &mut |_, _, _| {})
        }
        FkStep::General => bone_world(skeleton, pose, i, out, &mut |k, v| cache.sin_cos(k, v), &mut |_, _, _| {}),
    }
}
