//! Several obstacles sit between the hand and the ball; the arm goes around them.
//! The panel shows the smallest clearance live.
//!
//! `cargo run --release --features inspector --example obstacles`

mod common;

use bevy::math::DVec3;
use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use bevy_acclaim_ik::ui::ControlPanel;
use common::*;

fn main() {
    window_app("bevy_acclaim_ik: obstacles")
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
    let ball = spawn_ball(&mut commands, &mut meshes, &mut materials, Vec3::new(-0.35, 1.1, 0.45));
    let first = spawn_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        ObstacleShape::Cuboid { half_extents: DVec3::new(0.06, 0.2, 0.06) },
        Vec3::new(-0.55, 1.15, 0.2),
        true,
    );
    spawn_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        ObstacleShape::Sphere { radius: 0.08 },
        Vec3::new(-0.3, 1.35, 0.25),
        true,
    );
    let capsule = spawn_obstacle(
        &mut commands,
        &mut meshes,
        &mut materials,
        ObstacleShape::Capsule { half_length: 0.15, radius: 0.04 },
        Vec3::new(-0.45, 0.9, 0.3),
        true,
    );
    commands.entity(capsule).insert(Transform::from_xyz(-0.45, 0.9, 0.3).with_rotation(Quat::from_rotation_z(1.2)));
    let character = spawn_character(&mut commands, &assets, &mut materials, ball);
    panel.character = Some(character.entity);
    panel.obstacle = Some(first);
    panel.show_clearance = true;
    commands.insert_resource(character);
}
