//! ECS components: characters, bones, chains, targets, obstacles, playback.

use super::assets::{MotionAsset, SkeletonAsset};
use crate::kinematics::Skeleton;
use crate::kinematics::ik::{Body, BodyTracker, Chain, ChainTracker, IkError, IkSettings, IkStatus, Shape};
use bevy::math::DQuat;
use bevy::prelude::*;
use std::sync::Arc;

/// A character: spawns its bones once its skeleton asset is loaded.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
#[require(Transform, CharacterPose, BonePlacements, IkChains)]
pub struct AcclaimCharacter {
    /// The `.asf` asset.
    pub skeleton: Handle<SkeletonAsset>,
    /// Spawn one entity per bone (turn off for large crowds drawn another way).
    pub spawn_bones: bool,
}

impl AcclaimCharacter {
    /// A character with bone entities.
    pub fn new(skeleton: Handle<SkeletonAsset>) -> Self {
        Self { skeleton, spawn_bones: true }
    }
}

/// The character's dof values (radians, model units), in skeleton order.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct CharacterPose {
    /// The base pose: playback output, or edits.
    pub animated: Vec<f64>,
    /// The final pose: `animated` with the IK chains, bodies and grounding on top.
    pub values: Vec<f64>,
}

/// Every bone's placement in the character's own space (its entity's local frame, not the
/// world: the character's `GlobalTransform` places it in the world), in skeleton order.
///
/// In `f32`, like `Transform`: it is what rendering and gameplay read, and half the size
/// to write each frame. The forward pass behind it runs in `f64`; for full precision call
/// [`forward_kinematics`](crate::kinematics::forward_kinematics) on the [`CharacterPose`].
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct BonePlacements {
    /// Bone starts (joints).
    pub starts: Vec<Vec3>,
    /// Bone ends (tips).
    pub ends: Vec<Vec3>,
    /// Bone rotations `W`, in the character's space.
    pub rotations: Vec<Quat>,
}

/// The loaded skeleton a character was built from, and its bone entities.
#[derive(Component, Debug, Clone)]
pub struct SpawnedSkeleton {
    /// The model.
    pub skeleton: Arc<Skeleton>,
    /// Bone entities by bone index (empty without `spawn_bones`).
    pub bones: Vec<Entity>,
    pub(crate) asset: AssetId<SkeletonAsset>,
}

/// One bone entity of a character. Its name is the entity's `Name`; its dofs and limits are
/// the skeleton's (`SpawnedSkeleton::skeleton.bones()[index]`), the one place they live.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
#[require(Transform, BoneDofs, BonePlacement)]
pub struct CharacterBone {
    /// The character entity.
    pub character: Option<Entity>,
    /// Index in the skeleton (0 is the root).
    pub index: usize,
}

/// A bone's dof values, mirroring the final pose; editing them (in the inspector, say)
/// moves the bone. The mirror is written without change detection, so
/// `Changed<BoneDofs>` means an edit; to follow the bone's motion, watch its `Transform`
/// or [`BonePlacement`].
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct BoneDofs {
    /// Values in the bone's dof order.
    pub values: Vec<f64>,
}

/// A bone's placement in the character's space (its entry of [`BonePlacements`]).
#[derive(Component, Reflect, Debug, Clone, Copy, Default)]
#[reflect(Component, Default)]
pub struct BonePlacement {
    /// Joint position.
    pub start: Vec3,
    /// Tip position.
    pub end: Vec3,
    /// Rotation `W`, in the character's space.
    pub rotation: Quat,
}

/// An IK chain of a character, reaching for a target entity.
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_acclaim_ik::prelude::*;
/// # let ball = Entity::PLACEHOLDER;
/// let settings = IkSettings { method: IkMethod::SELECTIVELY_DAMPED, ..default() };
/// let chain = IkChain::new("lowerback", "rfingers", ball).with_blend(0.8).with_settings(settings);
/// ```
#[derive(Reflect, Debug, Clone, PartialEq)]
#[reflect(Default)]
pub struct IkChain {
    /// Its first and last bone: by name, or (on an [`IkRig`](super::IkRig)) as joint entities.
    pub ends: ChainEnds,
    /// The entity whose transform is the goal.
    pub target: Option<Entity>,
    /// Also match the target's rotation.
    pub match_rotation: bool,
    /// How the chain solves: the step method with its own parameters, the tolerance, the
    /// iteration cap per frame, the limits.
    pub settings: IkSettings,
    /// Steer around [`IkObstacle`] entities.
    pub avoid_obstacles: bool,
    /// Solve this chain.
    pub enabled: bool,
    /// How much of the solve is laid over the animation, in `[0, 1]`: 0 is pure
    /// animation, 1 pure IK.
    pub blend: f32,
    /// Stiffness of named bones of the chain, over the defaults by body region
    /// ([`BodyRegion`](crate::kinematics::ik::BodyRegion)): 0 moves freely, 1 not at all.
    pub stiffness: Vec<BoneStiffness>,
}

/// The first and last bone of an [`IkChain`].
#[derive(Reflect, Debug, Clone, PartialEq, Eq)]
pub enum ChainEnds {
    /// Bones by name: a skeleton's bone, or an [`IkRig`](super::IkRig) joint's `Name`.
    Named {
        /// The last bone allowed to move.
        start: String,
        /// The effector bone.
        end: String,
    },
    /// Joint entities of an [`IkRig`](super::IkRig).
    Joints {
        /// The last joint allowed to move.
        start: Entity,
        /// The effector joint.
        end: Entity,
    },
}

impl ChainEnds {
    /// Bones `start` to `end` by name.
    pub fn named(start: impl Into<String>, end: impl Into<String>) -> Self {
        Self::Named { start: start.into(), end: end.into() }
    }
}

impl std::fmt::Display for ChainEnds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Named { start, end } => write!(f, "`{start}` → `{end}`"),
            Self::Joints { start, end } => write!(f, "joint {start} → joint {end}"),
        }
    }
}

/// A bone's stiffness in a chain, in `[0, 1]`.
#[derive(Reflect, Debug, Clone, PartialEq)]
pub struct BoneStiffness {
    /// The bone's name.
    pub bone: String,
    /// 0 moves freely, 1 not at all.
    pub stiffness: f32,
}

impl Default for IkChain {
    /// `lowerback` → `rfingers` with no target yet.
    fn default() -> Self {
        Self {
            ends: ChainEnds::named("lowerback", "rfingers"),
            target: None,
            match_rotation: false,
            settings: IkSettings::default(),
            avoid_obstacles: true,
            enabled: true,
            blend: 1.0,
            stiffness: Vec::new(),
        }
    }
}

impl IkChain {
    /// A chain from bone `start` to bone `end` reaching for `target`, with default settings.
    pub fn new(start: impl Into<String>, end: impl Into<String>, target: Entity) -> Self {
        Self { ends: ChainEnds::named(start, end), target: Some(target), ..Self::default() }
    }

    /// A chain of an [`IkRig`](super::IkRig) from joint entity `start` to joint entity `end`
    /// reaching for `target`.
    pub fn between(start: Entity, end: Entity, target: Entity) -> Self {
        Self { ends: ChainEnds::Joints { start, end }, target: Some(target), ..Self::default() }
    }

    /// The chain laid over the animation by `blend` (0 is pure animation, 1 pure IK).
    pub fn with_blend(self, blend: f32) -> Self {
        Self { blend, ..self }
    }

    /// The chain solved with `settings`.
    pub fn with_settings(self, settings: IkSettings) -> Self {
        Self { settings, ..self }
    }

    /// The chain matching the target's rotation as well as its position.
    pub fn matching_rotation(self) -> Self {
        Self { match_rotation: true, ..self }
    }

    /// The chain with bone `bone` at `stiffness` (0 moves freely, 1 not at all).
    pub fn with_stiffness(mut self, bone: impl Into<String>, stiffness: f32) -> Self {
        let bone = bone.into();
        self.stiffness.retain(|s| s.bone != bone);
        self.stiffness.push(BoneStiffness { bone, stiffness });
        self
    }

    /// The stiffness of bone `bone` in `chain`: its override, else the chain's default.
    pub fn stiffness_of(&self, bone: &str, chain: &Chain, skeleton: &Skeleton) -> Option<f32> {
        if let Some(s) = self.stiffness.iter().find(|s| s.bone == bone) {
            return Some(s.stiffness);
        }
        let index = skeleton.bone_index(bone)?;
        chain.dofs.iter().position(|d| d.bone == index).map(|k| chain.stiffness[k] as f32)
    }

    /// The chain passing through obstacles.
    pub fn ignoring_obstacles(self) -> Self {
        Self { avoid_obstacles: false, ..self }
    }
}

/// The IK chains of a character, solved in order each frame. Chains that share a bone are
/// solved together as one body (each with its own status; the group takes the first
/// chain's settings, blend and obstacles); a chain through a common ancestor solves alone.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
#[require(ChainCache, IkChainStatus)]
pub struct IkChains(pub Vec<IkChain>);

/// The outcome of each chain's last solve, in [`IkChains`] order. It is written only when
/// an outcome changes, so `Changed<IkChainStatus>` means something changed.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct IkChainStatus {
    /// Each chain's last outcome.
    pub outcomes: Vec<IkStatus>,
    /// Why each chain was refused, if it was: an unknown bone name, a NaN target or weight,
    /// settings out of range, a target entity without a transform, a rig joint that
    /// cannot be placed. A chain that solved without a broken obstacle names it here too
    /// ([`IkError::ObstacleLeftOut`]). (Each problem is also logged once.)
    pub problems: Vec<Option<IkError>>,
}

/// Resolved chains and warm starts (internal).
#[derive(Component, Debug, Clone, Default)]
pub struct ChainCache {
    pub(crate) entries: Vec<CachedChain>,
    /// Chains that share bones, solved together as one body.
    pub(crate) groups: Vec<ChainGroup>,
    pub(crate) frame: Option<CharacterFrame>,
}

impl ChainCache {
    /// Forgets every chain's last answer: the next solves start afresh from the pose, as
    /// after a teleport or a new base pose (otherwise each starts from the last answer).
    pub fn forget_warm_starts(&mut self) {
        self.entries.iter_mut().for_each(|e| e.tracker.reset());
        self.groups.iter_mut().for_each(|g| g.tracker.reset());
    }

    /// Chain `chain` (its index in `IkChains`) as last resolved, if it was resolved on
    /// `skeleton` (after a reload or a rig rebuild the cache may still hold one of the old
    /// skeleton until the chain solves again).
    pub fn resolved_chain(&self, chain: usize, skeleton: &Skeleton) -> Option<&Arc<Chain>> {
        self.entries.get(chain).filter(|e| e.skeleton == skeleton.uid())?.chain.as_ref()
    }

    /// How many solves chain `chain` (its index in `IkChains`) has run; frames whose
    /// unchanged problem was skipped are not counted.
    pub fn solve_count(&self, chain: usize) -> u64 {
        self.entries.get(chain).map_or(0, |e| e.tracker.solve_count())
    }

    /// How many groups of chains that share bones (each solved as one body) are kept.
    pub fn group_count(&self) -> usize {
        self.groups.len()
    }
}

/// Chains of one character that share bones, laid out as one body (internal).
#[derive(Debug, Clone)]
pub(crate) struct ChainGroup {
    /// The chains' indices in `IkChains`, ascending.
    pub members: Vec<usize>,
    /// The chains the body was laid out from, and whether each matches its target's turn.
    pub chains: Vec<Arc<Chain>>,
    pub turns: Vec<bool>,
    pub body: Body,
    pub tracker: BodyTracker,
}

/// The character's `GlobalTransform` and what the solve derives from it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CharacterFrame {
    pub world: GlobalTransform,
    pub to_local: bevy::math::Affine3A,
    pub inv_rot: DQuat,
    pub inv_scale: f64,
}

#[derive(Debug, Clone, Default)]
pub(crate) struct CachedChain {
    /// [`Skeleton::uid`] of the model `chain` belongs to.
    pub skeleton: u64,
    pub names: (String, String),
    /// Shared by every character with the same skeleton and bone names.
    pub chain: Option<Arc<Chain>>,
    /// Why the names do not make a chain, when they do not.
    pub unresolved: Option<IkError>,
    /// Warm start, skip and blend across frames.
    pub tracker: ChainTracker,
    /// The chain with the component's stiffness overrides, and those overrides.
    pub stiffened: Option<(Vec<BoneStiffness>, Arc<Chain>)>,
    pub was_stable: bool,
    /// Why the last solve was refused, or what it left out (a broken obstacle), if
    /// anything (logged when it first appears).
    pub problem: Option<IkError>,
}

/// Something the chains must not pass through.
#[derive(Component, Reflect, Debug, Clone, Copy)]
#[reflect(Component)]
#[require(Transform)]
pub struct IkObstacle {
    /// Shape in the entity's local frame; the entity's scale multiplies its sizes.
    pub shape: ObstacleShape,
    /// Whether chains avoid it.
    pub enabled: bool,
}

/// The shape of an [`IkObstacle`], in its entity's frame (the core's
/// [`Shape`](crate::kinematics::ik::Shape) in `f32`).
#[derive(Reflect, Debug, Clone, Copy, PartialEq)]
pub enum ObstacleShape {
    /// A ball.
    Sphere {
        /// Radius.
        radius: f32,
    },
    /// A box.
    Cuboid {
        /// Half size along local x, y, z.
        half_extents: Vec3,
    },
    /// A capsule along local y.
    Capsule {
        /// Half the length of the core segment.
        half_length: f32,
        /// Radius.
        radius: f32,
    },
}

impl ObstacleShape {
    /// The core's shape, in `f64`.
    pub fn to_core(self) -> Shape {
        match self {
            Self::Sphere { radius } => Shape::Sphere { radius: radius.into() },
            Self::Cuboid { half_extents } => Shape::Cuboid { half_extents: half_extents.as_dvec3() },
            Self::Capsule { half_length, radius } => {
                Shape::Capsule { half_length: half_length.into(), radius: radius.into() }
            }
        }
    }
}

impl IkObstacle {
    /// An enabled obstacle of `shape`.
    pub fn new(shape: ObstacleShape) -> Self {
        Self { shape, enabled: true }
    }

    /// An enabled ball of `radius`.
    pub fn sphere(radius: f32) -> Self {
        Self::new(ObstacleShape::Sphere { radius })
    }

    /// An enabled box of half size `half_extents`.
    pub fn cuboid(half_extents: Vec3) -> Self {
        Self::new(ObstacleShape::Cuboid { half_extents })
    }

    /// An enabled capsule along local y.
    pub fn capsule(half_length: f32, radius: f32) -> Self {
        Self::new(ObstacleShape::Capsule { half_length, radius })
    }

    /// The core obstacle placed by `gt` (its scale multiplies the sizes).
    pub fn to_world(&self, gt: &GlobalTransform) -> crate::kinematics::ik::Obstacle {
        let (scale, rotation, center) = gt.to_scale_rotation_translation();
        let shape = self.shape.to_core().scaled(scale.as_dvec3());
        crate::kinematics::ik::Obstacle { shape, center: center.as_dvec3(), rotation: rotation.as_dquat() }
    }
}

/// Plays a motion on a character.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
pub struct MotionPlayer {
    /// The `.amc` asset.
    pub motion: Handle<MotionAsset>,
    /// Seconds into the motion (`f64`: a looping motion's clock runs on for hours, past
    /// where `f32` seconds would step by more than a frame).
    pub time: f64,
    /// Playback rate (1 is real time).
    pub speed: f32,
    /// Wrap at the end. The root's ground travel (x, z) carries on from lap to lap by the
    /// motion's last frame minus its first, so a looping walk walks on.
    pub looping: bool,
    /// Advance time.
    pub playing: bool,
    /// Hold the root's ground position (x, z) at the character's origin: walk on the spot.
    pub in_place: bool,
}

impl MotionPlayer {
    /// Plays `motion` in a loop at normal speed.
    pub fn new(motion: Handle<MotionAsset>) -> Self {
        Self { motion, time: 0.0, speed: 1.0, looping: true, playing: true, in_place: false }
    }
}

/// Fired on the character when one of its chains turns stable or unstable.
#[derive(EntityEvent, Debug, Clone, Copy, PartialEq)]
pub struct ChainStabilityChanged {
    /// The character.
    pub entity: Entity,
    /// Index of the chain in its [`IkChains`].
    pub chain: usize,
    /// Whether it is now converged.
    pub stable: bool,
}
