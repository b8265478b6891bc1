//! Gizmos and bone meshes for seeing what the solver does (feature `render`).

use crate::ecs::{
    AcclaimIkSystems, BonePlacements, ChainCache, CharacterBone, IkChainStatus, IkChains, IkObstacle, SpawnedSkeleton,
};
use crate::kinematics::ik::{Obstacle, Shape};
use bevy::prelude::*;

/// What the debug gizmos show.
#[derive(Resource, Reflect, Debug, Clone)]
#[reflect(Resource)]
pub struct DebugGizmos {
    /// Every bone as a line.
    pub bones: bool,
    /// The active chains, highlighted.
    pub chains: bool,
    /// A line from each chain's end bone to its target.
    pub target_lines: bool,
    /// Obstacle outlines.
    pub obstacles: bool,
    /// Closest points between bones and obstacles closer than this (world units; 0 hides).
    pub contact_distance: f32,
}

impl Default for DebugGizmos {
    fn default() -> Self {
        Self { bones: false, chains: true, target_lines: true, obstacles: true, contact_distance: 0.3 }
    }
}

/// Gives each bone of a character a lit capsule mesh.
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component)]
pub struct BoneMeshes {
    /// Capsule radius in the skeleton's units.
    pub radius: f32,
    /// Capsule material.
    pub material: Handle<StandardMaterial>,
}

#[derive(Component)]
struct HasBoneMesh;

/// Draws [`DebugGizmos`] and builds [`BoneMeshes`].
pub struct AcclaimDebugPlugin;

impl Plugin for AcclaimDebugPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<DebugGizmos>()
            .register_type::<DebugGizmos>()
            .register_type::<BoneMeshes>()
            .add_systems(PostUpdate, spawn_bone_meshes.after(AcclaimIkSystems::Sync))
            // This frame's propagated transforms, not last frame's.
            .add_systems(PostUpdate, draw_gizmos.after(bevy::transform::TransformSystems::Propagate));
    }
}

fn spawn_bone_meshes(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    characters: Query<(&BoneMeshes, &SpawnedSkeleton)>,
    bones: Query<&CharacterBone, Without<HasBoneMesh>>,
) {
    for (visual, spawned) in &characters {
        for (i, &entity) in spawned.bones.iter().enumerate() {
            if bones.get(entity).is_err() {
                continue;
            }
            commands.entity(entity).insert((HasBoneMesh, Visibility::default()));
            let b = &spawned.skeleton.bones()[i];
            // A capsule from `from` along `along`, in the frame of bone entity `on`.
            let mut capsule = |on: Entity, from: Vec3, along: Vec3| {
                let length = along.length();
                if length <= 0.0 {
                    return;
                }
                let radius = visual.radius.min(length * 0.5);
                let mesh = meshes.add(Capsule3d::new(radius, (length - 2.0 * radius).max(0.0)));
                commands.entity(on).with_child((
                    Mesh3d(mesh),
                    MeshMaterial3d(visual.material.clone()),
                    Transform::from_translation(from + along * 0.5)
                        .with_rotation(Quat::from_rotation_arc(Vec3::Y, along / length)),
                ));
            };
            // A joint offset from its parent's end (BVH, glTF) is drawn on the parent, whose
            // frame it is fixed in.
            if let Some(p) = b.parent {
                let parent = &spawned.skeleton.bones()[p];
                capsule(spawned.bones[p], (parent.direction * parent.length).as_vec3(), b.offset.as_vec3());
            }
            // The bone's frame is W at its start; the tip is W·direction·length.
            capsule(entity, Vec3::ZERO, (b.direction * b.length).as_vec3());
        }
    }
}

fn draw_gizmos(
    settings: Res<DebugGizmos>,
    mut gizmos: Gizmos,
    characters: Query<(&GlobalTransform, &BonePlacements, &IkChains, &IkChainStatus, &ChainCache)>,
    targets: Query<&GlobalTransform>,
    obstacles: Query<(&IkObstacle, &GlobalTransform)>,
) {
    let world_obstacles: Vec<Obstacle> =
        obstacles.iter().filter(|(o, _)| o.enabled).map(|(o, gt)| o.to_world(gt)).collect();
    if settings.obstacles {
        for o in &world_obstacles {
            let iso = Isometry3d::new(o.center.as_vec3(), o.rotation.as_quat());
            let color = Color::srgb(1.0, 0.55, 0.1);
            match o.shape {
                Shape::Sphere { radius } => {
                    gizmos.sphere(iso, radius as f32, color);
                }
                Shape::Cuboid { half_extents } => {
                    let t = Transform::from_translation(o.center.as_vec3())
                        .with_rotation(o.rotation.as_quat())
                        .with_scale(half_extents.as_vec3() * 2.0);
                    gizmos.cube(t, color);
                }
                Shape::Capsule { half_length, radius } => {
                    gizmos.primitive_3d(&Capsule3d::new(radius as f32, 2.0 * half_length as f32), iso, color);
                }
            }
        }
    }
    for (gt, world, chains, statuses, cache) in &characters {
        let to_world = |p: Vec3| gt.transform_point(p);
        if settings.bones {
            for (s, e) in world.starts.iter().zip(&world.ends) {
                gizmos.line(to_world(*s), to_world(*e), Color::srgb(0.8, 0.8, 0.8));
            }
        }
        for ((spec, entry), status) in chains.0.iter().zip(&cache.entries).zip(&statuses.outcomes) {
            let Some(chain) = entry.chain.as_ref().filter(|_| spec.enabled) else { continue };
            if world.ends.len() <= chain.end {
                continue;
            }
            let color = if status.converged { Color::srgb(0.2, 1.0, 0.3) } else { Color::srgb(1.0, 0.2, 0.2) };
            if settings.chains {
                for &b in &chain.bones {
                    gizmos.line(to_world(world.starts[b]), to_world(world.ends[b]), color);
                }
            }
            if settings.target_lines
                && let Some(t) = spec.target.and_then(|t| targets.get(t).ok())
            {
                gizmos.line(to_world(world.ends[chain.end]), t.translation(), Color::srgb(1.0, 1.0, 0.2));
            }
        }
        if settings.contact_distance > 0.0 {
            for o in &world_obstacles {
                for (s, e) in world.starts.iter().zip(&world.ends) {
                    let (a, b) = (to_world(*s).as_dvec3(), to_world(*e).as_dvec3());
                    if (b - a).length_squared() == 0.0 {
                        continue;
                    }
                    let c = o.segment_contact(a, b);
                    if c.distance < settings.contact_distance as f64 {
                        let surface = c.point - c.normal * c.distance;
                        let color =
                            if c.distance < 0.0 { Color::srgb(1.0, 0.0, 0.0) } else { Color::srgb(0.2, 0.8, 1.0) };
                        gizmos.line(c.point.as_vec3(), surface.as_vec3(), color);
                        gizmos.sphere(Isometry3d::from_translation(c.point.as_vec3()), 0.01, color);
                    }
                }
            }
        }
    }
}
