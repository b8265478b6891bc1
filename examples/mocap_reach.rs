//! A CMU walk plays in a loop while the right arm keeps reaching for the ball; the
//! panel's weight slider blends from pure animation (0) to pure IK (1).
//!
//! `cargo run --release --features inspector --example mocap_reach`

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use bevy_acclaim_ik::ui::ControlPanel;
use common::*;

fn main() {
    window_app("bevy_acclaim_ik: mocap_reach").add_systems(Startup, setup).run();
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut panel: ResMut<ControlPanel>,
) {
    let ball = spawn_ball(&mut commands, &mut meshes, &mut materials, Vec3::new(-0.45, 1.35, 0.35));
    let character = spawn_character(&mut commands, &assets, &mut materials, ball);
    // Walk on the spot at the first frame's place, so the ball stays in reach.
    let mut player = MotionPlayer::new(character.motion.clone());
    player.in_place = true;
    let mut chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]);
    chains.0[0].weight = 0.8;
    commands.entity(character.entity).insert((player, chains));
    panel.character = Some(character.entity);
    panel.show_weight = true;
}
