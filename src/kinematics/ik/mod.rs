//! Jacobian inverse kinematics over plain data: chains, solvers, limits, obstacles.
//!
//! An [`IkSolver`] owns reusable buffers; a solve copies nothing from the ECS and
//! allocates nothing per iteration once its buffers have grown.

mod body;
mod chain;
pub(crate) mod limb;
mod obstacle;
mod reach_model;
mod settings;
mod solver;
pub mod step;
mod stiffness;
mod swivel;
mod tracker;
mod trunk_model;

pub use body::{Body, BodyDof, BodySolver, BodyStatus, BodyTracker, FREE_ROOT_STIFFNESS, Goal, Task};
pub use chain::{Chain, ChainDof};
pub use obstacle::{Contact, Obstacle, Shape};
pub use reach_model::{ArmPlace, ArmReach, SwivelModel, SwivelSample};
pub use settings::{ARM_SWIVEL, ArmSwivel, IkMethod, IkSettings, IkStatus, StopReason, Target};
pub use solver::IkSolver;
pub use stiffness::BodyRegion;
pub use swivel::{ArmLimb, Limb, LimbKind};
pub use tracker::ChainTracker;
pub use trunk_model::{MAX_TRUNK_SHARE, TrunkModel, TrunkSample};

/// Largest change of a dof per iteration from the pull towards the preferred pose (radians;
/// for a free root's translation, reaches), for chains and bodies alike.
pub(crate) const PULL_STEP: f64 = 0.01;

/// An accepted step that leaves more than this fraction of the error halves the stiffness:
/// a reach the free joints cannot make bends the stiff ones (chains and bodies alike).
pub(crate) const RELAX_BELOW: f64 = 0.9;

/// Why a chain or a solve was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum IkError {
    /// No bone has this name (or index).
    #[error("unknown bone `{0}`")]
    UnknownBone(String),
    /// The chain has no rotational dofs.
    #[error("the chain has no rotational dofs")]
    NoDofs,
    /// A chain through a common ancestor needs a root with all six channels.
    #[error("a chain through a common ancestor needs a root with six channels")]
    FixedRoot,
    /// A target is NaN, infinite, or beyond [`COORDINATE_LIMIT`](crate::kinematics::COORDINATE_LIMIT).
    #[error("target is not finite (or is beyond {:e})", crate::kinematics::COORDINATE_LIMIT)]
    NonFiniteTarget,
    /// The pose has a NaN or infinite value.
    #[error("pose is not finite")]
    NonFinitePose,
    /// An obstacle has a non-finite or negative parameter.
    #[error("obstacle {0} is not valid")]
    InvalidObstacle(usize),
    /// A stiffness outside `[0, 1]`, or for a bone outside the chain.
    #[error("stiffness {stiffness} for `{bone}`: it must be in [0, 1], for a bone of the chain")]
    BadStiffness {
        /// The bone.
        bone: String,
        /// The value.
        stiffness: f64,
    },
    /// A joint at or above the chain's end cannot be placed (an `IkRig` joint whose scale
    /// is not uniform).
    #[error("{0} (not supported)")]
    UnsupportedJoint(String),
    /// An obstacle of the scene was left out of the solve (the plugin's report of a
    /// broken `Obstacle` entity; the chain solved without it).
    #[error("{0}")]
    ObstacleLeftOut(String),
    /// A setting is out of its range (see [`IkSettings::validate`]).
    #[error("settings: {0}")]
    BadSettings(&'static str),
    /// Targets and chains do not pair up, or anchored chains were stacked.
    #[error("{0}")]
    BadProblem(&'static str),
}
