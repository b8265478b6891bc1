//! The mannequin's walk (or `--asf A --amc M`) plays in a loop while the right arm keeps reaching for the ball; the
//! panel's weight slider blends from pure animation (0) to pure IK (1).
//!
//! `cargo run --release --features inspector --example mocap_reach`

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    posed_scene_app("bevy_acclaim_ik: mocap_reach").add_systems(Startup, setup).run();
}

fn setup(mut scene: SceneSetup) {
    let ball = scene.ball(Vec3::new(-0.45, 1.35, 0.35));
    let (skeleton, motion) = scene.character_files("walk.amc");
    let bones = scene.bone_meshes();

    let chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball).with_weight(0.8)]);
    let character = scene.commands.spawn((AcclaimCharacter::new(skeleton), chains, bones)).id();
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
    scene.panel.show_weight = true;
}
