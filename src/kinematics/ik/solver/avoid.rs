//! Obstacle avoidance over the whole chain: clearances, and a step deflected so no
//! near contact closes more than half its gap.

use super::state::{IkSolver, Near};
use crate::kinematics::Skeleton;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::IkSettings;
use glam::DVec3;

impl IkSolver {
    /// Smallest signed clearance between moved bones and obstacles; with
    /// `collect`, also records every contact closer than `margin`.
    pub(super) fn clearance(&mut self, obstacles: &[Obstacle], margin: f64, collect: bool) -> f64 {
        if collect {
            self.near.clear();
        }
        let mut min = f64::INFINITY;
        for o in obstacles {
            let r = o.bounding_radius();
            // Each moved bone, and each moved joint offset (rigid with the parent bone).
            for &q in &self.plan.moved {
                let (a, b) = (self.world[q].start, self.world[q].end);
                segment_clearance(o, r, q, a, b, margin, collect, &mut min, &mut self.near);
            }
            for &(p, q) in &self.plan.moved_offsets {
                let (a, b) = (self.world[p].end, self.world[q].start);
                segment_clearance(o, r, p, a, b, margin, collect, &mut min, &mut self.near);
            }
        }
        min
    }

    /// Deflects `delta` so no near contact closes more than half its gap
    /// (an inequality task above the goal), then re-applies the limits.
    pub(super) fn avoid(&mut self, skeleton: &Skeleton, pose: &[f64], settings: &IkSettings) {
        let n = self.plan.dofs.len();
        if self.near.is_empty() {
            return;
        }
        self.rows.clear();
        self.rhs.clear();
        for c in &self.near {
            for k in 0..n {
                let moves = Chain::moves(skeleton, &self.plan.dofs[k], c.bone);
                let v = if moves {
                    c.contact.normal.dot(self.axes[k].cross(c.contact.point - self.joints[k]))
                } else {
                    0.0
                };
                self.rows.push(v);
            }
            self.rhs.push(-0.5 * c.contact.distance);
        }
        for _ in 0..10 {
            let mut worst = 0.0f64;
            for (row, rhs) in self.rows.chunks_exact(n).zip(&self.rhs) {
                let dot: f64 = row.iter().zip(&self.delta).map(|(a, d)| a * d).sum();
                let norm2: f64 = row.iter().map(|a| a * a).sum();
                if dot < *rhs && norm2 > 1e-300 {
                    worst = worst.max(rhs - dot);
                    let f = (rhs - dot) / norm2;
                    self.delta.iter_mut().zip(row).for_each(|(d, a)| *d += f * a);
                }
            }
            if settings.respect_limits {
                for k in 0..n {
                    let theta = pose[self.plan.dofs[k].index];
                    self.delta[k] = self.plan.limits[k].clamp(theta + self.delta[k]) - theta;
                }
            }
            if worst < 1e-12 {
                break;
            }
        }
    }
}

/// Lowers `min` to the clearance of segment `a`–`b` of `bone` from `o` (bounding radius
/// `r`), and records the contact in `near` when `collect` and closer than `margin`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn segment_clearance(
    o: &Obstacle,
    r: f64,
    bone: usize,
    a: DVec3,
    b: DVec3,
    margin: f64,
    collect: bool,
    min: &mut f64,
    near: &mut Vec<Near>,
) {
    // Cheap cull: the segment's distance to the bounding sphere.
    let d = b - a;
    let t = ((o.center - a).dot(d) / d.length_squared().max(1e-300)).clamp(0.0, 1.0);
    let far = (a + d * t - o.center).length() - r;
    if far > margin {
        *min = min.min(far);
        return;
    }
    let contact = o.segment_contact(a, b);
    *min = min.min(contact.distance);
    if collect && contact.distance < margin {
        near.push(Near { bone, contact });
    }
}
