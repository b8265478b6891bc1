//! The Bevy layer: assets, components and systems over the kinematics core.
//!
//! Systems run in [`AcclaimIkSet`] order in `PostUpdate`, before transform
//! propagation: playback, then IK, then forward kinematics, then `Transform` sync.

mod assets;
mod components;
mod systems;

pub use assets::{AcclaimAssetError, AmcLoader, AmcSettings, AsfLoader, AsfSettings, MotionAsset, SkeletonAsset};
pub use components::{
    AcclaimCharacter, Bone, BoneDofs, BonePlacement, ChainCache, ChainStabilityChanged, ChainStop, CharacterPose,
    CharacterWorld, IkChain, IkChains, IkStatus, IkTarget, MotionPlayer, Obstacle, ObstacleShape, SolverKind,
    SpawnedSkeleton,
};

use bevy::prelude::*;
use bevy::transform::TransformSystems;

/// The ordered phases of a frame.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AcclaimIkSet {
    /// Spawn characters, apply edits, play motions.
    Playback,
    /// Solve the IK chains over the animation.
    Solve,
    /// Forward kinematics of the final poses.
    Forward,
    /// Write bone `Transform`s and components.
    Sync,
}

/// Adds the asset loaders, components and systems.
#[derive(Default)]
pub struct AcclaimIkPlugin;

impl Plugin for AcclaimIkPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<SkeletonAsset>()
            .init_asset::<MotionAsset>()
            .register_asset_loader(AsfLoader)
            .register_asset_loader(AmcLoader)
            .register_type::<AcclaimCharacter>()
            .register_type::<CharacterPose>()
            .register_type::<CharacterWorld>()
            .register_type::<Bone>()
            .register_type::<BoneDofs>()
            .register_type::<BonePlacement>()
            .register_type::<IkChains>()
            .register_type::<IkTarget>()
            .register_type::<Obstacle>()
            .register_type::<MotionPlayer>()
            .configure_sets(
                PostUpdate,
                (AcclaimIkSet::Playback, AcclaimIkSet::Solve, AcclaimIkSet::Forward, AcclaimIkSet::Sync)
                    .chain()
                    .before(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (
                    (
                        systems::spawn_characters,
                        systems::apply_bone_edits,
                        systems::play_motions,
                        systems::reset_to_animation,
                    )
                        .chain()
                        .in_set(AcclaimIkSet::Playback),
                    systems::solve_chains.in_set(AcclaimIkSet::Solve),
                    systems::forward_characters.in_set(AcclaimIkSet::Forward),
                    systems::sync_bones.in_set(AcclaimIkSet::Sync),
                ),
            );
    }
}
