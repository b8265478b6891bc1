//! The skinned mannequin (`assets/mannequin/mannequin.glb`, loaded with Bevy's glTF loader)
//! plays its idle animation through an `AnimationPlayer`, and its right hand reaches for a
//! ball you drag with the mouse: IK on a glTF rig with [`IkRig`].
//!
//! `cargo run --release --features inspector --example gltf_reach`
//!
//! Left-drag the ball, right-drag to orbit, scroll to zoom, F1 for the world inspector; the
//! panel sets the blend over the animation, the solver and the obstacle. `--screenshot
//! out.png --frames N` saves a screenshot after N frames and exits.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

fn main() {
    let mut app = gltf_window_app("bevy_acclaim_ik: gltf_reach");
    app.add_systems(Startup, setup).add_systems(Update, sync_obstacle_mesh).run();
}

fn setup(mut scene: SceneSetup, mut graphs: ResMut<Assets<AnimationGraph>>, assets: Res<AssetServer>) {
    let ball = scene.ball(Vec3::new(-0.45, 1.35, 0.35));
    let shape = ObstacleShape::Cuboid { half_extents: Vec3::splat(0.08) };
    let look = scene.see_through(&shape);
    let obstacle =
        scene.commands.spawn((IkObstacle { shape, enabled: false }, Transform::from_xyz(-0.5, 1.2, 0.12), look)).id();
    let rig = scene
        .commands
        .spawn((
            WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset(MANNEQUIN_GLB))),
            // IK on the scene's joints: from the lower back to the right fingertips.
            IkRig::default(),
            IkChains(vec![IkChain::new("lowerback", "rfingers_end", ball)]),
            IdleClip::first_of(MANNEQUIN_GLB, &mut graphs, &assets),
        ))
        .observe(play_idle)
        .id();
    scene.panel.character = Some(rig);
    scene.panel.obstacle = Some(obstacle);
    scene.panel.show_blend = true;
    scene.panel.show_clearance = true;
}
