//! The set-up a solve lays out once per problem and consecutive solves of one chain reuse:
//! its dofs, limits, cones, ball joints, effectors and forward-pass placements.

use crate::kinematics::channel::AxisOrder;
use crate::kinematics::forward::{Turn, Turns};
use crate::kinematics::ik::chain::ChainDof;
use crate::kinematics::ik::settings::Target;
use crate::kinematics::{ConeLimit, Limit};

/// The set-up of a problem, laid out once by `prepare` and kept while consecutive solves
/// pose the same one (a chain solved every frame, a crowd).
#[derive(Debug, Default, Clone)]
pub(super) struct Plan {
    /// The dofs the solve moves, and their limits.
    pub(super) dofs: Vec<ChainDof>,
    pub(super) limits: Vec<Limit>,
    /// Cone limits of the chain's ball joints: the pose index of each one's `rx`.
    pub(super) cones: Vec<(usize, ConeLimit)>,
    /// The ball joints stepped as one rotation each near their singularity.
    pub(super) balls: Vec<Ball>,
    pub(super) effectors: Vec<Effector>,
    /// The bones each forward pass places, and those placed once per solve (ancestors).
    pub(super) fk_bones: Vec<usize>,
    pub(super) init_bones: Vec<usize>,
    /// How [`IkSolver::fk`](super::IkSolver::fk) places each of `fk_bones`, and the turns of
    /// those it unrolls.
    pub(super) placements: Vec<Placement>,
    pub(super) chain_turns: Vec<ChainTurn>,
    /// Each bone's first dof among `dofs` (`u32::MAX` for none).
    pub(super) group_of: Vec<u32>,
    /// Scratch of the set-up: the chains' bones.
    pub(super) mark: Vec<bool>,
    /// Bones the dofs move, for the obstacles' clearance.
    pub(super) moved: Vec<usize>,
    /// Joint offsets that move: `(p, q)` is the segment from bone `p`'s end to its child
    /// `q`'s start, rigid with `p` (a glTF or BVH limb, whose bones have no length).
    pub(super) moved_offsets: Vec<(usize, usize)>,
    /// The problem this plan is for (one chain's), to reuse it.
    pub(super) prepared: Option<PreparedKey>,
    /// The root's rotation order, for a chain through the common ancestor.
    pub(super) root_order: Option<AxisOrder>,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Effector {
    pub(super) bone: usize,
    pub(super) target: Target,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct PreparedKey {
    pub(super) skeleton: u64,
    pub(super) start: usize,
    pub(super) end: usize,
    pub(super) dofs: usize,
    pub(super) with_obstacles: bool,
    pub(super) orientation: bool,
}

/// A ball joint whose three dofs the solver steps as one rotation near the triple's
/// singularity (see [`Bone::ball`](crate::kinematics::Bone::ball)): there the step's `δ` for
/// them is an angular velocity in the bone's own frame, composed as `M·exp(δ)`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ball {
    /// Its `rx` among the solver's dofs (`ry` and `rz` follow).
    pub first: usize,
    /// Its bone.
    pub bone: usize,
    /// Whether the last forward pass found it near the singularity (`|cos ry|` below
    /// [`NEAR_LOCK`]), so that its axes there are its own frame's.
    pub near_lock: bool,
    /// `near_lock` as the current iteration started: how this iteration steps it.
    pub turning: bool,
}

/// A ball joint steps as one rotation while `|cos ry|` is below this (`ry` within 30° of
/// ±90°); elsewhere its three angles step one by one, as cheaply as any dof (the rotation
/// costs about four sines and three arctangents a trial).
pub(super) const NEAR_LOCK: f64 = 0.5;

/// A rotation dof of a [`Placement::Turns`] bone, in the order the pass applies them.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChainTurn {
    /// The skeleton plan's turn.
    pub(super) turn: Turn,
    /// Its place among the solver's dofs.
    pub(super) dof: usize,
    /// −1 for a dof turned from the far end (see `ChainDof::reversed`), else 1.
    pub(super) sign: f64,
}

impl AsRef<Turn> for ChainTurn {
    #[inline(always)]
    fn as_ref(&self) -> &Turn {
        &self.turn
    }
}

/// How the pass places one moving bone.
// (Walked in order, bone by bone: a box would cost a load per bone.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub(super) enum Placement {
    /// A bone without chain dofs:
    /// [`bone_world_cached`](crate::kinematics::forward::bone_world_cached).
    Cached(usize),
    /// A chain bone with translation or length dofs, or the root:
    /// [`bone_world`](crate::kinematics::forward::bone_world), whose rotation dofs are the
    /// solver's from `first` on.
    General { bone: usize, first: usize },
    /// A chain bone with rotation dofs only: the skeleton's plan of it, with its turns at
    /// `range` in `chain_turns`. (A copy: reading the plan through the skeleton on every
    /// pass took 1 % more instructions on the benchmark.)
    Turns { turns: Turns, range: (usize, usize) },
}
