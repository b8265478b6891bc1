//! The project's own mannequin (`assets/mannequin/`): the committed files are the
//! generator's output, and the skeleton and motions are what the README promises.

use crate::mannequin;

use bevy_acclaim_ik::acclaim::Asf;
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::DVec3;

fn load(motion: &str) -> (Asf, Skeleton, Motion) {
    let amc = format!("assets/mannequin/{motion}.amc");
    crate::bench::asf_files("assets/mannequin/mannequin.asf", &amc, &LoadOptions::default()).unwrap()
}

fn world(skeleton: &Skeleton, pose: &[f64]) -> Vec<BoneWorld> {
    let mut out = Vec::new();
    forward_kinematics(skeleton, pose, &mut out);
    out
}

fn bone(skeleton: &Skeleton, name: &str) -> usize {
    skeleton.bone_index(name).unwrap_or_else(|| panic!("no bone {name}"))
}

#[test]
fn committed_files_are_the_generators_output() {
    let first = mannequin::files();
    assert_eq!(first.len(), 12);
    for ((path, text), (_, again)) in first.iter().zip(mannequin::files()) {
        assert_eq!(*text, again, "{path}: two runs of the generator differ");
        let committed = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert!(committed == *text, "{path} is not what `cargo run --example make_mannequin` writes");
    }
}

#[test]
fn skeleton_is_a_humanoid_in_metres_with_limits() {
    let (asf, skeleton, _) = load("idle");
    assert_eq!(asf.units.angle, bevy_acclaim_ik::acclaim::AngleUnit::Degrees, "angles in degrees");
    let middle = ["root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head"];
    let sides = [
        "hipjoint", "femur", "tibia", "foot", "toes", "clavicle", "humerus", "radius", "wrist", "hand", "fingers",
        "thumb",
    ];
    for name in middle {
        bone(&skeleton, name);
    }
    for name in sides {
        bone(&skeleton, &format!("l{name}"));
        bone(&skeleton, &format!("r{name}"));
    }
    assert_eq!(skeleton.bones().len(), 31);
    assert_eq!(skeleton.dof_count(), 62, "as many dofs as a CMU subject");
    for b in &skeleton.bones()[1..] {
        for (dof, limit) in b.dofs.iter().zip(&b.limits) {
            assert!(dof.rotation_axis().is_some(), "{}: only rotations", b.name);
            assert!(limit.min.is_finite() && limit.max.is_finite() && limit.min < limit.max, "{}: {limit:?}", b.name);
            assert!(limit.max - limit.min <= std::f64::consts::PI * 1.1, "{}: {limit:?} is not anatomical", b.name);
        }
    }
    // Standing height at rest: the top of the head above the sole.
    let rest = world(&skeleton, &vec![0.0; skeleton.dof_count()]);
    let height = rest[bone(&skeleton, "head")].end.y - rest[bone(&skeleton, "ltoes")].end.y + mannequin::BALL_HEIGHT;
    assert!((height - 1.75).abs() < 0.02, "height {height}");
    let span = rest[bone(&skeleton, "lfingers")].end.x - rest[bone(&skeleton, "rfingers")].end.x;
    assert!((1.6..1.9).contains(&span), "arm span {span}");
}

#[test]
fn the_generator_authors_inside_the_limits() {
    // Clamping would bend the authored curves (and could lift a planted foot).
    for (motion, frames) in [("idle", mannequin::idle_frames()), ("walk", mannequin::walk_frames())] {
        let worst = frames.iter().map(mannequin::Frame::clamped).fold(0.0, f64::max);
        println!("{motion}: largest cut to a limit {worst:.3}°");
        assert!(worst < 1.0, "{motion}: a value was cut by {worst}° to its limits");
    }
}

#[test]
fn motions_stay_inside_the_limits() {
    for (motion, frames) in [("idle", 721), ("walk", 121)] {
        let (_, skeleton, m) = load(motion);
        assert_eq!(m.frame_count(), frames, "{motion}");
        for f in 0..m.frame_count() {
            let pose = m.frame(f);
            for b in &skeleton.bones()[1..] {
                for (k, limit) in b.limits.iter().enumerate() {
                    let v = pose[b.dof_offset + k];
                    assert!(limit.min <= v && v <= limit.max, "{motion} frame {f} {}: {v}", b.name);
                }
            }
        }
    }
}

/// Positions of `name`'s start over `laps` plays of the motion, each lap carried on by the
/// root's travel over one lap (as a looping walk moves on). The last frame closes the loop
/// (it is the first pose again), so a lap is all frames but the last.
fn track(skeleton: &Skeleton, motion: &Motion, name: &str, laps: usize) -> Vec<DVec3> {
    let n = motion.frame_count() - 1;
    let lap = DVec3::from_slice(&motion.frame(n)[0..3]) - DVec3::from_slice(&motion.frame(0)[0..3]);
    let i = bone(skeleton, name);
    (0..laps * n).map(|f| world(skeleton, motion.frame(f % n))[i].start + lap * (f / n) as f64).collect()
}

/// The longest slide of a point over the runs of frames where it is on the ground, and the
/// number of frames on the ground.
fn slide_while_planted(points: &[DVec3]) -> (f64, usize) {
    let ground = points.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let (mut worst, mut planted, mut anchor) = (0.0f64, 0, None);
    for p in points {
        if p.y <= ground + 0.005 {
            planted += 1;
            let a = *anchor.get_or_insert(*p);
            worst = worst.max((*p - a).length());
        } else {
            anchor = None;
        }
    }
    (worst, planted)
}

#[test]
fn planted_feet_do_not_slide() {
    for (motion, laps) in [("idle", 1), ("walk", 3)] {
        let (_, skeleton, m) = load(motion);
        for side in ['l', 'r'] {
            // The ball of the foot (toes' start) and the ankle (foot's start).
            for (point, min_share) in [("toes", 0.5), ("foot", 0.3)] {
                let track = track(&skeleton, &m, &format!("{side}{point}"), laps);
                let (slide, planted) = slide_while_planted(&track);
                let share = planted as f64 / track.len() as f64;
                println!(
                    "{motion} {side}{point}: planted {:.0} % of frames, slides {:.2} mm",
                    share * 100.0,
                    slide * 1e3
                );
                assert!(share >= min_share, "{motion} {side}{point}: planted in only {:.0} % of frames", share * 100.0);
                assert!(slide < 0.02, "{motion} {side}{point}: slides {slide} m while planted");
            }
        }
    }
}

#[test]
fn motions_loop_without_a_jump() {
    for motion in ["idle", "walk"] {
        let (_, skeleton, m) = load(motion);
        let n = m.frame_count() - 1;
        // The closing frame is the first pose again (the walk one stride on).
        for k in (0..skeleton.dof_count()).filter(|&k| motion == "idle" || k != 2) {
            assert!((m.frame(n)[k] - m.frame(0)[k]).abs() < 1e-6, "{motion} dof {k}");
        }
    }
    let (_, _, m) = load("walk");
    let n = m.frame_count() - 1;
    let speed = (m.frame(n)[2] - m.frame(0)[2]) / (n as f64 / mannequin::FRAME_RATE);
    assert!((0.9..1.5).contains(&speed), "walks at {speed} m/s");
}

#[test]
fn the_skinned_mannequin_is_the_generators_output_with_a_skin_a_mesh_and_animations() {
    let glb = mannequin::glb();
    assert!(std::fs::read(mannequin::GLB).unwrap() == glb, "{} is not what make_mannequin writes", mannequin::GLB);
    let file = gltf::Gltf::from_slice(&glb).expect("a valid glTF binary");
    let buffers = [file.blob.clone().expect("a binary chunk")];
    let doc = file.document;
    let (_, skeleton, walk) = load("walk");
    // One joint per bone, in bone order, named as the bones.
    let skin = doc.skins().next().expect("a skin");
    let joints: Vec<gltf::Node> = skin.joints().collect();
    assert_eq!(joints.len(), skeleton.bones().len());
    for (j, b) in joints.iter().zip(skeleton.bones()) {
        assert_eq!(j.name(), Some(b.name.as_str()));
    }
    // A closed skinned mesh of at least 5k triangles, weights summing to one.
    let mesh = doc.meshes().next().expect("a mesh");
    let primitive = mesh.primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()][..]));
    let triangles = reader.read_indices().unwrap().into_u32().count() / 3;
    assert!(triangles >= 5000, "{triangles} triangles");
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    let influences: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
    assert_eq!(weights.len(), reader.read_positions().unwrap().count());
    assert!(weights.iter().all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-6));
    // Smooth: some vertices share their weight between two joints.
    let blended = weights.iter().filter(|w| w[1] > 0.1).count();
    assert!(blended * 5 > weights.len(), "{blended} of {} vertices blend two joints", weights.len());
    assert!(influences.iter().flatten().all(|&j| (j as usize) < joints.len()));

    // The walk animation, sampled at its keys and composed node by node, puts every joint
    // where the forward pass of the AMC frame does.
    let animation = doc.animations().find(|a| a.name() == Some("walk")).expect("a walk");
    assert!(doc.animations().any(|a| a.name() == Some("idle")));
    let key = 10;
    let mut rotation = vec![None; doc.nodes().count()];
    let mut translation = vec![None; doc.nodes().count()];
    let mut time = 0.0;
    for channel in animation.channels() {
        let reader = channel.reader(|b| Some(&buffers[b.index()][..]));
        time = reader.read_inputs().unwrap().nth(key).unwrap();
        let node = channel.target().node().index();
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(r) => rotation[node] = r.into_f32().nth(key),
            gltf::animation::util::ReadOutputs::Translations(mut t) => translation[node] = t.nth(key),
            _ => {}
        }
    }
    let frame = (time as f64 * walk.frame_rate).round() as usize;
    let fk = world(&skeleton, walk.frame(frame));
    let mut placed = vec![glam::DMat4::IDENTITY; doc.nodes().count()];
    let mut stack = vec![(doc.default_scene().unwrap().nodes().next().unwrap(), glam::DMat4::IDENTITY)];
    while let Some((node, parent)) = stack.pop() {
        let (t, r, _) = node.transform().decomposed();
        let t = translation[node.index()].unwrap_or(t);
        let r = rotation[node.index()].unwrap_or(r);
        let local = glam::DMat4::from_rotation_translation(
            glam::Quat::from_array(r).as_dquat().normalize(),
            glam::Vec3::from_array(t).as_dvec3(),
        );
        placed[node.index()] = parent * local;
        stack.extend(node.children().map(|c| (c, parent * local)));
    }
    for (j, b) in joints.iter().zip(&fk) {
        let p = placed[j.index()].w_axis.truncate();
        assert!((p - b.start).length() < 1e-5, "{:?}: {p} vs {}", j.name(), b.start);
    }
    // Tips below the leaf bones, for chains that reach with the fingertips.
    let (rig, _) = bevy_acclaim_ik::gltf_rig::skeleton_from_gltf(&glb).unwrap();
    bevy_acclaim_ik::kinematics::ik::Chain::from_names(&rig, "lowerback", "rfingers_end").unwrap();
}

#[cfg(feature = "gltf")]
#[test]
fn the_gltf_seed_is_the_mannequin_standing_on_the_ground() {
    use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
    let (_, skeleton, _) = load("idle");
    let (nodes, bone_of) = skeleton_from_gltf(&std::fs::read("fuzz/seeds/gltf/mannequin_nodes.gltf").unwrap()).unwrap();
    let rest = world(&skeleton, &vec![0.0; skeleton.dof_count()]);
    let seed = world(&nodes, &vec![0.0; nodes.dof_count()]);
    // Node k of the seed is bone k of the mannequin (then the tips); the root stands raised.
    let lift = seed[bone_of[0].unwrap()].start - rest[0].start;
    assert!(lift.x.abs() < 1e-6 && lift.z.abs() < 1e-6 && lift.y > 0.5, "the root is raised by {lift}");
    for (i, b) in skeleton.bones().iter().enumerate() {
        let joint = seed[bone_of[i].unwrap()].start;
        assert!((joint - rest[i].start - lift).length() < 1e-5, "{}: at {joint}", b.name);
    }
}

#[test]
fn the_bvh_seed_is_the_head_of_the_walk() {
    use bevy_acclaim_ik::bvh::{motion_from_bvh, parse_bvh, skeleton_from_bvh};
    let (_, skeleton, walk) = load("walk");
    let bvh = parse_bvh(&std::fs::read("fuzz/seeds/bvh/walk_head.bvh").unwrap()).unwrap();
    let (joints, motion) =
        (skeleton_from_bvh(&bvh, &LoadOptions::default()).unwrap(), motion_from_bvh(&bvh, &LoadOptions::default()));
    assert_eq!(motion.frame_count(), 3);
    for f in 0..3 {
        let (ours, seed) = (world(&skeleton, walk.frame(f)), world(&joints, motion.frame(f)));
        // Each bone's joint is where the BVH joint of its name is.
        for (i, b) in skeleton.bones().iter().enumerate() {
            let joint = seed[bone(&joints, &b.name)].start;
            assert!(
                (joint - ours[i].start).length() < 1e-9,
                "frame {f}, {}: {joint} against {}",
                b.name,
                ours[i].start
            );
        }
    }
}
