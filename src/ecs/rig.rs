//! IK on entity hierarchies: a spawned glTF scene, or any tree of entities with `Name`s.
//!
//! The rig is a [`Skeleton`] built from the hierarchy: every descendant with a `Transform`
//! is a joint. Each frame the joints' `Transform`s (as Bevy's animation left them) are read
//! into the pose, the chains solve as for any character, and the chain joints' rotations
//! are written back before transform propagation.

use super::components::{ChainCache, CharacterPose, IkChainStatus, IkChains, SpawnedSkeleton};
use super::systems::invalidate_chains_now;
use crate::kinematics::{BoneSpec, Channel, ConeLimit, Skeleton, SkeletonBuilder};
use bevy::math::{DMat3, DQuat, EulerRot};
use bevy::prelude::*;
use std::sync::Arc;

/// IK on a hierarchy of entities: put it on the root of a spawned glTF scene (the
/// `SceneRoot` entity) or of any tree of entities with `Name` and `Transform`, with
/// [`IkChains`](super::IkChains) naming joints (or see [`IkChain::between`](super::IkChain::between)).
///
/// The rig builds once the descendants exist, and rebuilds when a joint is despawned,
/// renamed or re-parented, a joint with children is rescaled, or a child is added. Each
/// joint is a ball joint about its rest: its `Transform` when the rig first sees it (kept
/// across rebuilds). Joint translations may animate; the chains turn the rotations only.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
#[require(Transform, CharacterPose, super::CharacterWorld, IkChains, IkChainStatus)]
pub struct IkRig {
    /// Joints in the built rig (0 until it is built).
    pub joint_count: usize,
    /// Why the hierarchy could not be built into a rig, if it could not (also logged once).
    pub problem: Option<String>,
    /// Swing-twist limits of named joints (the twist axis in the joint's rest frame),
    /// applied when the rig builds; a change rebuilds it.
    #[reflect(ignore)]
    pub cones: Vec<(String, ConeLimit)>,
}

impl IkRig {
    /// The rig with joint `joint` held in `cone`.
    pub fn with_cone(mut self, joint: impl Into<String>, cone: ConeLimit) -> Self {
        self.cones.push((joint.into(), cone));
        self
    }
}

/// The joints of a built [`IkRig`], by bone index (bone 0 is the rig entity itself).
#[derive(Component, Debug, Clone)]
pub struct RigJoints {
    joints: Vec<RigJoint>,
    /// The cones it was built with.
    cones: Vec<(String, ConeLimit)>,
}

/// One joint as the rig was built from it.
#[derive(Debug, Clone)]
struct RigJoint {
    entity: Entity,
    parent: Option<Entity>,
    name: String,
    /// Its `Name` then (the bone name may carry a `#k` suffix to be unique).
    source: Option<String>,
    /// The `Transform` at build time: its rotation is the rest, its translation the offset.
    rest: Transform,
    /// Product of the ancestors' (uniform) scales below the rig entity.
    scale_above: f64,
    children: usize,
}

impl RigJoints {
    /// The joint entity of each bone (bone 0 is the rig entity).
    pub fn entities(&self) -> impl Iterator<Item = Entity> + '_ {
        self.joints.iter().map(|j| j.entity)
    }

    /// The bone name of joint `entity`, as chains name it.
    pub fn name_of(&self, entity: Entity) -> Option<&str> {
        self.joints.iter().find(|j| j.entity == entity).map(|j| j.name.as_str())
    }
}

/// Why a built rig no longer matches its hierarchy.
fn stale(rig: &RigJoints, spec: &IkRig, joints: &JointQuery, children: &Query<Ref<Children>>) -> Option<String> {
    if rig.cones != spec.cones {
        return Some("its cone limits changed".into());
    }
    for (i, j) in rig.joints.iter().enumerate() {
        let kids = children.get(j.entity).ok();
        if kids.as_ref().map_or(0, |c| c.len()) != j.children || kids.is_some_and(|c| c.is_changed() && !c.is_added()) {
            return Some(format!("the children of `{}` changed", j.name));
        }
        if i == 0 {
            continue;
        }
        let Ok((transform, name, parent)) = joints.get(j.entity) else {
            return Some(format!("joint `{}` was despawned (or lost its Transform)", j.name));
        };
        if parent.map(|p| p.parent()) != j.parent {
            return Some(format!("joint `{}` was re-parented", j.name));
        }
        if name.map(|n| n.as_str()) != j.source.as_deref() {
            return Some(format!("joint `{}` was renamed", j.name));
        }
        let rescaled = (transform.scale - j.rest.scale).abs().max_element() > 1e-6 * j.rest.scale.abs().max_element();
        if rescaled && j.children > 0 {
            return Some(format!("joint `{}` was rescaled", j.name));
        }
    }
    None
}

type JointQuery<'w, 's> = Query<'w, 's, (&'static Transform, Option<&'static Name>, Option<&'static ChildOf>)>;

/// Why a hierarchy cannot be a rig.
fn build(
    root: Entity,
    previous: Option<&RigJoints>,
    cones: &[(String, ConeLimit)],
    joints: &JointQuery,
    children: &Query<Ref<Children>>,
) -> Result<(Skeleton, RigJoints), String> {
    let count = |e: Entity| children.get(e).map_or(0, |c| c.len());
    let mut rig = vec![RigJoint {
        entity: root,
        parent: None,
        name: "(rig)".into(),
        source: None,
        rest: Transform::IDENTITY,
        scale_above: 1.0,
        children: count(root),
    }];
    let mut builder = SkeletonBuilder::new(BoneSpec::new("(rig)"));
    let mut names = std::collections::HashSet::from(["(rig)".to_string()]);
    // Depth first, carrying each parent's bone and accumulated scale.
    let mut stack = vec![(root, 0usize, 1.0f64)];
    while let Some((entity, bone, scale)) = stack.pop() {
        let Ok(kids) = children.get(entity) else { continue };
        for child in kids.iter().rev() {
            let Ok((t, name, _)) = joints.get(child) else { continue };
            let mut label = name.map_or_else(|| format!("{child}"), |n| n.as_str().to_string());
            if !names.insert(label.clone()) {
                label = format!("{label}#{}", rig.len());
                names.insert(label.clone());
            }
            // A joint seen before keeps its rest (so cones and poses keep their frame).
            let t = &previous
                .and_then(|p| p.joints.iter().find(|j| j.entity == child))
                .map_or(*t, |j| Transform { scale: t.scale, ..j.rest });
            let s = t.scale;
            let uniform = s.x > 0.0 && s.is_finite() && (s - Vec3::splat(s.x)).abs().max_element() <= 1e-6 * s.x;
            // (A leaf's scale places nothing: any is fine.)
            if !uniform && count(child) > 0 {
                return Err(format!("joint `{label}`: scale {s} is not uniform and positive (not supported)"));
            }
            if !t.translation.is_finite() || !t.rotation.is_finite() {
                return Err(format!("joint `{label}`: its transform is not finite"));
            }
            let rest = DMat3::from_quat(t.rotation.as_dquat().normalize());
            let mut spec =
                BoneSpec::ball(label.clone(), t.translation.as_dvec3() * scale, rest).with_dofs(&TRANSLATED_BALL);
            if let Some((_, cone)) = cones.iter().find(|(j, _)| *j == label) {
                spec = spec.with_cone(*cone);
            }
            let index = builder.add(bone, spec);
            debug_assert_eq!(index, rig.len());
            rig.push(RigJoint {
                entity: child,
                parent: Some(entity),
                name: label,
                source: name.map(|n| n.as_str().to_string()),
                rest: *t,
                scale_above: scale,
                children: count(child),
            });
            stack.push((child, index, scale * s.x as f64));
        }
    }
    if let Some((joint, _)) = cones.iter().find(|(j, _)| !names.contains(j)) {
        return Err(format!("a cone limit names `{joint}`, which is not a joint of the rig"));
    }
    let skeleton = builder.build().map_err(|e| e.to_string())?;
    Ok((skeleton, RigJoints { joints: rig, cones: cones.to_vec() }))
}

/// A rig joint's dofs: its translation from the rest (so animated translations place the
/// joint), then the ball joint's rotations about the rest frame.
const TRANSLATED_BALL: [Channel; 6] = [Channel::Tx, Channel::Ty, Channel::Tz, Channel::Rx, Channel::Ry, Channel::Rz];

/// Builds each rig once its hierarchy exists, and rebuilds it when the hierarchy changes.
#[allow(clippy::type_complexity)] // a Bevy system's parameters
pub(crate) fn build_rigs(
    mut commands: Commands,
    mut rigs: Query<(
        Entity,
        &mut IkRig,
        Option<&mut RigJoints>,
        Option<&mut SpawnedSkeleton>,
        &mut CharacterPose,
        &IkChains,
        &mut IkChainStatus,
        &mut ChainCache,
    )>,
    joints: JointQuery,
    children: Query<Ref<Children>>,
) {
    for (entity, mut rig, built, spawned, mut pose, chains, mut status, mut cache) in &mut rigs {
        let why = match (&built, &spawned) {
            (None, _) => None,
            (Some(built), Some(_)) => match stale(built, &rig, &joints, &children) {
                Some(why) => Some(why),
                None => continue,
            },
            // The last build failed: try again (the joints' rests are kept).
            (Some(_), None) => None,
        };
        if children.get(entity).map_or(0, |c| c.len()) == 0 && built.is_none() {
            continue; // The scene has not spawned yet.
        }
        match build(entity, built.as_deref(), &rig.cones, &joints, &children) {
            Ok((skeleton, joints)) => {
                if let Some(why) = why {
                    info!("rig {entity}: {why}; rebuilt from the hierarchy");
                }
                rig.joint_count = joints.joints.len() - 1;
                rig.problem = None;
                let skeleton = Arc::new(skeleton);
                pose.animated = vec![0.0; skeleton.dof_count()];
                pose.values = pose.animated.clone();
                match (built, spawned) {
                    (Some(mut b), Some(mut s)) => {
                        *b = joints;
                        s.skeleton = skeleton;
                    }
                    _ => {
                        let spawned = SpawnedSkeleton { skeleton, bones: Vec::new(), asset: AssetId::default() };
                        commands.entity(entity).insert((joints, spawned));
                    }
                }
            }
            Err(problem) => {
                if rig.problem.as_ref() != Some(&problem) {
                    warn!("rig {entity}: {problem}");
                    rig.problem = Some(problem);
                }
                if spawned.is_some() {
                    // No solve until it builds; the chains say why.
                    commands.entity(entity).remove::<SpawnedSkeleton>();
                    let why =
                        crate::kinematics::ik::IkError::BadProblem("the rig could not be built (see IkRig::problem)");
                    invalidate_chains_now(&mut commands, entity, chains.0.len(), &why, &mut status, &mut cache);
                }
                if rig.joint_count != 0 {
                    rig.joint_count = 0;
                }
            }
        }
    }
}

/// Reads each rig joint's `Transform` into the animated pose.
pub(crate) fn read_rigs(mut rigs: Query<(&RigJoints, &SpawnedSkeleton, &mut CharacterPose)>, joints: JointQuery) {
    rigs.par_iter_mut().for_each(|(rig, spawned, mut pose)| {
        let skeleton = &spawned.skeleton;
        pose.animated.resize(skeleton.dof_count(), 0.0);
        for (joint, bone) in rig.joints.iter().zip(skeleton.bones()).skip(1) {
            let Ok((t, _, _)) = joints.get(joint.entity) else { continue };
            let rest = joint.rest.rotation.as_dquat().normalize();
            let local = rest.inverse() * t.rotation.as_dquat().normalize();
            // The angle triple nearest last frame's, so the animation's dofs do not jump.
            let values = &pose.animated[bone.dof_offset + 3..bone.dof_offset + 6];
            let [x, y, z] = crate::kinematics::euler_zyx_near(local, [values[0], values[1], values[2]]);
            let moved = rest.inverse() * (t.translation - joint.rest.translation).as_dvec3() * joint.scale_above;
            let values = &mut pose.animated[bone.dof_offset..bone.dof_offset + 6];
            values.copy_from_slice(&[moved.x, moved.y, moved.z, x, y, z]);
        }
    });
}

/// Writes the rotation of every rig joint the chains moved into its `Transform`.
pub(crate) fn write_rigs(
    rigs: Query<(&RigJoints, &SpawnedSkeleton, &CharacterPose)>,
    mut joints: Query<&mut Transform>,
) {
    for (rig, spawned, pose) in &rigs {
        if pose.values.len() != spawned.skeleton.dof_count() || pose.animated.len() != pose.values.len() {
            continue;
        }
        for (joint, bone) in rig.joints.iter().zip(spawned.skeleton.bones()).skip(1) {
            let range = bone.dof_offset + 3..bone.dof_offset + 6;
            if pose.values[range.clone()] == pose.animated[range.clone()] {
                continue;
            }
            let (x, y, z) = (pose.values[range.start], pose.values[range.start + 1], pose.values[range.start + 2]);
            let rotation = joint.rest.rotation.as_dquat().normalize() * DQuat::from_euler(EulerRot::ZYX, z, y, x);
            if let Ok(mut t) = joints.get_mut(joint.entity)
                && rotation.is_finite()
            {
                t.rotation = rotation.as_quat().normalize();
            }
        }
    }
}
