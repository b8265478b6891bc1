//! BVH data into the kinematics model, and back.

use super::Bvh;
use crate::kinematics::{BoneSpec, Channel, LoadOptions, Motion, Skeleton, SkeletonBuilder, SkeletonError};
use glam::DVec3;

impl Bvh {
    /// Each file column's pose index and its unit factor (degrees to radians, or the scale).
    /// A joint's dofs are its channels reversed, since the model multiplies the last dof
    /// first (`M = R_r⋯R_1`) and BVH the first.
    fn columns(&self, scale: f64) -> Vec<(usize, f64)> {
        let mut out = Vec::with_capacity(self.channels_per_frame);
        let mut offset = 0;
        for j in &self.joints {
            let n = j.channels.len();
            for (k, c) in j.channels.iter().enumerate() {
                let factor = if c.channel().rotation_axis().is_some() { 1f64.to_radians() } else { scale };
                out.push((offset + n - 1 - k, factor));
            }
            offset += n;
        }
        out
    }

    /// The model of the hierarchy: one bone per joint and End Site, in file order.
    pub fn skeleton(&self, options: &LoadOptions) -> Result<Skeleton, SkeletonError> {
        let spec = |j: &super::BvhJoint| {
            let dofs: Vec<Channel> = j.channels.iter().rev().map(|c| c.channel()).collect();
            BoneSpec::new(j.name.clone()).with_offset(DVec3::from_array(j.offset) * options.scale).with_dofs(&dofs)
        };
        let mut builder = SkeletonBuilder::new(spec(&self.joints[0]));
        for j in &self.joints[1..] {
            builder.add(j.parent.unwrap_or(0), spec(j));
        }
        builder.build()
    }

    /// The frames in model units (radians, scaled translations), at `1 / Frame Time` fps.
    pub fn motion(&self, options: &LoadOptions) -> Motion {
        let columns = self.columns(options.scale);
        let per = self.channels_per_frame;
        let mut values = vec![0.0; self.values.len()];
        if per > 0 {
            for (src, dst) in self.values.chunks_exact(per).zip(values.chunks_exact_mut(per)) {
                for (v, &(i, factor)) in src.iter().zip(&columns) {
                    dst[i] = v * factor;
                }
            }
        }
        Motion {
            values,
            dofs_per_frame: per,
            frame_numbers: (1..=self.frames as i64).collect(),
            frame_rate: 1.0 / self.frame_time,
        }
    }

    /// This hierarchy with the frames of `motion` (model units, as [`Bvh::motion`] gives them
    /// with `options`), at the motion's frame rate.
    pub fn with_motion(&self, motion: &Motion, options: &LoadOptions) -> Self {
        let columns = self.columns(options.scale);
        let per = self.channels_per_frame;
        let mut values = vec![0.0; motion.values.len()];
        if per > 0 {
            for (src, dst) in motion.values.chunks_exact(per).zip(values.chunks_exact_mut(per)) {
                for (d, &(i, factor)) in dst.iter_mut().zip(&columns) {
                    *d = src[i] / factor;
                }
            }
        }
        Self { frames: motion.frame_count(), frame_time: 1.0 / motion.frame_rate, values, ..self.clone() }
    }
}
