//! The [`Playback`](super::AcclaimIkSystems::Playback) systems of characters: spawn their
//! bones, take inspector edits, play their motions, and start each frame from the animation.

use super::assets::{MotionAsset, SkeletonAsset};
use super::components::{AcclaimCharacter, BoneDofs, CharacterBone, CharacterPose, MotionPlayer, SpawnedSkeleton};
use bevy::prelude::*;

/// Builds (or rebuilds after a reload) each character once its skeleton is loaded.
pub(crate) fn spawn_characters(
    mut commands: Commands,
    skeletons: Res<Assets<SkeletonAsset>>,
    mut events: MessageReader<AssetEvent<SkeletonAsset>>,
    mut characters: Query<(Entity, &AcclaimCharacter, &mut CharacterPose, Option<&SpawnedSkeleton>)>,
) {
    let modified: Vec<AssetId<SkeletonAsset>> = events
        .read()
        .filter_map(|e| match e {
            AssetEvent::Modified { id } => Some(*id),
            _ => None,
        })
        .collect();
    for (entity, character, mut pose, spawned) in &mut characters {
        let id = character.skeleton.id();
        let up_to_date = spawned.is_some_and(|s| s.asset == id && !modified.contains(&id));
        if up_to_date {
            continue;
        }
        let Some(asset) = skeletons.get(id) else { continue };
        if let Some(old) = spawned {
            for &b in &old.bones {
                commands.entity(b).try_despawn();
            }
        }
        let skeleton = asset.skeleton.clone();
        let rest = vec![0.0; skeleton.dof_count()];
        if pose.animated.len() != rest.len() {
            pose.animated = rest.clone();
        }
        pose.values = pose.animated.clone();
        let mut bones = Vec::new();
        if character.spawn_bones {
            bones = skeleton.bones().iter().map(|_| commands.spawn_empty().id()).collect();
            for (i, b) in skeleton.bones().iter().enumerate() {
                let parent = b.parent.map_or(entity, |p| bones[p]);
                commands.entity(bones[i]).insert((
                    Name::new(b.name.clone()),
                    CharacterBone { character: Some(entity), index: i },
                    BoneDofs { values: pose.values[b.dof_offset..b.dof_offset + b.dofs.len()].to_vec() },
                    ChildOf(parent),
                ));
            }
        }
        commands.entity(entity).insert(SpawnedSkeleton { skeleton, bones, asset: id });
    }
}

/// Copies inspector edits of [`BoneDofs`] into the character's pose (`sync_bones` writes
/// them without change detection, so a pose the user sets is not undone by last frame's).
pub(crate) fn apply_bone_edits(
    bones: Query<(&CharacterBone, &BoneDofs), Changed<BoneDofs>>,
    mut characters: Query<(&mut CharacterPose, &SpawnedSkeleton)>,
) {
    for (bone, dofs) in &bones {
        let Some(Ok((mut pose, spawned))) = bone.character.map(|c| characters.get_mut(c)) else { continue };
        let Some(b) = spawned.skeleton.bones().get(bone.index) else { continue };
        let range = b.dof_offset..b.dof_offset + b.dofs.len();
        if dofs.values.len() != range.len() || pose.values.len() < range.end || pose.animated.len() < range.end {
            continue;
        }
        if pose.values[range.clone()] != dofs.values[..] && dofs.values.iter().all(|v| v.is_finite()) {
            pose.animated[range.clone()].copy_from_slice(&dofs.values);
            pose.values[range].copy_from_slice(&dofs.values);
        }
    }
}

/// Moves a player's `time` on by `dt` seconds at `speed` while `playing`, held inside
/// `[0, duration]` unless `looping`; a time that is not finite starts again at 0.
pub(crate) fn advance(time: &mut f64, playing: bool, speed: f64, looping: bool, duration: f64, dt: f64) {
    if !time.is_finite() {
        *time = 0.0;
    }
    if playing && speed.is_finite() {
        *time += dt * speed;
        if !looping {
            // (`max`/`min`, not `clamp`: no panic on a motion without a valid duration.)
            *time = time.max(0.0).min(duration);
        }
    }
}

/// Advances motion players and samples their frames into the animated pose.
pub(crate) fn play_motions(
    time: Res<Time>,
    motions: Res<Assets<MotionAsset>>,
    mut players: Query<(&mut MotionPlayer, &mut CharacterPose, &SpawnedSkeleton)>,
) {
    let dt = time.delta_secs_f64();
    players.par_iter_mut().for_each(|(mut player, mut pose, spawned)| {
        let Some(asset) = motions.get(&player.motion) else { return };
        let motion = &asset.motion;
        if motion.dofs_per_frame != spawned.skeleton.dof_count() || motion.frame_count() == 0 {
            return;
        }
        let speed = f64::from(player.speed);
        let (playing, looping) = (player.playing, player.looping);
        // (Written only where it moved: a paused player is not marked changed.)
        let mut time = player.time;
        advance(&mut time, playing, speed, looping, motion.duration(), dt);
        if time.to_bits() != player.time.to_bits() {
            player.time = time;
        }
        let frame = motion.frame_at(player.time, player.looping);
        let pose = &mut *pose;
        // An edit (the inspector, say) may have resized the pose.
        pose.animated.resize(motion.dofs_per_frame, 0.0);
        motion.sample(&spawned.skeleton, frame, &mut pose.animated);
        // Laps completed: a looping motion's horizontal travel carries on from lap to lap.
        let last = motion.frame_count() - 1;
        // (From the same frame position as the sample, so the two agree at a lap's end.)
        let laps = if player.looping && last > 0 {
            ((player.time * motion.frame_rate - frame) / last as f64).round()
        } else {
            0.0
        };
        let root = &spawned.skeleton.bones()[0];
        for (k, c) in root.dofs.iter().enumerate() {
            if matches!(c.translation_axis(), Some(0 | 2)) {
                let i = root.dof_offset + k;
                pose.animated[i] = if player.in_place {
                    0.0
                } else {
                    pose.animated[i] + laps * (motion.frame(last)[i] - motion.frame(0)[i])
                };
            }
        }
    });
}

/// Starts each frame's final pose from the animated one.
pub(crate) fn reset_to_animation(mut poses: Query<(&mut CharacterPose, &SpawnedSkeleton)>) {
    poses.par_iter_mut().for_each(|(mut pose, spawned)| {
        let pose = &mut *pose;
        // An edit (the inspector, say) may have resized the pose: back to one value per dof.
        if pose.animated.len() != spawned.skeleton.dof_count() {
            pose.animated.resize(spawned.skeleton.dof_count(), 0.0);
        }
        if pose.values.len() == pose.animated.len() {
            pose.values.copy_from_slice(&pose.animated);
        } else {
            pose.values.clone_from(&pose.animated);
        }
    });
}
