//! Retargeting on an [`IkRig`](super::IkRig): a motion of another skeleton (ASF/AMC or BVH)
//! drives the rig's joints each frame, before the rig reads them, so that IK layers on top;
//! and the same motion baked into an `AnimationClip` for the rig's `AnimationPlayer`.

use super::assets::{MotionAsset, SkeletonAsset};
use super::components::SpawnedSkeleton;
use super::playback::advance;
use super::rig_joints::RigJoints;
use crate::kinematics::retarget::{
    BoneMap, Retarget, RetargetError, RetargetPose, RetargetReport, RetargetSettings, RetargetState,
};
use crate::kinematics::{Motion, Skeleton};
use bevy::animation::{AnimationClip, AnimationTargetId, animated_field, prelude::AnimatableCurve};
use bevy::math::curve::UnevenSampleAutoCurve;
use bevy::prelude::*;
use std::sync::Arc;

/// Plays a motion of another skeleton on this [`IkRig`](super::IkRig): CMU's ASF/AMC or a
/// BVH on a Mixamo, Unreal, VRM or any rig a [`BoneMap`] maps.
///
/// Each frame (in [`AcclaimIkSystems::Playback`](super::AcclaimIkSystems::Playback), before the
/// rig reads its joints) the mapped joints' `Transform`s are set as the motion poses them, as
/// an `AnimationPlayer` would; the rig's chains, body and ground then layer over it. Joints
/// the map leaves out (twist bones, fingers, a tail) are not written: they keep their rest,
/// or the rig's own clip (the mapped bones below such a joint are posed as if it were at
/// its rest, so a clip that turns a hip joint or a twist bone skews them).
#[derive(Component, Debug, Clone)]
pub struct IkRetarget {
    /// The source's skeleton (an `.asf`, or a `.bvh` file's skeleton).
    pub skeleton: Handle<SkeletonAsset>,
    /// The source's motion (an `.amc`, or `FILE.bvh#motion`).
    pub motion: Handle<MotionAsset>,
    /// Overrides of the rig's joints, for names no scheme knows.
    pub map: BoneMap,
    /// In place, foot planting, stance detection.
    pub settings: RetargetSettings,
    /// Seconds into the motion.
    pub time: f64,
    /// Playback rate (1 is real time).
    pub speed: f64,
    /// Wrap at the end; the root's ground travel carries on from lap to lap.
    pub looping: bool,
    /// Advance time.
    pub playing: bool,
    /// What the map did (an output, once the plan is built).
    pub report: Option<RetargetReport>,
    /// Why the motion cannot play on the rig, if it cannot (also logged once).
    pub problem: Option<String>,
}

impl IkRetarget {
    /// Plays `motion` of `skeleton` on the rig, looping, feet planted.
    pub fn new(skeleton: Handle<SkeletonAsset>, motion: Handle<MotionAsset>) -> Self {
        Self {
            skeleton,
            motion,
            map: BoneMap::new(),
            settings: RetargetSettings::default(),
            time: 0.0,
            speed: 1.0,
            looping: true,
            playing: true,
            report: None,
            problem: None,
        }
    }

    /// The same, with the rig's joints overridden by `map`.
    pub fn with_map(self, map: BoneMap) -> Self {
        Self { map, ..self }
    }

    /// The same, with `settings`.
    pub fn with_settings(self, settings: RetargetSettings) -> Self {
        Self { settings, ..self }
    }
}

/// What a retargeting rig keeps between frames: the plan, for the assets and the rig it was
/// built from, the stances and a pose.
#[derive(Component, Default)]
pub struct RetargetCache {
    plan: Option<Arc<Retarget>>,
    /// What the plan was made from: the source skeleton's uid, the motion (its allocation:
    /// a reload makes a new one), the rig skeleton's uid and the map.
    key: Option<(u64, usize, u64, BoneMap)>,
    state: RetargetState,
    pose: RetargetPose,
    source_pose: Vec<f64>,
    last_time: Option<f64>,
}

impl RetargetCache {
    /// The plan in use, once built.
    pub fn plan(&self) -> Option<&Retarget> {
        self.plan.as_deref()
    }

    /// The last pose retargeted (with which feet were planted).
    pub fn pose(&self) -> &RetargetPose {
        &self.pose
    }
}

/// The plan from `source` to the rig `target`, its floor from `motion`.
fn plan(source: &Skeleton, motion: &Motion, target: &Skeleton, map: &BoneMap) -> Result<Retarget, RetargetError> {
    Ok(Retarget::new(source, &BoneMap::new(), target, map)?.with_motion_floor(motion))
}

/// The source pose at `time`: the motion sampled, its root's ground travel carried on over
/// the laps a looping motion has run.
fn sample(source: &Skeleton, motion: &Motion, time: f64, looping: bool, out: &mut Vec<f64>) {
    let frame = motion.frame_at(time, looping);
    out.resize(motion.dofs_per_frame, 0.0);
    motion.sample(source, frame, out);
    let last = motion.frame_count() - 1;
    let laps = if looping && last > 0 { ((time * motion.frame_rate - frame) / last as f64).round() } else { 0.0 };
    let root = &source.bones()[0];
    for (k, c) in root.dofs.iter().enumerate() {
        if matches!(c.translation_axis(), Some(0 | 2)) {
            let i = root.dof_offset + k;
            out[i] += laps * (motion.frame(last)[i] - motion.frame(0)[i]);
        }
    }
}

/// Plays each [`IkRetarget`]: builds its plan when its assets or its rig change, advances
/// its time, and writes the mapped joints' `Transform`s.
#[allow(clippy::type_complexity)] // a Bevy system's parameters
pub(crate) fn retarget_rigs(
    mut commands: Commands,
    time: Res<Time>,
    skeletons: Res<Assets<SkeletonAsset>>,
    motions: Res<Assets<MotionAsset>>,
    mut rigs: Query<(Entity, &mut IkRetarget, Option<&mut RetargetCache>, &RigJoints, &SpawnedSkeleton)>,
    mut joints: Query<&mut Transform>,
) {
    let dt = time.delta_secs_f64();
    for (entity, mut retarget, cache, rig, spawned) in &mut rigs {
        let Some(mut cache) = cache else {
            commands.entity(entity).insert(RetargetCache::default());
            continue;
        };
        let (Some(source), Some(motion)) = (skeletons.get(&retarget.skeleton), motions.get(&retarget.motion)) else {
            continue;
        };
        let (source, motion) = (&source.skeleton, &motion.motion);
        // (Asset ids outlive a reload: the skeleton's uid and the motion's allocation do not.)
        let ids = (source.uid(), Arc::as_ptr(motion) as usize, spawned.skeleton.uid());
        // (The map is cloned only when the plan is made again, not each frame.)
        let same = cache.key.as_ref().is_some_and(|(s, m, u, map)| (*s, *m, *u) == ids && *map == retarget.map);
        if !same {
            cache.key = Some((ids.0, ids.1, ids.2, retarget.map.clone()));
            cache.state.reset();
            cache.last_time = None;
            let built = if motion.dofs_per_frame != source.dof_count() || motion.frame_count() == 0 {
                Err("the motion does not fit the skeleton, or has no frame".to_string())
            } else {
                plan(source, motion, &spawned.skeleton, &retarget.map).map_err(|e| e.to_string())
            };
            match built {
                Ok(p) => {
                    retarget.report = Some(p.report().clone());
                    retarget.problem = None;
                    cache.plan = Some(Arc::new(p));
                }
                Err(why) => {
                    warn!("retarget on {entity}: {why}");
                    retarget.problem = Some(why);
                    retarget.report = None;
                    cache.plan = None;
                }
            }
        }
        let Some(plan) = cache.plan.clone() else { continue };
        let (playing, speed, looping) = (retarget.playing, retarget.speed, retarget.looping);
        let before = retarget.time;
        advance(&mut retarget.time, playing, speed, looping, motion.duration(), dt);
        let now = retarget.time;
        let step = step_of(cache.last_time, before, now);
        let jumped = step.is_none();
        let step = step.unwrap_or(0.0);
        if jumped {
            cache.state.reset();
        }
        cache.last_time = Some(now);
        let cache = &mut *cache;
        sample(source, motion, now, retarget.looping, &mut cache.source_pose);
        if plan.retarget(&cache.source_pose, step, &retarget.settings, &mut cache.state, &mut cache.pose).is_err() {
            continue;
        }
        write_joints(&plan, rig, &cache.pose, &mut joints);
    }
}

/// The motion time a frame steps over, from the last frame's time `last` (if any) to `now`,
/// `before` the time before this frame's advance; `None` for a seek (the time moved between
/// frames, more than a quarter second off where the last frame left it, or is not a
/// number). Played at any speed, either way, or held (paused, or at a clip's end), it is
/// the time that went by.
fn step_of(last: Option<f64>, before: f64, now: f64) -> Option<f64> {
    let Some(t) = last else { return Some(0.0) };
    let sought = (before - t).abs().partial_cmp(&0.25).is_none_or(|o| o.is_gt());
    (!sought).then(|| (now - t).abs())
}

/// Writes the mapped joints' rotations (and the hips' translation) of `pose` into their
/// `Transform`s.
fn write_joints(plan: &Retarget, rig: &RigJoints, pose: &RetargetPose, joints: &mut Query<&mut Transform>) {
    let hips = plan.humanoids()[1].hips;
    for (bone, joint) in rig.joints.iter().enumerate().skip(1) {
        if plan.followed(bone).is_none() {
            continue;
        }
        let Ok(mut t) = joints.get_mut(joint.entity) else { continue };
        let rotation = pose.local[bone].as_quat().normalize();
        if rotation.is_finite() && t.rotation != rotation {
            t.rotation = rotation;
        }
        if bone == hips {
            let at = (pose.hips_offset / joint.scale_above).as_vec3();
            if at.is_finite() && t.translation != at {
                t.translation = at;
            }
        }
    }
}

/// Bakes `motion` of `source`, retargeted onto the rig, into an `AnimationClip` for the
/// rig's `AnimationPlayer`: a rotation curve for each mapped joint and a translation curve
/// for the hips, one key a source frame (feet planted as `settings` say). `targets` gives
/// each joint's animation target (the `AnimationTargetId` the glTF loader put on it, or one
/// made from its names); joints without one are left out. An error where the plan cannot
/// be built (it says why).
pub fn bake_retarget_clip(
    source: &Skeleton,
    motion: &Motion,
    rig: &RigJoints,
    rig_skeleton: &Skeleton,
    map: &BoneMap,
    settings: &RetargetSettings,
    targets: impl Fn(Entity) -> Option<AnimationTargetId>,
) -> Result<AnimationClip, RetargetError> {
    let plan = plan(source, motion, rig_skeleton, map)?;
    let (mut state, mut pose) = (RetargetState::default(), RetargetPose::default());
    let joints: Vec<(usize, Entity, f64)> = rig
        .joints
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(b, _)| plan.followed(*b).is_some())
        .map(|(b, j)| (b, j.entity, j.scale_above))
        .collect();
    let mut rotations = vec![Vec::new(); joints.len()];
    let mut hips = Vec::new();
    let dt = 1.0 / motion.frame_rate;
    for f in 0..motion.frame_count() {
        plan.retarget(motion.frame(f), if f == 0 { 0.0 } else { dt }, settings, &mut state, &mut pose)?;
        for (k, &(b, _, scale)) in joints.iter().enumerate() {
            rotations[k].push(pose.local[b].as_quat().normalize());
            if b == plan.humanoids()[1].hips {
                hips.push((pose.hips_offset / scale).as_vec3());
            }
        }
    }
    let times: Vec<f32> = (0..motion.frame_count()).map(|f| (f as f64 * dt) as f32).collect();
    let mut clip = AnimationClip::default();
    for (k, &(b, entity, _)) in joints.iter().enumerate() {
        let Some(id) = targets(entity) else { continue };
        let keys = times.iter().copied().zip(rotations[k].iter().copied());
        if let Ok(curve) = UnevenSampleAutoCurve::new(keys) {
            clip.add_curve_to_target(id, AnimatableCurve::new(animated_field!(Transform::rotation), curve));
        }
        if b == plan.humanoids()[1].hips
            && let Ok(curve) = UnevenSampleAutoCurve::new(times.iter().copied().zip(hips.iter().copied()))
        {
            clip.add_curve_to_target(id, AnimatableCurve::new(animated_field!(Transform::translation), curve));
        }
    }
    clip.set_duration(times.last().copied().unwrap_or(0.0));
    Ok(clip)
}

#[cfg(test)]
mod tests {
    use super::step_of;

    /// A seek is the time moved between frames; playing fast, backwards, held at a clip's
    /// end or paused is a step.
    #[test]
    fn a_seek_is_the_time_moved_between_frames_not_a_fast_player() {
        // Speed 4 at 15 fps: 0.27 s a frame.
        let fast = 1.0 + 4.0 / 15.0;
        assert_eq!(step_of(Some(1.0), 1.0, fast), Some(fast - 1.0));
        assert_eq!(step_of(Some(2.0), 2.0, 1.5), Some(0.5));
        // Held at the end (or paused): nothing went by, nothing forgotten.
        assert_eq!(step_of(Some(3.0), 3.0, 3.0), Some(0.0));
        // Set between frames: a seek, whatever the player then ran.
        assert_eq!(step_of(Some(3.0), 0.0, 0.02), None);
        assert_eq!(step_of(Some(3.0), f64::NAN, 0.0), None);
        assert_eq!(step_of(None, 5.0, 5.1), Some(0.0));
    }
}
