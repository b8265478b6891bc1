//! Several obstacles sit between the hand and the ball; the arm goes around them.
//! The panel shows the smallest clearance live.
//!
//! `cargo run --release --features inspector --example obstacles`

mod common;

use bevy::math::DVec3;
use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    posed_scene_app("bevy_acclaim_ik: obstacles").add_systems(Startup, setup).run();
}

fn setup(mut scene: SceneSetup) {
    let ball = scene.ball(Vec3::new(-0.35, 1.1, 0.45));
    let first = scene.obstacle(
        ObstacleShape::Cuboid { half_extents: DVec3::new(0.06, 0.2, 0.06) },
        Vec3::new(-0.55, 1.15, 0.2),
        true,
    );
    scene.obstacle(ObstacleShape::Sphere { radius: 0.08 }, Vec3::new(-0.3, 1.35, 0.25), true);
    let capsule =
        scene.obstacle(ObstacleShape::Capsule { half_length: 0.15, radius: 0.04 }, Vec3::new(-0.45, 0.9, 0.3), true);
    scene
        .commands
        .entity(capsule)
        .insert(Transform::from_xyz(-0.45, 0.9, 0.3).with_rotation(Quat::from_rotation_z(1.2)));
    let character = scene.character(ball, "idle.amc");
    scene.panel.character = Some(character.entity);
    scene.panel.obstacle = Some(first);
    scene.panel.show_clearance = true;
    scene.commands.insert_resource(character);
}
