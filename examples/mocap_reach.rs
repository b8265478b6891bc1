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
    let character = scene.character(ball, "walk.amc");
    // Walk on the spot at the first frame's place, so the ball stays in reach.
    let mut chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]);
    chains.0[0].weight = 0.8;
    scene.commands.entity(character.entity).insert(chains);
    match &character.motion {
        Some(motion) => {
            let mut player = MotionPlayer::new(motion.clone());
            player.in_place = true;
            scene.commands.entity(character.entity).insert(player);
        }
        None => eprintln!("mocap_reach: no motion to play (give --amc PATH with --asf)"),
    }
    scene.panel.character = Some(character.entity);
    scene.panel.show_weight = true;
    scene.commands.insert_resource(character);
}
