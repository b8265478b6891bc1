//! A CMU character reaches for a ball you drag with the mouse.
//!
//! `cargo run --release --features inspector --example reach_ball`
//!
//! Left-drag the ball (arrow keys and PageUp/PageDown nudge it), right-drag to orbit,
//! scroll to zoom, F1 for the world inspector. `--screenshot out.png --frames N` saves a
//! screenshot after N frames and exits.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use bevy_acclaim_ik::ui::ControlPanel;
use common::*;

fn main() {
    window_app("bevy_acclaim_ik: reach_ball")
        .add_systems(Startup, setup)
        .add_systems(Update, (pose_from_first_frame.run_if(resource_exists::<Character>), sync_obstacle_mesh))
        .run();
}

fn setup(
    mut commands: Commands,
    assets: Res<AssetServer>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut panel: ResMut<ControlPanel>,
) {
    let ball = spawn_ball(&mut commands, &mut meshes, &mut materials, Vec3::new(-0.45, 1.35, 0.35));
    let obstacle = spawn_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        ObstacleShape::Cuboid { half_extents: bevy::math::DVec3::splat(0.08) },
        Vec3::new(-0.5, 1.2, 0.12),
        false,
    );
    let character = spawn_character(&mut commands, &assets, &mut materials, ball);
    panel.character = Some(character.entity);
    panel.obstacle = Some(obstacle);
    panel.show_clearance = true;
    commands.insert_resource(character);
}
