//! Whole-body goals of a character: hands, pins, look-at and poles solved together
//! ([`IkBody`]), over the core's [`Body`].

use super::components::{CharacterPose, IkObstacle, SpawnedSkeleton};
use super::rig_joints::RigJoints;
use crate::kinematics::ik::{Body, BodySolver, BodyTracker, Goal, IkError, IkSettings, IkStatus, Obstacle, Task};
use crate::kinematics::{BoneWorld, Skeleton, forward_kinematics};
use bevy::math::DVec3;
use bevy::prelude::*;
use bevy::transform::helper::TransformHelper;
use bevy::utils::Parallel;

/// What an [`IkGoal`] asks of its bone.
#[derive(Reflect, Debug, Clone, Copy, PartialEq)]
pub enum GoalKind {
    /// The bone's tip at the target.
    Reach,
    /// The bone's tip at the target, turned as the target is.
    ReachAndTurn,
    /// The bone planted: its tip held at the target, or (without one) where the animation
    /// puts it this frame, and its joint held with it (a foot stays flat, see
    /// [`Task::Plant`](crate::kinematics::ik::Task::Plant)). Pins outrank every other goal.
    Pin,
    /// [`GoalKind::Pin`] of the bone's tip alone: the bone free to turn about it (a foot
    /// rolling on its ball, a hand on a rail).
    PinTip,
    /// The bone's `axis` (in its own frame) pointing at the target: a head that looks.
    LookAt {
        /// The axis, in the bone's frame.
        axis: Vec3,
    },
    /// The joint at the bone's start (an elbow: the bone is the forearm) swung towards the
    /// target, in what the other goals leave free.
    Pole,
}

/// One goal of an [`IkBody`].
#[derive(Reflect, Debug, Clone, PartialEq)]
pub struct IkGoal {
    /// What it asks.
    pub kind: GoalKind,
    /// The bone (an `IkRig` joint's name) it is for.
    pub bone: String,
    /// The highest bone that turns for it (its bone or an ancestor; ignored by pins and
    /// poles). With [`IkBody::free_root`], the root moves for reaches and pins too.
    pub from: String,
    /// The entity whose transform is the target (a pin without one holds the animation's).
    pub target: Option<Entity>,
    /// How much it counts against the goals of its rank.
    pub weight: f32,
    /// Solve this goal.
    pub enabled: bool,
}

impl IkGoal {
    fn new(kind: GoalKind, bone: impl Into<String>, from: impl Into<String>, target: Option<Entity>) -> Self {
        Self { kind, bone: bone.into(), from: from.into(), target, weight: 1.0, enabled: true }
    }

    /// `bone`'s tip at `target`, turning the bones from `from` down.
    pub fn reach(bone: impl Into<String>, from: impl Into<String>, target: Entity) -> Self {
        Self::new(GoalKind::Reach, bone, from, Some(target))
    }

    /// `bone` planted where the animation puts it: its tip held, and its joint where the
    /// animation has it from the tip (a foot stays flat).
    pub fn pin(bone: impl Into<String>) -> Self {
        Self::new(GoalKind::Pin, bone, "", None)
    }

    /// `bone` planted at `target`: its tip there, its joint where the animation has it from
    /// the tip.
    pub fn pin_at(bone: impl Into<String>, target: Entity) -> Self {
        Self::new(GoalKind::Pin, bone, "", Some(target))
    }

    /// `bone`'s tip held where the animation puts it, the bone free to turn about it.
    pub fn pin_tip(bone: impl Into<String>) -> Self {
        Self::new(GoalKind::PinTip, bone, "", None)
    }

    /// `bone`'s `axis` pointing at `target`, turning the bones from `from` down.
    pub fn look_at(bone: impl Into<String>, from: impl Into<String>, axis: Vec3, target: Entity) -> Self {
        Self::new(GoalKind::LookAt { axis }, bone, from, Some(target))
    }

    /// The joint at `bone`'s start swung towards `target`.
    pub fn pole(bone: impl Into<String>, target: Entity) -> Self {
        Self::new(GoalKind::Pole, bone, "", Some(target))
    }

    /// The goal with `weight`.
    pub fn with_weight(self, weight: f32) -> Self {
        Self { weight, ..self }
    }
}

/// A character's whole-body goals, solved together each frame over the union of their
/// bones (before its [`IkChains`](super::IkChains), which then see the body's pose).
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_acclaim_ik::prelude::*;
/// # let ball = Entity::PLACEHOLDER;
/// let body = IkBody::new(vec![
///     IkGoal::reach("rfingers", "root", ball),
///     IkGoal::pin("lfoot"),
///     IkGoal::pin("rfoot"),
///     IkGoal::look_at("head", "lowerneck", Vec3::Z, ball),
/// ])
/// .with_free_root();
/// ```
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component, Default)]
#[require(IkBodyStatus, BodyCache)]
pub struct IkBody {
    /// The goals.
    pub goals: Vec<IkGoal>,
    /// The root's translation and rotation move too (the pelvis drops for a low reach).
    pub free_root: bool,
    /// How the body solves (the tolerance, per-frame iteration cap, pull, limits).
    pub settings: IkSettings,
    /// Steer around [`IkObstacle`] entities.
    pub avoid_obstacles: bool,
    /// Solve the body.
    pub enabled: bool,
    /// How much of the solve is laid over the animation, in `[0, 1]`.
    pub blend: f32,
}

impl Default for IkBody {
    fn default() -> Self {
        Self {
            goals: Vec::new(),
            free_root: false,
            settings: IkSettings::default(),
            avoid_obstacles: true,
            enabled: true,
            blend: 1.0,
        }
    }
}

impl IkBody {
    /// A body of `goals`, with the root held.
    pub fn new(goals: Vec<IkGoal>) -> Self {
        Self { goals, ..Self::default() }
    }

    /// The body with its root free to move.
    pub fn with_free_root(self) -> Self {
        Self { free_root: true, ..self }
    }

    /// The body solved with `settings`.
    pub fn with_settings(self, settings: IkSettings) -> Self {
        Self { settings, ..self }
    }
}

/// How one goal of an [`IkBody`] ended.
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Default)]
pub struct GoalOutcome {
    /// Whether its error is within the body's tolerance.
    pub reached: bool,
    /// Its error: a distance for reaches and pins (a pin's slip), an angle (radians) for
    /// turns, looks and poles. NaN when not solved.
    pub error: f64,
}

/// The outcome of a character's last [`IkBody`] solve.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct IkBodyStatus {
    /// The solve's outcome: converged once every reach and pin is met.
    pub outcome: IkStatus,
    /// Each goal's outcome, in [`IkBody::goals`] order (a disabled goal's is the default).
    pub goals: Vec<GoalOutcome>,
    /// The largest slip of a pin.
    pub slip: f64,
    /// Why the body was refused, if it was (an unknown bone, a goal without a target, a
    /// target without a transform).
    pub problem: Option<IkError>,
}

/// What a body is laid out from: the skeleton's uid, each enabled goal's kind, bone and
/// `from`, and whether the root is free.
type BodyKey = (u64, Vec<(GoalKind, String, String)>, bool);

/// The body laid out for the core and its tracker (internal).
#[derive(Component, Debug, Clone, Default)]
pub struct BodyCache {
    /// What `body` was built from: the skeleton, the goals' kinds and bones, the root.
    key: Option<BodyKey>,
    body: Option<Result<Body, IkError>>,
    /// Each enabled goal's index in [`IkBody::goals`], in the core body's order.
    goals: Vec<usize>,
    /// Each enabled goal's error after the last solve.
    errors: Vec<f64>,
    tracker: BodyTracker,
}

impl BodyCache {
    /// Forgets the last answer: the next solve starts afresh from the pose.
    pub fn forget_warm_start(&mut self) {
        self.tracker.reset();
    }

    /// The body as last laid out, if it built.
    pub fn body(&self) -> Option<&Body> {
        self.body.as_ref().and_then(|b| b.as_ref().ok())
    }
}

/// Per-thread buffers of the body solve.
#[derive(Default)]
pub(crate) struct BodyScratch {
    solver: BodySolver,
    world: Vec<BoneWorld>,
    obstacles: Vec<Obstacle>,
}

/// Solves every enabled [`IkBody`], characters in parallel.
#[allow(clippy::type_complexity)] // a Bevy system's parameters
pub(crate) fn solve_bodies(
    mut bodies: Query<(
        Entity,
        &mut CharacterPose,
        &IkBody,
        &mut IkBodyStatus,
        &mut BodyCache,
        &SpawnedSkeleton,
        Option<&RigJoints>,
    )>,
    transforms: TransformHelper,
    obstacles: Query<(Entity, &IkObstacle)>,
    scratch: Local<Parallel<BodyScratch>>,
    mut scene: Local<Vec<Obstacle>>,
) {
    // The scene's obstacles, broken ones left out (the chains' solve logs them).
    scene.clear();
    let placed = obstacles
        .iter()
        .filter(|(_, o)| o.enabled)
        .filter_map(|(e, o)| transforms.compute_global_transform(e).ok().map(|gt| o.to_world(&gt)));
    scene.extend(placed.filter(|o| o.is_valid()));
    let scene = &*scene;
    bodies.par_iter_mut().for_each(|(entity, mut pose, spec, mut status, mut cache, spawned, rig)| {
        if !spec.enabled {
            cache.tracker.reset();
            if status.outcome.reason != crate::kinematics::ik::StopReason::NotSolved {
                *status = IkBodyStatus::default();
            }
            return;
        }
        let Ok(gt) = transforms.compute_global_transform(entity) else {
            refuse(&mut status, IkError::BadProblem("the character's transform cannot be computed"), spec);
            return;
        };
        scratch.scope(|s| {
            let result = solve_body(spec, &mut cache, spawned, rig, &gt, &transforms, scene, &mut pose, s);
            match result {
                Ok(()) => {
                    let solved = cache.tracker.status().expect("a solve ran");
                    let errors = &cache.errors;
                    let tolerance = spec.settings.tolerance;
                    let status = &mut *status;
                    status.outcome = solved.status;
                    status.slip = solved.slip;
                    status.problem = None;
                    status.goals.clear();
                    status.goals.resize(spec.goals.len(), GoalOutcome { reached: false, error: f64::NAN });
                    for (&g, &e) in cache.goals.iter().zip(errors) {
                        status.goals[g] = GoalOutcome { reached: e <= tolerance, error: e };
                    }
                }
                Err(why) => {
                    cache.tracker.reset();
                    if status.problem.as_ref() != Some(&why) {
                        warn!("IK body of {entity}: {why}");
                    }
                    refuse(&mut status, why, spec);
                }
            }
        });
    });
}

/// The status of a body that could not solve, for `why`.
fn refuse(status: &mut IkBodyStatus, why: IkError, spec: &IkBody) {
    *status = IkBodyStatus {
        outcome: IkStatus::INVALID,
        goals: vec![GoalOutcome { reached: false, error: f64::NAN }; spec.goals.len()],
        slip: f64::NAN,
        problem: Some(why),
    };
}

/// Lays the body out (when its goals changed), reads its targets into character space, and
/// solves it over the pose.
#[allow(clippy::too_many_arguments)]
fn solve_body(
    spec: &IkBody,
    cache: &mut BodyCache,
    spawned: &SpawnedSkeleton,
    rig: Option<&RigJoints>,
    gt: &GlobalTransform,
    transforms: &TransformHelper,
    scene: &[Obstacle],
    pose: &mut CharacterPose,
    s: &mut BodyScratch,
) -> Result<(), IkError> {
    let skeleton = &spawned.skeleton;
    // (Compared in place: a steady frame allocates nothing.)
    let enabled = || spec.goals.iter().filter(|g| g.enabled);
    let same = cache.key.as_ref().is_some_and(|(uid, goals, free)| {
        *uid == skeleton.uid()
            && *free == spec.free_root
            && goals.len() == enabled().count()
            && goals
                .iter()
                .zip(enabled())
                .all(|((kind, bone, from), g)| *kind == g.kind && *bone == g.bone && *from == g.from)
    });
    // (Each frame: a disabled goal removed or added leaves the enabled ones as they were,
    // at other places in the list.)
    cache.goals.clear();
    cache.goals.extend(spec.goals.iter().enumerate().filter(|(_, g)| g.enabled).map(|(i, _)| i));
    if !same {
        let goals = enabled().map(|g| (g.kind, g.bone.clone(), g.from.clone())).collect();
        cache.body = Some(lay_out(skeleton, spec, &cache.goals));
        cache.key = Some((skeleton.uid(), goals, spec.free_root));
        cache.tracker.reset();
    }
    let body = match cache.body.as_mut().expect("just laid out") {
        Ok(body) => body,
        Err(why) => return Err(why.clone()),
    };
    if let Some(why) = rig.and_then(|r| body.dofs().iter().find_map(|d| r.unsupported_above(skeleton, d.bone))) {
        return Err(why);
    }
    let to_local = gt.affine().inverse();
    let inv_rot = gt.to_scale_rotation_translation().1.inverse().as_dquat();
    let scale = 1.0 / (gt.to_scale_rotation_translation().0.abs().max_element() as f64).max(1e-12);
    let needs_animation = spec
        .goals
        .iter()
        .any(|g| g.enabled && matches!(g.kind, GoalKind::Pin | GoalKind::PinTip) && g.target.is_none());
    if needs_animation {
        forward_kinematics(skeleton, &pose.values, &mut s.world);
    }
    // Each goal's task at this frame's target.
    let mut at = 0;
    for &g in &cache.goals {
        let goal = &spec.goals[g];
        let bone = body.goals()[at].bone;
        let target = match goal.target {
            Some(t) => {
                let t = transforms
                    .compute_global_transform(t)
                    .map_err(|_| IkError::BadProblem("a goal's target entity has no transform"))?;
                Some((to_local.transform_point3(t.translation()).as_dvec3(), inv_rot * t.rotation().as_dquat()))
            }
            None => None,
        };
        let point = |t: Option<(DVec3, _)>| t.map(|t| t.0).ok_or(IkError::BadProblem("a goal has no target"));
        let task = match goal.kind {
            GoalKind::Reach | GoalKind::ReachAndTurn => Task::Position(point(target)?),
            GoalKind::Pin | GoalKind::PinTip => {
                let at = target.map_or(s.world.get(bone).map_or(DVec3::ZERO, |w| w.end), |t| t.0);
                if goal.kind == GoalKind::Pin { Task::Plant(at) } else { Task::Pin(at) }
            }
            GoalKind::LookAt { axis } => Task::Aim { axis: axis.as_dvec3(), at: point(target)? },
            GoalKind::Pole => Task::Pole(point(target)?),
        };
        body.set_task(at, task);
        body.set_weight(at, f64::from(goal.weight));
        at += 1;
        if goal.kind == GoalKind::ReachAndTurn {
            body.set_task(at, Task::Orientation(target.expect("a reach has its target").1));
            body.set_weight(at, f64::from(goal.weight));
            at += 1;
        }
    }
    let obstacles = &mut s.obstacles;
    obstacles.clear();
    if spec.avoid_obstacles {
        obstacles.extend(scene.iter().map(|o| Obstacle {
            shape: o.shape.scaled(DVec3::splat(scale)),
            center: to_local.transform_point3(o.center.as_vec3()).as_dvec3(),
            rotation: inv_rot * o.rotation,
        }));
    }
    let blend = f64::from(spec.blend);
    let weight = if blend.is_nan() { blend } else { blend.clamp(0.0, 1.0) };
    cache.tracker.solve(&mut s.solver, skeleton, body, &mut pose.values, &s.obstacles, &spec.settings, weight)?;
    // Each enabled goal's error (a reach-and-turn's two, position and turn, as the larger).
    let errors = cache.tracker.goal_errors();
    cache.errors.clear();
    let mut at = 0;
    for &g in &cache.goals {
        let two = spec.goals[g].kind == GoalKind::ReachAndTurn;
        cache.errors.push(if two { errors[at].max(errors[at + 1]) } else { errors[at] });
        at += 1 + two as usize;
    }
    Ok(())
}

/// The core body of the enabled goals `enabled` (indices into `spec.goals`).
fn lay_out(skeleton: &Skeleton, spec: &IkBody, enabled: &[usize]) -> Result<Body, IkError> {
    let find = |n: &str| skeleton.bone_index(n).ok_or_else(|| IkError::UnknownBone(n.to_string()));
    let mut goals = Vec::new();
    for &g in enabled {
        let goal = &spec.goals[g];
        let bone = find(&goal.bone)?;
        let from = match goal.kind {
            GoalKind::Pin | GoalKind::PinTip | GoalKind::Pole => bone,
            _ => find(&goal.from)?,
        };
        // (Targets are set each frame.)
        goals.push(match goal.kind {
            GoalKind::Reach | GoalKind::ReachAndTurn => Goal::position(bone, from, DVec3::ZERO),
            GoalKind::Pin => Goal::plant(bone, DVec3::ZERO),
            GoalKind::PinTip => Goal::pin(bone, DVec3::ZERO),
            GoalKind::LookAt { axis } => Goal::aim(bone, from, axis.as_dvec3(), DVec3::ZERO),
            GoalKind::Pole => Goal::pole(bone, DVec3::ZERO),
        });
        if goal.kind == GoalKind::ReachAndTurn {
            goals.push(Goal::orientation(bone, from, bevy::math::DQuat::IDENTITY));
        }
    }
    if goals.is_empty() {
        return Err(IkError::BadProblem("the body has no enabled goals"));
    }
    Body::new(skeleton, goals, spec.free_root)
}
