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
    // The ball: any entity with a `Transform` can be a chain's target.
    let ball = scene.ball(Vec3::new(-0.45, 1.35, 0.35));
    // A box between the hand and the ball, off until the panel turns it on.
    let shape = ObstacleShape::Cuboid { half_extents: Vec3::splat(0.08) };
    let look = scene.see_through(&shape);
    let obstacle =
        scene.commands.spawn((IkObstacle { shape, enabled: false }, Transform::from_xyz(-0.5, 1.2, 0.12), look)).id();
    // The character (the mannequin, or `--asf`): its right arm reaches from the lower back.
    let chains = IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]);
    let (character, motion) = scene.character("idle.amc", chains);
    scene.stand(character, motion);
    scene.panel.obstacle = Some(obstacle);
    scene.panel.show_clearance = true;
}
