//! Acclaim ASF/AMC motion-capture skeletons and Jacobian inverse kinematics for Bevy.
//!
//! Add [`AcclaimIkPlugin`], spawn an [`AcclaimCharacter`](ecs::AcclaimCharacter) from an
//! `.asf` asset, give it [`IkChains`](ecs::IkChains) aimed at any entity with a `Transform`,
//! and it reaches. This runs headless (no renderer):
//!
//! ```
//! use bevy::prelude::*;
//! use bevy_acclaim_ik::prelude::*;
//!
//! let mut app = App::new();
//! app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin, AcclaimIkPlugin::default()));
//! let skeleton = app.world().resource::<AssetServer>().load("mannequin/mannequin.asf");
//! let ball = app.world_mut().spawn(Transform::from_xyz(-0.5, 1.45, 0.3)).id();
//! let chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]);
//! // The mannequin's root (its pelvis) at hip height.
//! let placed = Transform::from_xyz(0.0, 0.97, 0.0);
//! let character = app.world_mut().spawn((AcclaimCharacter::new(skeleton), chains, placed)).id();
//! // The skeleton loads in the background; from then on the chain solves every frame.
//! let status = |app: &App| app.world().get::<IkChainStatus>(character).unwrap().outcomes.first().copied();
//! for _ in 0..10_000 {
//!     if status(&app).is_some_and(|s| s.reason != StopReason::NotSolved) { break; }
//!     app.update();
//!     std::thread::sleep(std::time::Duration::from_millis(1));
//! }
//! assert!(status(&app).unwrap().converged, "{:?}", status(&app));
//! ```
//!
//! Layers, lowest first; nothing imports upward:
//! - [`kinematics`]: the skeleton model (built from any source by a
//!   [`SkeletonBuilder`](kinematics::SkeletonBuilder)), poses, forward kinematics, and
//!   [`kinematics::ik`] (chains, solvers, limits, obstacles) over plain data;
//! - [`acclaim`], [`bvh`] and `gltf_rig`: the file formats (readers with typed errors that
//!   name the line or node, and writers), read into the model;
//! - [`ecs`]: Bevy assets, components and systems that copy data in and out of the core,
//!   for ASF/BVH characters and for glTF scenes or any named entity tree
//!   ([`IkRig`](ecs::IkRig)).
//!
//! The core works without Bevy's ECS too:
//!
//! ```
//! use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
//! use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
//! use bevy_acclaim_ik::kinematics::LoadOptions;
//!
//! let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf")?)?;
//! let amc = parse_amc(&std::fs::read("assets/mannequin/idle.amc")?, &asf)?;
//! let options = LoadOptions::default();
//! let skeleton = skeleton_from_asf(&asf, &options)?;
//! let mut pose = motion_from_amc(&amc, &skeleton, &options).frame(0).to_vec();
//! let chain = Chain::from_names(&skeleton, "lowerback", "rfingers")?;
//! let target = Target::at(glam::DVec3::new(-0.4, 1.3, 0.3));
//! let status = IkSolver::new().solve(&skeleton, &chain, &target, &mut pose, &[], &IkSettings::default())?;
//! println!("converged {} after {} iterations, error {}", status.converged, status.iterations, status.error);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

pub mod acclaim;
pub mod bvh;
#[cfg(feature = "bevy")]
pub mod ecs;
#[cfg(feature = "gltf")]
pub mod gltf_rig;
pub mod kinematics;
#[cfg(feature = "render")]
pub mod render;

#[cfg(feature = "bevy")]
pub use ecs::{AcclaimIkPlugin, AcclaimIkSystems};

/// What an app uses, for `use bevy_acclaim_ik::prelude::*`: the plugin, its components and
/// assets, and the core's settings, goals, limits, shapes and outcomes the components hold.
#[cfg(feature = "bevy")]
pub mod prelude {
    pub use crate::ecs::{
        AcclaimCharacter, AcclaimIkPlugin, AcclaimIkSystems, AmcSettings, AsfSettings, BoneDofs, BonePlacement,
        BonePlacements, BoneStiffness, BvhSettings, ChainCache, ChainEnds, ChainStabilityChanged, CharacterBone,
        CharacterPose, GoalKind, GoalOutcome, GroundSource, IkBody, IkBodyStatus, IkChain, IkChainStatus, IkChains,
        IkGoal, IkGround, IkGroundStatus, IkObstacle, IkRetarget, IkRig, MotionAsset, MotionPlayer, ObstacleShape,
        SkeletonAsset,
    };
    pub use crate::kinematics::ConeLimit;
    pub use crate::kinematics::ground::{GroundSettings, Profile};
    pub use crate::kinematics::ik::{IkError, IkMethod, IkSettings, IkStatus, StopReason, Target};
}
