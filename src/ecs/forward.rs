//! The [`Forward`](super::AcclaimIkSystems::Forward) system: forward kinematics of every
//! character's final pose into its [`BonePlacements`].

use super::components::{BonePlacements, ChainCache, CharacterPose, SpawnedSkeleton};
use crate::kinematics::{BoneWorldF32, TrigCache, forward_kinematics_f32};
use bevy::prelude::*;
use bevy::utils::Parallel;

/// Per-thread buffers of the Forward pass.
pub(crate) struct ForwardScratch {
    world: Vec<BoneWorldF32>,
    /// Sines and cosines within 2 ulps (the output is `f32`), as the solve leaves them.
    trig: TrigCache,
}

impl Default for ForwardScratch {
    fn default() -> Self {
        Self { world: Vec::new(), trig: TrigCache::near() }
    }
}

/// Forward kinematics of every character's final pose, in parallel, in `f32` lanes (it
/// only shows the pose; the solves place in `f64`).
pub(crate) fn forward_characters(
    mut characters: Query<(&CharacterPose, &mut BonePlacements, &SpawnedSkeleton, Option<&ChainCache>)>,
    scratch: Local<Parallel<ForwardScratch>>,
) {
    characters.par_iter_mut().for_each(|(pose, mut world, spawned, chains)| {
        let skeleton = &spawned.skeleton;
        if pose.values.len() != skeleton.dof_count() || pose.values.iter().any(|v| !v.is_finite()) {
            return;
        }
        scratch.scope(|ForwardScratch { world: fk, trig }| {
            let world = &mut *world;
            // The solve left each chain dof's sine and cosine; used while the value matches.
            trig.fit(pose.values.len());
            for entry in chains.iter().flat_map(|c| &c.entries) {
                let Some(chain) = entry.chain.as_ref().filter(|_| entry.skeleton == skeleton.uid()) else { continue };
                for (d, &(v, sin_cos)) in chain.dofs.iter().zip(entry.tracker.solution()) {
                    trig.seed(d.index, v, sin_cos);
                }
            }
            forward_kinematics_f32(skeleton, &pose.values, trig, fk);
            world.starts.resize(fk.len(), Vec3::ZERO);
            world.ends.resize(fk.len(), Vec3::ZERO);
            world.rotations.resize(fk.len(), Quat::IDENTITY);
            for (i, b) in fk.iter().enumerate() {
                world.starts[i] = b.start.into();
                world.ends[i] = b.end.into();
                world.rotations[i] = Quat::from_mat3a(&b.rotation);
            }
        });
    });
}
