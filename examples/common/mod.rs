//! Shared scene pieces of the window examples: arguments, screenshot mode, the ground,
//! lights, an orbit camera, and a ball that can be dragged with the mouse.

#![allow(dead_code)]

use bevy::ecs::system::SystemParam;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy_acclaim_ik::prelude::*;
use std::path::PathBuf;

pub mod files;
pub use files::*;

/// `--screenshot PATH`, `--frames N`, `--inspector`, and the character's files.
#[derive(Resource, Debug, Clone, Default)]
pub struct ExampleArgs {
    pub screenshot: Option<PathBuf>,
    pub frames: u32,
    /// `--inspector`: open the world inspector at start.
    pub inspector: bool,
    /// `--asf PATH [--amc PATH] [--scale S]` or `--bvh PATH [--scale S]`: a skeleton of the
    /// user's instead of the mannequin.
    pub files: CharacterFiles,
    /// `--plain-ik`: every joint equally free and no pull towards the animation (to compare).
    pub plain_ik: bool,
}

impl ExampleArgs {
    pub fn parse() -> Self {
        let mut a = ExampleArgs { frames: 120, ..default() };
        let mut args = std::env::args().skip(1);
        while let Some(flag) = args.next() {
            match flag.as_str() {
                "--inspector" => a.inspector = true,
                "--plain-ik" => a.plain_ik = true,
                "--screenshot" | "--frames" | "--asf" | "--amc" | "--bvh" | "--scale" => {
                    let Some(value) = args.next() else {
                        eprintln!("{flag} needs a value");
                        std::process::exit(2);
                    };
                    match flag.as_str() {
                        "--screenshot" => a.screenshot = Some(PathBuf::from(value)),
                        "--frames" => a.frames = value.parse().unwrap_or(120),
                        _ => a.files.set(&flag, &value),
                    }
                }
                other => eprintln!("ignoring argument `{other}`"),
            }
        }
        a.files.check();
        a
    }
}

/// After `frames` frames, saves a screenshot that is not one flat colour, then exits.
#[derive(Resource, Debug, Default)]
struct ScreenshotState {
    frame: u32,
    due: u32,
    pending: bool,
    attempts: u32,
}

pub struct ExamplePlugin;

/// A 1280×720 window with the plugin, its gizmos, the panel and [`ExamplePlugin`].
/// [`window_app`] for a scene whose character stands in its first frame and whose
/// obstacle meshes follow the panel.
pub fn posed_scene_app(title: &str) -> App {
    let mut app = window_app(title);
    app.add_systems(Update, (pose_from_first_frame.run_if(resource_exists::<Character>), sync_obstacle_mesh));
    app
}

pub fn window_app(title: &str) -> App {
    window_app_with(title, ExampleArgs::parse())
}

/// [`window_app`] for a scene of the mannequin's glTF: it refuses another skeleton's files.
pub fn gltf_window_app(title: &str) -> App {
    let args = ExampleArgs::parse();
    args.files.refuse();
    window_app_with(title, args)
}

/// [`window_app`] with arguments already parsed (and checked by the caller).
pub fn window_app_with(title: &str, args: ExampleArgs) -> App {
    let mut app = App::new();
    args.files.register_sources(&mut app);
    app.insert_resource(args);
    app.add_plugins((
        DefaultPlugins.set(WindowPlugin {
            primary_window: Some(Window { title: title.into(), resolution: (1280, 720).into(), ..default() }),
            ..default()
        }),
        AcclaimIkPlugin::default(),
        bevy_acclaim_ik::render::debug::AcclaimDebugPlugin,
        bevy_acclaim_ik::render::ui::AcclaimUiPlugin,
        ExamplePlugin,
    ));
    app
}

impl Plugin for ExamplePlugin {
    fn build(&self, app: &mut App) {
        let args = app.world().get_resource::<ExampleArgs>().cloned().unwrap_or_else(ExampleArgs::parse);
        app.insert_resource(bevy_acclaim_ik::render::ui::InspectorOpen(args.inspector))
            .insert_resource(ScreenshotState { due: args.frames, ..default() })
            .insert_resource(args)
            .insert_resource(GlobalAmbientLight { brightness: 250.0, ..default() })
            .add_plugins(MeshPickingPlugin)
            .add_systems(Startup, spawn_stage)
            .add_systems(Update, (orbit_camera, screenshot_when_due, nudge_ball));
    }
}

/// The camera orbits `focus`.
#[derive(Component, Debug, Clone)]
pub struct OrbitCamera {
    pub focus: Vec3,
    pub radius: f32,
    pub yaw: f32,
    pub pitch: f32,
}

/// The ball the character reaches for.
#[derive(Component, Debug, Clone, Copy)]
pub struct Ball;

fn spawn_stage(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(120.0, 120.0))),
        MeshMaterial3d(materials.add(StandardMaterial {
            base_color: Color::srgb(0.32, 0.36, 0.4),
            perceptual_roughness: 0.9,
            ..default()
        })),
        Pickable::IGNORE,
    ));
    commands.spawn((
        DirectionalLight { illuminance: 9000.0, shadow_maps_enabled: true, ..default() },
        Transform::from_xyz(3.0, 6.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    let orbit = OrbitCamera { focus: Vec3::new(0.0, 1.0, 0.0), radius: 3.4, yaw: 0.5, pitch: 0.2 };
    commands.spawn((Camera3d::default(), orbit_transform(&orbit), orbit));
}

fn orbit_transform(o: &OrbitCamera) -> Transform {
    let rot = Quat::from_euler(EulerRot::YXZ, o.yaw, -o.pitch, 0.0);
    Transform::from_translation(o.focus + rot * Vec3::new(0.0, 0.0, o.radius)).looking_at(o.focus, Vec3::Y)
}

/// Right or middle drag orbits, the wheel zooms (the left button drags the ball).
fn orbit_camera(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut cams: Query<(&mut OrbitCamera, &mut Transform)>,
) {
    for (mut o, mut t) in &mut cams {
        if buttons.pressed(MouseButton::Right) || buttons.pressed(MouseButton::Middle) {
            o.yaw -= motion.delta.x * 0.005;
            o.pitch = (o.pitch + motion.delta.y * 0.005).clamp(-1.4, 1.4);
        }
        if scroll.delta.y != 0.0 {
            o.radius = (o.radius * (1.0 - scroll.delta.y * 0.1)).clamp(0.5, 50.0);
        }
        *t = orbit_transform(&o);
    }
}

/// What the scenes' set-up systems spawn with.
#[derive(SystemParam)]
pub struct SceneSetup<'w, 's> {
    pub commands: Commands<'w, 's>,
    assets: Res<'w, AssetServer>,
    meshes: ResMut<'w, Assets<Mesh>>,
    materials: ResMut<'w, Assets<StandardMaterial>>,
    pub panel: ResMut<'w, bevy_acclaim_ik::render::ui::ControlPanel>,
    pub args: Res<'w, ExampleArgs>,
}

impl SceneSetup<'_, '_> {
    /// Spawns the ball at `at`: a red sphere, draggable on a plane facing the camera.
    pub fn ball(&mut self, at: Vec3) -> Entity {
        let (meshes, materials) = (&mut self.meshes, &mut self.materials);
        self.commands
            .spawn((
                Ball,
                Mesh3d(meshes.add(Sphere::new(0.06).mesh().uv(32, 16))),
                MeshMaterial3d(
                    materials.add(StandardMaterial { base_color: Color::srgb(0.95, 0.25, 0.2), ..default() }),
                ),
                Transform::from_translation(at),
            ))
            .observe(drag_ball)
            .id()
    }

    /// A small sphere of `color` at `at` (a target that is not dragged).
    pub fn marker(&mut self, at: Vec3, color: Color) -> Entity {
        let mesh = Mesh3d(self.meshes.add(Sphere::new(0.03).mesh().uv(16, 8)));
        let material = MeshMaterial3d(self.materials.add(StandardMaterial { base_color: color, ..default() }));
        self.commands.spawn((mesh, material, Transform::from_translation(at))).id()
    }

    /// `mesh` in `material`, for an entity of the scene.
    pub fn solid(&mut self, mesh: Mesh, material: StandardMaterial) -> impl Bundle {
        (Mesh3d(self.meshes.add(mesh)), MeshMaterial3d(self.materials.add(material)))
    }

    /// A see-through mesh of `shape`, for an obstacle entity.
    pub fn see_through(&mut self, shape: &ObstacleShape) -> impl Bundle {
        (
            Mesh3d(self.meshes.add(obstacle_mesh(shape))),
            MeshMaterial3d(self.materials.add(StandardMaterial {
                base_color: Color::srgba(0.2, 0.6, 1.0, 0.45),
                alpha_mode: AlphaMode::Blend,
                ..default()
            })),
            Pickable::IGNORE,
        )
    }

    /// The scene's skeleton and motion: the mannequin playing `default_motion`, or the
    /// user's `--asf`/`--amc` ([`CharacterFiles`]).
    pub fn character_files(&self, default_motion: &str) -> (Handle<SkeletonAsset>, Option<Handle<MotionAsset>>) {
        let files = &self.args.files;
        (files.skeleton(&self.assets), files.motion(&self.assets, default_motion))
    }

    /// Spawns the scene's character ([`character_files`](Self::character_files)) with its
    /// bone meshes and `extra`; gives it and its motion.
    pub fn character(&mut self, default_motion: &str, extra: impl Bundle) -> (Entity, Option<Handle<MotionAsset>>) {
        let (skeleton, motion) = self.character_files(default_motion);
        let bones = self.bone_meshes();
        (self.commands.spawn((AcclaimCharacter::new(skeleton), extra, bones)).id(), motion)
    }

    /// Capsule meshes for a character's bones.
    pub fn bone_meshes(&mut self) -> impl Bundle {
        let material = self.materials.add(StandardMaterial {
            base_color: Color::srgb(0.85, 0.75, 0.6),
            perceptual_roughness: 0.6,
            ..default()
        });
        (bevy_acclaim_ik::render::debug::BoneMeshes { radius: 0.03, material }, Visibility::default())
    }

    /// Stands `character` at the origin in frame 0 of `motion` (or its rest pose on the
    /// ground) and shows it in the panel.
    pub fn stand(&mut self, character: Entity, motion: Option<Handle<MotionAsset>>) {
        self.panel.character = Some(character);
        self.commands.insert_resource(Character { entity: character, motion, posed: false });
    }
}

fn drag_ball(
    drag: On<Pointer<Drag>>,
    mut balls: Query<&mut Transform, With<Ball>>,
    cams: Query<(&Camera, &GlobalTransform)>,
) {
    if drag.button != PointerButton::Primary {
        return;
    }
    let Ok(mut t) = balls.get_mut(drag.entity) else { return };
    let Some((camera, cam_gt)) = cams.iter().next() else { return };
    let Ok(ray) = camera.viewport_to_world(cam_gt, drag.pointer_location.position) else { return };
    let plane = InfinitePlane3d::new(cam_gt.forward());
    if let Some(d) = ray.intersect_plane(t.translation, plane) {
        t.translation = ray.get_point(d);
    }
}

/// Arrow keys, PageUp and PageDown nudge the ball.
fn nudge_ball(keys: Res<ButtonInput<KeyCode>>, time: Res<Time>, mut balls: Query<&mut Transform, With<Ball>>) {
    let mut d = Vec3::ZERO;
    for (k, v) in [
        (KeyCode::ArrowLeft, Vec3::NEG_X),
        (KeyCode::ArrowRight, Vec3::X),
        (KeyCode::ArrowUp, Vec3::NEG_Z),
        (KeyCode::ArrowDown, Vec3::Z),
        (KeyCode::PageUp, Vec3::Y),
        (KeyCode::PageDown, Vec3::NEG_Y),
    ] {
        if keys.pressed(k) {
            d += v;
        }
    }
    for mut t in &mut balls {
        t.translation += d * time.delta_secs() * 0.5;
    }
}

fn screenshot_when_due(mut commands: Commands, args: Res<ExampleArgs>, mut state: ResMut<ScreenshotState>) {
    let Some(path) = args.screenshot.clone() else { return };
    state.frame += 1;
    if state.pending || state.frame < state.due {
        return;
    }
    state.pending = true;
    commands.spawn(Screenshot::primary_window()).observe(
        move |shot: On<ScreenshotCaptured>, mut state: ResMut<ScreenshotState>, mut exit: MessageWriter<AppExit>| {
            let Ok(img) = shot.image.clone().try_into_dynamic() else {
                error!("screenshot: unsupported image format");
                exit.write(AppExit::error());
                return;
            };
            let rgb = img.to_rgb8();
            let first = rgb.pixels().next().copied();
            let flat = rgb.pixels().all(|p| Some(*p) == first);
            if flat && state.attempts < 30 {
                // Pipelines are still compiling (lavapipe): try again a bit later.
                state.attempts += 1;
                state.pending = false;
                state.due = state.frame + 20;
                return;
            }
            match rgb.save(&path) {
                Ok(()) => info!("screenshot saved to {}", path.display()),
                Err(e) => error!("screenshot: {e}"),
            }
            exit.write(if flat { AppExit::error() } else { AppExit::Success });
        },
    );
}

/// Keeps an obstacle's mesh matching its shape, and hides it when disabled.
pub fn sync_obstacle_mesh(
    mut meshes: ResMut<Assets<Mesh>>,
    mut obstacles: Query<(&IkObstacle, &mut Mesh3d, &mut Visibility), Changed<IkObstacle>>,
) {
    for (o, mut mesh, mut vis) in &mut obstacles {
        *mesh = Mesh3d(meshes.add(obstacle_mesh(&o.shape)));
        *vis = if o.enabled { Visibility::Inherited } else { Visibility::Hidden };
    }
}

pub fn obstacle_mesh(shape: &ObstacleShape) -> Mesh {
    match *shape {
        ObstacleShape::Sphere { radius } => Sphere::new(radius).mesh().uv(32, 16),
        ObstacleShape::Cuboid { half_extents } => Cuboid::from_size(half_extents * 2.0).mesh().build(),
        ObstacleShape::Capsule { half_length, radius } => Capsule3d::new(radius, 2.0 * half_length).mesh().build(),
    }
}

/// The scene's character (the mannequin, or the user's `--asf`), standing at the origin,
/// posed from frame 0 of its motion, or from its rest pose lifted onto the ground.
#[derive(Resource, Debug, Clone)]
pub struct Character {
    pub entity: Entity,
    pub motion: Option<Handle<MotionAsset>>,
    pub posed: bool,
}

/// Once the skeleton (and motion) are in: frame 0 as the base pose, moved over the origin;
/// without a motion, the rest pose with its lowest point on the ground.
pub fn pose_from_first_frame(
    mut character: ResMut<Character>,
    motions: Res<Assets<MotionAsset>>,
    mut poses: Query<(&mut CharacterPose, &bevy_acclaim_ik::ecs::SpawnedSkeleton, Option<&mut ChainCache>)>,
    mut panel: ResMut<bevy_acclaim_ik::render::ui::ControlPanel>,
) {
    if character.posed {
        return;
    }
    let Ok((mut pose, spawned, cache)) = poses.get_mut(character.entity) else { return };
    let skeleton = &spawned.skeleton;
    let root = &skeleton.bones()[0];
    let slot =
        |axis: usize| root.dofs.iter().position(|d| d.translation_axis() == Some(axis)).map(|k| root.dof_offset + k);
    let frame = match &character.motion {
        Some(handle) => {
            let Some(m) = motions.get(handle) else { return };
            let Some(first) = m.motion.get(0) else {
                error!("the motion has no frames");
                character.motion = None;
                return;
            };
            let mut frame = first.to_vec();
            for k in [slot(0), slot(2)].into_iter().flatten() {
                frame[k] = 0.0;
            }
            frame
        }
        None => {
            let mut frame = vec![0.0; skeleton.dof_count()];
            let mut world = Vec::new();
            bevy_acclaim_ik::kinematics::forward_kinematics(skeleton, &frame, &mut world);
            let lowest = world.iter().map(|b| b.end.y.min(b.start.y)).fold(0.0, f64::min);
            if let Some(k) = slot(1) {
                frame[k] = -lowest;
            }
            frame
        }
    };
    pose.animated.clone_from(&frame);
    pose.values.clone_from(&frame);
    // Solves from before (from the rest pose) are no warm start for this one.
    if let Some(mut cache) = cache {
        cache.forget_warm_starts();
    }
    panel.reset_pose = frame;
    character.posed = true;
}

/// The skinned mannequin's glTF (the project's own, see `make_mannequin`).
pub const MANNEQUIN_GLB: &str = "mannequin/mannequin.glb";

/// A glTF scene's clip to start once the scene has spawned (see [`play_idle`]).
#[derive(Component)]
pub struct IdleClip {
    graph: Handle<AnimationGraph>,
    node: AnimationNodeIndex,
}

impl IdleClip {
    /// The first animation of the glTF at `path` (the mannequin's is `idle`).
    pub fn first_of(path: &'static str, graphs: &mut Assets<AnimationGraph>, assets: &AssetServer) -> Self {
        let (graph, node) = AnimationGraph::from_clip(assets.load(GltfAssetLabel::Animation(0).from_asset(path)));
        Self { graph: graphs.add(graph), node }
    }
}

/// Starts the [`IdleClip`] on the scene's animation player once the scene is spawned (an
/// observer for the entity holding the scene).
pub fn play_idle(
    ready: On<bevy::world_serialization::WorldInstanceReady>,
    mut commands: Commands,
    idle: Query<&IdleClip>,
    children: Query<&Children>,
    mut players: Query<&mut AnimationPlayer>,
) {
    let Ok(idle) = idle.get(ready.entity) else { return };
    for entity in children.iter_descendants(ready.entity) {
        if let Ok(mut player) = players.get_mut(entity) {
            player.play(idle.node).repeat();
            commands.entity(entity).insert(AnimationGraphHandle(idle.graph.clone()));
        }
    }
}
