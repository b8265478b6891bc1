//! The skinned mannequin picks up a ball you drag anywhere from the floor to overhead: its
//! whole body takes part. An [`IkBody`] on the glTF rig solves together the right hand's
//! reach, both feet pinned where the idle animation plants them, a free pelvis (it drops,
//! and the knees bend the way knees do, from the rig's humanoid limits), the head looking at
//! the ball, and a pole target for the right elbow (P turns it on and off).
//!
//! `cargo run --release --features inspector --example pick_up`
//!
//! Left-drag the ball (arrow keys and PageUp/PageDown nudge it), right-drag to orbit, scroll
//! to zoom, F1 for the world inspector; the panel lists the goals, their errors and the feet's
//! slip. `--screenshot out.png --frames N` saves a screenshot after N frames and exits.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

/// The index of the elbow's pole among the body's goals.
const POLE: usize = 6;

fn main() {
    let mut app = gltf_window_app("bevy_acclaim_ik: pick_up");
    app.add_systems(Startup, setup).add_systems(Update, toggle_pole).run();
}

fn setup(mut scene: SceneSetup, mut graphs: ResMut<Assets<AnimationGraph>>, assets: Res<AssetServer>) {
    // The ball starts on the floor, in front of the right foot.
    let ball = scene.ball(Vec3::new(-0.3, 0.07, 0.45));
    // Out behind the right elbow: with the pole on, the elbow swings out that way.
    let pole = scene.marker(Vec3::new(-0.9, 1.0, -0.4), Color::srgb(0.2, 0.5, 0.95));
    let mut elbow = IkGoal::pole("rradius", pole);
    elbow.enabled = false;
    let body = IkBody::new(vec![
        IkGoal::reach("rfingers_end", "root", ball),
        // Each foot held at its ankle and the ball of the foot, where the idle plants them.
        IkGoal::pin("lfoot"),
        IkGoal::pin("ltoes"),
        IkGoal::pin("rfoot"),
        IkGoal::pin("rtoes"),
        IkGoal::look_at("head", "lowerneck", Vec3::Z, ball),
        elbow,
    ])
    .with_free_root();
    let rig = scene
        .commands
        .spawn((
            WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset(MANNEQUIN_GLB))),
            // The rig's joints, with humanoid limits by name; the body's goals over them.
            IkRig::default(),
            body,
            IdleClip::first_of(MANNEQUIN_GLB, &mut graphs, &assets),
        ))
        .observe(play_idle)
        .id();
    scene.panel.character = Some(rig);
    scene.panel.show_blend = true;
}

/// P turns the elbow's pole target on and off.
fn toggle_pole(keys: Res<ButtonInput<KeyCode>>, mut bodies: Query<&mut IkBody>) {
    if keys.just_pressed(KeyCode::KeyP) {
        for mut body in &mut bodies {
            if let Some(goal) = body.goals.get_mut(POLE) {
                goal.enabled = !goal.enabled;
            }
        }
    }
}
