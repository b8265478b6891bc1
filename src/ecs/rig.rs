//! IK on entity hierarchies: a spawned glTF scene, or any tree of entities with `Name`s.
//!
//! The rig is a [`Skeleton`] built from the hierarchy: the joints of its skins (and the
//! nodes above them), or, in a tree without a skin, every descendant with a `Transform`.
//! Each frame the joints' `Transform`s (as Bevy's animation left them) are read into the
//! pose, the chains solve as for any character, and the chain joints' rotations are
//! written back before transform propagation. The rig remembers what it wrote: a joint
//! whose `Transform` still holds it was not animated this frame, so its animated pose is
//! the one read before, never IK's own output fed back.

use super::components::{BonePlacements, ChainCache, CharacterPose, IkChainStatus, IkChains, SpawnedSkeleton};
use super::rig_joints::{RigJoint, RigJoints};
use super::solve::invalidate_chains_now;
use crate::kinematics::ik::IkError;
use crate::kinematics::{BoneSpec, Channel, ConeLimit, Skeleton, SkeletonBuilder, forward_kinematics, humanoid_cones};
use bevy::math::{DMat3, DQuat, DVec3, EulerRot};
use bevy::mesh::Mesh3d;
use bevy::mesh::skinning::SkinnedMesh;
use bevy::prelude::*;
use std::sync::Arc;

/// IK on a hierarchy of entities: put it on the entity that spawns a glTF scene (the one
/// holding its `WorldAssetRoot`) or on the root of any tree of entities with `Name` and
/// `Transform`, with [`IkChains`](super::IkChains) naming joints (or see
/// [`IkChain::between`](super::IkChain::between)).
///
/// The joints are the joints of the scene's skins, the nodes above them and the tips below
/// them (childless nodes without a mesh, such as `_end` nodes; mesh nodes and props are
/// not joints), or, in a tree without a skin, every descendant with a `Transform`. The rig builds once the descendants exist, and rebuilds when a joint is
/// despawned, renamed or re-parented, a joint with children is rescaled, or a skin is
/// added; entities added below a joint later (a prop in the hand) rebuild nothing, and are
/// not joints until the rig rebuilds for one of those reasons (in a tree without a skin,
/// a rebuild then takes every descendant). Each joint is a ball joint about its rest: its `Transform` when the
/// rig first sees it (kept across rebuilds). Joint translations may animate; the chains
/// turn the rotations only (an [`IkBody`](super::IkBody) with a free root also moves its hips).
///
/// Joints with humanoid names (CMU, Mixamo, Unreal's mannequin, VRM; see
/// [`HumanJoint::from_name`](crate::kinematics::HumanJoint::from_name)) get anatomical limits
/// by default ([`humanoid_cones`](crate::kinematics::humanoid_cones): knees and elbows bend
/// one way, the other joints swing and twist within a person's range); a joint's own cone
/// in [`IkRig::cones`] replaces its default, and [`IkRig::humanoid_limits`] turns them off.
/// Other names stay free.
///
/// Scale factors within [`UNIFORM_SCALE_TOLERANCE`](crate::kinematics::UNIFORM_SCALE_TOLERANCE)
/// of each other count as uniform. A joint with children whose scale is not uniform cannot
/// be placed by the rig's forward kinematics: the chains whose end lies at or below it say
/// so in [`IkChainStatus`](super::IkChainStatus), and the others solve.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component, Default)]
#[require(Transform, CharacterPose, BonePlacements, IkChains, IkChainStatus)]
pub struct IkRig {
    /// Give joints with humanoid names anatomical limits when the rig builds (on by
    /// default); a change rebuilds it.
    pub humanoid_limits: bool,
    /// Joints in the built rig (0 until it is built; an output).
    pub joint_count: usize,
    /// Why the hierarchy could not be built into a rig, if it could not (also logged once).
    pub problem: Option<String>,
    /// Joints the rig cannot place (a non-uniform scale with children), with why: chains
    /// ending at or below them are refused (an output).
    pub unsupported_joints: Vec<String>,
    /// Swing-twist limits of named joints (the twist axis in the joint's rest frame),
    /// applied when the rig builds; a change rebuilds it.
    #[reflect(ignore)]
    pub cones: Vec<(String, ConeLimit)>,
}

impl Default for IkRig {
    /// A rig with humanoid limits and no cones of its own.
    fn default() -> Self {
        Self { humanoid_limits: true, joint_count: 0, problem: None, unsupported_joints: Vec::new(), cones: Vec::new() }
    }
}

impl IkRig {
    /// The rig without the default humanoid limits: every joint free but for its cones.
    pub fn without_humanoid_limits(self) -> Self {
        Self { humanoid_limits: false, ..self }
    }

    /// The rig with joint `joint` held in `cone`.
    pub fn with_cone(mut self, joint: impl Into<String>, cone: ConeLimit) -> Self {
        self.cones.push((joint.into(), cone));
        self
    }
}

/// Why a built rig no longer matches its hierarchy.
fn stale(rig: &RigJoints, spec: &IkRig, joints: &JointQuery, skins: &SkinQuery, skins_changed: bool) -> Option<String> {
    if rig.cones != spec.cones || rig.humanoid_limits != spec.humanoid_limits {
        return Some("its cone limits changed".into());
    }
    for j in rig.joints.iter().skip(1) {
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
        if rescaled && j.has_children {
            return Some(format!("joint `{}` was rescaled", j.name));
        }
    }
    // A skin added (or its joints changed) under the rig.
    if skins_changed {
        let root = rig.joints[0].entity;
        let wanted = skin_joints(root, joints, skins);
        let known = |e: &Entity| rig.joints.iter().any(|j| j.entity == *e);
        if wanted.is_empty() == rig.skinned || wanted.iter().any(|e| !known(e)) {
            return Some("its skins changed".into());
        }
    }
    None
}

/// The joints of every skin whose mesh lies under `root`, with the nodes between them and
/// `root`; empty when there is no skin.
fn skin_joints(root: Entity, joints: &JointQuery, skins: &SkinQuery) -> std::collections::HashSet<Entity> {
    let under_root = |mut e: Entity| {
        for _ in 0..10_000 {
            if e == root {
                return true;
            }
            match joints.get(e).ok().and_then(|(_, _, p)| p) {
                Some(p) => e = p.parent(),
                None => return false,
            }
        }
        false
    };
    let mut set = std::collections::HashSet::new();
    for (mesh, skin) in skins {
        if !under_root(mesh) {
            continue;
        }
        for &joint in &skin.joints {
            // The joint and the nodes above it, up to the rig.
            let mut e = joint;
            while e != root && under_root(e) && set.insert(e) {
                match joints.get(e).ok().and_then(|(_, _, p)| p) {
                    Some(p) => e = p.parent(),
                    None => break,
                }
            }
        }
    }
    set
}

type JointQuery<'w, 's> = Query<'w, 's, (&'static Transform, Option<&'static Name>, Option<&'static ChildOf>)>;
type SkinQuery<'w, 's> = Query<'w, 's, (Entity, &'static SkinnedMesh)>;

/// The rig of the hierarchy under `root`, or why it cannot be one.
fn build(
    root: Entity,
    previous: Option<&RigJoints>,
    (cones, humanoid_limits): (&[(String, ConeLimit)], bool),
    joints: &JointQuery,
    children: &Query<Ref<Children>>,
    skins: &SkinQuery,
    meshes: &Query<(), With<Mesh3d>>,
) -> Result<(Skeleton, RigJoints), String> {
    let skin = skin_joints(root, joints, skins);
    // With a skin: its joints, the nodes above them, and the tips below them (a childless
    // node without a mesh, such as an exporter's `_end`), which chains reach with.
    let tip_of_skin = |e: Entity| {
        children.get(e).map_or(true, |c| c.is_empty())
            && !meshes.contains(e)
            && joints.get(e).is_ok_and(|(_, _, p)| p.is_some_and(|p| skin.contains(&p.parent())))
    };
    let is_joint = |e: Entity| joints.contains(e) && (skin.is_empty() || skin.contains(&e) || tip_of_skin(e));
    let has_joint_children = |e: Entity| children.get(e).is_ok_and(|c| c.iter().any(is_joint));
    let mut rig = vec![RigJoint {
        entity: root,
        parent: None,
        name: "(rig)".into(),
        source: None,
        rest: Transform::IDENTITY,
        scale_above: 1.0,
        has_children: has_joint_children(root),
        animated: Quat::IDENTITY,
        written: None,
        animated_at: Vec3::ZERO,
        written_at: None,
    }];
    let mut unsupported = Vec::new();
    let mut builder = SkeletonBuilder::new(BoneSpec::new("(rig)"));
    let mut names = std::collections::HashSet::from(["(rig)".to_string()]);
    // Depth first, carrying each parent's bone and accumulated scale.
    let mut stack = vec![(root, 0usize, 1.0f64)];
    while let Some((entity, bone, scale)) = stack.pop() {
        let Ok(kids) = children.get(entity) else { continue };
        for child in kids.iter().rev().filter(|&c| is_joint(c)) {
            let Ok((t, name, _)) = joints.get(child) else { continue };
            let mut label = name.map_or_else(|| format!("{child}"), |n| n.as_str().to_string());
            if !names.insert(label.clone()) {
                label = format!("{label}#{}", rig.len());
                names.insert(label.clone());
            }
            // A joint seen before keeps its rest (so cones and poses keep their frame) and
            // what it remembers of the animation.
            let known = previous.and_then(|p| p.joints.iter().find(|j| j.entity == child));
            let t = &known.map_or(*t, |j| Transform { scale: t.scale, ..j.rest });
            if !t.translation.is_finite() || !t.rotation.is_finite() {
                return Err(format!("joint `{label}`: its transform is not finite"));
            }
            let has_children = has_joint_children(child);
            let s = t.scale;
            // (A leaf's scale places nothing: any is fine.)
            let factor = match crate::kinematics::uniform_scale(s.as_dvec3().to_array()) {
                Some(f) => f,
                None if !has_children => 1.0,
                None => {
                    unsupported.push((rig.len(), format!("joint `{label}`: scale {s} is not uniform and positive")));
                    s.abs().max_element().max(f32::MIN_POSITIVE) as f64
                }
            };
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
                has_children,
                animated: known.map_or(t.rotation, |j| j.animated),
                written: known.and_then(|j| j.written),
                animated_at: known.map_or(t.translation, |j| j.animated_at),
                written_at: known.and_then(|j| j.written_at),
            });
            stack.push((child, index, scale * factor));
        }
    }
    if let Some((joint, _)) = cones.iter().find(|(j, _)| !names.contains(j)) {
        return Err(format!("a cone limit names `{joint}`, which is not a joint of the rig"));
    }
    let mut skeleton = builder.build().map_err(|e| e.to_string())?;
    if humanoid_limits {
        let mut rest = Vec::new();
        forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut rest);
        for (bone, cone) in humanoid_cones(&skeleton, &rest) {
            if !cones.iter().any(|(j, _)| *j == skeleton.bones()[bone].name) {
                skeleton.set_cone(bone, Some(cone));
            }
        }
    }
    let skinned = !skin.is_empty();
    Ok((skeleton, RigJoints { joints: rig, cones: cones.to_vec(), humanoid_limits, unsupported, skinned }))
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
    skins: SkinQuery,
    changed_skins: Query<(), Changed<SkinnedMesh>>,
    meshes: Query<(), With<Mesh3d>>,
) {
    let skins_changed = !changed_skins.is_empty();
    for (entity, mut rig, built, spawned, mut pose, chains, mut status, mut cache) in &mut rigs {
        let why = match (&built, &spawned) {
            (None, _) => None,
            (Some(built), Some(_)) => match stale(built, &rig, &joints, &skins, skins_changed) {
                Some(why) => Some(why),
                None => continue,
            },
            // The last build failed: try again (the joints' rests are kept).
            (Some(_), None) => None,
        };
        if children.get(entity).map_or(0, |c| c.len()) == 0 && built.is_none() {
            continue; // The scene has not spawned yet.
        }
        let limits = (&rig.cones[..], rig.humanoid_limits);
        match build(entity, built.as_deref(), limits, &joints, &children, &skins, &meshes) {
            Ok((skeleton, joints)) => {
                if let Some(why) = why {
                    info!("rig {entity}: {why}; rebuilt from the hierarchy");
                }
                rig.joint_count = joints.joints.len() - 1;
                rig.problem = None;
                let unsupported: Vec<String> = joints.unsupported.iter().map(|(_, why)| why.clone()).collect();
                if rig.unsupported_joints != unsupported {
                    for why in &unsupported {
                        warn!("rig {entity}: {why}; chains ending at or below it are refused");
                    }
                    rig.unsupported_joints = unsupported;
                }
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
                    let why = IkError::BadProblem("the rig could not be built (see IkRig::problem)");
                    invalidate_chains_now(&mut commands, entity, chains.0.len(), &why, &mut status, &mut cache);
                }
                if rig.joint_count != 0 {
                    rig.joint_count = 0;
                }
            }
        }
    }
}

/// Reads each rig joint's `Transform` into the animated pose: where it still holds what
/// [`write_rigs`] left there, nothing animated the joint this frame, and the animation's
/// last rotation stands.
pub(crate) fn read_rigs(mut rigs: Query<(&mut RigJoints, &SpawnedSkeleton, &mut CharacterPose)>, joints: JointQuery) {
    rigs.par_iter_mut().for_each(|(mut rig, spawned, mut pose)| {
        let skeleton = &spawned.skeleton;
        pose.animated.resize(skeleton.dof_count(), 0.0);
        // (What the rig remembers is bookkeeping: `Changed<RigJoints>` means a rebuild.)
        let rig = rig.bypass_change_detection();
        for (joint, bone) in rig.joints.iter_mut().zip(skeleton.bones()).skip(1) {
            let Ok((t, _, _)) = joints.get(joint.entity) else { continue };
            if joint.written != Some(t.rotation) {
                joint.animated = t.rotation;
            }
            if joint.written_at != Some(t.translation) {
                joint.animated_at = t.translation;
            }
            let rest = joint.rest.rotation.as_dquat().normalize();
            let local = rest.inverse() * joint.animated.as_dquat().normalize();
            // The angle triple nearest last frame's, so the animation's dofs do not jump.
            let values = &pose.animated[bone.dof_offset + 3..bone.dof_offset + 6];
            let [x, y, z] = crate::kinematics::euler_zyx_near(local, [values[0], values[1], values[2]]);
            let moved = rest.inverse() * (joint.animated_at - joint.rest.translation).as_dvec3() * joint.scale_above;
            let values = &mut pose.animated[bone.dof_offset..bone.dof_offset + 6];
            values.copy_from_slice(&[moved.x, moved.y, moved.z, x, y, z]);
        }
    });
}

/// Writes each rig joint's final rotation into its `Transform`: the chains' answer where
/// they moved it, else the animation's rotation (so a chain turned off or blended out
/// gives the joint back to the animation); likewise its translation, which only a body's
/// free root moves.
pub(crate) fn write_rigs(
    mut rigs: Query<(&mut RigJoints, &SpawnedSkeleton, &CharacterPose)>,
    mut joints: Query<&mut Transform>,
) {
    for (mut rig, spawned, pose) in &mut rigs {
        if pose.values.len() != spawned.skeleton.dof_count() || pose.animated.len() != pose.values.len() {
            continue;
        }
        let rig = rig.bypass_change_detection();
        for (joint, bone) in rig.joints.iter_mut().zip(spawned.skeleton.bones()).skip(1) {
            let range = bone.dof_offset + 3..bone.dof_offset + 6;
            let rotation = if pose.values[range.clone()] == pose.animated[range.clone()] {
                joint.animated
            } else {
                let (x, y, z) = (pose.values[range.start], pose.values[range.start + 1], pose.values[range.start + 2]);
                let r = joint.rest.rotation.as_dquat().normalize() * DQuat::from_euler(EulerRot::ZYX, z, y, x);
                if !r.is_finite() {
                    continue;
                }
                r.as_quat().normalize()
            };
            // A translation the solve moved (a body's free root), in the rest frame.
            let moves = bone.dof_offset..bone.dof_offset + 3;
            let translation = if pose.values[moves.clone()] == pose.animated[moves.clone()] {
                joint.animated_at
            } else {
                let v = &pose.values[moves];
                let local = joint.rest.rotation.as_dquat().normalize() * DVec3::new(v[0], v[1], v[2]);
                let at = joint.rest.translation + (local / joint.scale_above).as_vec3();
                if !at.is_finite() {
                    continue;
                }
                at
            };
            let Ok(mut t) = joints.get_mut(joint.entity) else { continue };
            if t.rotation != rotation {
                t.rotation = rotation;
            }
            if t.translation != translation {
                t.translation = translation;
            }
            joint.written = Some(rotation);
            joint.written_at = Some(translation);
        }
    }
}
