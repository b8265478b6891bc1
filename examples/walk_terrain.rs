//! The mannequin walks over a 15° slope, a landing and a flight of stairs, its feet on the
//! ground: planted feet stay where they land, soles follow the slope, and the pelvis moves
//! as the lower foot needs. The ground comes from Bevy's mesh ray casts against the course.
//!
//! `cargo run --release --features inspector --example walk_terrain`
//!
//! `G` turns grounding off and on; right-drag orbits, scroll zooms, F1 opens the inspector.
//! `--screenshot out.png --frames N` saves a screenshot after N frames and exits.

mod common;
#[path = "common/ground_measure.rs"]
mod ground_measure;

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy_acclaim_ik::prelude::*;
use common::*;

/// The course's half width.
const HALF_WIDTH: f32 = 0.7;

/// The walker, and where its walk starts over.
#[derive(Component)]
struct Walker {
    end: f32,
}

fn main() {
    window_app("bevy_acclaim_ik: walk_terrain")
        .add_systems(Startup, setup)
        .add_systems(Update, (walk_on, toggle))
        .run();
}

fn setup(mut scene: SceneSetup) {
    let course = ground_measure::course();
    let material = StandardMaterial {
        base_color: Color::srgb(0.55, 0.5, 0.42),
        perceptual_roughness: 0.95,
        double_sided: true,
        cull_mode: None,
        ..default()
    };
    // Lifted a hair above the stage's floor, so the rays meet the course first.
    let solid = scene.solid(course_mesh(&course), material);
    scene.commands.spawn((solid, Transform::from_xyz(0.0, 0.001, 0.0)));
    let end = course.points().last().map_or(8.0, |p| p[0]) as f32 + course.origin().z as f32 - 1.0;
    let (character, motion) = scene.character("walk.amc", (IkGround::default(), Walker { end }));
    if let Some(motion) = motion {
        scene.commands.entity(character).insert(MotionPlayer::new(motion));
    }
    scene.panel.character = Some(character);
}

/// The camera follows the walker from its side; past the course's end it starts over.
fn walk_on(
    mut walkers: Query<(&CharacterPose, &mut MotionPlayer, &Walker)>,
    mut cameras: Query<&mut OrbitCamera>,
    mut placed: Local<bool>,
) {
    for (pose, mut player, walker) in &mut walkers {
        let Some(&z) = pose.values.get(2) else { continue };
        let y = pose.values.get(1).copied().unwrap_or(1.0);
        if z as f32 > walker.end {
            player.time = 0.0;
        }
        for mut camera in &mut cameras {
            camera.focus = Vec3::new(0.0, y as f32 - 0.3, z as f32);
            if !*placed {
                (camera.radius, camera.yaw, camera.pitch) = (3.6, 1.2, 0.25);
            }
        }
        *placed = true;
    }
}

/// `G` turns grounding off and on.
fn toggle(keys: Res<ButtonInput<KeyCode>>, mut grounds: Query<&mut IkGround>) {
    if keys.just_pressed(KeyCode::KeyG) {
        for mut g in &mut grounds {
            g.enabled = !g.enabled;
        }
    }
}

/// The course as a solid: its top (treads, slopes and risers) and its two sides, down to 0.
fn course_mesh(course: &Profile) -> Mesh {
    let (o, points) = (course.origin().as_vec3(), course.points());
    let at = |s: f64, y: f64, x: f32| Vec3::new(x, y as f32, o.z + s as f32);
    let (mut positions, mut indices) = (Vec::<Vec3>::new(), Vec::<u32>::new());
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        let n = positions.len() as u32;
        positions.extend([a, b, c, d]);
        indices.extend([n, n + 1, n + 2, n, n + 2, n + 3]);
    };
    for w in points.windows(2) {
        let ([s0, y0], [s1, y1]) = (w[0], w[1]);
        // The top, facing up (or, on a riser, towards -z).
        quad(at(s0, y0, HALF_WIDTH), at(s0, y0, -HALF_WIDTH), at(s1, y1, -HALF_WIDTH), at(s1, y1, HALF_WIDTH));
        if s1 > s0 {
            quad(at(s1, 0.0, HALF_WIDTH), at(s0, 0.0, HALF_WIDTH), at(s0, y0, HALF_WIDTH), at(s1, y1, HALF_WIDTH));
            quad(at(s0, 0.0, -HALF_WIDTH), at(s1, 0.0, -HALF_WIDTH), at(s1, y1, -HALF_WIDTH), at(s0, y0, -HALF_WIDTH));
        }
    }
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
        .with_inserted_indices(Indices::U32(indices));
    mesh.duplicate_vertices();
    mesh.compute_flat_normals();
    mesh
}
