//! The forward plan: each bone's forward step laid out once, when its skeleton is built,
//! and a rotations-only bone's step run from it.

use super::bone::{Bone, BoneWorld};
use super::rotation::mul_axis_rotation;
use glam::{DMat3, DVec3, Mat3A, Vec3A};

/// A bone's forward step laid out when its skeleton is built: [`bone_world`]'s steps with
/// the bone's constants read once, bit for bit the same.
///
/// [`bone_world`]: super::forward::bone_world
// (Walked in order, bone by bone: a box would cost a load per bone.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum FkStep {
    /// The root, or a bone with translation or length dofs: [`bone_world`](super::forward::bone_world) itself.
    General,
    /// A bone with a parent and rotation dofs only.
    Turns(Turns),
}

/// A bone with a parent and rotation dofs only, laid out for the pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Turns {
    /// The bone.
    pub bone: usize,
    /// Its parent.
    parent: usize,
    /// The offset from the parent's end, if not zero.
    offset: Option<DVec3>,
    /// The frame `C`, if not the identity.
    axis: Option<DMat3>,
    /// `Cᵀ·R`, if not the identity.
    post: Option<DMat3>,
    /// `direction·length`, if the length is not zero.
    tip: Option<DVec3>,
    /// Its rotations' range in [`FkPlan::turns`].
    range: (usize, usize),
}

/// One rotation dof of a [`Turns`] bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Turn {
    /// Pose index of the value.
    pub index: usize,
    /// Its place among the bone's dofs.
    pub channel: usize,
    /// 0, 1 or 2: about x, y or z.
    pub axis: usize,
}

impl AsRef<Turn> for Turn {
    #[inline(always)]
    fn as_ref(&self) -> &Turn {
        self
    }
}

/// Every bone's [`FkStep`], by bone index, and the rotations of the [`Turns`] ones in the
/// order [`bone_world`] applies them (reverse channel order).
///
/// [`bone_world`]: super::forward::bone_world
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct FkPlan {
    steps: Vec<FkStep>,
    turns: Vec<Turn>,
    /// Every bone's constants in `f32`, for the `f32` pass.
    f32_bones: Vec<BoneF32>,
}

impl FkPlan {
    /// The plan of `bones` (indexed as in their skeleton).
    pub(crate) fn new(bones: &[Bone]) -> Self {
        let mut plan = Self::default();
        for (i, bone) in bones.iter().enumerate() {
            let step = match bone.parent {
                Some(parent) if bone.dofs.iter().all(|c| c.rotation_axis().is_some()) => {
                    let start = plan.turns.len();
                    for (channel, c) in bone.dofs.iter().enumerate().rev() {
                        let axis = c.rotation_axis().expect("rotations only");
                        plan.turns.push(Turn { index: bone.dof_offset + channel, channel, axis });
                    }
                    // (`bone_world` adds the length dofs' sum, here 0.)
                    let reach = bone.length + 0.0;
                    FkStep::Turns(Turns {
                        bone: i,
                        parent,
                        offset: (bone.offset != DVec3::ZERO).then_some(bone.offset),
                        axis: (!bone.plain_axis()).then_some(bone.axis),
                        post: bone.post(),
                        tip: (reach != 0.0).then(|| bone.direction * reach),
                        range: (start, plan.turns.len()),
                    })
                }
                _ => FkStep::General,
            };
            plan.steps.push(step);
            plan.f32_bones.push(BoneF32::new(bone));
        }
        plan
    }

    /// Every bone's constants in `f32`, by bone index.
    #[inline]
    pub(crate) fn f32_bones(&self) -> &[BoneF32] {
        &self.f32_bones
    }

    /// Bone `i`'s step.
    #[inline]
    pub(crate) fn step(&self, i: usize) -> &FkStep {
        &self.steps[i]
    }

    /// The rotations of `turns`, in the order they are applied.
    #[inline]
    pub(crate) fn turns(&self, turns: &Turns) -> &[Turn] {
        &self.turns[turns.range.0..turns.range.1]
    }
}

impl Turns {
    /// [`bone_world`] for this bone, over its rotations `turns` (the plan's, or a copy with
    /// more to say of each): `sincos(turn, value)` supplies each rotation's sine and cosine
    /// and `axis(turn, world axis, joint)` receives its axis, as there.
    ///
    /// [`bone_world`]: super::forward::bone_world
    #[inline(always)]
    pub(crate) fn place<T: AsRef<Turn>>(
        &self,
        turns: &[T],
        pose: &[f64],
        out: &[BoneWorld],
        sincos: &mut impl FnMut(&T, f64) -> (f64, f64),
        axis: &mut impl FnMut(&T, DVec3, DVec3),
    ) -> BoneWorld {
        let (parent_rotation, parent_end) = (out[self.parent].rotation, out[self.parent].end);
        let mut rotation = match &self.axis {
            Some(c) => parent_rotation * *c,
            None => parent_rotation,
        };
        let mut start = parent_end;
        if let Some(o) = &self.offset {
            start += parent_rotation * *o;
        }
        for t in turns {
            let Turn { index, axis: a, .. } = *t.as_ref();
            axis(t, rotation.col(a), start);
            rotation = mul_axis_rotation(rotation, a, sincos(t, pose[index]));
        }
        self.finish(rotation, start)
    }

    /// The placement from `C·M` turned into the world (`rotation`, before `post`) and the
    /// joint `start`: `post` applied, and the end at the tip.
    #[inline(always)]
    pub(super) fn finish(&self, mut rotation: DMat3, start: DVec3) -> BoneWorld {
        if let Some(post) = &self.post {
            rotation *= *post;
        }
        let end = match &self.tip {
            Some(d) => start + rotation * *d,
            None => start,
        };
        BoneWorld { start, end, rotation }
    }
}

/// A bone's constants in `f32`, laid out when its skeleton is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BoneF32 {
    /// The frame `C`, if not the identity (the root's always).
    pub(crate) axis: Option<Mat3A>,
    pub(crate) offset: Vec3A,
    /// `Cᵀ·R`, if not the identity.
    pub(crate) post: Option<Mat3A>,
    pub(crate) direction: Vec3A,
    pub(crate) length: f32,
    /// Whether it has translation or length dofs.
    pub(crate) moves: bool,
}

impl BoneF32 {
    /// The constants of `bone`.
    pub(crate) fn new(bone: &Bone) -> Self {
        let plain = bone.plain_axis() && bone.parent.is_some();
        Self {
            axis: (!plain).then(|| bone.axis.as_mat3().into()),
            offset: bone.offset.as_vec3().into(),
            post: bone.post().map(|p| p.as_mat3().into()),
            direction: bone.direction.as_vec3().into(),
            length: bone.length as f32,
            moves: bone.dofs.iter().any(|c| c.rotation_axis().is_none()),
        }
    }
}
