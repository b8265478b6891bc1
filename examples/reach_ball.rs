//! The mannequin (or `--asf PATH [--amc PATH] [--scale S]`) reaches for a ball you drag with the mouse.
//!
//! `cargo run --release --features inspector --example reach_ball`
//!
//! Left-drag the ball (arrow keys and PageUp/PageDown nudge it), right-drag to orbit,
//! scroll to zoom, F1 for the world inspector. `--screenshot out.png --frames N` saves a
//! screenshot after N frames and exits.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    posed_scene_app("bevy_acclaim_ik: reach_ball").add_systems(Startup, setup).run();
}

fn setup(mut scene: SceneSetup) {
    let ball = scene.ball(Vec3::new(-0.45, 1.35, 0.35));
    let obstacle = scene.obstacle(
        ObstacleShape::Cuboid { half_extents: bevy::math::DVec3::splat(0.08) },
        Vec3::new(-0.5, 1.2, 0.12),
        false,
    );
    let character = scene.character(ball, "idle.amc");
    scene.panel.character = Some(character.entity);
    scene.panel.obstacle = Some(obstacle);
    scene.panel.show_clearance = true;
    scene.commands.insert_resource(character);
}
