//! Acclaim ASF/AMC motion-capture skeletons and Jacobian inverse kinematics for Bevy.

pub mod acclaim;
pub mod kinematics;
