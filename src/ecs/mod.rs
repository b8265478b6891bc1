//! The Bevy layer: assets, components and systems over the kinematics core.
//!
//! Systems run in [`AcclaimIkSystems`] order in `PostUpdate` (or the schedule given to
//! [`AcclaimIkPlugin::new`]), before transform propagation: playback, then IK, then forward
//! kinematics, then `Transform` sync.

mod assets;
mod body;
mod components;
mod forward;
mod ground;
mod playback;
mod retarget;
mod rig;
mod rig_joints;
mod solve;
mod sync;

pub use assets::{
    AcclaimAssetError, AmcLoader, AmcSettings, AsfLoader, AsfSettings, BvhLoader, BvhSettings, MotionAsset,
    SkeletonAsset,
};
pub use body::{BodyCache, GoalKind, GoalOutcome, IkBody, IkBodyStatus, IkGoal};
pub use components::{
    AcclaimCharacter, BoneDofs, BonePlacement, BonePlacements, BoneStiffness, ChainCache, ChainEnds,
    ChainStabilityChanged, CharacterBone, CharacterPose, IkChain, IkChainStatus, IkChains, IkObstacle, MotionPlayer,
    ObstacleShape, SpawnedSkeleton,
};
pub use ground::{GroundCache, GroundSource, HeightFn, IkGround, IkGroundStatus};
pub use retarget::{IkRetarget, RetargetCache, bake_retarget_clip};
pub use rig::IkRig;
pub use rig_joints::RigJoints;

use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;
use bevy::transform::TransformSystems;

/// The ordered phases of a frame.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AcclaimIkSystems {
    /// Spawn characters, apply edits, play motions.
    Playback,
    /// Ground the feet, then solve the bodies and the IK chains over the animation.
    Solve,
    /// Forward kinematics of the final poses.
    Forward,
    /// Write bone `Transform`s and components.
    Sync,
}

/// Adds the asset loaders, components and systems, in `PostUpdate` by default.
pub struct AcclaimIkPlugin {
    schedule: Interned<dyn ScheduleLabel>,
}

impl AcclaimIkPlugin {
    /// The plugin with its systems in `schedule` (for example `FixedPostUpdate`). In a
    /// schedule without transform propagation, the sets see the transforms as they are.
    pub fn new(schedule: impl ScheduleLabel) -> Self {
        Self { schedule: schedule.intern() }
    }
}

impl Default for AcclaimIkPlugin {
    fn default() -> Self {
        Self::new(PostUpdate)
    }
}

impl Plugin for AcclaimIkPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<SkeletonAsset>()
            .init_asset::<MotionAsset>()
            .register_asset_loader(AsfLoader)
            .register_asset_loader(AmcLoader)
            .register_asset_loader(BvhLoader)
            .register_type::<AcclaimCharacter>()
            .register_type::<CharacterPose>()
            .register_type::<BonePlacements>()
            .register_type::<CharacterBone>()
            .register_type::<BoneDofs>()
            .register_type::<BonePlacement>()
            .register_type::<IkChains>()
            .register_type::<IkChainStatus>()
            .register_type::<IkBody>()
            .register_type::<IkBodyStatus>()
            .register_type::<IkGround>()
            .register_type::<IkGroundStatus>()
            .register_type::<IkObstacle>()
            .register_type::<MotionPlayer>()
            .register_type::<IkRig>()
            .configure_sets(
                self.schedule,
                (
                    AcclaimIkSystems::Playback,
                    AcclaimIkSystems::Solve,
                    AcclaimIkSystems::Forward,
                    AcclaimIkSystems::Sync,
                )
                    .chain()
                    // Over Bevy's animation (an empty set without it), before propagation.
                    .after(bevy::app::AnimationSystems)
                    .before(TransformSystems::Propagate),
            )
            .add_systems(
                self.schedule,
                (
                    (
                        rig::build_rigs,
                        retarget::retarget_rigs,
                        rig::read_rigs,
                        playback::spawn_characters,
                        playback::apply_bone_edits,
                        playback::play_motions,
                        playback::reset_to_animation,
                    )
                        .chain()
                        .in_set(AcclaimIkSystems::Playback),
                    (
                        ground::ground_on_heights,
                        ground::ground_on_meshes.run_if(resource_exists::<Assets<Mesh>>),
                        body::solve_bodies,
                        solve::solve_chains,
                    )
                        .chain()
                        .in_set(AcclaimIkSystems::Solve),
                    forward::forward_characters.in_set(AcclaimIkSystems::Forward),
                    (sync::sync_bones, rig::write_rigs).in_set(AcclaimIkSystems::Sync),
                ),
            );
    }
}
