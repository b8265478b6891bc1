//! The [`Solve`](super::AcclaimIkSystems::Solve) set's IK chains (after the ground and the
//! bodies): every character's chains, alone or grouped where they share a dof, and their
//! statuses and stability events.

use super::components::{
    CachedChain, ChainCache, ChainEnds, ChainGroup, ChainStabilityChanged, CharacterFrame, CharacterPose, IkChain,
    IkChainStatus, IkChains, IkObstacle, SpawnedSkeleton,
};
use super::rig_joints::RigJoints;
use crate::kinematics::Skeleton;
use crate::kinematics::ik::{Body, BodySolver, Chain, Goal, IkError, IkSolver, IkStatus, Obstacle, StopReason, Target};
use bevy::math::{DQuat, DVec3};
use bevy::prelude::*;
use bevy::transform::helper::TransformHelper;
use bevy::utils::Parallel;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// A chain resolved for this frame (`None`: disabled), with its goal in character space.
type ResolvedChain = (Option<Result<Arc<Chain>, IkError>>, Option<(DVec3, Option<DQuat>)>);

/// Per-thread solve buffers.
#[derive(Default)]
pub(crate) struct SolveScratch {
    solver: IkSolver,
    obstacles: Vec<Obstacle>,
    /// Stability changes found this frame, fired after the parallel loop.
    events: Vec<ChainStabilityChanged>,
    /// This character's outcomes, one per chain, before they are published.
    outcomes: Vec<IkStatus>,
    /// Each chain of this character resolved (`None`: disabled), with its goal.
    resolved: Vec<ResolvedChain>,
    /// Each chain's group (see `share_groups`), and one group's members.
    group_of: Vec<usize>,
    members: Vec<usize>,
    body_solver: BodySolver,
}

/// Chains by skeleton and bone names, built once and shared by every character.
#[derive(Default)]
pub(crate) struct ChainLibrary(Mutex<HashMap<ChainKey, Result<Arc<Chain>, IkError>>>);

/// A skeleton's [`Skeleton::uid`] and the chain's start and end bone names.
type ChainKey = (u64, String, String);

impl ChainLibrary {
    /// The shared chain (`None` if the names do not make one); called only when a
    /// character's chain is (re)built, never per frame.
    fn get(&self, skeleton: &Skeleton, start: &str, end: &str) -> Result<Arc<Chain>, IkError> {
        let mut map = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let uid = skeleton.uid();
        let chain = map
            .entry((uid, start.to_string(), end.to_string()))
            .or_insert_with(|| Chain::from_names(skeleton, start, end).map(Arc::new))
            .clone();
        // Chains of other (replaced) skeletons go once no character holds them.
        map.retain(|k, v| k.0 == uid || v.as_ref().is_ok_and(|c| Arc::strong_count(c) > 1));
        chain
    }
}

/// Solves every enabled chain of every character, characters in parallel, and fires
/// [`ChainStabilityChanged`] when a chain turns stable or unstable.
#[allow(clippy::too_many_arguments, clippy::type_complexity)] // a Bevy system's parameters
pub(crate) fn solve_chains(
    mut commands: Commands,
    mut characters: Query<(
        Entity,
        &mut CharacterPose,
        &IkChains,
        &mut IkChainStatus,
        &mut ChainCache,
        &SpawnedSkeleton,
        Option<&RigJoints>,
    )>,
    // This frame's transforms (propagation runs after these sets), from `Transform`s and parents.
    transforms: TransformHelper,
    obstacles: Query<(Entity, &IkObstacle)>,
    mut world_obstacles: Local<Vec<Obstacle>>,
    mut invalid_obstacles: Local<Vec<Entity>>,
    mut scratch: Local<Parallel<SolveScratch>>,
    library: Local<ChainLibrary>,
) {
    let current = &mut *world_obstacles;
    current.clear();
    // Obstacles named as broken and since despawned or fixed are forgotten.
    invalid_obstacles.retain(|&e| obstacles.get(e).is_ok_and(|(_, o)| o.enabled));
    for (entity, o) in obstacles.iter().filter(|(_, o)| o.enabled) {
        let Ok(gt) = transforms.compute_global_transform(entity) else { continue };
        let world = o.to_world(&gt);
        // A broken obstacle is left out (logged once, and named in the status of every
        // chain that avoids obstacles), not allowed to stop every solve.
        let known = invalid_obstacles.contains(&entity);
        match (world.is_valid(), known) {
            (true, true) => invalid_obstacles.retain(|e| *e != entity),
            (true, false) => {}
            (false, true) => continue,
            (false, false) => {
                warn!("obstacle {entity} has a size or transform that is not finite (or is negative): left out");
                invalid_obstacles.push(entity);
                continue;
            }
        }
        current.push(world);
    }
    let world_obstacles = &*current;
    // What chains that avoid obstacles report while one is left out.
    let left_out = invalid_obstacles.first().map(|e| {
        IkError::ObstacleLeftOut(format!(
            "obstacle {e} has a size or transform that is not finite (or is negative): solved without it"
        ))
    });
    let left_out = left_out.as_ref();
    characters.par_iter_mut().for_each(|(entity, mut pose, chains, mut statuses, mut cache, spawned, rig)| {
        let Ok(gt) = transforms.compute_global_transform(entity) else {
            // No solve this frame (and the next must not replay an old answer): say why.
            scratch.scope(|s| unplaceable(entity, chains, &mut statuses, &mut cache, s));
            return;
        };
        let gt = &gt;
        scratch.scope(|s| {
            let cache = &mut *cache;
            // World to character space, recomputed only when the character moves. (The
            // tracker's skip of unchanged goals compares obstacles in character space: a
            // character that moves has its obstacles move relative to it.)
            let CharacterFrame { to_local, inv_rot, inv_scale: k, .. } = match cache.frame {
                Some(f) if f.world == *gt => f,
                _ => {
                    let (scale, rotation, _) = gt.to_scale_rotation_translation();
                    *cache.frame.insert(CharacterFrame {
                        world: *gt,
                        to_local: gt.affine().inverse(),
                        inv_rot: rotation.inverse().as_dquat(),
                        // Obstacle sizes in the character's units (uniform character scale assumed).
                        inv_scale: 1.0 / (scale.abs().max_element() as f64).max(1e-12),
                    })
                }
            };
            s.obstacles.clear();
            for o in world_obstacles {
                let c = to_local.transform_point3(o.center.as_vec3()).as_dvec3();
                let shape = o.shape.scaled(DVec3::splat(k));
                s.obstacles.push(Obstacle { shape, center: c, rotation: inv_rot * o.rotation });
            }
            let skeleton = &spawned.skeleton;
            cache.entries.resize_with(chains.0.len(), CachedChain::default);
            s.outcomes.clear();
            s.outcomes.resize(chains.0.len(), IkStatus::default());
            // Each enabled chain resolved (or why not), and its goal in character space.
            s.resolved.clear();
            for (spec, entry) in chains.0.iter().zip(cache.entries.iter_mut()) {
                let resolved = spec.enabled.then(|| {
                    let names = bone_names(spec, rig)?;
                    resolve(skeleton, spec, names, entry, rig, &library).cloned()
                });
                let goal = spec.target.and_then(|t| transforms.compute_global_transform(t).ok()).map(|t| {
                    let p = to_local.transform_point3(t.translation()).as_dvec3();
                    // The rotation is only decomposed when the chain matches it.
                    (p, spec.match_rotation.then(|| inv_rot * t.rotation().as_dquat()))
                });
                s.resolved.push((resolved, goal));
            }
            // Chains that share a dof are solved together, as one body.
            share_groups(&chains.0, s);
            let grouped = |s: &SolveScratch, i: usize| s.group_of.iter().filter(|r| **r == s.group_of[i]).count() > 1;
            // (A group is dropped where its members no longer share, or any of them was
            // rebuilt or changed its goals: the one made for them now takes its place.)
            cache.groups.retain(|g| group_holds(g, s));
            let mut members = std::mem::take(&mut s.members);
            for first in 0..chains.0.len() {
                if s.group_of[first] != first || !grouped(s, first) {
                    continue;
                }
                members.clear();
                members.extend((0..chains.0.len()).filter(|&i| s.group_of[i] == first));
                let problem = solve_group(skeleton, chains, &members, cache, &mut pose, s);
                for &i in &members {
                    let entry = &mut cache.entries[i];
                    entry.tracker.reset();
                    if let Some(why) = problem.as_ref().filter(|p| entry.problem.as_ref() != Some(*p)) {
                        warn!("IK chain {}: {why}", chains.0[i].ends);
                    }
                    entry.problem =
                        problem.clone().or_else(|| left_out.filter(|_| chains.0[i].avoid_obstacles).cloned());
                }
            }
            s.members = members;
            for (i, (spec, entry)) in chains.0.iter().zip(cache.entries.iter_mut()).enumerate() {
                if grouped(s, i) {
                    continue;
                }
                let (resolved, goal) = std::mem::take(&mut s.resolved[i]);
                let status = if let Some(resolved) = resolved {
                    let solved =
                        resolved.and_then(|chain| solve_one(skeleton, spec, &chain, entry, goal, &mut pose, s));
                    let (status, problem) = match solved {
                        Ok(status) => (status, left_out.filter(|_| spec.avoid_obstacles).cloned()),
                        Err(problem) => {
                            entry.tracker.reset();
                            (IkStatus::INVALID, Some(problem))
                        }
                    };
                    // Each new problem is logged once (a broken obstacle once for all).
                    let logged = |p: &IkError| matches!(p, IkError::ObstacleLeftOut(_));
                    if let Some(why) = problem.as_ref().filter(|p| problem != entry.problem && !logged(p)) {
                        warn!("IK chain {}: {why}", spec.ends);
                    }
                    entry.problem = problem;
                    status
                } else {
                    // Disabled: pure animation, and the next solve starts afresh.
                    entry.problem = None;
                    entry.tracker.reset();
                    IkStatus::default()
                };
                s.outcomes[i] = status;
            }
            publish(entity, &mut statuses, &mut cache.entries, s);
        });
    });
    for s in scratch.iter_mut() {
        for event in s.events.drain(..) {
            commands.trigger(event);
        }
    }
}

/// Each chain's group into `s.group_of` (the lowest index of the chains it shares a dof
/// with, transitively; its own index when alone): enabled chains with targets that
/// resolved and that run down from their start bone (a chain through a common ancestor
/// solves alone).
fn share_groups(specs: &[IkChain], s: &mut SolveScratch) {
    let SolveScratch { resolved, group_of, .. } = s;
    let chain = |i: usize| match &resolved[i] {
        (Some(Ok(c)), Some(_)) if !c.anchored && specs[i].enabled => Some(c),
        _ => None,
    };
    let n = resolved.len();
    group_of.clear();
    group_of.extend(0..n);
    fn root(group: &mut [usize], mut i: usize) -> usize {
        while group[i] != i {
            group[i] = group[group[i]];
            i = group[i];
        }
        i
    }
    for i in 0..n {
        let Some(a) = chain(i) else { continue };
        for j in i + 1..n {
            let Some(b) = chain(j) else { continue };
            if a.dofs.iter().any(|d| b.dofs.iter().any(|e| e.index == d.index)) {
                let (ri, rj) = (root(group_of, i), root(group_of, j));
                group_of[ri.max(rj)] = ri.min(rj);
            }
        }
    }
    for i in 0..n {
        group_of[i] = root(group_of, i);
    }
}

/// Whether `g` is still the group of this frame's resolved chains: its members still share
/// one group, and no other chain, each resolved to the chain it was made with, with the
/// same kinds of goal.
fn group_holds(g: &ChainGroup, s: &SolveScratch) -> bool {
    let Some(&root) = g.members.first().and_then(|&m| s.group_of.get(m)) else { return false };
    s.group_of.iter().filter(|&&r| r == root).count() == g.members.len()
        && g.members.iter().zip(&g.chains).zip(&g.turns).all(|((&i, chain), turns)| {
            s.group_of.get(i) == Some(&root)
                && matches!(s.resolved.get(i), Some((Some(Ok(c)), Some(goal))) if Arc::ptr_eq(c, chain) && *turns == goal.1.is_some())
        })
}

/// Solves chains `members` (a group of [`share_groups`]) together as one body, with the
/// first member's settings, blend and obstacles; writes each member's outcome. The problem
/// that stopped it, if one did.
fn solve_group(
    skeleton: &Skeleton,
    chains: &IkChains,
    members: &[usize],
    cache: &mut ChainCache,
    pose: &mut CharacterPose,
    s: &mut SolveScratch,
) -> Option<IkError> {
    let member = |i: usize| match &s.resolved[i] {
        (Some(Ok(c)), Some(goal)) => (c, *goal),
        _ => unreachable!("a group's chains resolved, with targets"),
    };
    let at = cache.groups.iter().position(|g| {
        g.members == members
            && members.iter().zip(&g.chains).zip(&g.turns).all(|((&i, c), t)| {
                let (chain, goal) = member(i);
                Arc::ptr_eq(c, chain) && *t == goal.1.is_some()
            })
    });
    let group = match at {
        Some(at) => &mut cache.groups[at],
        None => {
            let mut goals = Vec::new();
            for &i in members {
                let (c, goal) = member(i);
                goals.push(Goal::position(c.end, c.start, goal.0));
                if let Some(q) = goal.1 {
                    goals.push(Goal::orientation(c.end, c.start, q));
                }
            }
            let mut body = match Body::new(skeleton, goals, false) {
                Ok(body) => body,
                Err(why) => return Some(fail_group(members, &why, s)),
            };
            for &i in members {
                let c = member(i).0;
                for (d, stiffness) in c.dofs.iter().zip(&c.stiffness) {
                    body.set_dof_stiffness(d.index, *stiffness);
                }
            }
            let chains = members.iter().map(|&i| member(i).0.clone()).collect();
            let turns = members.iter().map(|&i| member(i).1.1.is_some()).collect();
            cache.groups.push(ChainGroup {
                members: members.to_vec(),
                chains,
                turns,
                body,
                tracker: Default::default(),
            });
            cache.groups.last_mut().expect("just pushed")
        }
    };
    let mut at = 0;
    for &i in members {
        let goal = member(i).1;
        group.body.set_task(at, crate::kinematics::ik::Task::Position(goal.0));
        at += 1;
        if let Some(q) = goal.1 {
            group.body.set_task(at, crate::kinematics::ik::Task::Orientation(q));
            at += 1;
        }
    }
    let first = &chains.0[members[0]];
    let obstacles: &[Obstacle] = if first.avoid_obstacles { &s.obstacles } else { &[] };
    let blend = f64::from(first.blend);
    let weight = if blend.is_nan() { blend } else { blend.clamp(0.0, 1.0) };
    let solved = group.tracker.solve(
        &mut s.body_solver,
        skeleton,
        &group.body,
        &mut pose.values,
        obstacles,
        &first.settings,
        weight,
    );
    let solved = match solved {
        Ok(solved) => solved.status,
        Err(why) => return Some(fail_group(members, &why, s)),
    };
    // Each member's own outcome: its goals' errors (a position and perhaps a turn).
    let errors = group.tracker.goal_errors();
    let mut at = 0;
    for (&i, turn) in members.iter().zip(&group.turns) {
        let error = if *turn { errors[at].max(errors[at + 1]) } else { errors[at] };
        at += 1 + *turn as usize;
        let converged = error <= first.settings.tolerance;
        let reason = if converged {
            StopReason::Converged
        } else if solved.converged {
            StopReason::Stalled
        } else {
            solved.reason
        };
        s.outcomes[i] = IkStatus { converged, reason, error, ..solved };
    }
    None
}

/// Marks a group's chains refused for `why`; returns it.
fn fail_group(members: &[usize], why: &IkError, s: &mut SolveScratch) -> IkError {
    for &i in members {
        s.outcomes[i] = IkStatus::INVALID;
    }
    why.clone()
}

/// Marks every chain of a character whose transform cannot be computed (an ancestor has no
/// `Transform`) as invalid, once, and logs it once.
fn unplaceable(
    entity: Entity,
    chains: &IkChains,
    statuses: &mut Mut<IkChainStatus>,
    cache: &mut ChainCache,
    s: &mut SolveScratch,
) {
    let why = IkError::BadProblem("the character's transform cannot be computed (an ancestor has no Transform)");
    if invalidate_chains(entity, chains.0.len(), &why, statuses, cache, s) {
        warn!("character {entity}: {why}");
    }
}

/// Marks each of a character's `count` chains invalid for `why`: no warm start, the
/// statuses written through [`publish`] (so a stable chain's event is queued); whether
/// `why` is new to any chain.
fn invalidate_chains(
    entity: Entity,
    count: usize,
    why: &IkError,
    statuses: &mut Mut<IkChainStatus>,
    cache: &mut ChainCache,
    s: &mut SolveScratch,
) -> bool {
    cache.entries.resize_with(count, CachedChain::default);
    let new = cache.entries.iter().any(|e| e.problem.as_ref() != Some(why));
    s.outcomes.clear();
    for entry in cache.entries.iter_mut() {
        entry.tracker.reset();
        entry.problem = Some(why.clone());
        s.outcomes.push(IkStatus::INVALID);
    }
    publish(entity, statuses, &mut cache.entries, s);
    new
}

/// [`invalidate_chains`] outside the solve (a rig that cannot build): the events fire now.
pub(crate) fn invalidate_chains_now(
    commands: &mut Commands,
    entity: Entity,
    count: usize,
    why: &IkError,
    statuses: &mut Mut<IkChainStatus>,
    cache: &mut ChainCache,
) {
    let mut s = SolveScratch::default();
    invalidate_chains(entity, count, why, statuses, cache, &mut s);
    for event in s.events.drain(..) {
        commands.trigger(event);
    }
}

/// Writes each chain's outcome in `s.outcomes` (and its entry's problem) where it changed,
/// marking `IkChainStatus` changed only then, and queues the stability changes.
fn publish(entity: Entity, statuses: &mut Mut<IkChainStatus>, entries: &mut [CachedChain], s: &mut SolveScratch) {
    let n = s.outcomes.len();
    let mut changed = statuses.outcomes.len() != n || statuses.problems.len() != n;
    let written = statuses.bypass_change_detection();
    written.outcomes.resize(n, IkStatus::default());
    written.problems.resize(n, None);
    for (chain, (status, entry)) in s.outcomes.iter().zip(entries.iter_mut()).enumerate() {
        if !status.same_as(&written.outcomes[chain]) || written.problems[chain] != entry.problem {
            written.outcomes[chain] = *status;
            written.problems[chain].clone_from(&entry.problem);
            changed = true;
        }
        if status.converged != entry.was_stable {
            entry.was_stable = status.converged;
            s.events.push(ChainStabilityChanged { entity, chain, stable: status.converged });
        }
    }
    if changed {
        statuses.set_changed();
    }
}

/// The chain's start and end bone names: its own, or those of its joint entities on a rig.
fn bone_names<'a>(spec: &'a IkChain, rig: Option<&'a RigJoints>) -> Result<(&'a str, &'a str), IkError> {
    let (start, end) = match &spec.ends {
        ChainEnds::Named { start, end } => return Ok((start, end)),
        ChainEnds::Joints { start, end } => (*start, *end),
    };
    let name = |e: Entity| {
        rig.and_then(|r| r.name_of(e))
            .ok_or_else(|| IkError::UnknownBone(format!("entity {e} (not a joint of this rig)")))
    };
    Ok((name(start)?, name(end)?))
}

/// The chain `spec` names, with its stiffness overrides (built when its names, skeleton or
/// overrides change), or why it cannot be solved.
fn resolve<'a>(
    skeleton: &Skeleton,
    spec: &IkChain,
    (start, end): (&str, &str),
    entry: &'a mut CachedChain,
    rig: Option<&RigJoints>,
    library: &ChainLibrary,
) -> Result<&'a Arc<Chain>, IkError> {
    // (A chain that does not resolve stays `None` until its names or skeleton change.)
    if entry.skeleton != skeleton.uid() || entry.names.0 != start || entry.names.1 != end {
        entry.skeleton = skeleton.uid();
        entry.names = (start.to_string(), end.to_string());
        // (Overrides made on the old chain are made again on the new one.)
        entry.stiffened = None;
        (entry.chain, entry.unresolved) = match library.get(skeleton, start, end) {
            Ok(chain) => (Some(chain), None),
            Err(why) => (None, Some(why)),
        };
        entry.tracker.reset();
    }
    // (Why a chain does not resolve was found once, when it was built.)
    let Some(shared) = entry.chain.as_ref() else {
        return Err(entry.unresolved.clone().unwrap_or(IkError::BadProblem("the bones do not make a chain")));
    };
    if let Some(why) = rig.and_then(|r| r.unsupported_above(skeleton, shared.end)) {
        return Err(why);
    }
    // Stiffness overrides: a chain of this character's own, rebuilt when they change.
    let chain = if spec.stiffness.is_empty() {
        entry.stiffened = None;
        shared
    } else {
        if entry.stiffened.as_ref().is_none_or(|(s, _)| *s != spec.stiffness) {
            let mut chain = (**shared).clone();
            for s in &spec.stiffness {
                chain = chain.with_stiffness(skeleton, &s.bone, f64::from(s.stiffness))?;
            }
            entry.stiffened = Some((spec.stiffness.clone(), Arc::new(chain)));
            entry.tracker.reset();
        }
        &entry.stiffened.as_ref().expect("just set").1
    };
    Ok(chain)
}

/// Solves one resolved chain over the pose, or says why it cannot.
fn solve_one(
    skeleton: &Skeleton,
    spec: &IkChain,
    chain: &Chain,
    entry: &mut CachedChain,
    goal: Option<(DVec3, Option<DQuat>)>,
    pose: &mut CharacterPose,
    s: &mut SolveScratch,
) -> Result<IkStatus, IkError> {
    let Some((position, orientation)) = goal else {
        return Err(IkError::BadProblem(if spec.target.is_some() {
            "the target entity has no transform"
        } else {
            "the chain has no target"
        }));
    };
    let target = Target { position, orientation, weight: 1.0 };
    let obstacles: &[Obstacle] = if spec.avoid_obstacles { &s.obstacles } else { &[] };
    let blend = f64::from(spec.blend);
    let weight = if blend.is_nan() { blend } else { blend.clamp(0.0, 1.0) };
    entry.tracker.solve(&mut s.solver, skeleton, chain, &target, &mut pose.values, obstacles, &spec.settings, weight)
}
