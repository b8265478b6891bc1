//! The [`Sync`](super::AcclaimIkSystems::Sync) system of characters: each bone's
//! `Transform`, dofs and placement written from the final pose.

use super::components::{BoneDofs, BonePlacement, BonePlacements, CharacterBone, CharacterPose, SpawnedSkeleton};
use bevy::prelude::*;

/// Writes each bone's `Transform` (relative to its parent bone), dofs and placement.
pub(crate) fn sync_bones(
    mut bones: Query<(&CharacterBone, &mut Transform, &mut BoneDofs, &mut BonePlacement)>,
    characters: Query<(&CharacterPose, &BonePlacements, &SpawnedSkeleton)>,
) {
    bones.par_iter_mut().for_each(|(bone, mut transform, mut dofs, mut placement)| {
        let Some(Ok((pose, world, spawned))) = bone.character.map(|c| characters.get(c)) else { return };
        let i = bone.index;
        let Some(b) = spawned.skeleton.bones().get(i) else { return };
        // (`BonePlacements` is public: an edit may leave its lists of other lengths.)
        let placed = |k: usize| Some((*world.starts.get(k)?, *world.ends.get(k)?, *world.rotations.get(k)?));
        let Some((start, end, rotation)) = placed(i) else { return };
        let (local_t, local_r) = match b.parent {
            None => (start, rotation),
            Some(p) => {
                let Some((parent_start, _, parent_rotation)) = placed(p) else { return };
                let inv = parent_rotation.inverse();
                (inv * (start - parent_start), inv * rotation)
            }
        };
        let t = Transform::from_translation(local_t).with_rotation(local_r.normalize());
        if t.translation.is_finite() && t.rotation.is_finite() && *transform != t {
            *transform = t;
        }
        let p = BonePlacement { start, end, rotation };
        if placement.start != p.start || placement.end != p.end || placement.rotation != p.rotation {
            *placement = p;
        }
        let Some(values) = pose.values.get(b.dof_offset..b.dof_offset + b.dofs.len()) else { return };
        if dofs.values != values {
            // A mirror of the pose, not an edit: `apply_bone_edits` sees only the user's.
            let dofs = dofs.bypass_change_detection();
            dofs.values.clear();
            dofs.values.extend_from_slice(values);
        }
    });
}
