//! The mannequin's walk (or `--asf A --amc M`) plays in a loop while the right arm keeps reaching for the ball; the
//! panel's weight slider blends from pure animation (0) to pure IK (1).
//!
//! `cargo run --release --features inspector --example mocap_reach [-- --plain-ik]`
//!
//! `--plain-ik` turns off the stiffness, the pull towards the animation, the swivel model
//! and the trunk's share, to compare.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    posed_scene_app("bevy_acclaim_ik: mocap_reach").add_systems(Startup, setup).run();
}

fn setup(mut scene: SceneSetup) {
    let ball = scene.ball(Vec3::new(-0.45, 1.35, 0.35));
    // At the default weight the hand stays on the ball (the panel's slider blends back to
    // the animation); the stiff spine and the pull towards the walk keep the rest of it.
    let mut chain = IkChain::new("lowerback", "rfingers", ball);
    if scene.args.plain_ik {
        // As before natural reaching: every joint alike, nothing pulling towards the walk.
        for bone in
            ["lowerback", "upperback", "thorax", "rclavicle", "rhumerus", "rradius", "rwrist", "rhand", "rfingers"]
        {
            chain = chain.with_stiffness(bone, 0.0);
        }
        chain.settings.pull = 0.0;
        chain.settings.arm_swivel = None;
        chain.settings.trunk_share = None;
    }
    let (character, motion) = scene.character("walk.amc", IkChains(vec![chain]));
    match &motion {
        // The walk plays in a loop, on the spot.
        Some(motion) => {
            scene
                .commands
                .entity(character)
                .insert(MotionPlayer { in_place: true, ..MotionPlayer::new(motion.clone()) });
        }
        None => eprintln!("mocap_reach: no motion to play (give --amc PATH with --asf)"),
    }
    scene.stand(character, motion);
    scene.panel.show_blend = true;
}
