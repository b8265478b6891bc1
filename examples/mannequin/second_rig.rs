//! A second skinned rig (`second_rig.glb`) that differs from the mannequin in everything a
//! retargeter must cope with: Mixamo's names (`mixamorig:Hips`, `mixamorig:LeftForeArm`…,
//! with `_end` tips), an A-pose (the arms 45° below the horizontal), bone axes of its own
//! (each joint's local +Y along its bone, as Mixamo's: the limbs' rest frames are turned far
//! from the world's, where the mannequin's are the world's), an `Armature` node scaled by 0.01 above joints placed in centimetres, and other
//! proportions (1.6 m tall on short legs: the hips at 0.64 m, the torso long). No
//! animations: it moves only as it is retargeted.

use super::glb::{self, Blob, Capsules, Document, f32s};
use glam::{DMat3, DMat4, DQuat, DVec3};

/// Where `make_mannequin` writes [`glb`].
pub const GLB: &str = "assets/second_rig/second_rig.glb";
/// The joints' names start with it.
const PREFIX: &str = "mixamorig:";
/// The `Armature` node's scale: the joints' translations are in centimetres.
const ARMATURE_SCALE: f64 = 0.01;
/// The arms' angle below the horizontal at rest, degrees.
const ARM_DROP: f64 = 45.0;

/// A joint of the rig: its name, its parent (an index into the list), where it is at rest
/// (world, metres), and its capsule's radius (none: a tip, which has no bone of its own).
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub at: DVec3,
    pub radius: Option<f64>,
}

/// The joints, parents first; a joint's first child is the one its bone points to.
pub fn joints() -> Vec<Joint> {
    let mut list: Vec<Joint> = Vec::new();
    let mut add = |name: &str, parent: Option<usize>, at: [f64; 3], radius: Option<f64>| {
        list.push(Joint { name: format!("{PREFIX}{name}"), parent, at: DVec3::from_array(at), radius });
        list.len() - 1
    };
    let hips = add("Hips", None, [0.0, 0.69, 0.0], Some(0.12));
    let spine = add("Spine", Some(hips), [0.0, 0.78, 0.005], Some(0.12));
    let spine1 = add("Spine1", Some(spine), [0.0, 0.92, 0.01], Some(0.13));
    let chest = add("Spine2", Some(spine1), [0.0, 1.06, 0.0], Some(0.14));
    let neck = add("Neck", Some(chest), [0.0, 1.30, -0.01], Some(0.05));
    let head = add("Head", Some(neck), [0.0, 1.38, 0.0], Some(0.085));
    add("Head_end", Some(head), [0.0, 1.52, 0.0], None);
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        let shoulder = add(&format!("{side}Shoulder"), Some(chest), [x * 0.035, 1.245, -0.01], Some(0.05));
        let arm_at = DVec3::new(x * 0.165, 1.26, -0.015);
        let drop = ARM_DROP.to_radians();
        let along = |d: f64| (arm_at + DVec3::new(x * drop.cos(), -drop.sin(), 0.0) * d).to_array();
        let arm = add(&format!("{side}Arm"), Some(shoulder), arm_at.to_array(), Some(0.048));
        let forearm = add(&format!("{side}ForeArm"), Some(arm), along(0.26), Some(0.04));
        let hand = add(&format!("{side}Hand"), Some(forearm), along(0.49), Some(0.033));
        add(&format!("{side}Hand_end"), Some(hand), along(0.64), None);
    }
    for (side, x) in [("Left", 0.085), ("Right", -0.085)] {
        let thigh = add(&format!("{side}UpLeg"), Some(hips), [x, 0.64, 0.0], Some(0.075));
        let shin = add(&format!("{side}Leg"), Some(thigh), [x, 0.355, 0.015], Some(0.055));
        // The foot's and toes' capsules touch the ground.
        let foot = add(&format!("{side}Foot"), Some(shin), [x, 0.075, -0.01], Some(0.04));
        let toes = add(&format!("{side}ToeBase"), Some(foot), [x, 0.04, 0.10], Some(0.04));
        add(&format!("{side}ToeBase_end"), Some(toes), [x, 0.04, 0.16], None);
    }
    list
}

/// Each joint's rest frame in the world: +Y along its bone (to its first child), +Z as near
/// forward as that allows (as near up, for a bone that points forward: the feet and toes).
/// Tips keep their parent's frame.
pub fn rest_frames(joints: &[Joint]) -> Vec<DQuat> {
    let mut frames: Vec<DQuat> = Vec::with_capacity(joints.len());
    for (i, j) in joints.iter().enumerate() {
        let child = joints.iter().position(|c| c.parent == Some(i));
        let frame = match child {
            None => frames[j.parent.expect("a tip has a parent")],
            Some(c) => {
                let y = (joints[c].at - j.at).normalize();
                let reference = if y.z.abs() > 0.7 { DVec3::Y } else { DVec3::Z };
                let z = (reference - y * y.dot(reference)).normalize();
                DQuat::from_mat3(&DMat3::from_cols(y.cross(z), y, z)).normalize()
            }
        };
        frames.push(frame);
    }
    frames
}

/// The `second_rig.glb` bytes.
pub fn glb() -> Vec<u8> {
    let joints = joints();
    let frames = rest_frames(&joints);
    // Nodes: 0 the character, 1 the armature, 2 the mesh, then one per joint (tips too).
    let node = |i: usize| 3 + i;
    // The skin's joints: every joint with a bone, in list order.
    let skin: Vec<usize> = (0..joints.len()).filter(|&i| joints[i].radius.is_some()).collect();
    let skin_index = |i: usize| skin.iter().position(|&k| k == i);
    let mut blob = Blob::default();

    // The mesh: a capsule per bone, and a bar across the pelvis on the hips.
    let mut capsules = Capsules::default();
    for (i, j) in joints.iter().enumerate() {
        let Some(radius) = j.radius else { continue };
        let child = joints.iter().position(|c| c.parent == Some(i)).expect("a bone has a child");
        let parent = j.parent.and_then(skin_index);
        capsules.add(skin_index(i).unwrap(), j.at, joints[child].at, radius, parent, skin_index(child));
    }
    let hip = |side: &str| joints.iter().find(|j| j.name == format!("{PREFIX}{side}UpLeg")).unwrap().at;
    capsules.add(0, hip("Left") + DVec3::Y * 0.03, hip("Right") + DVec3::Y * 0.03, 0.1, None, None);
    let mesh = capsules.write(&mut blob);

    let mut nodes = vec![
        "{\"name\":\"second_rig\",\"children\":[1,2]}".to_string(),
        format!("{{\"name\":\"Armature\",\"scale\":{:?},\"children\":[{}]}}", [ARMATURE_SCALE as f32; 3], node(0)),
        "{\"name\":\"second_rig_mesh\",\"mesh\":0,\"skin\":0}".to_string(),
    ];
    for (i, j) in joints.iter().enumerate() {
        // Relative to the parent's frame, in centimetres (the armature's scale above).
        let (parent_at, parent_frame) = j.parent.map_or((DVec3::ZERO, DQuat::IDENTITY), |p| (joints[p].at, frames[p]));
        let t = parent_frame.inverse() * (j.at - parent_at) / ARMATURE_SCALE;
        let q = (parent_frame.inverse() * frames[i]).normalize();
        let children: Vec<usize> = (0..joints.len()).filter(|&c| joints[c].parent == Some(i)).map(node).collect();
        let children = if children.is_empty() { String::new() } else { format!(",\"children\":{children:?}") };
        let rotation = if j.radius.is_some() {
            format!(",\"rotation\":{:?}", [q.x as f32, q.y as f32, q.z as f32, q.w as f32])
        } else {
            String::new()
        };
        nodes.push(format!("{{\"name\":\"{}\",\"translation\":{:?}{rotation}{children}}}", j.name, f32s(t)));
    }
    // Inverse bind matrices: the inverse of each joint's rest world transform, scale included.
    let inverse_binds: Vec<f32> = skin
        .iter()
        .flat_map(|&i| {
            let world = DMat4::from_scale_rotation_translation(DVec3::splat(ARMATURE_SCALE), frames[i], joints[i].at);
            world.inverse().to_cols_array().map(|v| v as f32)
        })
        .collect();
    let binds = blob.floats(&inverse_binds, 16, "MAT4", false, None);
    let joint_nodes: Vec<usize> = skin.iter().map(|&i| node(i)).collect();
    let doc = Document {
        name: "second_rig",
        color: "[0.1,0.36,0.42,1.0]",
        nodes: &nodes,
        mesh,
        binds,
        skeleton: node(0),
        joints: &joint_nodes,
        animations: &[],
    };
    glb::glb(&doc, blob)
}
