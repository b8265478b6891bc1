//! [`RigJoints`]: the joints an [`IkRig`](super::IkRig) was built from, which its systems
//! and the solves read.

use crate::kinematics::ik::IkError;
use crate::kinematics::{ConeLimit, Skeleton};
use bevy::prelude::*;

/// The joints of a built [`IkRig`](super::IkRig), by bone index (bone 0 is the rig entity
/// itself).
#[derive(Component, Debug, Clone)]
pub struct RigJoints {
    pub(super) joints: Vec<RigJoint>,
    /// The cones it was built with, and whether humanoid limits were on.
    pub(super) cones: Vec<(String, ConeLimit)>,
    pub(super) humanoid_limits: bool,
    /// Bones the rig cannot place, with why.
    pub(super) unsupported: Vec<(usize, String)>,
    /// Whether the joints are those of skins (else every descendant).
    pub(super) skinned: bool,
}

/// One joint as the rig was built from it.
#[derive(Debug, Clone)]
pub(super) struct RigJoint {
    pub(super) entity: Entity,
    pub(super) parent: Option<Entity>,
    pub(super) name: String,
    /// Its `Name` then (the bone name may carry a `#k` suffix to be unique).
    pub(super) source: Option<String>,
    /// The `Transform` at build time: its rotation is the rest, its translation the offset.
    pub(super) rest: Transform,
    /// Product of the ancestors' (uniform) scales below the rig entity.
    pub(super) scale_above: f64,
    /// Whether other joints hang below it.
    pub(super) has_children: bool,
    /// The rotation the animation gave it last (its rest until then).
    pub(super) animated: Quat,
    /// The rotation the rig last left in its `Transform`.
    pub(super) written: Option<Quat>,
    /// The translation the animation gave it last, and the one the rig last left (a free
    /// root's, moved by a body).
    pub(super) animated_at: Vec3,
    pub(super) written_at: Option<Vec3>,
}

impl RigJoints {
    /// The joint entity of each bone (bone 0 is the rig entity).
    pub fn entities(&self) -> impl Iterator<Item = Entity> + '_ {
        self.joints.iter().map(|j| j.entity)
    }

    /// The bone name of joint `entity`, as chains name it.
    pub fn name_of(&self, entity: Entity) -> Option<&str> {
        self.joints.iter().find(|j| j.entity == entity).map(|j| j.name.as_str())
    }

    /// Why the rig cannot place bone `end` (of `skeleton`, the rig's model): a joint at or
    /// above it that the rig cannot support.
    pub(crate) fn unsupported_above(&self, skeleton: &Skeleton, end: usize) -> Option<IkError> {
        if self.unsupported.is_empty() {
            return None;
        }
        let mut bone = Some(end);
        while let Some(b) = bone {
            if let Some((_, why)) = self.unsupported.iter().find(|(u, _)| *u == b) {
                return Some(IkError::UnsupportedJoint(why.clone()));
            }
            bone = skeleton.bones().get(b).and_then(|b| b.parent);
        }
        None
    }
}
