//! One bone of a skeleton: its model data (hierarchy, rest frames, dofs and limits), and
//! its placement in the world.

use super::channel::Channel;
use super::cone::ConeLimit;
use super::limit::Limit;
use glam::{DMat3, DVec3};

/// One bone of a [`Skeleton`]; index 0 is the root.
///
/// A bone's world rotation is `W = W_parent·C·M·Cᵀ·R`, with `C` its [`axis`](Self::axis),
/// `M` the product of its rotation dofs and `R` its [`rest`](Self::rest) rotation. It
/// starts at its parent's end plus `W_parent·offset` (plus any translation dofs, taken in
/// the frame `W_parent·C`), and ends at `start + W·direction·(length + l)`.
///
/// [`Skeleton`]: crate::kinematics::Skeleton
#[derive(Debug, Clone, PartialEq)]
pub struct Bone {
    /// Name, unique in the skeleton.
    pub name: String,
    /// Parent bone index (`None` for the root).
    pub parent: Option<usize>,
    /// Children in hierarchy order.
    pub children: Vec<usize>,
    /// Start relative to the parent's end, in the parent's frame (the root: its rest position).
    pub offset: DVec3,
    /// Rest direction, normalised (zero for a zero direction).
    pub direction: DVec3,
    /// Length along `direction`, in model units.
    pub length: f64,
    /// The frame `C` the dof axes are expressed in.
    pub axis: DMat3,
    /// Rest rotation `R` relative to the parent.
    pub rest: DMat3,
    /// Dofs in channel order.
    pub dofs: Vec<Channel>,
    /// Index of the first dof in a pose.
    pub dof_offset: usize,
    /// One limit per dof.
    pub limits: Vec<Limit>,
    /// A ball joint's swing-twist limit on `M` (so its twist axis is in the frame `C`, the
    /// rest frame of a glTF or BVH joint), for bones whose rotations are `rx ry rz`. The
    /// solver applies it after the per-dof limits: where both hold a dof, the cone wins.
    pub cone: Option<ConeLimit>,
    /// A ball joint ([`BoneSpec::ball`]: a glTF node, an `IkRig` joint): where its `rx ry rz`
    /// have no per-axis limits and `ry` is within 30° of ±90°, the solver steps them as one
    /// rotation about the current pose (an angular velocity, composed on the right of `M`),
    /// so the triple's singularity there does not slow it; elsewhere, and on other bones,
    /// dofs step one by one, as their files define them.
    ///
    /// [`BoneSpec::ball`]: crate::kinematics::BoneSpec::ball
    pub ball: bool,
    /// `Cᵀ·R`, or `None` when it is the identity (`C = R`).
    pub(super) post: Option<DMat3>,
    /// Whether `C` is the identity (FK then skips the product by it).
    pub(super) plain_axis: bool,
}

impl Bone {
    /// Its rotation dofs in channel order: each one's pose index and axis (0 = x).
    pub fn rotation_dofs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.dofs.iter().enumerate().filter_map(|(k, c)| c.rotation_axis().map(|a| (self.dof_offset + k, a)))
    }

    /// `Cᵀ·R`, applied after the dof rotations (`None` for the identity).
    #[inline]
    pub(crate) fn post(&self) -> Option<DMat3> {
        self.post
    }

    /// Whether the frame `C` is the identity.
    #[inline]
    pub(crate) fn plain_axis(&self) -> bool {
        self.plain_axis
    }
}

/// World placement of one bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoneWorld {
    /// Joint position (the parent's end).
    pub start: DVec3,
    /// Tip position.
    pub end: DVec3,
    /// World rotation `W`.
    pub rotation: DMat3,
}

impl Default for BoneWorld {
    fn default() -> Self {
        Self { start: DVec3::ZERO, end: DVec3::ZERO, rotation: DMat3::IDENTITY }
    }
}
