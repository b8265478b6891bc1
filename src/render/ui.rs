//! The egui control panel and the world inspector (features `render`, `inspector`).

use crate::ecs::ChainEnds;
use crate::ecs::{
    AcclaimCharacter, AcclaimIkSystems, ChainCache, CharacterPose, IkChainStatus, IkChains, IkObstacle, MotionPlayer,
    ObstacleShape, SpawnedSkeleton,
};
use crate::ecs::{GoalKind, IkBody, IkBodyStatus};
use crate::kinematics::ik::{IkMethod, IkSettings};
use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};

/// Which character, chain and obstacle the panel edits.
#[derive(Resource, Debug, Clone, Default)]
pub struct ControlPanel {
    /// The character.
    pub character: Option<Entity>,
    /// Index of the chain in its `IkChains`.
    pub chain: usize,
    /// The obstacle entity the panel edits.
    pub obstacle: Option<Entity>,
    /// Show the blend slider.
    pub show_blend: bool,
    /// Show the smallest obstacle clearance.
    pub show_clearance: bool,
    /// The pose "Reset skeleton" restores (taken when the character spawns).
    pub reset_pose: Vec<f64>,
}

/// Whether the world inspector is open (F1 toggles it).
#[derive(Resource, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InspectorOpen(pub bool);

/// Adds the control panel (and, with `inspector`, the world inspector on F1).
pub struct AcclaimUiPlugin;

impl Plugin for AcclaimUiPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<EguiPlugin>() {
            app.add_plugins(EguiPlugin::default());
        }
        app.init_resource::<ControlPanel>()
            .init_resource::<InspectorOpen>()
            .add_systems(Update, toggle_inspector)
            .add_systems(PostUpdate, remember_reset_pose.after(AcclaimIkSystems::Playback))
            .add_systems(EguiPrimaryContextPass, control_panel);
        #[cfg(feature = "inspector")]
        app.add_plugins(
            bevy_inspector_egui::quick::WorldInspectorPlugin::new().run_if(resource_equals(InspectorOpen(true))),
        );
    }
}

fn toggle_inspector(keys: Res<ButtonInput<KeyCode>>, mut open: ResMut<InspectorOpen>) {
    if keys.just_pressed(KeyCode::F1) {
        open.0 = !open.0;
    }
}

fn remember_reset_pose(mut panel: ResMut<ControlPanel>, poses: Query<&CharacterPose, With<SpawnedSkeleton>>) {
    if panel.reset_pose.is_empty()
        && let Some(pose) = panel.character.and_then(|c| poses.get(c).ok())
        && !pose.animated.is_empty()
    {
        panel.reset_pose = pose.animated.clone();
    }
}

fn vec3_editor(ui: &mut egui::Ui, label: &str, v: &mut Vec3, speed: f32) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        ui.label(label);
        for (axis, value) in ["x", "y", "z"].iter().zip([&mut v.x, &mut v.y, &mut v.z]) {
            changed |= ui.add(egui::DragValue::new(value).speed(speed).prefix(format!("{axis} "))).changed();
        }
    });
    changed
}

#[allow(clippy::too_many_arguments, clippy::type_complexity)] // a Bevy system's parameters
fn control_panel(
    mut contexts: EguiContexts,
    time: Res<Time>,
    mut fps: Local<f32>,
    mut panel: ResMut<ControlPanel>,
    mut characters: Query<(
        &mut IkChains,
        &IkChainStatus,
        &mut CharacterPose,
        &mut ChainCache,
        &SpawnedSkeleton,
        Option<&mut MotionPlayer>,
    )>,
    mut transforms: Query<&mut Transform>,
    mut obstacles: Query<&mut IkObstacle>,
    mut bodies: Query<(&mut IkBody, &IkBodyStatus)>,
    open: Res<InspectorOpen>,
    (loading, assets): (Query<&AcclaimCharacter>, Res<AssetServer>),
) -> Result {
    let dt = time.delta_secs();
    if dt > 0.0 {
        *fps = if *fps == 0.0 { 1.0 / dt } else { *fps * 0.95 + 0.05 / dt };
    }
    let ctx = contexts.ctx_mut()?;
    let panel = &mut *panel;
    egui::Window::new("bevy_acclaim_ik").anchor(egui::Align2::RIGHT_TOP, [-10.0, 10.0]).default_width(300.0).show(
        ctx,
        |ui| {
            ui.label(format!("FPS {:.0}   F1: world inspector ({})", *fps, if open.0 { "open" } else { "closed" }));
            let Some(Ok((mut chains, statuses, mut pose, mut cache, spawned, player))) =
                panel.character.map(|c| characters.get_mut(c))
            else {
                // A failed load says why (Bevy's message names the path it tried).
                let handle = panel.character.and_then(|c| loading.get(c).ok()).map(|c| &c.skeleton);
                match handle.map(|h| assets.load_state(h)) {
                    Some(bevy::asset::LoadState::Failed(e)) => {
                        ui.colored_label(
                            egui::Color32::from_rgb(230, 90, 80),
                            format!("the skeleton did not load: {e}"),
                        );
                        ui.label("(run through `cargo run`, or set BEVY_ASSET_ROOT to the folder holding `assets/`)");
                    }
                    _ => {
                        ui.label("loading skeleton…");
                    }
                }
                return;
            };
            let names: Vec<String> = spawned.skeleton.bones().iter().map(|b| b.name.clone()).collect();
            // Edit a copy, written back only when it changed, so change detection on
            // `IkChains` means something.
            if let Some(Ok((mut body, status))) = panel.character.map(|c| bodies.get_mut(c)) {
                body_section(ui, &mut body, status, panel.show_blend);
                ui.separator();
            }
            let Some(mut chain) = chains.0.get(panel.chain).cloned() else {
                if let Some(mut player) = player {
                    ui.checkbox(&mut player.playing, "play");
                }
                return;
            };
            let chain = &mut chain;
            let st = statuses.outcomes.get(panel.chain).copied().unwrap_or_default();
            let problem = statuses.problems.get(panel.chain).cloned().flatten();
            let detail = format!("error {:.2e}  iterations {}  {:?}", st.error, st.iterations, st.reason);
            outcome_line(ui, st.converged, detail, problem);
            if panel.show_clearance {
                let c = if st.min_clearance.is_finite() { format!("{:.4}", st.min_clearance) } else { "-".into() };
                ui.label(format!("min clearance {c}"));
            }
            ui.separator();
            if let Some(mut t) = chain.target.and_then(|t| transforms.get_mut(t).ok()) {
                let mut p = t.translation;
                if vec3_editor(ui, "target", &mut p, 0.01) {
                    t.translation = p;
                }
            }
            // (A chain of joint entities is edited in the inspector.)
            if let ChainEnds::Named { start, end } = &mut chain.ends {
                for (label, value) in [("start", start), ("end", end)] {
                    egui::ComboBox::from_label(label).selected_text(value.as_str()).show_ui(ui, |ui| {
                        for n in &names {
                            ui.selectable_value(value, n.clone(), n);
                        }
                    });
                }
            }
            settings_editor(ui, &mut chain.settings);
            // Per-bone stiffness of the resolved chain, start bone first.
            // (Only a chain resolved on this skeleton: a reload or a rebuilt rig may have left
            // one of an older skeleton in the cache.)
            if let Some(resolved) = cache.resolved_chain(panel.chain, &spawned.skeleton).cloned() {
                egui::CollapsingHeader::new("stiffness (0 free, 1 locked)").show(ui, |ui| {
                    for b in resolved.bones.iter().rev().filter_map(|&b| spawned.skeleton.bones().get(b)) {
                        let name = &b.name;
                        let Some(mut v) = chain.stiffness_of(name, &resolved, &spawned.skeleton) else { continue };
                        if ui.add(egui::Slider::new(&mut v, 0.0..=1.0).text(name.as_str())).changed() {
                            *chain = chain.clone().with_stiffness(name.clone(), v);
                        }
                    }
                });
            }
            ui.checkbox(&mut chain.avoid_obstacles, "avoid obstacles");
            ui.checkbox(&mut chain.enabled, "IK enabled");
            if panel.show_blend {
                ui.add(egui::Slider::new(&mut chain.blend, 0.0..=1.0).text("IK blend (0 = animation)"));
            }
            if chains.0[panel.chain] != *chain {
                chains.0[panel.chain] = chain.clone();
            }
            if let Some(mut player) = player {
                ui.horizontal(|ui| {
                    ui.checkbox(&mut player.playing, "play");
                    ui.add(egui::Slider::new(&mut player.speed, 0.0..=2.0).text("speed"));
                });
            }
            if ui.button("Reset skeleton").clicked() && panel.reset_pose.len() == pose.animated.len() {
                pose.animated.clone_from(&panel.reset_pose);
                pose.values.clone_from(&panel.reset_pose);
                cache.forget_warm_starts();
            }
            if let Some(entity) = panel.obstacle {
                ui.separator();
                if let Ok(mut o) = obstacles.get_mut(entity) {
                    ui.checkbox(&mut o.enabled, "obstacle");
                    let current = o.shape;
                    egui::ComboBox::from_label("shape").selected_text(shape_name(&current)).show_ui(ui, |ui| {
                        let size = shape_size(&current);
                        for s in [
                            ObstacleShape::Sphere { radius: size },
                            ObstacleShape::Cuboid { half_extents: Vec3::splat(size) },
                            ObstacleShape::Capsule { half_length: size, radius: size * 0.5 },
                        ] {
                            if ui.selectable_label(shape_name(&current) == shape_name(&s), shape_name(&s)).clicked() {
                                o.shape = s;
                            }
                        }
                    });
                    let mut size = shape_size(&o.shape);
                    if ui.add(egui::Slider::new(&mut size, 0.01..=2.0).text("size")).changed() {
                        o.shape = match o.shape {
                            ObstacleShape::Sphere { .. } => ObstacleShape::Sphere { radius: size },
                            ObstacleShape::Cuboid { .. } => ObstacleShape::Cuboid { half_extents: Vec3::splat(size) },
                            ObstacleShape::Capsule { .. } => {
                                ObstacleShape::Capsule { half_length: size, radius: size * 0.5 }
                            }
                        };
                    }
                }
                if let Ok(mut t) = transforms.get_mut(entity) {
                    let mut p = t.translation;
                    if vec3_editor(ui, "position", &mut p, 0.01) {
                        t.translation = p;
                    }
                }
            }
        },
    );
    Ok(())
}

/// The editor of a solve's settings: the method and its parameters, the tolerance, the
/// iteration cap, the angle clamp, the pull and the limits.
fn settings_editor(ui: &mut egui::Ui, settings: &mut IkSettings) {
    let method = settings.method;
    egui::ComboBox::from_label("solver").selected_text(method_label(&method)).show_ui(ui, |ui| {
        // Each method with its own default parameters.
        for m in IkMethod::ALL {
            if ui.selectable_label(m.name() == method.name(), method_label(&m)).clicked() && m.name() != method.name() {
                settings.method = m;
            }
        }
    });
    match &mut settings.method {
        IkMethod::DampedLeastSquares { damping, adaptive } => {
            ui.add(egui::Slider::new(damping, 1e-4..=1.0).logarithmic(true).text("damping (× reach)"));
            ui.checkbox(adaptive, "adaptive damping");
        }
        IkMethod::PseudoInverse { threshold } => {
            ui.add(egui::Slider::new(threshold, 1e-8..=1e-1).logarithmic(true).text("σ threshold"));
        }
        IkMethod::SelectivelyDamped { max_angle } => {
            ui.add(egui::Slider::new(max_angle, 1e-3..=3.0).logarithmic(true).text("γ max (rad)"));
        }
        IkMethod::Transpose => {}
    }
    ui.add(egui::Slider::new(&mut settings.tolerance, 1e-5..=1e-1).logarithmic(true).text("tolerance"));
    ui.add(egui::Slider::new(&mut settings.max_iterations, 1..=1000).logarithmic(true).text("max iterations"));
    ui.add(egui::Slider::new(&mut settings.max_angle_step, 0.01..=3.0).logarithmic(true).text("angle clamp (rad)"));
    ui.add(egui::Slider::new(&mut settings.pull, 0.0..=1.0).text("pull to animation"));
    ui.checkbox(&mut settings.respect_limits, "joint limits");
}

/// A solve's outcome: STABLE or UNSTABLE and `detail`, with the problem under it, if any.
fn outcome_line(ui: &mut egui::Ui, converged: bool, detail: String, problem: Option<impl std::fmt::Display>) {
    let (text, color) = if converged {
        ("STABLE", egui::Color32::from_rgb(60, 200, 90))
    } else {
        ("UNSTABLE", egui::Color32::from_rgb(230, 70, 60))
    };
    ui.horizontal(|ui| {
        ui.colored_label(color, egui::RichText::new(text).strong());
        ui.label(detail);
    });
    if let Some(problem) = problem {
        ui.colored_label(egui::Color32::from_rgb(230, 90, 80), problem.to_string());
    }
}

/// The section of a character's [`IkBody`]: its outcome, each goal (on or off, its error),
/// the free root, the blend and the settings. Edits a copy, written back only when it
/// changed.
fn body_section(ui: &mut egui::Ui, body: &mut Mut<IkBody>, status: &IkBodyStatus, show_blend: bool) {
    let mut edited = (**body).clone();
    let o = status.outcome;
    let detail = format!("body: error {:.2e}  iterations {}  slip {:.2e}", o.error, o.iterations, status.slip);
    outcome_line(ui, o.converged, detail, status.problem.as_ref());
    for (i, goal) in edited.goals.iter_mut().enumerate() {
        let outcome = status.goals.get(i).copied().unwrap_or_default();
        let kind = match goal.kind {
            GoalKind::Reach => "reach",
            GoalKind::ReachAndTurn => "reach and turn",
            GoalKind::Pin => "pin",
            GoalKind::PinTip => "pin tip",
            GoalKind::LookAt { .. } => "look at",
            GoalKind::Pole => "pole",
        };
        ui.horizontal(|ui| {
            ui.checkbox(&mut goal.enabled, format!("{kind} {}", goal.bone));
            if goal.enabled && outcome.error.is_finite() {
                let mark = if outcome.reached { "reached" } else { "off by" };
                ui.label(format!("{mark} {:.2e}", outcome.error));
            }
        });
    }
    ui.checkbox(&mut edited.free_root, "free root (the pelvis moves)");
    ui.checkbox(&mut edited.avoid_obstacles, "avoid obstacles");
    ui.checkbox(&mut edited.enabled, "body IK enabled");
    if show_blend {
        ui.add(egui::Slider::new(&mut edited.blend, 0.0..=1.0).text("IK blend (0 = animation)"));
    }
    egui::CollapsingHeader::new("body settings").show(ui, |ui| settings_editor(ui, &mut edited.settings));
    if edited != **body {
        **body = edited;
    }
}

fn method_label(m: &IkMethod) -> &'static str {
    match m {
        IkMethod::DampedLeastSquares { .. } => "damped least squares",
        IkMethod::PseudoInverse { .. } => "SVD pseudo-inverse",
        IkMethod::SelectivelyDamped { .. } => "selectively damped (SDLS)",
        IkMethod::Transpose => "Jacobian transpose",
    }
}

fn shape_name(s: &ObstacleShape) -> &'static str {
    match s {
        ObstacleShape::Sphere { .. } => "sphere",
        ObstacleShape::Cuboid { .. } => "box",
        ObstacleShape::Capsule { .. } => "capsule",
    }
}

fn shape_size(s: &ObstacleShape) -> f32 {
    match *s {
        ObstacleShape::Sphere { radius } => radius,
        ObstacleShape::Cuboid { half_extents } => half_extents.max_element(),
        ObstacleShape::Capsule { half_length, .. } => half_length,
    }
}
