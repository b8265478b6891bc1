//! ASF and AMC data into the kinematics model.

use super::{Amc, Asf};
use crate::kinematics::{BoneSpec, Limit, LoadOptions, Motion, Skeleton, SkeletonBuilder, SkeletonError, euler};
use glam::DVec3;

/// Builds the model of a parsed ASF (as [`skeleton_from_bvh`](crate::bvh::skeleton_from_bvh)
/// and `gltf_rig::skeleton_from_gltf` do for theirs): bone indices are the file's (0 is the
/// root, then `:bonedata` order), each bone's `axis` is its `C`, and the root's is its
/// `orientation`. Fails only if a length, the root's position or a limit, scaled by
/// `options.scale`, is not finite, or a length or the position is beyond
/// [`COORDINATE_LIMIT`](crate::kinematics::COORDINATE_LIMIT).
pub fn skeleton_from_asf(asf: &Asf, options: &LoadOptions) -> Result<Skeleton, SkeletonError> {
    let angle = asf.units.angle.to_radians();
    let scale = options.scale;
    let limits = |dofs: &[crate::kinematics::Channel], raw: &[(f64, f64)]| -> Vec<Limit> {
        (0..dofs.len())
            .map(|k| match raw.get(k) {
                None => Limit::FREE,
                Some(&(lo, hi)) => {
                    let f = if dofs[k].rotation_axis().is_some() { angle } else { scale };
                    // A reversed pair is read as the same range.
                    Limit::between(lo * f, hi * f)
                }
            })
            .collect()
    };
    let o = euler(asf.root.axis, asf.root.orientation.map(|a| a * angle));
    let root = BoneSpec::new(asf.bone_name(0))
        .with_offset(DVec3::from_array(asf.root.position) * scale)
        .with_axis(o)
        .with_rest(o)
        .with_dofs(asf.channels(0));
    let mut builder = SkeletonBuilder::new(root);
    if let Some(name) = &asf.name {
        builder = builder.named(name.clone());
    }
    for (i, b) in asf.bones.iter().enumerate() {
        let parent = asf.parents[i + 1].unwrap_or(0);
        let spec = BoneSpec::new(b.name.clone())
            .with_direction(DVec3::from_array(b.direction), b.length * scale)
            .with_axis(euler(b.axis_order, b.axis.map(|a| a * angle)))
            .with_dofs(&b.dofs);
        let spec = BoneSpec { limits: limits(&b.dofs, &b.limits), ..spec };
        builder.add(parent, spec);
    }
    builder.build()
}

/// Converts parsed AMC values into model units for `skeleton` (the AMC counterpart of
/// [`motion_from_bvh`](crate::bvh::motion_from_bvh)).
///
/// `amc` must have been parsed against the ASF that built `skeleton`.
pub fn motion_from_amc(amc: &Amc, skeleton: &Skeleton, options: &LoadOptions) -> Motion {
    let angle = amc.angle.to_radians();
    let factors: Vec<f64> = skeleton
        .bones()
        .iter()
        .flat_map(|b| b.dofs.iter())
        .map(|c| if c.rotation_axis().is_some() { angle } else { options.scale })
        .collect();
    debug_assert_eq!(factors.len(), amc.channels_per_frame);
    let per = factors.len();
    let values = if per == 0 {
        Vec::new()
    } else {
        amc.values.chunks_exact(per).flat_map(|f| f.iter().zip(&factors).map(|(v, k)| v * k)).collect()
    };
    Motion { values, dofs_per_frame: per, frame_numbers: amc.frame_numbers.clone(), frame_rate: options.frame_rate }
}
