//! Several obstacles sit between the hand and the ball; the arm goes around them.
//! The panel shows the smallest clearance live.
//!
//! `cargo run --release --features inspector --example obstacles`

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    posed_scene_app("bevy_acclaim_ik: obstacles").add_systems(Startup, setup).run();
}

fn setup(mut scene: SceneSetup) {
    let ball = scene.ball(Vec3::new(-0.35, 1.1, 0.45));
    // A post, a ball and a tilted bar between the hand and the ball. An obstacle's entity
    // places it; its `Transform` scale would multiply the sizes.
    let mut obstacle = |shape: ObstacleShape, at: Transform| {
        let look = scene.see_through(&shape);
        scene.commands.spawn((IkObstacle::new(shape), at, look)).id()
    };
    let post = obstacle(
        ObstacleShape::Cuboid { half_extents: Vec3::new(0.06, 0.2, 0.06) },
        Transform::from_xyz(-0.55, 1.15, 0.2),
    );
    obstacle(ObstacleShape::Sphere { radius: 0.08 }, Transform::from_xyz(-0.3, 1.35, 0.25));
    let bar = Transform::from_xyz(-0.45, 0.9, 0.3).with_rotation(Quat::from_rotation_z(1.2));
    obstacle(ObstacleShape::Capsule { half_length: 0.15, radius: 0.04 }, bar);
    let chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]);
    let (character, motion) = scene.character("idle.amc", chains);
    scene.stand(character, motion);
    scene.panel.obstacle = Some(post);
    scene.panel.show_clearance = true;
}
