//! BVH data into the kinematics model, and back.

use super::Bvh;
use crate::kinematics::{BoneSpec, Channel, LoadOptions, Motion, Skeleton, SkeletonBuilder, SkeletonError};
use glam::DVec3;

/// How one file column stands to its pose dof: a dof is `(value − rest)·factor`.
#[derive(Debug, Clone, Copy)]
struct Column {
    /// The dof's index in a frame of the pose.
    dof: usize,
    /// Degrees to radians, or the scale.
    factor: f64,
    /// The rest value in file units (a position channel's `OFFSET`, which the model's bone
    /// offset already holds).
    rest: f64,
}

impl Column {
    fn to_model(self, value: f64) -> f64 {
        (value - self.rest) * self.factor
    }

    fn to_file(self, dof: f64) -> f64 {
        dof / self.factor + self.rest
    }
}

impl Bvh {
    /// The column map, walked over `len` values (whole frames of `channels_per_frame`): `f`
    /// gets each value's index in file order, its index in pose order and its [`Column`].
    /// [`motion_from_bvh`] reads it one way and [`Bvh::with_motion`] the other. A joint's
    /// dofs are its channels reversed, since the model multiplies the last dof first
    /// (`M = R_r⋯R_1`) and BVH the first.
    fn walk_columns(&self, scale: f64, len: usize, mut f: impl FnMut(usize, usize, Column)) {
        let per = self.channels_per_frame;
        let mut columns = Vec::with_capacity(per);
        let mut offset = 0;
        for j in &self.joints {
            let n = j.channels.len();
            for (k, c) in j.channels.iter().enumerate() {
                let (factor, rest) = match c.channel().translation_axis() {
                    Some(axis) => (scale, j.offset[axis]),
                    None => (1f64.to_radians(), 0.0),
                };
                columns.push(Column { dof: offset + n - 1 - k, factor, rest });
            }
            offset += n;
        }
        if per == 0 {
            return;
        }
        for start in (0..len / per).map(|frame| frame * per) {
            for (k, c) in columns.iter().enumerate().take(per) {
                f(start + k, start + c.dof, *c);
            }
        }
    }

    /// This hierarchy with the frames of `motion` (model units, as [`motion_from_bvh`] gives them
    /// with `options`), at the motion's frame rate.
    pub fn with_motion(&self, motion: &Motion, options: &LoadOptions) -> Self {
        let mut values = vec![0.0; motion.values.len()];
        self.walk_columns(options.scale, values.len(), |file, dof, c| values[file] = c.to_file(motion.values[dof]));
        Self { frames: motion.frame_count(), frame_time: 1.0 / motion.frame_rate, values, ..self.clone() }
    }
}

/// Why a model cannot be written as BVH.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot write BVH: {0}")]
pub struct ExportError(pub String);

impl Bvh {
    /// A BVH whose FK equals the model's: one joint per bone, depth first from the root,
    /// at the bone's start, with an End Site at the tip of each leaf with a length. Each
    /// joint turns by `Zrotation Xrotation Yrotation` (its rotation relative to its
    /// parent, `C·M·Cᵀ·R`, turned into those angles per frame); the root and any bone that
    /// translates (or whose parent changes length) get position channels too. Values are in
    /// degrees and model units, at the motion's frame rate.
    pub fn from_model(skeleton: &Skeleton, motion: &Motion) -> Result<Self, ExportError> {
        use super::{BvhChannel as C, BvhJoint};
        let bones = skeleton.bones();
        if motion.dofs_per_frame != skeleton.dof_count() {
            return Err(ExportError("the motion does not belong to the skeleton".into()));
        }
        if let Some(b) = bones.iter().find(|b| b.children.is_empty() && b.dofs.contains(&Channel::L)) {
            return Err(ExportError(format!("the leaf `{}` changes length (`l`), which BVH cannot say", b.name)));
        }
        // Depth-first order, and each bone's joint.
        let mut order = Vec::with_capacity(bones.len());
        let mut stack = vec![0usize];
        while let Some(b) = stack.pop() {
            order.push(b);
            stack.extend(bones[b].children.iter().rev());
        }
        let rotates = |b: usize| bones[b].dofs.iter().any(|c| c.rotation_axis().is_some());
        let translates = |b: usize| {
            bones[b].parent.is_none()
                || bones[b].dofs.iter().any(|c| c.translation_axis().is_some())
                || bones[b].parent.is_some_and(|p| bones[p].dofs.contains(&Channel::L))
        };
        let mut joints: Vec<BvhJoint> = Vec::new();
        // (joint index, bone, whether it is the bone's End Site)
        let mut rows: Vec<(usize, bool)> = Vec::new();
        let mut joint_of = vec![usize::MAX; bones.len()];
        for &b in &order {
            let bone = &bones[b];
            let offset = match bone.parent {
                None => bone.offset,
                Some(p) => bones[p].direction * bones[p].length + bone.offset,
            };
            let mut channels = Vec::new();
            if translates(b) {
                channels.extend([C::Xposition, C::Yposition, C::Zposition]);
            }
            if rotates(b) || bone.parent.is_none() {
                channels.extend([C::Zrotation, C::Xrotation, C::Yrotation]);
            }
            joint_of[b] = joints.len();
            let parent = bone.parent.map(|p| joint_of[p]);
            joints.push(BvhJoint {
                name: bone.name.clone(),
                parent,
                offset: offset.to_array(),
                channels,
                end_site: false,
                line: 0,
            });
            rows.push((b, false));
            if bone.children.is_empty() && bone.length != 0.0 && bone.direction != DVec3::ZERO {
                let tip = bone.direction * bone.length;
                let name = format!("{}_end", bone.name);
                joints.push(BvhJoint {
                    name,
                    parent: Some(joint_of[b]),
                    offset: tip.to_array(),
                    channels: Vec::new(),
                    end_site: true,
                    line: 0,
                });
                rows.push((b, true));
            }
        }
        let mut names = std::collections::HashSet::new();
        if let Some(j) = joints.iter().find(|j| !names.insert(j.name.as_str())) {
            return Err(ExportError(format!("two joints would be called `{}`", j.name)));
        }
        let per: usize = joints.iter().map(|j| j.channels.len()).sum();
        let zxy = crate::kinematics::AxisOrder([1, 0, 2]);
        let mut values = Vec::with_capacity(per * motion.frame_count());
        let mut world = Vec::new();
        for f in 0..motion.frame_count() {
            crate::kinematics::forward_kinematics(skeleton, motion.frame(f), &mut world);
            for (j, &(b, end)) in joints.iter().zip(&rows) {
                if end {
                    continue;
                }
                let w = &world[b];
                // A position channel holds the whole local translation, the OFFSET with it.
                let (rotation, t) = match bones[b].parent {
                    None => (w.rotation, w.start),
                    Some(p) => {
                        let inv = world[p].rotation.transpose();
                        (inv * w.rotation, inv * (w.start - world[p].start))
                    }
                };
                // Rz(a)·Rx(b)·Ry(c): Y applied first, then X, then Z.
                let [ay, ax, az] = crate::kinematics::euler_angles(zxy, rotation);
                for c in &j.channels {
                    values.push(match c {
                        C::Xposition | C::Yposition | C::Zposition => t[*c as usize],
                        _ => [ax, ay, az][*c as usize - 3].to_degrees(),
                    });
                }
            }
        }
        Ok(Self {
            joints,
            frame_time: 1.0 / motion.frame_rate,
            frames: motion.frame_count(),
            channels_per_frame: per,
            values,
        })
    }
}

/// The model of a BVH hierarchy (as [`skeleton_from_asf`](crate::acclaim::skeleton_from_asf)
/// does for an ASF): one bone per joint and End Site, in file order.
pub fn skeleton_from_bvh(bvh: &Bvh, options: &LoadOptions) -> Result<Skeleton, SkeletonError> {
    let spec = |j: &super::BvhJoint| {
        let dofs: Vec<Channel> = j.channels.iter().rev().map(|c| c.channel()).collect();
        BoneSpec::new(j.name.clone()).with_offset(DVec3::from_array(j.offset) * options.scale).with_dofs(&dofs)
    };
    let mut builder = SkeletonBuilder::new(spec(&bvh.joints[0]));
    for j in &bvh.joints[1..] {
        builder.add(j.parent.unwrap_or(0), spec(j));
    }
    builder.build()
}

/// A BVH file's frames in model units (radians, scaled translations), at `1 / Frame Time` fps.
pub fn motion_from_bvh(bvh: &Bvh, options: &LoadOptions) -> Motion {
    let mut values = vec![0.0; bvh.values.len()];
    bvh.walk_columns(options.scale, values.len(), |file, dof, c| values[dof] = c.to_model(bvh.values[file]));
    let per = bvh.channels_per_frame;
    Motion {
        values,
        dofs_per_frame: per,
        frame_numbers: (1..=bvh.frames as i64).collect(),
        frame_rate: 1.0 / bvh.frame_time,
    }
}
