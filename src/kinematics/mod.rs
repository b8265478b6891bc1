//! Skeleton model, poses and forward kinematics: plain data, no ECS.

mod bone;
mod channel;
mod cone;
mod forward;
mod forward_f32;
pub mod ground;
mod humanoid;
pub mod ik;
mod limit;
mod plan;
mod pose;
pub mod retarget;
mod rotation;
mod skeleton;
#[cfg(test)]
mod test_support;

pub use bone::{Bone, BoneWorld};
pub use channel::{AxisOrder, Channel};
pub use cone::ConeLimit;
pub use forward::{TrigCache, forward_kinematics, forward_kinematics_cached};
pub use forward_f32::{BoneWorldF32, forward_kinematics_f32};
pub use humanoid::{HumanJoint, Side, humanoid_cones};
pub use limit::Limit;
pub use pose::Motion;
pub use rotation::{axis_rotation, euler, euler_angles, euler_zyx_near};
pub use skeleton::{
    BoneSpec, COORDINATE_LIMIT, LoadOptions, Skeleton, SkeletonBuilder, SkeletonError, UNIFORM_SCALE_TOLERANCE,
    uniform_scale,
};
