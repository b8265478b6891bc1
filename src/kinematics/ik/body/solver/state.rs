//! The body solver's state: [`BodySolver`]'s buffers, the number of ranks, and what a trial
//! pose measures, shared by the solve and its parts.

use crate::kinematics::forward::{BoneWorld, TrigCache};
use glam::DVec3;

/// Ranks of a body: pins, then positions and orientations, then aims and poles.
pub(super) const LEVELS: usize = 3;

/// Reusable state of whole-body solves. Keep one per thread and call [`BodySolver::solve`].
#[derive(Debug, Default, Clone)]
pub struct BodySolver {
    pub(super) world: Vec<BoneWorld>,
    /// Each pose index's column among the body's dofs (`u32::MAX` for none).
    pub(super) column: Vec<u32>,
    pub(super) axes: Vec<DVec3>,
    pub(super) joints: Vec<DVec3>,
    /// Each goal's error (distance or angle, unweighted), see [`BodySolver::goal_errors`].
    pub(super) errors: Vec<f64>,
    /// How many of the goals were given (the rest hold plants' joints).
    pub(super) given: usize,
    /// For each goal holding a plant's joint, where it holds it, and the point held: its
    /// offset from the bone's tip in the bone's frame.
    pub(super) anchor_points: Vec<DVec3>,
    pub(super) anchor_local: Vec<DVec3>,
    /// Each goal's weighted 3-vector error, and its Jacobian (3 rows per goal, unscaled).
    pub(in crate::kinematics::ik::body) err: Vec<DVec3>,
    pub(in crate::kinematics::ik::body) jac: Vec<DVec3>,
    /// Each dof's scale: `1 − stiffness·relax`, times the reach for a translation.
    pub(super) scale: Vec<f64>,
    pub(super) relax: f64,
    pub(super) preferred: Vec<f64>,
    pub(super) saved: Vec<f64>,
    pub(super) delta: Vec<f64>,
    pub(super) pull: Vec<f64>,
    pub(super) fixed: Vec<bool>,
    pub(super) fixed_delta: Vec<f64>,
    /// The fixed dofs' columns, listed for a pass of the clamping loop.
    pub(super) fixed_cols: Vec<usize>,
    /// This step's scaled Jacobian and errors, rank by rank (see `lay_out_ranks`).
    pub(super) scaled: Vec<f64>,
    pub(super) scaled_err: Vec<f64>,
    pub(super) ranks: Vec<usize>,
    pub(super) tiny: f64,
    /// Whether each entry of `scaled` is a dof serving its goal, and whether each rank has a
    /// goal with a column that does not serve it (then solved over `solve_rows` into `step`).
    pub(super) served: Vec<bool>,
    pub(super) masked: Vec<bool>,
    pub(super) solve_rows: Vec<f64>,
    pub(super) step: Vec<f64>,
    /// The pins' rank's part of the last pass's step, and its rows' basis.
    pub(super) pin_step: Vec<f64>,
    pub(super) pin_basis: Vec<f64>,
    pub(super) rows: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) w: Vec<f64>,
    pub(super) basis: Vec<f64>,
    pub(super) gram: Vec<f64>,
    pub(super) scratch: Vec<f64>,
    pub(super) moved: Vec<usize>,
    /// The bones the goals and obstacles read, and whether a pass places every bone.
    pub(super) needed: Vec<bool>,
    pub(super) place_all: bool,
    /// Each bone's rotation dofs' columns (`None`: a bone without body dofs).
    pub(super) bone_columns: Vec<Option<[u32; 8]>>,
    pub(super) trig: TrigCache,
    /// The body layout ([`Body`](crate::kinematics::ik::Body)'s own id) and obstacle presence
    /// the buffers are laid out for.
    pub(super) laid_out: Option<(u64, bool)>,
    /// Scratch for the limbs' closed form.
    pub(super) seed_world: Vec<BoneWorld>,
}

/// What [`BodySolver::evaluate`] measures: each rank's merit, and the hard goals' worst error.
#[derive(Debug, Clone, Copy)]
pub(in crate::kinematics::ik::body) struct Measure {
    pub(super) merit: [f64; LEVELS],
    pub(super) worst: f64,
}
