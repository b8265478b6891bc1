use super::*;
use crate::kinematics::test_support::Lcg;
use crate::kinematics::{BoneSpec, Channel, Side, SkeletonBuilder};

/// How a test humanoid is built.
struct Body {
    names: &'static [(&'static str, &'static str)],
    /// Arms' angle below the horizontal at rest (0: a T-pose), radians.
    arm_drop: f64,
    /// Units a metre (100 for centimetres).
    units: f64,
    spine: usize,
    neck: usize,
    /// Torso and leg lengths, metres.
    torso: f64,
    leg: f64,
    /// Bone axes turned at random (else every rest frame is the world's).
    twisted: bool,
    /// Toes (else the foot is a leaf: its joint its only point, as a glTF foot's).
    toes: bool,
}

const CMU: &[(&str, &str)] = &[
    ("hips", "hips"),
    ("spine", "lowerback"),
    ("neck", "lowerneck"),
    ("head", "head"),
    ("shoulder", "clavicle"),
    ("arm", "humerus"),
    ("forearm", "radius"),
    ("hand", "hand"),
    ("thigh", "femur"),
    ("shin", "tibia"),
    ("foot", "foot"),
    ("toes", "toes"),
];
const MIXAMO: &[(&str, &str)] = &[
    ("hips", "mixamorig:Hips"),
    ("spine", "mixamorig:Spine"),
    ("neck", "mixamorig:Neck"),
    ("head", "mixamorig:Head"),
    ("shoulder", "mixamorig:Shoulder"),
    ("arm", "mixamorig:Arm"),
    ("forearm", "mixamorig:ForeArm"),
    ("hand", "mixamorig:Hand"),
    ("thigh", "mixamorig:UpLeg"),
    ("shin", "mixamorig:Leg"),
    ("foot", "mixamorig:Foot"),
    ("toes", "mixamorig:ToeBase"),
];

fn name(body: &Body, part: &str, side: Option<bool>, k: usize) -> String {
    let base = body.names.iter().find(|(p, _)| *p == part).unwrap().1;
    let cmu = body.names[1].1 == "lowerback";
    let chain = if k == 0 { String::new() } else { k.to_string() };
    match (side, cmu) {
        (None, true) if part == "spine" => ["lowerback", "upperback", "thorax", "chest"][k.min(3)].to_string(),
        (None, true) if part == "neck" => ["lowerneck", "upperneck"][k.min(1)].to_string(),
        (None, _) => format!("{base}{chain}"),
        (Some(left), true) => format!("{}{base}", if left { "l" } else { "r" }),
        (Some(left), false) => {
            let (prefix, rest) = base.split_once(':').unwrap();
            format!("{prefix}:{}{rest}", if left { "Left" } else { "Right" })
        }
    }
}

/// The humanoid's skeleton: a root that translates, then ball joints placed at world rest
/// points, each with its own rest frame.
fn humanoid(body: &Body, seed: u64) -> Skeleton {
    humanoid_standing(body, seed, DQuat::IDENTITY)
}

/// [`humanoid`] with its whole space turned by `space` (a Z-up exporter's: +Y onto +Z).
fn humanoid_standing(body: &Body, seed: u64, space: DQuat) -> Skeleton {
    let mut rng = Lcg(seed);
    let u = body.units;
    let mut b = SkeletonBuilder::new(BoneSpec::new("root").with_dofs(&[Channel::Tx, Channel::Ty, Channel::Tz]));
    // World rest points and frames of the bones added so far (bone 0 at the origin).
    let mut at = vec![DVec3::ZERO];
    let mut frame = vec![DQuat::IDENTITY];
    let mut add = |b: &mut SkeletonBuilder, parent: usize, name: String, p: DVec3| {
        let q = space
            * if body.twisted {
                DQuat::from_euler(
                    glam::EulerRot::XYZ,
                    rng.inside(crate::kinematics::Limit::between(-3.0, 3.0)),
                    rng.inside(crate::kinematics::Limit::between(-3.0, 3.0)),
                    rng.inside(crate::kinematics::Limit::between(-3.0, 3.0)),
                )
            } else {
                DQuat::IDENTITY
            };
        let p = space * p;
        let offset = frame[parent].inverse() * (p - at[parent]);
        let rest = DMat3::from_quat(frame[parent].inverse() * q);
        let i = b.add(parent, BoneSpec::ball(name, offset * u, rest));
        at.push(p);
        frame.push(q);
        i
    };
    let hip = body.leg + 0.08;
    let hips = add(&mut b, 0, name(body, "hips", None, 0), DVec3::new(0.0, hip, 0.0));
    let mut top = hips;
    for k in 0..body.spine {
        let y = hip + body.torso * (k as f64) / body.spine as f64 + 0.02;
        top = add(&mut b, top, name(body, "spine", None, k), DVec3::new(0.0, y, 0.01 * k as f64));
    }
    let chest = hip + body.torso;
    let mut neck = top;
    for k in 0..body.neck {
        neck = add(&mut b, neck, name(body, "neck", None, k), DVec3::new(0.0, chest + 0.05 * k as f64, 0.0));
    }
    let head = add(&mut b, neck, name(body, "head", None, 0), DVec3::new(0.0, chest + 0.12, 0.02));
    add(&mut b, head, "head_end".into(), DVec3::new(0.0, chest + 0.32, 0.02));
    for left in [true, false] {
        let x = if left { 1.0 } else { -1.0 };
        let side = Some(left);
        let arm = DVec3::new(x * body.arm_drop.cos(), -body.arm_drop.sin(), 0.0);
        let shoulder = add(&mut b, top, name(body, "shoulder", side, 0), DVec3::new(x * 0.03, chest - 0.03, 0.0));
        let s = DVec3::new(x * 0.18, chest - 0.05, 0.0);
        let upper = add(&mut b, shoulder, name(body, "arm", side, 0), s);
        let fore = add(&mut b, upper, name(body, "forearm", side, 0), s + arm * 0.28);
        let hand = add(&mut b, fore, name(body, "hand", side, 0), s + arm * 0.53);
        add(&mut b, hand, format!("{}_end", name(body, "hand", side, 0)), s + arm * 0.62);
        let h = DVec3::new(x * 0.1, hip - 0.05, 0.0);
        let thigh = add(&mut b, hips, name(body, "thigh", side, 0), h);
        let shin = add(&mut b, thigh, name(body, "shin", side, 0), h - DVec3::Y * body.leg * 0.5);
        let foot = add(&mut b, shin, name(body, "foot", side, 0), DVec3::new(h.x, 0.08, 0.0));
        if body.toes {
            let toes = add(&mut b, foot, name(body, "toes", side, 0), DVec3::new(h.x, 0.02, 0.12));
            add(&mut b, toes, format!("{}_end", name(body, "toes", side, 0)), DVec3::new(h.x, 0.0, 0.18));
        }
    }
    b.build().unwrap()
}

fn cmu() -> Body {
    Body { names: CMU, arm_drop: 0.0, units: 1.0, spine: 3, neck: 2, torso: 0.5, leg: 0.85, twisted: false, toes: true }
}

/// A Mixamo-named rig in an A-pose, centimetres, other bone axes, a long torso on short legs.
fn mixamo(spine: usize) -> Body {
    Body { names: MIXAMO, arm_drop: 0.8, units: 100.0, spine, neck: 1, torso: 0.7, leg: 0.6, twisted: true, toes: true }
}

/// A pose of `s` with every ball joint turned at random by up to `angle` radians a dof.
fn random_pose(s: &Skeleton, rng: &mut Lcg, angle: f64) -> Vec<f64> {
    let mut pose = vec![0.0; s.dof_count()];
    for bone in s.bones().iter().skip(1) {
        for (i, _) in bone.rotation_dofs() {
            pose[i] = rng.inside(crate::kinematics::Limit::between(-angle, angle));
        }
    }
    pose
}

fn plan(target: &Body) -> Retarget {
    let (s, t) = (humanoid(&cmu(), 1), humanoid(target, 2));
    Retarget::new(&s, &BoneMap::new(), &t, &BoneMap::new()).unwrap()
}

/// A segment's direction, bone `a` to bone `b`, by name, in the character's frame.
fn segment(s: &Skeleton, world: &[BoneWorld], frame: &CharacterFrame, a: &str, b: &str) -> DVec3 {
    let (a, b) = (s.bone_index(a).unwrap(), s.bone_index(b).unwrap());
    frame.rotation.inverse() * (world[b].start - world[a].start).normalize()
}

fn no_plant() -> RetargetSettings {
    RetargetSettings { plant_feet: false, ..RetargetSettings::default() }
}

#[test]
fn names_map_across_schemes_and_unknown_rigs_are_refused() {
    let r = plan(&mixamo(3));
    let [s, t] = r.humanoids();
    assert_eq!((s.spine.len(), t.spine.len(), s.neck.len(), t.neck.len()), (3, 3, 2, 1));
    let mapped: Vec<&str> = r.report().mapped.iter().map(|(n, _, _)| n.as_str()).collect();
    assert!(mapped.contains(&"mixamorig:LeftForeArm") && mapped.contains(&"mixamorig:RightToeBase"), "{mapped:?}");
    assert!(r.report().unmapped.iter().any(|n| n == "mixamorig:LeftHand_end"), "{:?}", r.report().unmapped);
    // A rig with other names (the fox's): the missing joints are named.
    let mut fox = SkeletonBuilder::new(BoneSpec::new("(scene)"));
    let spine = fox.add(0, BoneSpec::ball("b_Spine01_02", DVec3::Y, DMat3::IDENTITY));
    fox.add(spine, BoneSpec::ball("b_Tail01_012", DVec3::Z, DMat3::IDENTITY));
    let fox = fox.build().unwrap();
    let err = Humanoid::find(&fox, &BoneMap::new()).unwrap_err();
    let RetargetError::NotHumanoid { missing, .. } = &err else { panic!("{err}") };
    assert!(missing.contains(&"hips".to_string()) && missing.contains(&"left_upper_arm".to_string()), "{err}");
    assert!(err.to_string().contains("left_forearm"), "{err}");
    // Overrides: a bone that does not exist is refused; an override renames a joint.
    let map = BoneMap::new().with(HumanJoint::Hips, "pelvis_x");
    let t = humanoid(&mixamo(3), 2);
    assert!(matches!(Humanoid::find(&t, &map), Err(RetargetError::UnknownBone { .. })));
    let map = BoneMap::parse("# the hand's tip as the hand\nleft_hand = mixamorig:LeftHand_end\n").unwrap();
    let hand = Humanoid::find(&t, &map).unwrap().sides[0].hand;
    assert_eq!(hand, t.bone_index("mixamorig:LeftHand_end"));
}

#[test]
fn bone_map_files_name_their_bad_lines() {
    let map = BoneMap::parse("hips = torso_joint_1\n\nleft_upper_arm = arm_joint_L_2 # upper\n").unwrap();
    assert_eq!(map.entries()[1], (HumanJoint::UpperArm(Side::Left), "arm_joint_L_2".to_string()));
    for (text, line) in [("hips = a\ntail = b\n", 2), ("\n\nhips a\n", 3), ("head =\n", 1)] {
        match BoneMap::parse(text) {
            Err(RetargetError::MapFile { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn aligned_rests_point_each_limb_the_way_the_source_does() {
    // T-pose to a twisted A-pose in centimetres: every limb segment's direction in the
    // character's frame is the source's, to rounding.
    let r = plan(&mixamo(3));
    let mut rng = Lcg(7);
    let (mut state, mut out, mut world) = (RetargetState::default(), RetargetPose::default(), Vec::new());
    for _ in 0..20 {
        let pose = random_pose(r.source(), &mut rng, 0.6);
        r.retarget(&pose, 0.0, &no_plant(), &mut state, &mut out).unwrap();
        forward_kinematics(r.source(), &pose, &mut world);
        for (sa, sb, ta, tb) in [
            ("lhumerus", "lradius", "mixamorig:LeftArm", "mixamorig:LeftForeArm"),
            ("rradius", "rhand", "mixamorig:RightForeArm", "mixamorig:RightHand"),
            ("lfemur", "ltibia", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg"),
            ("rtibia", "rfoot", "mixamorig:RightLeg", "mixamorig:RightFoot"),
            ("lowerneck", "head", "mixamorig:Neck", "mixamorig:Head"),
        ] {
            let s = segment(r.source(), &world, &r.frames()[0], sa, sb);
            let t = segment(r.target(), &out.world, &r.frames()[1], ta, tb);
            assert!(s.distance(t) < 1e-9, "{sa}: {s} against {t}");
        }
    }
}

#[test]
fn a_spine_of_other_length_spreads_the_turn() {
    // Three source segments onto five and onto two: the top segment turns as the source's
    // top, and the chain from the hips to the neck points within a degree of the source's.
    for n in [2, 5] {
        let r = plan(&mixamo(n));
        let s = r.source();
        let mut pose = vec![0.0; s.dof_count()];
        for b in ["lowerback", "upperback", "thorax"] {
            let bone = &s.bones()[s.bone_index(b).unwrap()];
            pose[bone.dof_offset] = 0.25;
            pose[bone.dof_offset + 2] = 0.1;
        }
        let (mut state, mut out, mut world) = (RetargetState::default(), RetargetPose::default(), Vec::new());
        r.retarget(&pose, 0.0, &no_plant(), &mut state, &mut out).unwrap();
        forward_kinematics(s, &pose, &mut world);
        let [sf, tf] = r.frames();
        // The top segment turns within a few degrees of the source's top.
        let top = format!("mixamorig:Spine{}", n - 1);
        let turn = |w: &BoneWorld, rest: &BoneWorld, f: &CharacterFrame| {
            f.rotation.inverse() * DQuat::from_mat3(&(w.rotation * rest.rotation.transpose())) * f.rotation
        };
        let (st, tt) = (s.bone_index("thorax").unwrap(), r.target().bone_index(&top).unwrap());
        let mut source_rest = Vec::new();
        forward_kinematics(s, &vec![0.0; s.dof_count()], &mut source_rest);
        let a = turn(&world[st], &source_rest[st], sf);
        let b = turn(&out.world[tt], &r.target_rest()[tt], tf);
        assert!(a.angle_between(b).to_degrees() < 5.0, "{n}: {a} against {b}");
        // The chain from the hips to the neck points along the source's.
        let sd = segment(s, &world, sf, "hips", "lowerneck");
        let td = segment(r.target(), &out.world, tf, "mixamorig:Hips", "mixamorig:Neck");
        assert!(sd.distance(td) < 1e-4, "{n}: {sd} against {td}");
        let spread = r.report().mapped.iter().filter(|(_, j, _)| *j == HumanJoint::Spine).count();
        assert_eq!(spread, n);
    }
}

#[test]
fn root_motion_is_scaled_by_the_hip_heights_or_kept_in_place() {
    let r = plan(&mixamo(3));
    let k = r.scale();
    // Hips 0.68 m high against 0.93 m, in centimetres.
    assert!((k - 100.0 * 0.68 / 0.93).abs() < 1e-9, "{k}");
    let s = r.source();
    let mut pose = vec![0.0; s.dof_count()];
    let (mut state, mut out) = (RetargetState::default(), RetargetPose::default());
    r.retarget(&pose, 0.0, &no_plant(), &mut state, &mut out).unwrap();
    let hips = r.humanoids()[1].hips;
    let rest = out.world[hips].start;
    assert!(rest.distance(r.target_rest()[hips].start) < 1e-9);
    pose[0] = 1.0; // one metre to the character's left
    pose[1] = 0.1; // and up
    r.retarget(&pose, 0.0, &no_plant(), &mut state, &mut out).unwrap();
    let moved = out.world[hips].start - rest;
    assert!(moved.distance(DVec3::new(k, 0.1 * k, 0.0)) < 1e-9, "{moved}");
    let in_place = RetargetSettings { in_place: true, ..no_plant() };
    r.retarget(&pose, 0.0, &in_place, &mut state, &mut out).unwrap();
    let moved = out.world[hips].start - rest;
    assert!(moved.distance(DVec3::new(0.0, 0.1 * k, 0.0)) < 1e-9, "{moved}");
}

#[test]
fn planted_feet_move_only_as_the_sources_do_scaled() {
    // The source sways its hips slowly on bent legs: its feet move with them, slowly
    // enough to count as planted. The target's feet move as the source's do, scaled (its
    // own slide, no more), and stand at the source's height, scaled.
    let r = plan(&mixamo(3));
    let s = r.source();
    let dt = 1.0 / 30.0;
    let left_toes = r.target().bone_index("mixamorig:LeftToeBase").unwrap();
    // The drop of the root that keeps the source's toes at their rest height.
    let toes = s.bone_index("ltoes").unwrap();
    let (mut bent, mut world, mut rest) = (vec![0.0; s.dof_count()], Vec::new(), Vec::new());
    for side in ["l", "r"] {
        for (bone, angle) in [("femur", -0.4), ("tibia", 0.8), ("foot", -0.4)] {
            bent[s.bones()[s.bone_index(&format!("{side}{bone}")).unwrap()].dof_offset] = angle;
        }
    }
    forward_kinematics(s, &bent, &mut world);
    forward_kinematics(s, &vec![0.0; s.dof_count()], &mut rest);
    let drop = rest[toes].start.y - world[toes].start.y;
    for plant in [true, false] {
        // (The source's height exactly: no give.)
        let settings = RetargetSettings { plant_feet: plant, height_give: 0.0, ..RetargetSettings::default() };
        let (mut state, mut out) = (RetargetState::default(), RetargetPose::default());
        let (mut balls, mut source_balls) = (Vec::new(), Vec::new());
        for f in 0..60 {
            // Knees bent by 0.8 rad, the root lowered to keep the toes on the floor.
            let mut pose = bent.clone();
            pose[1] = drop;
            pose[2] = 0.05 * (f as f64 * dt * 2.0).sin();
            r.retarget(&pose, if f == 0 { 0.0 } else { dt }, &settings, &mut state, &mut out).unwrap();
            if f > 0 {
                assert_eq!(out.planted[0], plant, "frame {f}");
            }
            balls.push(out.world[left_toes].start);
            forward_kinematics(s, &pose, &mut world);
            source_balls.push(r.to_target(world[toes].start));
        }
        // (Frame 0 has no speed yet: the stance starts at frame 1.)
        let slide = balls[1..].iter().map(|b| b.distance(balls[1])).fold(0.0, f64::max);
        if plant {
            // Across the floor, each frame's move from the landing is the source's, scaled.
            let across = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
            let beyond = balls[1..]
                .iter()
                .zip(&source_balls[1..])
                .map(|(b, s)| across((*b - balls[1]) - (*s - source_balls[1])).length())
                .fold(0.0, f64::max);
            assert!(beyond < 1e-6 * r.scale(), "slid {beyond} beyond the source");
            assert!(slide > 0.04 * r.scale(), "the source's own slide, scaled, is kept: {slide}");
            // Held at the source's height above the floor, scaled (2 cm at rest).
            let lift = balls[30].y - r.target_origin().y - 0.02 * r.scale();
            assert!(lift.abs() < 1e-6 * r.scale(), "{lift}");
        } else {
            assert!(slide > 0.04 * r.scale(), "slid only {slide}");
        }
    }
}

#[test]
fn a_paused_frame_holds_the_pose_and_planting_off_forgets_it() {
    // The source steps down and sways on bent legs, the target's legs other than its own:
    // the pelvis comes down and the feet's heights give, easing frame by frame. A frame of
    // `dt` 0 (or less) repeats the last one bit for bit, in the middle of the easing.
    let r = plan(&mixamo(3));
    let s = r.source();
    let dt = 1.0 / 30.0;
    let bent = vec![0.0; s.dof_count()];
    let settings = RetargetSettings::default();
    let (mut state, mut out) = (RetargetState::default(), RetargetPose::default());
    let pose_at = |f: usize| {
        let mut pose = bent.clone();
        let t = f as f64 * dt;
        for side in ["l", "r"] {
            for (bone, angle) in [("femur", -0.3), ("tibia", 0.6), ("foot", -0.3)] {
                pose[s.bones()[s.bone_index(&format!("{side}{bone}")).unwrap()].dof_offset] =
                    angle * (1.0 - (-4.0 * t).exp());
            }
        }
        pose[1] = -0.03 * (1.0 - (-4.0 * t).exp());
        pose[2] = 0.05 * (t * 2.0).sin();
        pose
    };
    // (At frame 5 the pelvis's drop is easing back up: 0.24 to 0.20 of a unit.)
    for f in 0..6 {
        r.retarget(&pose_at(f), if f == 0 { 0.0 } else { dt }, &settings, &mut state, &mut out).unwrap();
    }
    let (last, kept) = (out.clone(), state.clone());
    assert!(state.drop > 0.1, "no drop to hold: {}", state.drop);
    for paused in [0.0, -dt, f64::NAN] {
        r.retarget(&pose_at(5), paused, &settings, &mut state, &mut out).unwrap();
        assert_eq!(out.world, last.world, "a step of {paused}");
    }
    // Playing on from the pause is playing on from the frame before it.
    let mut unpaused = (kept, RetargetPose::default());
    r.retarget(&pose_at(6), dt, &settings, &mut unpaused.0, &mut unpaused.1).unwrap();
    r.retarget(&pose_at(6), dt, &settings, &mut state, &mut out).unwrap();
    assert_eq!(out.world, unpaused.1.world);
    // Planting off, then on: it starts afresh (as after a reset), not from the old pins.
    let off = RetargetSettings { plant_feet: false, ..settings };
    r.retarget(&pose_at(7), dt, &off, &mut state, &mut out).unwrap();
    let mut fresh = (RetargetState::default(), RetargetPose::default());
    r.retarget(&pose_at(8), dt, &settings, &mut state, &mut out).unwrap();
    r.retarget(&pose_at(8), dt, &settings, &mut fresh.0, &mut fresh.1).unwrap();
    assert_eq!(out.world, fresh.1.world);
}

#[test]
fn a_foot_without_toes_plants_its_ball_not_its_ankle() {
    // The target's foot is a leaf (its joint its only point, as a glTF foot's): its ball is
    // the source's, faced and scaled. As the source rolls its planted feet, the target's ball
    // moves as the source's does, scaled, and its ankle rises and falls about it (before, the
    // ankle was held where the ball should be, and the foot turned about it).
    let source = humanoid(&cmu(), 1);
    let target = humanoid(&Body { toes: false, ..cmu() }, 2);
    let r = Retarget::new(&source, &BoneMap::new(), &target, &BoneMap::new()).unwrap();
    let settings = RetargetSettings { height_give: 0.0, ..RetargetSettings::default() };
    let (mut state, mut out) = (RetargetState::default(), RetargetPose::default());
    let (ltoes, lfoot) = (source.bone_index("ltoes").unwrap(), target.bone_index("lfoot").unwrap());
    let dt = 1.0 / 30.0;
    let (mut landed, mut ankles, mut beyond) = (None, Vec::new(), 0.0f64);
    let mut world = Vec::new();
    forward_kinematics(&source, &vec![0.0; source.dof_count()], &mut world);
    let rest = world[ltoes].start.y;
    for f in 0..90 {
        let t = f as f64 * dt;
        let mut pose = vec![0.0; source.dof_count()];
        for side in ["l", "r"] {
            for (bone, angle) in [("femur", -0.3), ("tibia", 0.6), ("foot", -0.3 + 0.25 * (t * 1.5).sin())] {
                pose[source.bones()[source.bone_index(&format!("{side}{bone}")).unwrap()].dof_offset] = angle;
            }
        }
        // The root lowered to keep the source's balls on the floor.
        forward_kinematics(&source, &pose, &mut world);
        pose[1] = rest - world[ltoes].start.y;
        forward_kinematics(&source, &pose, &mut world);
        r.retarget(&pose, if f == 0 { 0.0 } else { dt }, &settings, &mut state, &mut out).unwrap();
        if !out.planted[0] {
            continue;
        }
        let (ball, source_ball) = (r.feet[0].target_ball(&out.world), r.to_target(world[ltoes].start));
        let (b0, s0) = *landed.get_or_insert((ball, source_ball));
        beyond = beyond.max(((ball - b0) - (source_ball - s0)).length());
        ankles.push(out.world[lfoot].start.y);
    }
    assert!(ankles.len() > 60, "planted in {} frames", ankles.len());
    assert!(beyond < 1e-6, "the ball moved {beyond} beyond the source's");
    let (low, high) = ankles.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
    assert!(high - low > 0.01, "the ankle held at {low}..{high}");
}

#[test]
fn a_short_pose_is_refused() {
    let r = plan(&mixamo(3));
    let err = r.retarget(&[0.0; 3], 0.0, &no_plant(), &mut RetargetState::default(), &mut RetargetPose::default());
    assert!(matches!(err, Err(RetargetError::PoseSize { got: 3, .. })), "{err:?}");
}

/// `s` with its bones listed children first (the root kept first): an order an ASF file or a
/// builder may give, which the hierarchy, not the listing, must rule.
fn relisted(s: &Skeleton) -> Skeleton {
    let bones = s.bones();
    let n = bones.len();
    let new = |i: usize| if i == 0 { 0 } else { n - i };
    let spec = |b: &crate::kinematics::Bone| BoneSpec {
        name: b.name.clone(),
        offset: b.offset,
        direction: b.direction,
        length: b.length,
        axis: b.axis,
        rest: b.rest,
        dofs: b.dofs.clone(),
        limits: b.limits.clone(),
        cone: b.cone,
        ball: b.ball,
    };
    let mut builder = SkeletonBuilder::new(spec(&bones[0]));
    for i in (1..n).rev() {
        let at = builder.add(new(bones[i].parent.unwrap()), spec(&bones[i]));
        assert_eq!(at, new(i));
    }
    builder.build().unwrap()
}

/// A target whose bones are not listed parents first retargets as the same rig listed so.
#[test]
fn a_target_listed_children_first_retargets_as_one_listed_parents_first() {
    let (s, t) = (humanoid(&cmu(), 1), humanoid(&mixamo(3), 2));
    let u = relisted(&t);
    assert!(u.bones().iter().enumerate().any(|(i, b)| b.parent.is_some_and(|p| p > i)), "not parent-first");
    let (a, b) = (
        Retarget::new(&s, &BoneMap::new(), &t, &BoneMap::new()).unwrap(),
        Retarget::new(&s, &BoneMap::new(), &u, &BoneMap::new()).unwrap(),
    );
    let mut rng = Lcg(5);
    let (mut sa, mut sb) = (RetargetState::default(), RetargetState::default());
    let (mut oa, mut ob) = (RetargetPose::default(), RetargetPose::default());
    for frame in 0..10 {
        let pose = random_pose(&s, &mut rng, 0.5);
        let dt = if frame == 0 { 0.0 } else { 1.0 / 30.0 };
        a.retarget(&pose, dt, &RetargetSettings::default(), &mut sa, &mut oa).unwrap();
        b.retarget(&pose, dt, &RetargetSettings::default(), &mut sb, &mut ob).unwrap();
        for (i, bone) in t.bones().iter().enumerate() {
            let j = u.bone_index(&bone.name).unwrap();
            let d = oa.world[i].start.distance(ob.world[j].start);
            assert!(d < 1e-9, "{}: {} against {}", bone.name, oa.world[i].start, ob.world[j].start);
        }
    }
}

#[test]
fn a_z_up_source_plays_as_the_same_source_y_up() {
    // The same humanoid and motion, once from a Z-up exporter (its whole space turned +Y
    // onto +Z, its root's translations along its own axes): the target plays them alike,
    // feet planted, standing on the target's +Y.
    let space = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let (y_up, z_up) = (humanoid(&cmu(), 1), humanoid_standing(&cmu(), 1, space));
    let target = humanoid(&mixamo(3), 2);
    let mut rng = Lcg(7);
    let (mut poses, mut turned) = (Vec::new(), Vec::new());
    for f in 0..40 {
        let mut pose = random_pose(&y_up, &mut rng, 0.3);
        let walked = DVec3::new(0.02 * f as f64, 0.03 * (f as f64 * 0.4).sin(), 0.01 * f as f64);
        pose[..3].copy_from_slice(&walked.to_array());
        poses.extend_from_slice(&pose);
        pose[..3].copy_from_slice(&(space * walked).to_array());
        turned.extend_from_slice(&pose);
    }
    let motion = |values: &[f64], s: &Skeleton| Motion {
        values: values.to_vec(),
        dofs_per_frame: s.dof_count(),
        frame_numbers: (1..=40).collect(),
        frame_rate: 30.0,
    };
    let plan = |s: &Skeleton, m: Motion| {
        Retarget::new(s, &BoneMap::new(), &target, &BoneMap::new()).unwrap().with_motion_floor(&m)
    };
    let (a, b) = (plan(&y_up, motion(&poses, &y_up)), plan(&z_up, motion(&turned, &z_up)));
    assert!((a.scale() - b.scale()).abs() < 1e-12 * a.scale(), "{} against {}", a.scale(), b.scale());
    let settings = RetargetSettings::default();
    let (mut sa, mut sb) = (RetargetState::default(), RetargetState::default());
    let (mut oa, mut ob) = (RetargetPose::default(), RetargetPose::default());
    let mut worst = 0.0f64;
    let n = y_up.dof_count();
    for f in 0..40 {
        let dt = if f == 0 { 0.0 } else { 1.0 / 30.0 };
        a.retarget(&poses[f * n..(f + 1) * n], dt, &settings, &mut sa, &mut oa).unwrap();
        b.retarget(&turned[f * n..(f + 1) * n], dt, &settings, &mut sb, &mut ob).unwrap();
        assert_eq!(oa.planted, ob.planted, "frame {f}");
        for (p, q) in oa.world.iter().zip(&ob.world) {
            worst = worst.max(p.start.distance(q.start)).max(p.end.distance(q.end));
        }
    }
    // (To rounding: the planted legs are solved, 3e-9 of a metre measured.)
    assert!(worst < 1e-8 * a.scale(), "the Z-up source's target strays {worst} from the Y-up's");
    // The Z-up source's +Z is the target's up; without its motion, a plan takes the
    // source's space to stand on +Y.
    let way = |r: &Retarget, v: DVec3| (r.to_target(v) - r.to_target(DVec3::ZERO)).normalize();
    assert!(way(&b, DVec3::Z).distance(DVec3::Y) < 1e-12, "{}", way(&b, DVec3::Z));
    let rest_only = Retarget::new(&z_up, &BoneMap::new(), &target, &BoneMap::new()).unwrap();
    assert!(way(&rest_only, DVec3::Y).distance(DVec3::Y) < 1e-12, "{}", way(&rest_only, DVec3::Y));
    assert_eq!((a.source_up(), b.source_up(), rest_only.source_up()), (DVec3::Y, DVec3::Z, DVec3::Y));
    let told = rest_only.with_source_up(DVec3::Z);
    assert!(way(&told, DVec3::Z).distance(DVec3::Y) < 1e-12, "{}", way(&told, DVec3::Z));
    // A Y-up figure lying along +Z all through its motion (its rest upright) stays on +Y.
    let hips = y_up.bones()[y_up.bone_index("hips").unwrap()].dof_offset;
    let mut lying = poses.clone();
    for f in 0..40 {
        lying[f * n + hips] = std::f64::consts::FRAC_PI_2;
    }
    assert_eq!(plan(&y_up, motion(&lying, &y_up)).source_up(), DVec3::Y);
}

#[test]
fn a_foot_without_toes_stands_its_ankle_above_the_floor() {
    // A leaf foot's sole lies below its joint: the rig's rest stands it on its space's floor,
    // its ankle 8 cm up. Retargeted from a source at rest, each ankle stands there, as the
    // same rig's with toes does (before, the floor was counted from the ankle: 15 cm up), and
    // so from a leaf-footed source whose floor is taken from its motion (before: 7 cm low).
    let mut ankles = Vec::new();
    for (source_toes, target_toes, from_motion) in
        [(true, true, false), (true, false, false), (false, true, true), (false, false, true)]
    {
        let source = humanoid(&Body { toes: source_toes, ..cmu() }, 1);
        let target = humanoid(&Body { toes: target_toes, ..cmu() }, 2);
        let still = vec![0.0; source.dof_count()];
        let mut r = Retarget::new(&source, &BoneMap::new(), &target, &BoneMap::new()).unwrap();
        if from_motion {
            let frames = 10;
            let walk = Motion {
                values: still.repeat(frames),
                dofs_per_frame: source.dof_count(),
                frame_numbers: (1..=frames as i64).collect(),
                frame_rate: 30.0,
            };
            r = r.with_motion_floor(&walk);
        }
        let (mut state, mut out) = (RetargetState::default(), RetargetPose::default());
        r.retarget(&still, 0.0, &RetargetSettings::default(), &mut state, &mut out).unwrap();
        assert!(r.target_origin.y.abs() < 1e-9, "toes {target_toes}: the floor at {}", r.target_origin.y);
        for foot in ["lfoot", "rfoot"] {
            ankles.push((source_toes, target_toes, out.world[target.bone_index(foot).unwrap()].start.y));
        }
    }
    for (source_toes, target_toes, y) in ankles {
        assert!((y - 0.08).abs() < 1e-6, "toes {source_toes} onto {target_toes}: an ankle at {y}, not 0.08 up");
    }
}
