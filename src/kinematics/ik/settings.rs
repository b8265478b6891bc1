//! What a solve is asked and what it answers: the step method, the settings, a goal and
//! the outcome.

pub use super::reach_model::ARM_SWIVEL;
use super::reach_model::SwivelModel;
use super::trunk_model::TrunkModel;
#[cfg(feature = "bevy")]
use bevy::reflect::std_traits::ReflectDefault;
use glam::{DQuat, DVec3};

/// How each iteration turns the task error into joint changes; each method carries its
/// own parameters ([`IkMethod::ALL`] lists them with their defaults).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum IkMethod {
    /// SVD pseudo-inverse; singular values at or below `threshold` are dropped.
    PseudoInverse {
        /// Singular-value cut-off.
        threshold: f64,
    },
    /// Damped least squares with damping λ = `damping`·reach. With `adaptive`, the
    /// damping fades to zero as the smallest singular value grows past `2λ`. Against a
    /// target provably out of reach, a step that fails raises λ tenfold for the steps that
    /// follow, and a full step lowers it again (Levenberg–Marquardt).
    DampedLeastSquares {
        /// Damping as a fraction of the chain's reach.
        damping: f64,
        /// Adapt λ from the smallest singular value.
        adaptive: bool,
    },
    /// Selectively damped least squares (Buss & Kim 2005).
    SelectivelyDamped {
        /// Largest angle change per iteration, γ_max (radians).
        max_angle: f64,
    },
    /// Jacobian transpose with Buss's step α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩.
    Transpose,
}

impl IkMethod {
    /// Damped least squares with its default damping, 0.01 of the chain's reach.
    pub const DAMPED_LEAST_SQUARES: Self = Self::DampedLeastSquares { damping: 0.01, adaptive: false };
    /// The SVD pseudo-inverse with its default singular-value cut-off, 1e-4.
    pub const PSEUDO_INVERSE: Self = Self::PseudoInverse { threshold: 1e-4 };
    /// SDLS with its default γ_max, π/4.
    pub const SELECTIVELY_DAMPED: Self = Self::SelectivelyDamped { max_angle: std::f64::consts::FRAC_PI_4 };
    /// Every method with its default parameters, the default ([`Self::DAMPED_LEAST_SQUARES`]) first.
    pub const ALL: [Self; 4] =
        [Self::DAMPED_LEAST_SQUARES, Self::PSEUDO_INVERSE, Self::SELECTIVELY_DAMPED, Self::Transpose];

    /// The method's name as used on command lines (`pinv`, `dls`, `sdls`, `transpose`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::PseudoInverse { .. } => "pinv",
            Self::DampedLeastSquares { .. } => "dls",
            Self::SelectivelyDamped { .. } => "sdls",
            Self::Transpose => "transpose",
        }
    }

    /// The method called `name`, with its default parameters.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Where a chain's arm points its elbow once the reach leaves the swivel free.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum ArmSwivel {
    /// Down and this far out from the body (radians, in `[0, π/2)`): the pole
    /// `down + tan α·out`, whatever the target.
    Fixed(f64),
    /// Where people put it for the target's place ([`SwivelModel`]).
    Human(SwivelModel),
}

impl From<f64> for ArmSwivel {
    /// A fixed swivel of `alpha` radians.
    fn from(alpha: f64) -> Self {
        Self::Fixed(alpha)
    }
}

impl ArmSwivel {
    /// The model fitted on people's reaches, [`SwivelModel::HUMAN`].
    pub const HUMAN: Self = Self::Human(SwivelModel::HUMAN);
}

/// Settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect), reflect(Default))]
pub struct IkSettings {
    /// Step method.
    pub method: IkMethod,
    /// Position error (and orientation error, in radians) that counts as reached.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Largest change of any dof in one iteration (radians).
    pub max_angle_step: f64,
    /// Far targets are pulled to this fraction of the chain's reach per iteration.
    pub target_clamp: f64,
    /// Keep dofs inside their ASF limits.
    pub respect_limits: bool,
    /// Re-solve without dofs pinned at a limit (the clamping loop); otherwise just clamp.
    pub clamping_loop: bool,
    /// Clearance, as a fraction of the chain's reach, below which obstacles push back.
    pub obstacle_margin: f64,
    /// Iterations of negligible progress before the solve reports a stall.
    pub stall_iterations: u32,
    /// Pull towards the preferred pose (the animation), in the task's null space: the
    /// fraction of the way closed per iteration (0 = off), asking at most 0.01 rad of each
    /// dof (the dofs that keep the goal may move further to make up for it). It never
    /// costs the goal: a step that would is cut back, and once the goal is reached only
    /// steps that stay within tolerance count.
    pub pull: f64,
    /// The arm's default swivel: after a reach converges, a chain's arm ([`Chain::arm`](super::Chain::arm))
    /// turns about the line from its shoulder to the chain's tip, which stays where it is,
    /// until the elbow points at its pole, as far as its limits allow (see
    /// [`Limb::swivel`](super::Limb::swivel)); a limb solved in closed form is swung to the
    /// same pole. Not for targets with an orientation or solves with obstacles. While it is
    /// on, the pull towards the animation leaves that turn alone. `None`: off. Default
    /// [`ArmSwivel::HUMAN`], the pole turned as people turn it for the target's place;
    /// `Fixed(`[`ARM_SWIVEL`]`)` is the fixed pole of earlier versions. With the model on,
    /// a body's arm with no pole goal starts its solve swung to the model's pole too.
    pub arm_swivel: Option<ArmSwivel>,
    /// The knee's default swivel: after a reach converges, a chain's leg ([`Chain::leg`](super::Chain::leg))
    /// turns about the line from its hip to the chain's tip until the knee points where the
    /// feet face (their way at rest, carried by the pelvis), as far as its limits allow; as
    /// [`IkSettings::arm_swivel`] otherwise. Default on.
    pub knee_swivel: bool,
    /// Solve a chain that is a limb alone (an upper bone with three rotation dofs, then a
    /// one-dof hinge: upper arm and forearm, thigh and shin) in closed form, by the law of
    /// cosines and the swivel to the limb's pole (or the nearest inside the limits), before
    /// any iteration; the iterations take over where it finds no pose. A longer chain with
    /// such a limb in it (the trunk down to a fingertip), solved towards its start pose, first
    /// sets the limb alone so, its tip solved for exactly and the rest held: where that
    /// reaches inside the limits, no iteration runs. A body's cold solve
    /// ([`BodySolver`](super::BodySolver), not a warm [`BodyTracker`](super::BodyTracker)
    /// frame) without obstacles starts each limb that serves a position goal alone so, swung
    /// to its pole goal or as little as the reach needs (with a free root, reaching as far
    /// as it goes where the goal is out of the limb's reach). Default on.
    pub closed_form_limbs: bool,
    /// The trunk's share of a reach whose arm is set in closed form inside a longer chain
    /// ([`IkSettings::closed_form_limbs`]): the spine first turns by the model's share of
    /// the turn that would carry the tip onto the target (where the arm then finds no pose
    /// inside its limits: held, then 0.7 of the turn, then all of it); `None` holds it. A
    /// tracked chain takes it from each frame's animation. Default [`TrunkModel::HUMAN`],
    /// fitted on people's reaches.
    pub trunk_share: Option<TrunkModel>,
}

impl Default for IkSettings {
    /// Damped least squares (λ = 0.01·reach) with a full step and a backtracking
    /// line search (and, after a stall or a crawl short of a target within reach without
    /// obstacles, restarts from the neutral pose and from poses spread over the limits,
    /// while iterations are left). On the 301-target benchmark it converges as often and in as
    /// few iterations as the pseudo-inverse and SDLS, but each iteration needs only
    /// a 3×3 Cholesky solve instead of an eigen-decomposition, so it is the fastest;
    /// the damping also keeps steps bounded next to singular, stretched poses.
    fn default() -> Self {
        Self {
            method: IkMethod::DAMPED_LEAST_SQUARES,
            tolerance: 1e-3,
            max_iterations: 100,
            max_angle_step: 0.5,
            target_clamp: 0.5,
            respect_limits: true,
            clamping_loop: true,
            obstacle_margin: 0.02,
            stall_iterations: 6,
            pull: 0.5,
            arm_swivel: Some(ArmSwivel::HUMAN),
            knee_swivel: true,
            closed_form_limbs: true,
            trunk_share: Some(TrunkModel::HUMAN),
        }
    }
}

impl IkSettings {
    /// Whether every setting is in its range: a positive finite tolerance, an angle step and
    /// target clamp above 0 (infinite for none), a finite margin and method parameters of at least 0 (an SDLS angle
    /// above 0), a pull in `[0, 1]`, a fixed arm swivel in `[0, π/2)` (a model's weights finite). A solve refuses settings that are not
    /// ([`IkError::BadSettings`](super::IkError::BadSettings)): a NaN tolerance would
    /// never converge, and a negative angle step would turn each step round.
    pub fn validate(&self) -> Result<(), super::IkError> {
        use super::IkError::BadSettings;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        // (An infinite angle step or target clamp is no clamp at all.)
        let positive_or_none = |v: f64| v > 0.0 && !v.is_nan();
        let at_least_zero = |v: f64| v.is_finite() && v >= 0.0;
        if !positive(self.tolerance) {
            return Err(BadSettings("the tolerance must be finite and above 0"));
        }
        if !positive_or_none(self.max_angle_step) {
            return Err(BadSettings("the largest angle step must be above 0"));
        }
        if !positive_or_none(self.target_clamp) {
            return Err(BadSettings("the target clamp must be above 0"));
        }
        if !at_least_zero(self.obstacle_margin) {
            return Err(BadSettings("the obstacle margin must be finite and at least 0"));
        }
        if !(0.0..=1.0).contains(&self.pull) {
            return Err(BadSettings("the pull must be in [0, 1]"));
        }
        match self.arm_swivel {
            Some(ArmSwivel::Fixed(a)) if !(0.0..std::f64::consts::FRAC_PI_2).contains(&a) => {
                return Err(BadSettings("the arm's swivel must be in [0, π/2)"));
            }
            Some(ArmSwivel::Human(m)) if !m.weights.iter().all(|w| w.is_finite()) => {
                return Err(BadSettings("the arm's swivel model must have finite weights"));
            }
            _ => {}
        }
        if self.trunk_share.is_some_and(|m| !m.weights.iter().all(|w| w.is_finite())) {
            return Err(BadSettings("the trunk's share model must have finite weights"));
        }
        match self.method {
            IkMethod::PseudoInverse { threshold } if !at_least_zero(threshold) => {
                Err(BadSettings("the pseudo-inverse threshold must be finite and at least 0"))
            }
            IkMethod::DampedLeastSquares { damping, .. } if !at_least_zero(damping) => {
                Err(BadSettings("the damping must be finite and at least 0"))
            }
            IkMethod::SelectivelyDamped { max_angle } if !positive(max_angle) => {
                Err(BadSettings("the SDLS angle must be finite and above 0"))
            }
            _ => Ok(()),
        }
    }
}

/// A goal for a chain's end bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Where the end bone's tip should be.
    pub position: DVec3,
    /// Optional world orientation for the end bone.
    pub orientation: Option<DQuat>,
    /// Weight of this goal in a stacked solve.
    pub weight: f64,
}

impl Target {
    /// A position goal of weight 1.
    pub fn at(position: DVec3) -> Self {
        Self { position, orientation: None, weight: 1.0 }
    }

    /// The goal with the end bone's world orientation to match as well.
    pub fn with_orientation(self, orientation: DQuat) -> Self {
        Self { orientation: Some(orientation), ..self }
    }

    /// The goal with `weight` in a stacked solve.
    pub fn with_weight(self, weight: f64) -> Self {
        Self { weight, ..self }
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum StopReason {
    /// No solve has run (a chain not solved yet, or disabled).
    #[default]
    NotSolved,
    /// Every goal is within tolerance.
    Converged,
    /// The error stopped falling (an unreachable or blocked target).
    Stalled,
    /// The iteration cap was hit.
    IterationCap,
    /// The input was refused (an unknown bone, a NaN target, no target): the pose is unchanged.
    InvalidInput,
}

/// The outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect), reflect(Default))]
pub struct IkStatus {
    /// Whether every goal is within tolerance.
    pub converged: bool,
    /// Why the solve stopped.
    pub reason: StopReason,
    /// Iterations used.
    pub iterations: u32,
    /// Largest remaining goal error.
    pub error: f64,
    /// Smallest signed clearance to any obstacle over all iterates (`inf` with none).
    pub min_clearance: f64,
    /// Clearance of the pose the iterations start from: the input clamped into the
    /// limits (and, for an anchored chain, re-anchored). From a clear start, every
    /// iterate stays clear.
    pub start_clearance: f64,
}

impl Default for IkStatus {
    /// Not solved yet: no error measured, no obstacle seen.
    fn default() -> Self {
        Self {
            converged: false,
            reason: StopReason::NotSolved,
            iterations: 0,
            error: f64::NAN,
            min_clearance: f64::INFINITY,
            start_clearance: f64::INFINITY,
        }
    }
}

impl IkStatus {
    /// A refused solve: the pose was left alone.
    pub const INVALID: Self = Self {
        converged: false,
        reason: StopReason::InvalidInput,
        iterations: 0,
        error: f64::NAN,
        min_clearance: f64::INFINITY,
        start_clearance: f64::INFINITY,
    };

    /// Whether two outcomes are the same, NaN errors included.
    pub fn same_as(&self, other: &Self) -> bool {
        self.converged == other.converged
            && self.reason == other.reason
            && self.iterations == other.iterations
            && self.error.to_bits() == other.error.to_bits()
            && self.min_clearance.to_bits() == other.min_clearance.to_bits()
            && self.start_clearance.to_bits() == other.start_clearance.to_bits()
    }
}
