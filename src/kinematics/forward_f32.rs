//! Forward kinematics in `f32` SIMD lanes (glam's `Mat3A`, `Vec3A`), for showing a pose:
//! the same steps as [`forward_kinematics`](super::forward_kinematics), each bone's
//! constants read from its skeleton's plan. The `f64` pass stays for solving and checks.

use super::TrigCache;
use super::channel::Channel;
use super::rotation::axis_turned;
use super::skeleton::Skeleton;
use glam::{Mat3A, Vec3A};

/// World placement of one bone in `f32` lanes: [`BoneWorld`](super::BoneWorld)'s fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoneWorldF32 {
    /// Rotation `W` of the bone's local frame.
    pub rotation: Mat3A,
    /// The joint.
    pub start: Vec3A,
    /// The tip.
    pub end: Vec3A,
}

impl Default for BoneWorldF32 {
    fn default() -> Self {
        Self { rotation: Mat3A::IDENTITY, start: Vec3A::ZERO, end: Vec3A::ZERO }
    }
}

/// [`forward_kinematics_cached`](super::forward_kinematics_cached) in `f32` lanes: each
/// sine and cosine from `cache` while its dof's value is unchanged (computed in `f64`, then
/// rounded), the products in `f32`: within about 1e-6 m of the `f64` pass for a human
/// skeleton near the origin, the error growing with the distance from it (about 1e-7 of
/// it per level of the tree).
pub fn forward_kinematics_f32(skeleton: &Skeleton, pose: &[f64], cache: &mut TrigCache, out: &mut Vec<BoneWorldF32>) {
    cache.fit(pose.len());
    let bones = skeleton.bones();
    let constants = skeleton.fk_plan().f32_bones();
    out.resize(bones.len(), BoneWorldF32::default());
    for &i in skeleton.order() {
        let (bone, c) = (&bones[i], &constants[i]);
        let values = &pose[bone.dof_offset..bone.dof_offset + bone.dofs.len()];
        let (mut t, mut dl) = (Vec3A::ZERO, 0.0f32);
        if c.moves {
            for (ch, &v) in bone.dofs.iter().zip(values) {
                match ch {
                    Channel::Tx | Channel::Ty | Channel::Tz => t[*ch as usize] += v as f32,
                    Channel::L => dl += v as f32,
                    _ => {}
                }
            }
        }
        let (frame, start) = match bone.parent {
            None => (c.axis.unwrap_or(Mat3A::IDENTITY), c.offset + t),
            Some(p) => {
                let parent = &out[p];
                let frame = c.axis.map_or(parent.rotation, |a| parent.rotation * a);
                let start = parent.end + parent.rotation * c.offset;
                (frame, if c.moves { start + frame * t } else { start })
            }
        };
        let mut rotation = frame;
        for (k, (ch, &v)) in bone.dofs.iter().zip(values).enumerate().rev() {
            if let Some(a) = ch.rotation_axis() {
                let (s, co) = cache.sin_cos(bone.dof_offset + k, v);
                rotation = mul_axis_rotation(rotation, a, s as f32, co as f32);
            }
        }
        if let Some(post) = c.post {
            rotation *= post;
        }
        let reach = c.length + dl;
        let end = if reach != 0.0 { start + rotation * (c.direction * reach) } else { start };
        out[i] = BoneWorldF32 { rotation, start, end };
    }
}

/// `m·R_axis(θ)` from `θ`'s sine and cosine (`f32`
/// [`mul_axis_rotation`](super::rotation::mul_axis_rotation)).
#[inline(always)]
fn mul_axis_rotation(m: Mat3A, axis: usize, s: f32, c: f32) -> Mat3A {
    axis_turned!(Mat3A, m, axis, s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::test_support::{Lcg, mannequin_idle};

    /// Random poses of the mannequin: every bone within 2e-6 m and 2e-6 of the `f64` pass.
    #[test]
    fn the_f32_pass_matches_the_f64_one() {
        let (s, idle) = mannequin_idle();
        let (mut rng, mut cache, mut lanes, mut world) = (Lcg(3), TrigCache::near(), Vec::new(), Vec::new());
        let chain = crate::kinematics::ik::Chain::from_names(&s, "lowerback", "rfingers").unwrap();
        for _ in 0..50 {
            let mut pose = rng.chain_pose(&s, &chain, &idle);
            // The root moved and turned too.
            for v in &mut pose[..6] {
                *v += 0.3;
            }
            forward_kinematics(&s, &pose, &mut world);
            forward_kinematics_f32(&s, &pose, &mut cache, &mut lanes);
            for (b, (w, l)) in world.iter().zip(&lanes).enumerate() {
                let near = |a: glam::DVec3, b: Vec3A| (a - b.as_dvec3()).length() <= 2e-6;
                assert!(near(w.start, l.start) && near(w.end, l.end), "bone {b}: {w:?} {l:?}");
                let off = (w.rotation - l.rotation.as_dmat3()).abs().to_cols_array();
                assert!(off.iter().all(|&d| d <= 2e-6), "bone {b}: {off:?}");
            }
        }
    }
}
