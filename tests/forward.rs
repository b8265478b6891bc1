//! The forward pass of what changed computes, for every bone it says moved, what the whole
//! pass computes, and says so for exactly the bones below a changed dof.

use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
use bevy_acclaim_ik::kinematics::{
    BoneWorld, LoadOptions, Motion, MovedBones, Skeleton, TrigCache, forward_kinematics, forward_kinematics_changed,
};

fn mannequin() -> (Skeleton, Motion) {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let options = LoadOptions::default();
    let skeleton = Skeleton::from_asf(&asf, &options).unwrap();
    let motion = Motion::from_amc(&amc, &skeleton, &options);
    (skeleton, motion)
}

/// Bones that have `bone` as an ancestor or are `bone`.
fn below(s: &Skeleton, bone: usize) -> Vec<usize> {
    (0..s.bones().len()).filter(|&b| s.is_ancestor_or_self(bone, b)).collect()
}

#[test]
fn changed_bones_match_the_whole_pass_bit_for_bit() {
    let (s, motion) = mannequin();
    let (mut cache, mut moved) = (TrigCache::default(), MovedBones::default());
    let (mut whole, mut part) = (Vec::new(), Vec::new());
    let mut previous = motion.frame(0).to_vec();
    forward_kinematics(&s, &previous, &mut part);
    let mut checked = 0;
    for f in 1..motion.frame_count().min(40) {
        // Every frame of the walk (all dofs change), then only the right arm's dofs.
        for arm_only in [false, true] {
            let mut pose = previous.clone();
            let arm = s.bone_index("rhumerus").unwrap();
            for (b, bone) in s.bones().iter().enumerate() {
                if !arm_only || s.is_ancestor_or_self(arm, b) {
                    let r = bone.dof_offset..bone.dof_offset + bone.dofs.len();
                    pose[r.clone()].copy_from_slice(&motion.frame(f)[r]);
                }
            }
            let count = forward_kinematics_changed(&s, &pose, &previous, &mut cache, &mut part, &mut moved);
            forward_kinematics(&s, &pose, &mut whole);
            let moved_list: Vec<usize> = (0..s.bones().len()).filter(|&b| moved.contains(b)).collect();
            assert_eq!(count, moved_list.len());
            if arm_only && pose != previous {
                assert_eq!(moved_list, below(&s, arm), "frame {f}: only the arm and what hangs from it moved");
            }
            for (b, (w, p)) in whole.iter().zip(&part).enumerate() {
                let same = |x: &BoneWorld, y: &BoneWorld| {
                    let bits = |v: &BoneWorld| {
                        let mut a = v.rotation.to_cols_array().to_vec();
                        a.extend(v.start.to_array());
                        a.extend(v.end.to_array());
                        a.into_iter().map(f64::to_bits).collect::<Vec<_>>()
                    };
                    bits(x) == bits(y)
                };
                // Unmoved bones keep what the last pass left; moved ones are recomputed.
                assert!(same(w, p), "frame {f}, bone {}", s.bones()[b].name);
                checked += 1;
            }
            previous = pose;
        }
    }
    assert!(checked > 1000);
    // Nothing changed: nothing moves, and `out` is left alone.
    let sentinel = part.clone();
    assert_eq!(forward_kinematics_changed(&s, &previous, &previous.clone(), &mut cache, &mut part, &mut moved), 0);
    assert!((0..s.bones().len()).all(|b| !moved.contains(b)));
    assert_eq!(part, sentinel);
}
