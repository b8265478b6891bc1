//! `IkGround`: a walking mannequin's feet on a ramp given as a height function.

use super::*;
use bevy_acclaim_ik::kinematics::Side;
use bevy_acclaim_ik::kinematics::ground::Leg;

/// A 15° ramp up along +z from z = 0.6.
fn ramp(p: Vec3) -> Option<(f32, Vec3)> {
    let t = 15f32.to_radians().tan();
    if p.z < 0.6 { Some((0.0, Vec3::Y)) } else { Some((t * (p.z - 0.6), Vec3::new(0.0, 1.0, -t).normalize())) }
}

#[test]
fn a_walk_keeps_its_planted_feet_on_a_ramp() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    app.world_mut().entity_mut(character).insert((MotionPlayer::new(motion), IkGround::on_height(ramp)));
    let skeleton = skeleton_of(&app, character);
    let legs = [Side::Left, Side::Right].map(|s| Leg::find(&skeleton, s).unwrap());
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
