//! Swing-twist limits of ball joints.

use super::rotation::euler_zyx_near;
use glam::{DQuat, DVec3, EulerRot};

/// A ball joint's swing cone and twist range: the joint's twist `axis` (in its rest frame)
/// may swing at most `swing` radians away from where it points at rest, and the joint may
/// turn about it between `twist_min` and `twist_max`.
///
/// The rotation is split as `swing·twist`, the twist about `axis` and the swing about an
/// axis perpendicular to it; [`ConeLimit::clamp`] shortens each to its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeLimit {
    /// Twist axis, a unit vector in the joint's rest frame.
    pub axis: DVec3,
    /// Largest swing, radians in `[0, π]`.
    pub swing: f64,
    /// Smallest twist, radians.
    pub twist_min: f64,
    /// Largest twist, radians.
    pub twist_max: f64,
}

impl ConeLimit {
    /// A cone of half-angle `swing` about `axis` (normalised), with twists in `twist`.
    pub fn new(axis: DVec3, swing: f64, twist: (f64, f64)) -> Self {
        Self { axis: axis.normalize_or_zero(), swing, twist_min: twist.0.min(twist.1), twist_max: twist.0.max(twist.1) }
    }

    /// Whether the numbers make a limit: a unit axis, a swing in `[0, π]`, an ordered
    /// twist range within `[−π, π]`.
    pub fn is_valid(&self) -> bool {
        (self.axis.length() - 1.0).abs() < 1e-9
            && (0.0..=std::f64::consts::PI).contains(&self.swing)
            && self.twist_min <= self.twist_max
            && self.twist_min >= -std::f64::consts::PI
            && self.twist_max <= std::f64::consts::PI
    }

    /// `q` split into its swing (about an axis perpendicular to [`ConeLimit::axis`]) and its
    /// twist angle about the axis, in `(−π, π]`.
    pub fn swing_twist(&self, q: DQuat) -> (DQuat, f64) {
        let q = if q.w < 0.0 { -q } else { q };
        let along = q.xyz().dot(self.axis);
        let twist = 2.0 * along.atan2(q.w);
        let twist_q = DQuat::from_axis_angle(self.axis, twist);
        (q * twist_q.inverse(), twist)
    }

    /// The rotation inside the limit nearest `q` in swing and twist: each shortened to its
    /// range (the twist to the nearer end of its range round the circle).
    pub fn clamp(&self, q: DQuat) -> DQuat {
        let (swing, twist) = self.swing_twist(q);
        self.clamp_split(swing, twist)
    }

    /// [`ConeLimit::clamp`] of the rotation `swing·twist` already split.
    fn clamp_split(&self, swing: DQuat, twist: f64) -> DQuat {
        let (axis, angle) = swing.to_axis_angle();
        let swing = if angle > self.swing { DQuat::from_axis_angle(axis, self.swing) } else { swing };
        let twist = if self.twist_in_range(twist) {
            twist
        } else if wrap(twist - self.twist_min).abs() <= wrap(twist - self.twist_max).abs() {
            self.twist_min
        } else {
            self.twist_max
        };
        swing * DQuat::from_axis_angle(self.axis, twist)
    }

    /// Whether `q` is inside the limit (to `1e-9`).
    pub fn contains(&self, q: DQuat) -> bool {
        let (swing, twist) = self.swing_twist(q);
        self.contains_split(swing, twist)
    }

    /// [`ConeLimit::contains`] of the rotation `swing·twist` already split.
    fn contains_split(&self, swing: DQuat, twist: f64) -> bool {
        swing.to_axis_angle().1 <= self.swing + 1e-9 && self.twist_in_range(twist)
    }

    /// Whether twist angle `t` (any turn of it) is in the range, to `1e-9`.
    fn twist_in_range(&self, t: f64) -> bool {
        let tau = std::f64::consts::TAU;
        [t, t - tau, t + tau].iter().any(|t| *t >= self.twist_min - 1e-9 && *t <= self.twist_max + 1e-9)
    }

    /// Clamps a ball joint's `rx ry rz` values (local rotation `Rz·Ry·Rx`) into the limit;
    /// returns whether they changed. Values already inside are left bit for bit; others get
    /// the angle triple of the clamped rotation nearest the values they had (so no angle
    /// jumps by a turn, and the other Euler branch is taken when it is nearer).
    pub fn clamp_angles(&self, xyz: &mut [f64]) -> bool {
        // (Split once: this runs at every line-search trial of a solve.)
        let (swing, twist) = self.swing_twist(DQuat::from_euler(EulerRot::ZYX, xyz[2], xyz[1], xyz[0]));
        if self.contains_split(swing, twist) {
            return false;
        }
        let best = euler_zyx_near(self.clamp_split(swing, twist), [xyz[0], xyz[1], xyz[2]]);
        xyz.copy_from_slice(&best);
        true
    }
}

/// `a` turned into `(−π, π]`.
fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * (a / tau).round();
    if w <= -std::f64::consts::PI { w + tau } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamping_keeps_rotations_inside_and_moves_outside_ones_to_the_boundary() {
        let cone = ConeLimit::new(DVec3::Y, 0.6, (-0.3, 0.5));
        assert!(cone.is_valid());
        let mut state = 5u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut inside, mut outside) = (0, 0);
        for i in 0..2000 {
            // Near the rest, and (every other one) beyond a half turn and the ±90° of the
            // middle angle.
            let spread = if i % 2 == 0 { [0.6, 0.4, 0.6] } else { [4.0, 2.5, 4.0] };
            let mut xyz = [next() * spread[0], next() * spread[1], next() * spread[2]];
            let before = xyz;
            let q = DQuat::from_euler(EulerRot::ZYX, xyz[2], xyz[1], xyz[0]);
            let was_inside = cone.contains(q);
            cone.clamp_angles(&mut xyz);
            // Whatever triple it picks, no angle jumps by a turn.
            assert!((0..3).all(|k| (xyz[k] - before[k]).abs() <= std::f64::consts::PI + 1e-9), "{before:?} → {xyz:?}");
            let after = DQuat::from_euler(EulerRot::ZYX, xyz[2], xyz[1], xyz[0]);
            assert!(cone.contains(after), "{before:?} → {xyz:?}");
            if was_inside {
                inside += 1;
                assert_eq!(xyz, before);
            } else {
                outside += 1;
                // On the boundary: at the swing limit or a twist limit.
                let (swing, twist) = cone.swing_twist(after);
                let at_edge = (swing.to_axis_angle().1 - 0.6).abs() < 1e-9
                    || (twist - 0.5).abs() < 1e-9
                    || (twist + 0.3).abs() < 1e-9;
                assert!(at_edge, "{swing:?} {twist}");
            }
            // The split recomposes the rotation.
            let (swing, twist) = cone.swing_twist(q);
            assert!((swing * DQuat::from_axis_angle(cone.axis, twist)).dot(q).abs() > 1.0 - 1e-12);
            // The swing moves the axis; the twist does not.
            assert!(swing.xyz().dot(cone.axis).abs() < 1e-12);
        }
        assert!(inside > 100 && outside > 100, "{inside} inside, {outside} outside");
    }

    #[test]
    fn a_twist_beyond_its_range_goes_to_the_nearer_end_round_the_circle() {
        let cone = ConeLimit::new(DVec3::Z, 1.0, (2.5, std::f64::consts::PI));
        // −3.0 is 0.14 from π round the circle, 5.5 from 2.5 along the line.
        let q = DQuat::from_axis_angle(DVec3::Z, -3.0);
        let (_, twist) = cone.swing_twist(cone.clamp(q));
        assert!((wrap(twist - std::f64::consts::PI)).abs() < 1e-9, "{twist}");
        assert!(cone.contains(DQuat::from_axis_angle(DVec3::Z, std::f64::consts::PI)));
        assert!(!cone.contains(DQuat::from_axis_angle(DVec3::Z, 2.0)));
    }
}
