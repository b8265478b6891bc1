//! The skeleton model: bones, hierarchy and rest data, whatever file they came from.

use super::bone::Bone;
use super::channel::Channel;
use super::cone::ConeLimit;
use super::limit::Limit;
use super::plan::FkPlan;
use glam::{DMat3, DVec3};

/// Options applied when turning file data into a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Multiplies raw file lengths and translations (ASF `:units length` is not applied).
    pub scale: f64,
    /// Frames per second of the motion (AMC files do not store it).
    pub frame_rate: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { scale: 1.0, frame_rate: 120.0 }
    }
}

/// The largest size of a coordinate the kinematics takes (a bone offset or length, an IK
/// target): finite values beyond it could add up to infinity.
pub const COORDINATE_LIMIT: f64 = 1e100;

/// The relative spread within which a node's three scale factors count as one uniform
/// scale: exporters write `[0.99999946, 1.0000005, 0.99999934]` for a scale of 1.
pub const UNIFORM_SCALE_TOLERANCE: f64 = 1e-5;

/// The uniform factor of scale `s` (the mean of its three), if its factors are finite,
/// positive and within [`UNIFORM_SCALE_TOLERANCE`] of each other.
pub fn uniform_scale(s: [f64; 3]) -> Option<f64> {
    let mean = (s[0] + s[1] + s[2]) / 3.0;
    let uniform = s.iter().all(|v| v.is_finite() && *v > 0.0 && (v - mean).abs() <= UNIFORM_SCALE_TOLERANCE * mean);
    uniform.then_some(mean)
}

/// A bone to add to a [`SkeletonBuilder`]: a plain value with `with_*` setters.
#[derive(Debug, Clone, PartialEq)]
pub struct BoneSpec {
    /// Name, unique in the skeleton.
    pub name: String,
    /// See [`Bone::offset`].
    pub offset: DVec3,
    /// Rest direction (any length; normalised on build).
    pub direction: DVec3,
    /// See [`Bone::length`].
    pub length: f64,
    /// See [`Bone::axis`].
    pub axis: DMat3,
    /// See [`Bone::rest`].
    pub rest: DMat3,
    /// Dofs in channel order.
    pub dofs: Vec<Channel>,
    /// One limit per dof, or empty for none.
    pub limits: Vec<Limit>,
    /// See [`Bone::cone`].
    pub cone: Option<ConeLimit>,
    /// See [`Bone::ball`].
    pub ball: bool,
}

impl BoneSpec {
    /// A bone with no offset, no length, identity frames and no dofs.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            offset: DVec3::ZERO,
            direction: DVec3::ZERO,
            length: 0.0,
            axis: DMat3::IDENTITY,
            rest: DMat3::IDENTITY,
            dofs: Vec::new(),
            limits: Vec::new(),
            cone: None,
            ball: false,
        }
    }

    /// A ball joint at `offset` with rest rotation `rest`: dofs `rx ry rz` about the rest
    /// frame's axes, so its local rotation is `rest·Rz·Ry·Rx` (the triple is singular at
    /// `ry = ±90°`; the solver steps it as one rotation, see [`Bone::ball`]).
    pub fn ball(name: impl Into<String>, offset: DVec3, rest: DMat3) -> Self {
        let spec = Self::new(name).with_offset(offset).with_axis(rest).with_rest(rest);
        Self { ball: true, ..spec.with_dofs(&[Channel::Rx, Channel::Ry, Channel::Rz]) }
    }

    /// Sets [`BoneSpec::offset`].
    pub fn with_offset(self, offset: DVec3) -> Self {
        Self { offset, ..self }
    }

    /// Sets the direction and length from the vector to the bone's end.
    pub fn with_tip(self, tip: DVec3) -> Self {
        Self { direction: tip, length: tip.length(), ..self }
    }

    /// Sets the direction and the length separately.
    pub fn with_direction(self, direction: DVec3, length: f64) -> Self {
        Self { direction, length, ..self }
    }

    /// Sets the dof frame `C`.
    pub fn with_axis(self, axis: DMat3) -> Self {
        Self { axis, ..self }
    }

    /// Sets the rest rotation `R`.
    pub fn with_rest(self, rest: DMat3) -> Self {
        Self { rest, ..self }
    }

    /// Sets the dofs, in channel order (with no limits).
    pub fn with_dofs(self, dofs: &[Channel]) -> Self {
        Self { dofs: dofs.to_vec(), limits: Vec::new(), ..self }
    }

    /// Sets one limit per dof.
    pub fn with_limits(self, limits: Vec<Limit>) -> Self {
        Self { limits, ..self }
    }

    /// Sets [`BoneSpec::cone`]: a swing cone and twist range for a ball joint (rotations `rx ry rz`).
    pub fn with_cone(self, cone: ConeLimit) -> Self {
        Self { cone: Some(cone), ..self }
    }
}

/// Why a [`SkeletonBuilder`] could not build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    /// A parent index names no bone.
    #[error("bone `{bone}`: parent index {parent} names no bone")]
    UnknownParent {
        /// The bone.
        bone: String,
        /// Its parent index.
        parent: usize,
    },
    /// A bone is not below the root (the parents form a cycle).
    #[error("bone `{0}` is not below the root (its parents form a cycle)")]
    Cycle(String),
    /// Two bones share a name.
    #[error("two bones are called `{0}`")]
    DuplicateName(String),
    /// A bone has limits, but not one per dof.
    #[error("bone `{bone}`: {limits} limits for {dofs} dofs")]
    LimitCount {
        /// The bone.
        bone: String,
        /// Limits given.
        limits: usize,
        /// Dofs it has.
        dofs: usize,
    },
    /// A bone repeats a dof channel.
    #[error("bone `{0}` repeats a dof")]
    RepeatedDof(String),
    /// A cone limit is on a bone whose rotations are not `rx ry rz`, or its numbers are not a limit.
    #[error(
        "bone `{0}`: a cone limit needs rotations `rx ry rz`, a unit axis, a swing in [0, π] and an ordered twist range in [−π, π]"
    )]
    BadCone(String),
    /// A value is infinite or NaN (or an offset or length beyond [`COORDINATE_LIMIT`]), or a
    /// rotation is not one.
    #[error("bone `{bone}`: {what} is not finite (or is beyond {:e}), or not a rotation", COORDINATE_LIMIT)]
    BadValue {
        /// The bone.
        bone: String,
        /// Which field.
        what: &'static str,
    },
}

/// Builds a [`Skeleton`] from bones of any source (ASF, glTF, BVH, code).
///
/// ```
/// use bevy_acclaim_ik::kinematics::{BoneSpec, Channel, SkeletonBuilder};
/// use glam::{DMat3, DVec3};
///
/// let mut builder = SkeletonBuilder::new(BoneSpec::new("root"));
/// let upper = builder.add(0, BoneSpec::ball("upper", DVec3::ZERO, DMat3::IDENTITY));
/// let lower = builder.add(upper, BoneSpec::ball("lower", DVec3::Y, DMat3::IDENTITY));
/// builder.add(lower, BoneSpec::new("hand").with_offset(DVec3::Y));
/// let skeleton = builder.build()?;
/// assert_eq!(skeleton.dof_count(), 6);
/// # Ok::<(), bevy_acclaim_ik::kinematics::SkeletonError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SkeletonBuilder {
    name: Option<String>,
    bones: Vec<(Option<usize>, BoneSpec)>,
}

impl SkeletonBuilder {
    /// A builder whose bone 0 (the root) is `root`.
    pub fn new(root: BoneSpec) -> Self {
        Self { name: None, bones: vec![(None, root)] }
    }

    /// Names the skeleton.
    pub fn named(self, name: impl Into<String>) -> Self {
        Self { name: Some(name.into()), ..self }
    }

    /// Adds `bone` below `parent` and returns its index. The parent may be added later:
    /// the hierarchy is checked by [`SkeletonBuilder::build`].
    pub fn add(&mut self, parent: usize, bone: BoneSpec) -> usize {
        self.bones.push((Some(parent), bone));
        self.bones.len() - 1
    }

    /// Checks the hierarchy and values and builds the model. Bone indices are kept; dofs
    /// are laid out in a pose in bone index order.
    pub fn build(self) -> Result<Skeleton, SkeletonError> {
        let count = self.bones.len();
        let mut names = std::collections::HashSet::with_capacity(count);
        let mut bones = Vec::with_capacity(count);
        let mut offset = 0;
        for (parent, spec) in self.bones {
            let bad = |what| SkeletonError::BadValue { bone: spec.name.clone(), what };
            if let Some(p) = parent.filter(|&p| p >= count) {
                return Err(SkeletonError::UnknownParent { bone: spec.name, parent: p });
            }
            if !names.insert(spec.name.clone()) {
                return Err(SkeletonError::DuplicateName(spec.name));
            }
            let limits = if spec.limits.is_empty() { vec![Limit::FREE; spec.dofs.len()] } else { spec.limits };
            if limits.len() != spec.dofs.len() {
                let (limits, dofs) = (limits.len(), spec.dofs.len());
                return Err(SkeletonError::LimitCount { bone: spec.name, limits, dofs });
            }
            if spec.dofs.iter().enumerate().any(|(k, c)| spec.dofs[..k].contains(c)) {
                return Err(SkeletonError::RepeatedDof(spec.name));
            }
            // (Finite but huge, two of them add to infinity in FK.)
            if !spec.offset.is_finite() || spec.offset.abs().max_element() > COORDINATE_LIMIT {
                return Err(bad("offset"));
            }
            if !spec.direction.is_finite() || !spec.length.is_finite() || spec.length.abs() > COORDINATE_LIMIT {
                return Err(bad("direction or length"));
            }
            if !is_rotation(spec.axis) {
                return Err(bad("axis"));
            }
            if !is_rotation(spec.rest) {
                return Err(bad("rest"));
            }
            if limits.iter().any(|l| l.min.is_nan() || l.max.is_nan() || l.min > l.max) {
                return Err(bad("a limit"));
            }
            if spec.cone.is_some_and(|c| !c.is_valid() || ball_rotations(&spec.dofs).is_none()) {
                return Err(SkeletonError::BadCone(spec.name));
            }
            let len = spec.direction.length();
            let direction = if len > 0.0 && len.is_finite() { spec.direction / len } else { DVec3::ZERO };
            let n = spec.dofs.len();
            bones.push(Bone {
                name: spec.name,
                parent,
                children: Vec::new(),
                offset: spec.offset,
                direction,
                length: spec.length,
                axis: spec.axis,
                rest: spec.rest,
                post: (spec.axis != spec.rest).then(|| spec.axis.transpose() * spec.rest),
                plain_axis: spec.axis == DMat3::IDENTITY,
                dofs: spec.dofs,
                dof_offset: offset,
                limits,
                cone: spec.cone,
                ball: spec.ball,
            });
            offset += n;
        }
        for i in 1..count {
            if let Some(p) = bones[i].parent {
                bones[p].children.push(i);
            }
        }
        let mut order = Vec::with_capacity(count);
        order.push(0);
        let mut k = 0;
        while k < order.len() {
            let b = order[k];
            order.extend_from_slice(&bones[b].children);
            k += 1;
        }
        if order.len() != count {
            let mut reached = vec![false; count];
            order.iter().for_each(|&b| reached[b] = true);
            let lost = reached.iter().position(|r| !r).expect("a bone was not reached");
            return Err(SkeletonError::Cycle(bones[lost].name.clone()));
        }
        let mut span = vec![(0u32, 0u32); count];
        let mut clock = 0u32;
        let mut stack = vec![(0usize, false)];
        while let Some((b, done)) = stack.pop() {
            if done {
                span[b].1 = clock;
            } else {
                span[b].0 = clock;
                clock += 1;
                stack.push((b, true));
                stack.extend(bones[b].children.iter().rev().map(|&c| (c, false)));
            }
        }
        let fk_plan = FkPlan::new(&bones);
        Ok(Skeleton { name: self.name, bones, order, dof_count: offset, span, fk_plan, uid: next_uid() })
    }
}

fn is_rotation(m: DMat3) -> bool {
    m.is_finite() && (m * m.transpose()).abs_diff_eq(DMat3::IDENTITY, 1e-9) && (m.determinant() - 1.0).abs() < 1e-9
}

fn next_uid() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// A skeleton: bones, hierarchy and rest data, in model units.
///
/// Built by a [`SkeletonBuilder`] (or a format's reader: [`skeleton_from_asf`](crate::acclaim::skeleton_from_asf), [`skeleton_from_bvh`](crate::bvh::skeleton_from_bvh), `gltf_rig::skeleton_from_gltf`), and read-only after that
/// except for limits, through [`Skeleton::set_limit`] and [`Skeleton::set_cone`], so derived
/// data (the ancestor spans, the forward plan) never goes stale.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    name: Option<String>,
    bones: Vec<Bone>,
    order: Vec<usize>,
    dof_count: usize,
    /// Depth-first entry and exit numbers, for O(1) ancestor tests.
    span: Vec<(u32, u32)>,
    /// Each bone's forward step, laid out once.
    fk_plan: FkPlan,
    /// Identity of this model (clones share it), for caches keyed by skeleton.
    uid: u64,
}

impl Skeleton {
    /// The skeleton's name, if it has one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// Bones by index; 0 is the root.
    #[inline]
    pub fn bones(&self) -> &[Bone] {
        &self.bones
    }

    /// Bone indices with every parent before its children.
    #[inline]
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// Each bone's forward step, laid out when the skeleton was built.
    #[inline]
    pub(crate) fn fk_plan(&self) -> &FkPlan {
        &self.fk_plan
    }

    /// Number of dofs in a pose.
    #[inline]
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// The root's rest position.
    pub fn root_position(&self) -> DVec3 {
        self.bones[0].offset
    }

    /// Identity of this model: equal for clones, new for every build and every edit.
    pub fn uid(&self) -> u64 {
        self.uid
    }

    /// Index of the bone called `name`.
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// Whether `ancestor` is `bone` or one of its ancestors.
    #[inline]
    pub fn is_ancestor_or_self(&self, ancestor: usize, bone: usize) -> bool {
        let (a, q) = (self.span[ancestor], self.span[bone]);
        a.0 <= q.0 && q.1 <= a.1
    }

    /// Limit of every dof, in pose order.
    pub fn limits(&self) -> impl Iterator<Item = Limit> + '_ {
        self.bones.iter().flat_map(|b| b.limits.iter().copied())
    }

    /// Sets (or with `None` removes) the cone limit of ball joint `bone`. Returns `false`,
    /// and changes nothing, if the bone's rotations are not `rx ry rz` or the limit is not valid.
    /// The skeleton gets a new [`uid`](Self::uid).
    pub fn set_cone(&mut self, bone: usize, cone: Option<ConeLimit>) -> bool {
        let Some(b) = self.bones.get_mut(bone) else { return false };
        if cone.is_some_and(|c| !c.is_valid() || ball_rotations(&b.dofs).is_none()) {
            return false;
        }
        b.cone = cone;
        self.uid = next_uid();
        true
    }

    /// Sets the limit of dof `dof` (in channel order) of bone `bone`. Returns `false`, and
    /// changes nothing, if there is no such dof or the limit is NaN or reversed. The
    /// skeleton gets a new [`uid`](Self::uid), so solvers set up for it set up afresh.
    pub fn set_limit(&mut self, bone: usize, dof: usize, limit: Limit) -> bool {
        let ok = !(limit.min.is_nan() || limit.max.is_nan() || limit.min > limit.max);
        let Some(slot) = self.bones.get_mut(bone).and_then(|b| b.limits.get_mut(dof)).filter(|_| ok) else {
            return false;
        };
        *slot = limit;
        self.uid = next_uid();
        true
    }
}

/// Where a ball joint's `rx ry rz` start among `dofs`: its only rotations, in that order
/// (translations may come before or after).
pub(crate) fn ball_rotations(dofs: &[Channel]) -> Option<usize> {
    let start = dofs.iter().position(|c| *c == Channel::Rx)?;
    let rotations = dofs.iter().filter(|c| c.rotation_axis().is_some()).count();
    (dofs.get(start..start + 3) == Some(&[Channel::Rx, Channel::Ry, Channel::Rz][..]) && rotations == 3)
        .then_some(start)
}
