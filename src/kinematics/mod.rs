//! Skeleton model, poses and forward kinematics: plain data, no ECS.

mod channel;
mod cone;
mod forward;
pub mod ground;
mod humanoid;
pub mod ik;
mod pose;
mod rotation;
mod skeleton;
#[cfg(test)]
mod test_support;

pub use channel::{AxisOrder, Channel};
pub use cone::{ConeLimit, euler_zyx_near};
pub use forward::{BoneWorld, TrigCache, forward_kinematics, forward_kinematics_cached};
pub use humanoid::{HumanJoint, Side, humanoid_cones};
pub use pose::Motion;
pub use rotation::{axis_rotation, euler, euler_angles};
pub use skeleton::{
    Bone, BoneSpec, COORDINATE_LIMIT, Limit, LoadOptions, Skeleton, SkeletonBuilder, SkeletonError,
    UNIFORM_SCALE_TOLERANCE, uniform_scale,
};
