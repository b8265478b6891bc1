//! The solver's state: [`IkSolver`]'s buffers, and the small types, constants and helpers
//! its set-up, iterations and closed forms share.

use super::plan::Plan;
use super::trunk::Trunk;
use crate::kinematics::forward::{BoneWorld, TrigCache};
use crate::kinematics::ik::limb::{HeldStart, LimbReach, TwoBone};
use crate::kinematics::ik::obstacle::Contact;
use crate::kinematics::ik::step::StepScratch;
use crate::kinematics::ik::swivel::{Limb, LimbKind};
use glam::{DMat3, DQuat, DVec3};

/// A polish step that moves no dof by more than this (radians) leaves the pose settled.
pub(super) const SETTLED_STEP: f64 = 1e-6;

/// Against a target out of reach, a DLS step that no fraction of helps multiplies the
/// damping by this for the steps that follow, and a full step accepted divides it back
/// (never below the set damping, never above [`MAX_DAMPING_BOOST`] times it): the
/// Levenberg–Marquardt rule, for the stretched poses whose linear model misleads. (On
/// reachable goals it costs success: the fox's neck.)
pub(super) const DAMPING_BOOST: f64 = 10.0;

/// The largest factor on the DLS damping (λ² stays far from overflow).
pub(super) const MAX_DAMPING_BOOST: f64 = 1e6;

#[derive(Debug, Clone, Copy)]
pub(super) struct Anchor {
    pub(super) bone: usize,
    pub(super) rotation: DMat3,
    pub(super) position: DVec3,
}

/// The pose a solve pulls towards.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Preferred<'a> {
    /// The pose it starts from.
    Start,
    /// A whole pose.
    Pose(&'a [f64]),
    /// A value per dof of the (single) chain.
    Chain(&'a [f64]),
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Near {
    pub(super) bone: usize,
    pub(super) contact: Contact,
}

/// A closed-form limb (or that there is none), with what made it: the skeleton's uid and
/// the limb's bones and kind, which set the rest of a [`Limb`].
pub(super) type KeptTwoBone = ((u64, usize, usize, LimbKind), Option<TwoBone>);

/// A limb serving a longer chain's end, kept with what made it (as [`KeptTwoBone`], and the end).
pub(super) type KeptLimbReach = ((u64, usize, usize, LimbKind, usize), Option<LimbReach>);

/// Reusable IK solver state. Keep one per thread and call [`IkSolver::solve`].
#[derive(Debug, Default, Clone)]
pub struct IkSolver {
    pub(super) world: Vec<BoneWorld>,
    /// The arm whose turn the pull leaves alone, during a single chain's solve with the
    /// swivel on.
    pub(super) swivel_arm: Option<Limb>,
    /// Which limb start `world` holds from the last closed-form solve (an iterative
    /// solve forgets it).
    pub(super) limb_start: HeldStart,
    /// What the set-up laid out for the solves of one problem.
    pub(super) plan: Plan,
    /// `preferred − θ` per dof (a ball joint's as a rotation vector), see `preference_offsets`.
    pub(super) offsets: Vec<f64>,
    pub(super) axes: Vec<DVec3>,
    pub(super) joints: Vec<DVec3>,
    pub(super) jac: Vec<DVec3>,
    /// Whether dof `k` moves effector `e`'s bone, at `e * n + k`.
    pub(super) moves: Vec<bool>,
    pub(super) err: Vec<DVec3>,
    pub(super) residual: Vec<DVec3>,
    pub(super) delta: Vec<f64>,
    pub(super) pinned_delta: Vec<f64>,
    pub(super) pinned: Vec<bool>,
    pub(super) saved: Vec<f64>,
    pub(super) best: Vec<f64>,
    pub(super) near: Vec<Near>,
    pub(super) scratch: StepScratch,
    /// Each dof's stiffness, and `1 − stiffness·relax`: the step is solved in coordinates
    /// scaled by the latter.
    pub(super) stiffness: Vec<f64>,
    pub(super) scale: Vec<f64>,
    pub(super) relax_factor: f64,
    /// The factor on the DLS damping for this step (see [`DAMPING_BOOST`]).
    pub(super) damping_boost: f64,
    /// The Jacobian with its columns scaled by `scale`.
    pub(super) jac_scaled: Vec<DVec3>,
    /// The pose the solve is pulled towards in the task's null space, per dof.
    pub(super) preferred: Vec<f64>,
    pub(super) pull: Vec<f64>,
    pub(super) pull_task: Vec<DVec3>,
    /// Whether this iteration's step carries a pull (see `set_pull`).
    pub(super) pulling: bool,
    pub(super) rows: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) anchor: Option<Anchor>,
    pub(super) reach: f64,
    pub(super) trig: TrigCache,
    /// See [`IkSolver::chain_sin_cos`]. Every entry is a value with its `sin_cos_near` (or
    /// NaN with NaNs), so a pass may take any entry whose value matches.
    pub(super) chain_trig: Vec<(f64, (f64, f64))>,
    /// See [`IkSolver::unsettled`].
    pub(super) unsettled: bool,
    /// The last arm swivel angle's bits and its tangent (the default, `(0, 0.0)`, is +0's).
    pub(super) swivel_tan: (u64, f64),
    /// The last closed-form limb, kept with what made it: the skeleton's uid and the limb's
    /// bones and kind (which set the rest of a [`Limb`]).
    pub(super) two_bone: Option<KeptTwoBone>,
    /// The last limb set in closed form inside a longer chain, and its scratch pose.
    pub(super) limb_reach: Option<KeptLimbReach>,
    pub(super) reach_pose: Vec<f64>,
    /// The trunks of the last chains whose trunk took a share (up to [`KEPT_CHAINS`]), and
    /// which dofs of the chain held now are its trunk's.
    pub(super) trunks: Vec<(TrunkKey, Trunk)>,
    pub(super) held_mask: Vec<bool>,
    /// Whether the iterations hold those dofs still, the pose they started from, and the
    /// answer they gave while the whole chain tries.
    pub(super) holding_trunk: bool,
    pub(super) trunk_saved: Vec<f64>,
    pub(super) trunk_best: Vec<f64>,
    /// The start of a chain whose trunk takes a share, placed where the trunk turn sees it.
    pub(super) trunk_start: PlacedStart,
    /// The preferred pose and its FK, for a swivel model's view from the animation.
    pub(super) seen_pose: Vec<f64>,
    pub(super) seen_world: Vec<BoneWorld>,
    /// The swivelling arm's clavicle and shoulder in the pose the solve pulls towards (set
    /// by its first placement where that is the pose it starts from).
    pub(super) swivel_seen_from: Option<[DVec3; 2]>,
    /// Arms the swivel turned after an iterated solve (for the tests).
    #[cfg(test)]
    pub(super) swivels_turned: usize,
}

/// A chain's trunk, by what made it: the skeleton's uid, the chain's start and end, and its
/// dof count.
pub(super) type TrunkKey = (u64, usize, usize, usize);

/// Chains whose set-ups a solver keeps at once (several chains on one solver, both arms of
/// a rig, take their turns without making theirs again).
pub(super) const KEPT_CHAINS: usize = 8;

/// Where `kept` holds `key`'s entry, made by `make` where it holds none (the oldest of
/// [`KEPT_CHAINS`] then dropped): allocation-free while no more chains take turns.
pub(super) fn kept_among<K: PartialEq, V>(kept: &mut Vec<(K, V)>, key: K, make: impl FnOnce() -> V) -> usize {
    if let Some(at) = kept.iter().position(|k| k.0 == key) {
        return at;
    }
    if kept.len() >= KEPT_CHAINS {
        kept.remove(0);
    }
    kept.push((key, make()));
    kept.len() - 1
}

/// What `kept` holds for `key`, made again by `make` where it was made for another key:
/// the solver's per-chain set-ups, kept while the chain and skeleton are the same.
pub(super) fn kept_for<K: PartialEq, V>(kept: &mut Option<(K, V)>, key: K, make: impl FnOnce() -> V) -> &V {
    if kept.as_ref().is_none_or(|k| k.0 != key) {
        *kept = Some((key, make()));
    }
    // (Just set where it was not already.)
    &kept.as_ref().expect("kept").1
}

/// A pose's limb and its ancestors placed, with the caches that keep the placement while
/// their dofs are unchanged.
#[derive(Debug, Default, Clone)]
pub(super) struct PlacedStart {
    pub(super) world: Vec<BoneWorld>,
    pub(super) trig: TrigCache,
    pub(super) held: HeldStart,
    /// For which skeleton uid, chain start and end, and whether the limits were respected,
    /// `world` holds the start placed whole (the limb, its ancestors and the bones down to
    /// the tip). (A chain is taken as its start and end make it.)
    pub(super) whole: Option<(u64, usize, usize, bool)>,
    /// The pose that start was given.
    pub(super) given: Vec<f64>,
    /// That pose clamped into the limits.
    pub(super) clamped: Vec<f64>,
    /// Its tip.
    pub(super) tip: glam::DVec3,
}

impl PlacedStart {
    /// Whether `world` holds the start from `given` for `key`, bit for bit.
    pub(super) fn holds_whole(&self, key: (u64, usize, usize, bool), given: &[f64]) -> bool {
        self.whole == Some(key)
            && self.given.len() == given.len()
            && self.given.iter().zip(given).all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// Records that `world` holds the start from `given` for `key`: `clamped`, its tip at `tip`.
    pub(super) fn hold_whole(
        &mut self,
        key: (u64, usize, usize, bool),
        given: &[f64],
        clamped: &[f64],
        tip: glam::DVec3,
    ) {
        self.whole = Some(key);
        self.given.clear();
        self.given.extend_from_slice(given);
        self.clamped.clear();
        self.clamped.extend_from_slice(clamped);
        self.tip = tip;
    }
}

/// A ball joint's `M = Rz·Ry·Rx` from its triple `[x, y, z]`.
#[inline]
pub(super) fn ball_rotation([x, y, z]: [f64; 3]) -> DQuat {
    DQuat::from_euler(glam::EulerRot::ZYX, z, y, x)
}

/// Whether every value is finite: `0·v` is 0 for a finite `v` and NaN otherwise, summed
/// four lanes at a time without a branch.
pub(super) fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0f64; 4];
    let mut chunks = values.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            lanes[k] += 0.0 * c[k];
        }
    }
    let rest: f64 = chunks.remainder().iter().map(|v| 0.0 * v).sum();
    lanes.iter().sum::<f64>() + rest == 0.0
}
