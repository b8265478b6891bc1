//! `IkGround`: a walking mannequin's feet on a ramp given as a height function.

use super::*;
use bevy_acclaim_ik::kinematics::Side;
use bevy_acclaim_ik::kinematics::ground::Leg;

/// A 15° ramp up along +z from z = 0.6.
fn ramp(p: Vec3) -> Option<(f32, Vec3)> {
    let t = 15f32.to_radians().tan();
    if p.z < 0.6 { Some((0.0, Vec3::Y)) } else { Some((t * (p.z - 0.6), Vec3::new(0.0, 1.0, -t).normalize())) }
}

/// The mannequin walking, grounded on the ramp: the character, its skeleton and its legs.
fn walk_on_the_ramp(app: &mut App) -> (Entity, std::sync::Arc<Skeleton>, [Leg; 2]) {
    let character = load_character(app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    run_until(app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    app.world_mut().entity_mut(character).insert((MotionPlayer::new(motion), IkGround::on_height(ramp)));
    let skeleton = skeleton_of(app, character);
    let legs = [Side::Left, Side::Right].map(|s| Leg::find(&skeleton, s).unwrap());
    (character, skeleton, legs)
}

#[test]
fn a_walk_keeps_its_planted_feet_on_a_ramp() {
    let mut app = app();
    let (character, skeleton, legs) = walk_on_the_ramp(&mut app);
    let mut world = Vec::new();
    let (mut planted, mut worst_in, mut worst_above, mut raised) = (0, 0.0f64, 0.0f64, 0.0f64);
    // Two seconds at 240 Hz: onto the ramp and 0.4 m up it.
    for _ in 0..480 {
        app.update();
        let status = app.world().get::<IkGroundStatus>(character).unwrap();
        assert_eq!(status.problem, None);
        raised = raised.max(status.pelvis_offset);
        let feet = status.feet.clone();
        let pose = app.world().get::<CharacterPose>(character).unwrap();
        forward_kinematics(&skeleton, &pose.values, &mut world);
        for (leg, foot) in legs.iter().zip(&feet) {
            if !foot.stance.planted() {
                continue;
            }
            planted += 1;
            // The sole's lowest point as high above the ramp as the walk has it above its
            // floor: at most 5 mm in, 1 cm above.
            let sole = leg.sole(&world);
            let lowest = sole.iter().zip(foot.clearance).fold(f64::INFINITY, |m, (p, c)| {
                let (h, n) = ramp(p.as_vec3()).unwrap();
                m.min((p.y - f64::from(h)) * f64::from(n.y) - c.max(0.0))
            });
            worst_in = worst_in.max(-lowest);
            worst_above = worst_above.max(lowest);
        }
    }
    assert!(planted > 300, "{planted} planted foot-frames");
    assert!(worst_in <= 5e-3 && worst_above <= 1e-2, "a planted sole {worst_in} m in, {worst_above} m above");
    assert!(raised > 0.3, "the pelvis rose {raised} m with the ramp");
}

/// Holds the walk's root over the character's origin across the ground and moves the
/// character's transform instead, as a character controller carries an in-place animation.
fn carry_the_walk(mut characters: Query<(&mut CharacterPose, &SpawnedSkeleton, &mut Transform)>) {
    let mut world = Vec::new();
    for (mut pose, spawned, mut transform) in &mut characters {
        let root = &spawned.skeleton.bones()[0];
        forward_kinematics(&spawned.skeleton, &pose.values, &mut world);
        let before = world[0].start;
        for (k, c) in root.dofs.iter().enumerate() {
            if matches!(c.translation_axis(), Some(0 | 2)) {
                pose.values[root.dof_offset + k] = 0.0;
            }
        }
        forward_kinematics(&spawned.skeleton, &pose.values, &mut world);
        let shift = (before - world[0].start).as_vec3();
        transform.translation = Vec3::new(shift.x, 0.0, shift.z);
    }
}

#[test]
fn a_character_carried_by_its_transform_keeps_its_planted_feet() {
    let mut app = app();
    app.add_systems(PostUpdate, carry_the_walk.after(AcclaimIkSystems::Playback).before(AcclaimIkSystems::Solve));
    let (character, skeleton, legs) = walk_on_the_ramp(&mut app);
    let mut world = Vec::new();
    let mut landed = [None::<Vec3>; 2];
    let (mut planted, mut slide, mut travel) = (0, 0.0f32, 0.0f32);
    for _ in 0..480 {
        app.update();
        let status = app.world().get::<IkGroundStatus>(character).unwrap();
        assert_eq!(status.problem, None);
        let feet = status.feet.clone();
        let transform = *app.world().get::<Transform>(character).unwrap();
        travel = travel.max(transform.translation.length());
        let pose = app.world().get::<CharacterPose>(character).unwrap();
        forward_kinematics(&skeleton, &pose.values, &mut world);
        for (i, (leg, foot)) in legs.iter().zip(&feet).enumerate() {
            if !foot.stance.planted() {
                landed[i] = None;
                continue;
            }
            planted += 1;
            // The ball in the world, across the ground, from where it landed.
            let ball = transform.transform_point(leg.sole(&world)[1].as_vec3());
            let at = *landed[i].get_or_insert(ball);
            slide = slide.max(Vec3::new(ball.x - at.x, 0.0, ball.z - at.z).length());
        }
    }
    assert!(travel > 1.0, "the transform carried the walk {travel} m");
    assert!(planted > 300, "{planted} planted foot-frames");
    assert!(slide <= 5e-3, "a planted ball slid {slide} m in the world");
}
