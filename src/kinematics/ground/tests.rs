//! The ground shapes, and the grounder on the mannequin's walk.

use super::*;
use crate::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use crate::kinematics::{LoadOptions, Skeleton, forward_kinematics};
use glam::DAffine3;

#[test]
fn a_profile_has_slopes_and_stairs() {
    let p = Profile::new(DVec3::ZERO, DVec3::Z).flat(1.0).slope(0.25f64.atan(), 2.0).stairs(0.2, 0.3, 2);
    let at = |z: f64| p.ground(DVec3::new(5.0, 9.0, z)).unwrap();
    assert_eq!(at(-3.0), GroundHit::flat(0.0));
    assert_eq!(at(0.5).height, 0.0);
    assert!((at(2.0).height - 0.25).abs() < 1e-12);
    let n = at(2.0).normal;
    assert!((n - DVec3::new(0.0, 1.0, -0.25).normalize()).length() < 1e-12, "{n}");
    // On a riser the upper step counts; past the end it stays flat.
    assert!((at(3.0).height - 0.7).abs() < 1e-12);
    assert!((at(3.1).height - 0.7).abs() < 1e-12);
    assert!((at(3.3).height - 0.9).abs() < 1e-12);
    assert!((at(50.0).height - 0.9).abs() < 1e-12);
    assert_eq!(at(3.1).normal, DVec3::Y);
}

fn walk() -> (Skeleton, crate::kinematics::Motion) {
    let asf = parse_asf(include_bytes!("../../../assets/mannequin/mannequin.asf")).unwrap();
    let amc = parse_amc(include_bytes!("../../../assets/mannequin/walk.amc"), &asf).unwrap();
    let skeleton = skeleton_from_asf(&asf, &LoadOptions::default()).unwrap();
    let motion = motion_from_amc(&amc, &skeleton, &LoadOptions::default());
    (skeleton, motion)
}

#[test]
fn stance_comes_from_the_animation() {
    let (skeleton, motion) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let settings = GroundSettings::default();
    let mut planted = [0usize; 2];
    for f in 0..motion.frame_count() {
        let mut pose = motion.frame(f).to_vec();
        grounder.ground(&skeleton, &mut pose, 0.0, 1.0 / motion.frame_rate, &Profile::level(0.0), &settings).unwrap();
        for (n, foot) in planted.iter_mut().zip(grounder.feet()) {
            *n += foot.stance.planted() as usize;
        }
    }
    // Each foot is planted for about the first 62 % of its cycle (until its toe leaves).
    for n in planted {
        assert!((55..=80).contains(&n), "{n} of 121 frames planted");
    }
}

#[test]
fn flat_ground_leaves_the_walk_as_it_is() {
    let (skeleton, motion) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let settings = GroundSettings::default();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut worst = 0.0f64;
    for f in 0..motion.frame_count() {
        let mut pose = motion.frame(f).to_vec();
        grounder.ground(&skeleton, &mut pose, 0.0, 1.0 / motion.frame_rate, &Profile::level(0.0), &settings).unwrap();
        forward_kinematics(&skeleton, motion.frame(f), &mut a);
        forward_kinematics(&skeleton, &pose, &mut b);
        for leg in grounder.legs() {
            for (p, q) in leg.sole(&a).iter().zip(leg.sole(&b)) {
                worst = worst.max((*p - q).length());
            }
        }
    }
    // Only the pins' mending of the walk's own slide (2.5 mm) and its blend move a sole.
    assert!(worst < 5e-3, "a sole point moved {worst} m on the floor the walk was made on");
}

#[test]
fn bad_frames_are_refused() {
    let (skeleton, motion) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let flat = Profile::level(0.0);
    let settings = GroundSettings::default();
    let mut pose = motion.frame(0).to_vec();
    assert!(grounder.ground(&skeleton, &mut pose, 0.0, -0.01, &flat, &settings).is_err());
    let flattened = DAffine3::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(grounder.ground_placed(&skeleton, &mut pose, flattened, 0.0, 0.01, &flat, &settings).is_err());
    assert!(grounder.ground(&skeleton, &mut pose, f64::NAN, 0.01, &flat, &settings).is_err());
    assert!(grounder.ground(&skeleton, &mut pose[1..], 0.0, 0.01, &flat, &settings).is_err());
    let bad = GroundSettings { lift_speed: 0.1, plant_speed: 0.2, ..settings };
    assert!(grounder.ground(&skeleton, &mut pose, 0.0, 0.01, &flat, &bad).is_err());
    assert_eq!(pose, motion.frame(0), "a refused frame leaves the pose alone");
}

#[test]
fn a_jump_starts_the_feet_afresh() {
    let (skeleton, motion) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let (flat, settings, dt) = (Profile::level(0.0), GroundSettings::default(), 1.0 / motion.frame_rate);
    for f in 0..40 {
        let mut pose = motion.frame(f).to_vec();
        grounder.ground(&skeleton, &mut pose, 0.0, dt, &flat, &settings).unwrap();
    }
    assert!(grounder.feet().iter().any(|f| f.pin.is_some()), "a foot is planted before the jump");
    // The walk carried 5 m on in one frame: no foot is held back where it was.
    let mut pose = motion.frame(40).to_vec();
    pose[2] += 5.0;
    grounder.ground(&skeleton, &mut pose, 0.0, dt, &flat, &settings).unwrap();
    let mut world = Vec::new();
    forward_kinematics(&skeleton, &pose, &mut world);
    for (leg, foot) in grounder.legs().iter().zip(grounder.feet()) {
        let ball = leg.sole(&world)[1];
        assert!(
            (foot.target - ball).length() < 0.01,
            "a ball sent {} m from where the walk has it",
            (foot.target - ball).length()
        );
    }
}

#[test]
fn a_grounder_serves_its_own_skeleton() {
    let (skeleton, motion) = walk();
    let (other, _) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let mut pose = motion.frame(0).to_vec();
    let flat = Profile::level(0.0);
    assert!(grounder.ground(&other, &mut pose, 0.0, 0.01, &flat, &GroundSettings::default()).is_err());
    assert_eq!(pose, motion.frame(0));
}

/// The walk over a 15° slope twice: as it is, and in place (its root held over the origin
/// across the ground) with the character's placement carrying it.
#[test]
fn an_in_place_walk_carried_by_its_placement_is_grounded_alike() {
    let (skeleton, motion) = walk();
    let slope = Profile::new(DVec3::ZERO, DVec3::Z).flat(0.2).slope(15f64.to_radians(), 8.0);
    let across: Vec<usize> = skeleton.bones()[0]
        .dofs
        .iter()
        .enumerate()
        .filter(|(_, c)| matches!(c.translation_axis(), Some(0 | 2)))
        .map(|(k, _)| skeleton.bones()[0].dof_offset + k)
        .collect();
    assert_eq!(across.len(), 2, "the root moves across the ground");
    let (settings, dt) = (GroundSettings::default(), 1.0 / motion.frame_rate);
    let (mut carried, mut placed) = (Grounder::humanoid(&skeleton).unwrap(), Grounder::humanoid(&skeleton).unwrap());
    let (mut a, mut b, mut held) = (Vec::new(), Vec::new(), Vec::new());
    let mut worst = 0.0f64;
    let mut planted = 0;
    for f in 0..motion.frame_count() {
        let mut pose = motion.frame(f).to_vec();
        carried.ground(&skeleton, &mut pose, 0.0, dt, &slope, &settings).unwrap();
        forward_kinematics(&skeleton, &pose, &mut a);
        let mut in_place = motion.frame(f).to_vec();
        forward_kinematics(&skeleton, &in_place, &mut held);
        let root = held[0].start;
        for &d in &across {
            in_place[d] = 0.0;
        }
        forward_kinematics(&skeleton, &in_place, &mut held);
        let shift = root - held[0].start;
        let placement = DAffine3::from_translation(shift);
        let local = |p: DVec3| slope.ground(p + shift).map(|h| GroundHit { height: h.height - shift.y, ..h });
        placed.ground_placed(&skeleton, &mut in_place, placement, 0.0, dt, &local, &settings).unwrap();
        forward_kinematics(&skeleton, &in_place, &mut b);
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x.end - (y.end + shift)).length());
        }
        for (p, q) in carried.feet().iter().zip(placed.feet()) {
            assert_eq!(p.stance.planted(), q.stance.planted(), "frame {f}");
            planted += p.stance.planted() as usize;
            if let (Some(p), Some(q)) = (p.pin, q.pin) {
                assert!((p - q).length() < 1e-6, "frame {f}: pins {p} and {q}");
            }
        }
    }
    assert!(planted > 100, "{planted} planted foot-frames");
    assert!(worst < 1e-6, "the two differ by {worst}");
}

#[test]
fn a_paused_frame_keeps_the_feet_as_they_were() {
    let (skeleton, motion) = walk();
    let mut grounder = Grounder::humanoid(&skeleton).unwrap();
    let slope = Profile::new(DVec3::ZERO, DVec3::Z).flat(0.2).slope(15f64.to_radians(), 8.0);
    let (settings, dt) = (GroundSettings::default(), 1.0 / motion.frame_rate);
    let mut last = Vec::new();
    for f in 0..30 {
        last = motion.frame(f).to_vec();
        grounder.ground(&skeleton, &mut last, 0.0, dt, &slope, &settings).unwrap();
    }
    let feet = grounder.feet().to_vec();
    for _ in 0..3 {
        let mut pose = motion.frame(29).to_vec();
        grounder.ground(&skeleton, &mut pose, 0.0, 0.0, &slope, &settings).unwrap();
        // Grounded still (the feet tilted to the slope), as the last frame was.
        let apart = pose.iter().zip(&last).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(apart < 0.5f64.to_radians(), "a paused frame moved a dof by {apart} rad");
        let grounded = pose.iter().zip(motion.frame(29)).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(grounded > 5f64.to_radians(), "the paused pose is {grounded} rad from the animation's");
        for (p, q) in grounder.feet().iter().zip(&feet) {
            assert_eq!((p.stance, p.pin), (q.stance, q.pin));
        }
    }
}

#[test]
fn a_closed_form_leg_pins_the_ball_and_turns_the_foot() {
    // Each leg sent from one frame of the walk to where another frame has its ball and its
    // foot's turn (in the first frame's hips): both goals met, without iterating.
    let (skeleton, motion) = walk();
    let mut rest = Vec::new();
    forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut rest);
    let (mut world, mut scratch) = (Vec::new(), Vec::new());
    let mut worst = (0.0f64, 0.0f64);
    let mut solves = 0;
    for side in [crate::kinematics::Side::Left, crate::kinematics::Side::Right] {
        let leg = Leg::find(&skeleton, side).unwrap();
        let closed =
            super::closed::ClosedLeg::new(&skeleton, &leg, &rest).expect("the mannequin's leg has a closed form");
        let dofs: Vec<usize> = [leg.thigh, leg.shin, leg.foot]
            .iter()
            .flat_map(|&b| {
                let bone = &skeleton.bones()[b];
                bone.dof_offset..bone.dof_offset + bone.dofs.len()
            })
            .collect();
        for f in (0..motion.frame_count() - 6).step_by(3) {
            let start = motion.frame(f).to_vec();
            let mut answer = start.clone();
            for &d in &dofs {
                answer[d] = motion.frame(f + 6)[d];
            }
            forward_kinematics(&skeleton, &answer, &mut world);
            let (ball, turn) = (leg.sole(&world)[1], glam::DQuat::from_mat3(&world[leg.foot].rotation));
            let mut pose = start.clone();
            let miss =
                closed.solve(&skeleton, &mut pose, ball, turn, &Default::default(), &mut scratch).expect("reachable");
            forward_kinematics(&skeleton, &pose, &mut world);
            let at = leg.sole(&world)[1];
            assert!((at - ball).length() <= miss.slip + 1e-12, "the miss is the FK's");
            worst = (worst.0.max(miss.slip), worst.1.max(miss.turn));
            solves += 1;
        }
    }
    assert!(solves > 20);
    assert!(worst.0 < 1e-9 && worst.1 < 1e-7, "{worst:?}");
}
