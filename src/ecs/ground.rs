//! Feet on the ground for characters ([`IkGround`]), over the core's
//! [`Grounder`](crate::kinematics::ground::Grounder): after the animation, before the
//! bodies and chains.

use super::components::{CharacterPose, SpawnedSkeleton};
use crate::kinematics::Skeleton;
use crate::kinematics::ground::{FootState, GroundHit, GroundQuery, GroundSettings, Grounder};
use crate::kinematics::ik::IkError;
use bevy::math::{Affine3A, DVec3, Vec3A};
use bevy::picking::mesh_picking::ray_cast::{MeshRayCast, MeshRayCastSettings, RayCastVisibility};
use bevy::prelude::*;
use bevy::transform::helper::TransformHelper;
use std::cell::RefCell;
use std::sync::Arc;

/// A height function: the ground's height and upward normal under a world point, if any.
pub type HeightFn = Arc<dyn Fn(Vec3) -> Option<(f32, Vec3)> + Send + Sync>;

/// Where an [`IkGround`] finds the ground.
#[derive(Clone, Default)]
pub enum GroundSource {
    /// Bevy's mesh ray casts against the scene's meshes (not skinned ones, nor the
    /// character's own), cast down from a leg's length above each point.
    #[default]
    Meshes,
    /// The app's own function of a world point.
    Height(HeightFn),
}

impl std::fmt::Debug for GroundSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Meshes => "Meshes",
            Self::Height(_) => "Height(..)",
        })
    }
}

/// Puts a character's feet on the ground under them, each frame after the animation and
/// before its [`IkBody`](super::IkBody) and [`IkChains`](super::IkChains): planted feet stay
/// where they landed in the world (also when the character's transform carries it, as a
/// character controller does with an in-place animation), soles follow the ground's height and slope, and the pelvis moves as
/// the lower foot needs. Its legs are found by name (CMU's `lfemur`…, Mixamo's
/// `LeftUpLeg`…). The character's up is the world's +Y.
///
/// ```
/// # use bevy::prelude::*;
/// # use bevy_acclaim_ik::prelude::*;
/// // On the scene's meshes (the default), or on a height function of the app's:
/// let on_meshes = IkGround::default();
/// let on_a_ramp = IkGround::on_height(|p: Vec3| Some((0.25 * p.z.max(0.0), Vec3::new(0.0, 1.0, -0.25).normalize())));
/// ```
#[derive(Component, Reflect, Debug, Clone)]
#[reflect(Component, Default)]
#[require(IkGroundStatus, GroundCache)]
pub struct IkGround {
    /// Where the ground comes from.
    #[reflect(ignore)]
    pub source: GroundSource,
    /// Height of the floor the animation was made on, in the character's space (0 for the
    /// mannequin and CMU files).
    pub floor: f32,
    /// Stance, smoothing and solve settings.
    #[reflect(ignore)]
    pub settings: GroundSettings,
    /// Ground the feet.
    pub enabled: bool,
}

impl Default for IkGround {
    fn default() -> Self {
        Self { source: GroundSource::Meshes, floor: 0.0, settings: GroundSettings::default(), enabled: true }
    }
}

impl IkGround {
    /// Grounding on `height`: the ground's height and upward normal under a world point.
    pub fn on_height(height: impl Fn(Vec3) -> Option<(f32, Vec3)> + Send + Sync + 'static) -> Self {
        Self { source: GroundSource::Height(Arc::new(height)), ..Self::default() }
    }

    /// The grounding with `settings`.
    pub fn with_settings(self, settings: GroundSettings) -> Self {
        Self { settings, ..self }
    }
}

/// The outcome of a character's last grounding.
#[derive(Component, Reflect, Debug, Clone, Default)]
#[reflect(Component, Default)]
pub struct IkGroundStatus {
    /// Each foot: its stance, pin, target and slip.
    pub feet: Vec<FootState>,
    /// How far the pelvis was raised (negative: lowered), in the character's units.
    pub pelvis_offset: f64,
    /// Why the character could not be grounded, if it could not (no legs found, say).
    pub problem: Option<IkError>,
}

/// The grounder of a character (internal).
#[derive(Component, Debug, Default)]
pub struct GroundCache {
    grounder: Option<(u64, Result<Grounder, IkError>)>,
}

/// The ground in a character's space, from a world query.
struct CharacterGround<'a, F: Fn(Vec3) -> Option<(f32, Vec3)>> {
    to_world: &'a GlobalTransform,
    to_local: Affine3A,
    world: F,
}

impl<F: Fn(Vec3) -> Option<(f32, Vec3)>> GroundQuery for CharacterGround<'_, F> {
    fn ground(&self, at: DVec3) -> Option<GroundHit> {
        let p = self.to_world.transform_point(at.as_vec3());
        let (height, normal) = (self.world)(p)?;
        let local = self.to_local.transform_point3(Vec3::new(p.x, height, p.z));
        // A normal goes back by the inverse transpose (the transform's own transpose).
        let normal = (self.to_world.affine().matrix3.transpose() * Vec3A::from(normal)).normalize_or(Vec3A::Y);
        Some(GroundHit { height: f64::from(local.y), normal: normal.as_dvec3() })
    }
}

impl GroundCache {
    /// Forgets the past frames (stances, pins, smoothing): grounding starts afresh.
    pub fn forget(&mut self) {
        if let Some((_, Ok(g))) = &mut self.grounder {
            g.reset();
        }
    }

    /// The character's grounder, built for `skeleton` when it first comes or changes.
    fn grounder(&mut self, skeleton: &Skeleton) -> Result<&mut Grounder, IkError> {
        if self.grounder.as_ref().is_none_or(|(uid, _)| *uid != skeleton.uid()) {
            self.grounder = Some((skeleton.uid(), Grounder::humanoid(skeleton)));
        }
        match &mut self.grounder.as_mut().expect("just built").1 {
            Ok(g) => Ok(g),
            Err(why) => Err(why.clone()),
        }
    }
}

/// Grounds one character on `world` (heights and normals under world points).
#[allow(clippy::too_many_arguments)]
fn ground_one(
    spec: &IkGround,
    cache: &mut GroundCache,
    status: &mut IkGroundStatus,
    skeleton: &Skeleton,
    pose: &mut CharacterPose,
    gt: &GlobalTransform,
    dt: f64,
    world: impl Fn(Vec3) -> Option<(f32, Vec3)>,
) -> Result<(), IkError> {
    let grounder = cache.grounder(skeleton)?;
    let ground = CharacterGround { to_world: gt, to_local: gt.affine().inverse(), world };
    let placement = gt.affine().as_daffine3();
    grounder.ground_placed(
        skeleton,
        &mut pose.values,
        placement,
        f64::from(spec.floor),
        dt,
        &ground,
        &spec.settings,
    )?;
    status.feet.clear();
    status.feet.extend_from_slice(grounder.feet());
    status.pelvis_offset = grounder.pelvis_offset();
    status.problem = None;
    Ok(())
}

/// Records `result` in the status (warning once per new problem).
fn report(entity: Entity, status: &mut IkGroundStatus, cache: &mut GroundCache, result: Result<(), IkError>) {
    if let Err(why) = result {
        if status.problem.as_ref() != Some(&why) {
            warn!("grounding of {entity}: {why}");
        }
        cache.forget();
        *status = IkGroundStatus { problem: Some(why), ..IkGroundStatus::default() };
    }
}

/// The query of characters to ground.
type Grounded<'a> =
    (Entity, &'a mut CharacterPose, &'a IkGround, &'a mut IkGroundStatus, &'a mut GroundCache, &'a SpawnedSkeleton);

/// Grounds the characters whose ground is a height function, in parallel.
pub(crate) fn ground_on_heights(mut characters: Query<Grounded>, transforms: TransformHelper, time: Res<Time>) {
    // A paused frame (0) grounds the pose as the last one left the feet.
    let dt = time.delta_secs_f64().max(0.0);
    characters.par_iter_mut().for_each(|(entity, mut pose, spec, mut status, mut cache, spawned)| {
        let GroundSource::Height(height) = &spec.source else { return };
        if !spec.enabled {
            cache.forget();
            return;
        }
        let result = match transforms.compute_global_transform(entity) {
            Ok(gt) => ground_one(spec, &mut cache, &mut status, &spawned.skeleton, &mut pose, &gt, dt, |p| height(p)),
            Err(_) => Err(IkError::BadProblem("the character's transform cannot be computed")),
        };
        report(entity, &mut status, &mut cache, result);
    });
}

/// Grounds the characters on the scene's meshes, one after another (a ray cast needs the
/// scene to itself).
pub(crate) fn ground_on_meshes(
    mut characters: Query<Grounded>,
    transforms: TransformHelper,
    time: Res<Time>,
    ray_cast: MeshRayCast,
    parents: Query<&ChildOf>,
    skinned: Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
) {
    // A paused frame (0) grounds the pose as the last one left the feet.
    let dt = time.delta_secs_f64().max(0.0);
    let ray_cast = RefCell::new(ray_cast);
    for (entity, mut pose, spec, mut status, mut cache, spawned) in &mut characters {
        if !matches!(spec.source, GroundSource::Meshes) {
            continue;
        }
        if !spec.enabled {
            cache.forget();
            continue;
        }
        let Ok(gt) = transforms.compute_global_transform(entity) else {
            report(
                entity,
                &mut status,
                &mut cache,
                Err(IkError::BadProblem("the character's transform cannot be computed")),
            );
            continue;
        };
        // Not the character's own meshes, nor anyone's skin.
        let own = |e: Entity| parents.iter_ancestors(e).any(|a| a == entity) || e == entity;
        let filter = |e: Entity| !own(e) && !skinned.contains(e);
        let settings = MeshRayCastSettings::default().with_filter(&filter).with_visibility(RayCastVisibility::Any);
        // Rays start a leg's length above each point.
        let leg = match cache.grounder(&spawned.skeleton) {
            Ok(g) => g.leg_lengths().iter().copied().fold(0.0, f64::max),
            Err(why) => {
                report(entity, &mut status, &mut cache, Err(why));
                continue;
            }
        };
        let above = leg as f32 * gt.scale().max_element();
        let world = |p: Vec3| {
            let ray = Ray3d::new(p + Vec3::Y * above, Dir3::NEG_Y);
            let mut cast = ray_cast.borrow_mut();
            let (_, hit) = cast.cast_ray(ray, &settings).first()?;
            Some((hit.point.y, hit.normal))
        };
        let result = ground_one(spec, &mut cache, &mut status, &spawned.skeleton, &mut pose, &gt, dt, world);
        report(entity, &mut status, &mut cache, result);
    }
}
