//! Feet on the ground (`ground_bench`'s measure): the mannequin's walk grounded on flat
//! ground, on a 15° slope and on stairs.

use crate::bench::asf_motion;
use crate::ground_measure::{course, flat, measure, slope, stairs};
use bevy_acclaim_ik::kinematics::LoadOptions;
use bevy_acclaim_ik::kinematics::ground::GroundSettings;
use bevy_acclaim_ik::kinematics::ik::IkSettings;

#[test]
fn grounding_holds_planted_feet_and_follows_the_ground() {
    let (skeleton, motion) =
        asf_motion("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc", &LoadOptions::default()).unwrap();
    let frames = 2 * (motion.frame_count() - 1);
    let settings = GroundSettings::default();
    let run = |ground, on| measure(&skeleton, &motion, frames, &ground, on, &settings);
    let (flat_raw, flat_grounded) = (run(flat(), false), run(flat(), true));
    assert!(flat_grounded.planted > frames / 2, "{} planted foot-frames", flat_grounded.planted);
    assert!(
        flat_grounded.slide <= 1.0 && flat_grounded.slide < flat_raw.slide,
        "{} against {}",
        flat_grounded.summary(),
        flat_raw.summary()
    );
    assert!(flat_grounded.penetration <= 1.0 && flat_grounded.float <= 1.0, "{}", flat_grounded.summary());
    for ground in [slope(), stairs()] {
        let (raw, grounded) = (run(ground.clone(), false), run(ground, true));
        // Far nearer the ground than the walk made on a flat floor.
        assert!(grounded.penetration < raw.penetration / 4.0, "{} against {}", grounded.summary(), raw.summary());
        assert!(grounded.pop <= 5.0 + 1e-9, "a dof turned {}° in a frame beyond the animation", grounded.pop);
    }
    // On the slope and up the stairs, the goals: at most 5 mm in, 1 cm above, 5 mm
    // of slide; with the legs in closed form (the default) and solved as one body.
    let body = GroundSettings { ik: IkSettings { closed_form_limbs: false, ..settings.ik }, ..settings };
    for settings in [settings, body] {
        for ground in [slope(), stairs(), course()] {
            let on = measure(&skeleton, &motion, frames, &ground, true, &settings);
            assert!(on.penetration <= 5.0 && on.float <= 10.0 && on.slide <= 5.0, "{}", on.summary());
            assert!(on.pop <= 5.0 + 1e-9, "{}", on.summary());
        }
    }
}

/// CMU 02_01 (a walk, in metres) played once on flat ground: the planted feet hold where
/// they landed, where the file's own slide by centimetres.
#[test]
#[ignore = "needs ../shared (CMU 02_01)"]
fn cmu_walk_planted_feet_do_not_slide() {
    let options = LoadOptions { scale: 0.0254 / 0.45, ..LoadOptions::default() };
    let (skeleton, motion) =
        asf_motion("../shared/acclaim/cmu/02/02.asf", "../shared/acclaim/cmu/02/02_01.amc", &options).unwrap();
    let frames = motion.frame_count() - 1;
    let settings = GroundSettings::default();
    let raw = measure(&skeleton, &motion, frames, &flat(), false, &settings);
    let grounded = measure(&skeleton, &motion, frames, &flat(), true, &settings);
    println!("CMU 02_01 raw {} | grounded {}", raw.summary(), grounded.summary());
    assert!(grounded.planted > frames / 2, "{} planted foot-frames", grounded.planted);
    assert!(raw.slide > 20.0, "the file's own slide: {}", raw.summary());
    assert!(grounded.slide <= 5.0 && grounded.penetration <= 5.0, "{}", grounded.summary());
    assert!(grounded.float <= 10.0, "{}", grounded.summary());
    assert!(grounded.pop <= 5.0 + 1e-9, "{}", grounded.summary());
}
