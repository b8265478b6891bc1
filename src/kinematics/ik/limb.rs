//! Two-bone limbs in closed form: the hinge by the law of cosines, then the upper joint by
//! the turn that carries the limb's end onto the target, swung about the line to the target
//! until the middle joint points at its pole, as far as the limits allow.

use super::Chain;
use super::swivel::{Limb, swivel_angle};
use crate::kinematics::forward::bone_world;
use crate::kinematics::rotation::nearest_twin;
use crate::kinematics::{BoneWorld, Skeleton, euler, euler_angles, forward_kinematics};
use glam::{DMat3, DVec3};

/// Samples each way round the line to the target when the pole's swivel breaks a limit.
const SWIVEL_SAMPLES: i32 = 12;

/// Bisections towards the pole from the nearest sample inside the limits.
const SWIVEL_BISECTIONS: u32 = 6;

/// Deepest limb whose ancestors are placed one by one (deeper: a whole FK).
const MAX_DEPTH: usize = 32;

/// A chain that is a limb alone: the upper bone (three rotation dofs) and the lower bone,
/// whose one dof is a hinge; the target is for the lower bone's end.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TwoBone {
    limb: Limb,
    /// The hinge's pose index, and its axis in the lower bone's axis frame.
    hinge: usize,
    hinge_axis: DVec3,
}

impl TwoBone {
    /// The two-bone limb `chain` is, if it is one: its arm or leg, and nothing else.
    pub(crate) fn of(skeleton: &Skeleton, chain: &Chain) -> Option<Self> {
        let limb = chain.arm.or(chain.leg)?;
        if chain.bones.len() != 2 || chain.end != limb.lower || !chain.bones.contains(&limb.upper) {
            return None;
        }
        let lower = &skeleton.bones()[limb.lower];
        let [dof] = lower.dofs[..] else { return None };
        let axis = dof.rotation_axis()?;
        Some(Self { limb, hinge: lower.dof_offset, hinge_axis: DVec3::AXES[axis] })
    }

    /// Places the limb's two bones in `world`, and first their ancestors when `ancestors`
    /// (root first; the other bones are left as they were).
    fn place(&self, skeleton: &Skeleton, pose: &[f64], world: &mut Vec<BoneWorld>, ancestors: bool) {
        let bones = skeleton.bones();
        let place = |world: &mut Vec<BoneWorld>, b: usize| {
            world[b] = bone_world(skeleton, pose, b, world, &mut |_, v| v.sin_cos(), &mut |_, _, _| {});
        };
        if ancestors {
            world.resize(bones.len(), BoneWorld::default());
            let (mut path, mut depth, mut at) = ([0usize; MAX_DEPTH], 0, bones[self.limb.upper].parent);
            while let Some(b) = at {
                if depth == MAX_DEPTH {
                    forward_kinematics(skeleton, pose, world);
                    return;
                }
                path[depth] = b;
                depth += 1;
                at = bones[b].parent;
            }
            for &b in path[..depth].iter().rev() {
                place(world, b);
            }
        }
        place(world, self.limb.upper);
        place(world, self.limb.lower);
    }

    /// Solves for the lower bone's end at `target` from `pose`, the middle joint towards
    /// the limb's pole where `alpha` is given (the arm's angle out from down; any for a leg),
    /// else swung no more than the reach needs; inside the limits when `limits`. Writes the
    /// four dofs and returns the end's distance from the target, or leaves `pose` alone and
    /// returns `None` where no pose inside the limits reaches it in closed form. `world` is
    /// scratch for the FK.
    pub(crate) fn solve(
        &self,
        skeleton: &Skeleton,
        target: DVec3,
        pose: &mut [f64],
        alpha: Option<f64>,
        limits: bool,
        world: &mut Vec<BoneWorld>,
    ) -> Option<f64> {
        let bones = skeleton.bones();
        let (upper, lower) = (self.limb.upper, self.limb.lower);
        self.place(skeleton, pose, world, true);
        let (hip, knee, ankle) = (world[upper].start, world[lower].start, world[lower].end);
        // The hinge: |u + R(a, Δ)·v| = |target − hip|, with u and v the two bones' vectors.
        let a = (world[upper].rotation * bones[lower].axis * self.hinge_axis).try_normalize()?;
        let (u, v) = (knee - hip, ankle - knee);
        let (along, across) = (a * v.dot(a), v - a * v.dot(a));
        let (big_a, big_b) = (u.dot(across), u.dot(a.cross(across)));
        let reach = (target - hip).length();
        let k = 0.5 * (reach * reach - u.length_squared() - v.length_squared()) - u.dot(along);
        let r = big_a.hypot(big_b);
        if r.is_nan() || r <= 0.0 || k.abs() > r {
            return None;
        }
        let (phi, spread) = (big_b.atan2(big_a), (k / r).acos());
        let current = pose[self.hinge];
        let hinge_limits = bones[lower].limits[0];
        let wrap = |d: f64| (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let delta = [phi + spread, phi - spread]
            .map(wrap)
            .into_iter()
            .filter(|d| !limits || hinge_limits.clamp(current + d) == current + d)
            .min_by(|x, y| x.abs().total_cmp(&y.abs()))?;
        // The upper joint: the end's new way from the hip turned onto the target's.
        let bent = u + DMat3::from_axis_angle(a, delta) * v;
        let to = (target - hip).try_normalize()?;
        let onto = DMat3::from_quat(glam::DQuat::from_rotation_arc(bent.try_normalize()?, to));
        let swing = |psi: f64| DMat3::from_axis_angle(to, psi) * onto;
        // The swivel that points the middle joint at the pole (0: as little as the reach needs).
        let psi = alpha.and_then(|alpha| swivel_angle(to, onto * u, self.limb.pole(world, alpha))).unwrap_or(0.0);
        // The upper bone's rotation after a swing: `frameᵀ·swing·frame·M` (as `Limb::turned`
        // builds it), its constant parts once.
        let frame = world[self.limb.parent].rotation * self.limb.axis;
        let now = self.limb.dofs.map(|i| pose[i]);
        let (back, ahead) = (frame.transpose(), frame * euler(self.limb.order, now));
        let local = |psi: f64| back * swing(psi) * ahead;
        let angles = |psi: f64| nearest_twin(euler_angles(self.limb.order, local(psi)), now);
        let inside = |psi: f64| !limits || self.limb.upper_inside_rotation(skeleton, &local(psi), &angles(psi));
        let psi = if inside(psi) {
            psi
        } else {
            // The nearest swivel inside the limits, sampled each way and bisected towards the pole's.
            let step = std::f64::consts::PI / f64::from(SWIVEL_SAMPLES);
            let found = (1..=SWIVEL_SAMPLES)
                .flat_map(|k| [psi + f64::from(k) * step, psi - f64::from(k) * step])
                .find(|&p| inside(p))?;
            let (mut out, mut ok) = (psi, found);
            for _ in 0..SWIVEL_BISECTIONS {
                let mid = 0.5 * (out + ok);
                if inside(mid) { ok = mid } else { out = mid }
            }
            ok
        };
        let write = |pose: &mut [f64], upper: [f64; 3], hinge: f64| {
            for (&i, value) in self.limb.dofs.iter().zip(upper) {
                pose[i] = value;
            }
            pose[self.hinge] = hinge;
        };
        write(pose, angles(psi), current + delta);
        self.place(skeleton, pose, world, false);
        let error = (world[lower].end - target).length();
        if !error.is_finite() {
            write(pose, now, current);
            return None;
        }
        Some(error)
    }
}
