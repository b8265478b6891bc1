//! One chain's solve: a limb alone in closed form first, the iterations for what it cannot
//! reach, then the arm's or leg's swivel.

use super::state::{IkSolver, KeptLimbReach, KeptTwoBone, Preferred, all_finite, kept_for};
use crate::kinematics::Skeleton;
use crate::kinematics::forward::BoneWorld;
use crate::kinematics::forward::place_line;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::limb::{LimbReach, SwivelAim, TwoBone};
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{ArmSwivel, IkSettings, IkStatus, StopReason, Target};
use crate::kinematics::ik::swivel::{Limb, LimbKind};
use glam::DVec3;

impl IkSolver {
    /// `tan α` of an arm's swivel angle, kept while the angle is the same.
    fn swivel_tan(&mut self, alpha: f64) -> f64 {
        if self.swivel_tan.0 != alpha.to_bits() {
            self.swivel_tan = (alpha.to_bits(), alpha.tan());
        }
        self.swivel_tan.1
    }

    /// The settings checked (refused before any closed form, as the iterations refuse
    /// them), then what the solve may take in closed form.
    pub(crate) fn set_up<'c>(
        &mut self,
        skeleton: &Skeleton,
        chain: &'c Chain,
        target: &Target,
        pose: &[f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<SetUp<'c>, IkError> {
        settings.validate()?;
        // With the swivel on, the pull leaves the arm's turn about its shoulder–tip line to it.
        let free = obstacles.is_empty() && target.orientation.is_none();
        let (limb, aim) = self.limb_aim(chain, settings, free);
        let sound = free && closed_form_sound(skeleton, chain, target, pose, settings);
        Ok(SetUp { sound, limb, aim })
    }

    /// One chain's solve, pulled towards `preferred`, from its [`IkSolver::set_up`] where
    /// the caller made it (else made here).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve_chain(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        preferred: Preferred,
        obstacles: &[Obstacle],
        settings: &IkSettings,
        setup: Option<SetUp>,
    ) -> Result<IkStatus, IkError> {
        let SetUp { sound, limb, aim } = match setup {
            Some(setup) => setup,
            None => self.set_up(skeleton, chain, target, pose, obstacles, settings)?,
        };
        let (chains, targets) = (std::slice::from_ref(chain), std::slice::from_ref(target));
        // A limb alone is solved in closed form (the iterations are for what it cannot reach).
        if sound
            && let Some(two) = kept_two_bone(&mut self.two_bone, skeleton, chain)
            && all_finite(pose)
        {
            two.place_cached(skeleton, pose, &mut self.world, &mut self.trig, &mut self.limb_start);
            if let Some(error) =
                two.solve(skeleton, target.position, pose, aim, settings.respect_limits, &mut self.world)
                && error <= settings.tolerance
            {
                return Ok(self.reached(error));
            }
        }
        // (A limb inside a longer chain only where the solve pulls towards its start: under a
        // pull towards an animation the trunk must be free to return to it. A tracker tries
        // it from the animation itself: `reach_in_closed_form`.)
        if matches!(preferred, Preferred::Start)
            && let Some(status) =
                self.reach_in_closed_form(SetUp { sound, limb, aim }, skeleton, chain, target, pose, settings)
        {
            return Ok(status);
        }
        // An arm with no closed form, pulled towards the start: the trunk first takes the
        // model's share and is held while the arm iterates (`hold_trunk`).
        let held = matches!(preferred, Preferred::Start)
            && self.arm_without_closed_form(sound, skeleton, chain, pose)
            && self.hold_trunk(skeleton, chain, target.position, pose, settings);
        // A model sees the target from the animation's shoulder (the preferred pose's), so
        // that under a tracked target its pole moves with the animation, not the trunk's solve.
        self.swivel_seen_from = match limb {
            Some((arm, ArmSwivel::Human(_))) if arm.kind == LimbKind::Arm => {
                self.preferred_shoulder(skeleton, chain, arm, pose, preferred)
            }
            _ => None,
        };
        // (The pull leaves an arm's turn alone; a leg's it may take back until the swivel.)
        self.swivel_arm = limb.map(|(l, _)| *l).filter(|l| l.kind == LimbKind::Arm);
        let mut status = self.solve_inner(skeleton, chains, targets, pose, preferred, obstacles, settings);
        if held {
            // (Short of the target, the whole chain from where it came.)
            status = self.release_trunk(skeleton, (chains, targets), pose, preferred, obstacles, settings, status);
        }
        self.swivel_arm = None;
        // (From the pose the solve started from where it pulls towards that: its first
        // placement holds it.)
        let seen_from = self.swivel_seen_from.take();
        let status = status?;
        if let Some((limb, swivel)) = limb
            && status.converged
            && let Some((axis, turn, _)) =
                limb.swivel_placed(skeleton, &self.world, self.world[chain.end].end, pose, swivel, seen_from)
        {
            if self.anchor.is_none() {
                // Only the chain's bones from the upper limb down moved: turned as one about
                // the line through the upper joint (the FK of the angles written, to their
                // rounding).
                let (r, pivot) = (turn.about(axis), self.world[limb.upper].start);
                #[cfg(test)]
                {
                    self.swivels_turned += 1;
                }
                for &b in chain.bones.iter().rev().skip_while(|&&b| b != limb.upper) {
                    let w = &mut self.world[b];
                    *w = BoneWorld {
                        rotation: r * w.rotation,
                        start: pivot + r * (w.start - pivot),
                        end: pivot + r * (w.end - pivot),
                    };
                }
            } else {
                self.update_world(skeleton, pose);
            }
        }
        Ok(status)
    }
}

impl IkSolver {
    /// A limb inside a longer chain (the trunk down to a hand's tip) set in closed form from
    /// `pose`, the trunk leaning by the model's share, else held, else further (see
    /// `limb_in_chain`), the rest held: where that reaches within the limits, writes `pose`
    /// and gives the status, the iterations skipped; `None`, the pose untouched, where it
    /// does not reach, the chain is not such a one or `setup` allows no closed form.
    pub(crate) fn reach_in_closed_form(
        &mut self,
        setup: SetUp,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        settings: &IkSettings,
    ) -> Option<IkStatus> {
        if !(setup.sound && !chain.anchored && TwoBone::limb_of(chain).is_none() && all_finite(pose)) {
            return None;
        }
        let &reach = kept_limb_reach(&mut self.limb_reach, skeleton, chain)?;
        let error = self.limb_in_chain(skeleton, chain, reach, target.position, pose, setup.aim, settings)?;
        Some(self.reached(error))
    }

    /// A chain whose arm has no closed form (a ball-jointed forearm) solved from `pose` as
    /// [`IkSolver::solve`] does, in `scratch` (a copy of it), the trunk turned by the model's
    /// share and held while the arm iterates: what a tracker takes from each frame's
    /// animation as a closed form's answer (settled: the same animation gives the same). The
    /// status where it converged; `None`, no solve run, where the chain is not such a one or
    /// its trunk would not be held (no model or iterations, a target near the arm's stretch).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn reach_held(
        &mut self,
        setup: SetUp,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &[f64],
        scratch: &mut Vec<f64>,
        settings: &IkSettings,
    ) -> Option<IkStatus> {
        if !(self.arm_without_closed_form(setup.sound, skeleton, chain, pose)
            && self.trunk_holds(skeleton, chain, target.position, pose, settings).is_some())
        {
            return None;
        }
        scratch.clear();
        scratch.extend_from_slice(pose);
        let status = self.solve_chain(skeleton, chain, target, scratch, Preferred::Start, &[], settings, Some(setup));
        let status = status.ok().filter(|s| s.converged)?;
        self.unsettled = false;
        Some(status)
    }

    /// Whether `chain` (free to take a closed form where `sound`, from a finite `pose`) ends
    /// in an arm with no closed form, whose trunk a solve towards its start may hold.
    fn arm_without_closed_form(&mut self, sound: bool, skeleton: &Skeleton, chain: &Chain, pose: &[f64]) -> bool {
        sound
            && !chain.anchored
            && TwoBone::limb_of(chain).is_none()
            && chain.arm.is_some()
            && kept_limb_reach(&mut self.limb_reach, skeleton, chain).is_none()
            && all_finite(pose)
    }

    /// The status of a closed-form reach, `error` from the target (the solver settled).
    fn reached(&mut self, error: f64) -> IkStatus {
        self.unsettled = false;
        IkStatus { converged: true, reason: StopReason::Converged, error, ..IkStatus::default() }
    }

    /// The chain's limb and its swivel, where the swivel is on and the solve `free` (no
    /// obstacle or orientation goal), and the aim it gives a closed form.
    fn limb_aim<'c>(
        &mut self,
        chain: &'c Chain,
        settings: &IkSettings,
        free: bool,
    ) -> (Option<(&'c Limb, ArmSwivel)>, Option<SwivelAim>) {
        let limb = match (&chain.arm, &chain.leg) {
            (Some(arm), _) => settings.arm_swivel.map(|swivel| (arm, swivel)),
            (None, Some(leg)) => settings.knee_swivel.then_some((leg, ArmSwivel::Fixed(0.0))),
            (None, None) => None,
        };
        let limb = limb.filter(|_| free);
        let aim = limb.map(|(_, swivel)| match swivel {
            ArmSwivel::Fixed(alpha) => SwivelAim::Default(self.swivel_tan(alpha)),
            ArmSwivel::Human(model) => SwivelAim::Human(model),
        });
        (limb, aim)
    }
}

/// What a chain's solve may take in closed form ([`IkSolver::set_up`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SetUp<'c> {
    /// Whether a closed form may serve ([`closed_form_sound`], free of obstacles and
    /// orientation goals).
    sound: bool,
    /// The chain's limb and its swivel, where the swivel is on and the solve free.
    limb: Option<(&'c Limb, ArmSwivel)>,
    /// The aim it gives a closed form.
    aim: Option<SwivelAim>,
}

impl SetUp<'_> {
    /// The same set-up with no swivel (none after the iterations, whose pull then acts on
    /// the arm's turn too, towards a pose that has its swivel already; none for a closed form).
    pub(crate) fn without_swivel(self) -> Self {
        Self { limb: None, aim: None, ..self }
    }
}

/// Whether a closed form may serve the solve: on in the settings, a full-weight finite
/// target, the pose the skeleton's, and no joint of the chain held stiff.
fn closed_form_sound(skeleton: &Skeleton, chain: &Chain, target: &Target, pose: &[f64], settings: &IkSettings) -> bool {
    // (A chain of another skeleton is the iterations' to refuse.)
    let n = skeleton.bones().len();
    settings.closed_form_limbs
        && chain.end < n
        && chain.bones.iter().all(|&b| b < n)
        && chain.dofs.iter().all(|d| d.bone < n && d.index < pose.len())
        && target.weight == 1.0
        && target.position.is_finite()
        && pose.len() == skeleton.dof_count()
        && chain.stiffness.iter().all(|&s| s < 1.0)
}

impl IkSolver {
    /// The clavicle's inner end and the shoulder of `arm` in the pose the solve pulls
    /// towards (`pose` with `preferred`'s values), placed from the root down their line
    /// alone ([`place_line`]); `None` for the pose it starts from, which the first
    /// iteration places.
    fn preferred_shoulder(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        arm: &Limb,
        pose: &[f64],
        preferred: Preferred,
    ) -> Option<[DVec3; 2]> {
        let values: &[f64] = match preferred {
            Preferred::Start => return None,
            Preferred::Pose(p) => p,
            Preferred::Chain(p) => {
                self.seen_pose.clear();
                self.seen_pose.extend_from_slice(pose);
                for (d, &v) in chain.dofs.iter().zip(p) {
                    self.seen_pose[d.index] = v;
                }
                &self.seen_pose
            }
        };
        if values.len() != skeleton.dof_count() {
            return None;
        }
        place_line(skeleton, values, &mut self.seen_world, arm.upper);
        Some([self.seen_world[arm.parent].start, self.seen_world[arm.upper].start])
    }
}

/// The limb inside `chain` that serves its end in closed form ([`LimbReach::new`]), from
/// `kept` while the skeleton, the limb and the end are those it was made for.
fn kept_limb_reach<'a>(
    kept: &'a mut Option<KeptLimbReach>,
    skeleton: &Skeleton,
    chain: &Chain,
) -> Option<&'a LimbReach> {
    let limb = chain.arm.as_ref().or(chain.leg.as_ref())?;
    let key = (skeleton.uid(), limb.upper, limb.lower, limb.kind, chain.end);
    kept_for(kept, key, || LimbReach::new(skeleton, *limb, chain.end, false)).as_ref()
}

/// The closed-form limb `chain` is, if it is one ([`TwoBone::limb_of`], [`TwoBone::new`]),
/// from `kept` while the skeleton and the limb are those it was made for (a copy made for
/// each solve cost 3 % of a limb's).
fn kept_two_bone<'a>(kept: &'a mut Option<KeptTwoBone>, skeleton: &Skeleton, chain: &Chain) -> Option<&'a TwoBone> {
    let limb = TwoBone::limb_of(chain)?;
    let key = (skeleton.uid(), limb.upper, limb.lower, limb.kind);
    kept_for(kept, key, || TwoBone::new(skeleton, *limb)).as_ref()
}
