//! Obstacle shapes and closest points to bone segments.

use glam::{DQuat, DVec3};

/// The shape of an obstacle, in its local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
pub enum Shape {
    /// A ball.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// A box.
    Cuboid {
        /// Half size along local x, y, z.
        half_extents: DVec3,
    },
    /// A capsule along local y.
    Capsule {
        /// Half the length of the core segment.
        half_length: f64,
        /// Radius.
        radius: f64,
    },
}

impl Shape {
    /// The shape with local x, y, z stretched by `s` (round parts take the largest factor).
    pub fn scaled(self, s: DVec3) -> Self {
        let s = s.abs();
        match self {
            Self::Sphere { radius } => Self::Sphere { radius: radius * s.max_element() },
            Self::Cuboid { half_extents } => Self::Cuboid { half_extents: half_extents * s },
            Self::Capsule { half_length, radius } => {
                Self::Capsule { half_length: half_length * s.y, radius: radius * s.max_element() }
            }
        }
    }
}

/// An obstacle placed in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Shape.
    pub shape: Shape,
    /// Centre.
    pub center: DVec3,
    /// Orientation.
    pub rotation: DQuat,
}

/// The closest approach of a segment to an obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Signed distance (negative inside).
    pub distance: f64,
    /// Closest point on the segment.
    pub point: DVec3,
    /// Segment parameter of `point` (0 at the start).
    pub t: f64,
    /// Unit direction in which moving `point` increases the distance.
    pub normal: DVec3,
}

impl Obstacle {
    /// A sphere.
    pub fn sphere(center: DVec3, radius: f64) -> Self {
        Self { shape: Shape::Sphere { radius }, center, rotation: DQuat::IDENTITY }
    }

    /// An axis-aligned box.
    pub fn cuboid(center: DVec3, half_extents: DVec3) -> Self {
        Self { shape: Shape::Cuboid { half_extents }, center, rotation: DQuat::IDENTITY }
    }

    /// A capsule along the rotated y axis.
    pub fn capsule(center: DVec3, rotation: DQuat, half_length: f64, radius: f64) -> Self {
        Self { shape: Shape::Capsule { half_length, radius }, center, rotation }
    }

    /// Radius of a sphere around `center` that holds the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self.shape {
            Shape::Sphere { radius } => radius,
            Shape::Cuboid { half_extents } => half_extents.length(),
            Shape::Capsule { half_length, radius } => half_length + radius,
        }
    }

    /// Whether every parameter is finite and sizes are not negative.
    pub fn is_valid(&self) -> bool {
        let sizes = match self.shape {
            Shape::Sphere { radius } => radius.is_finite() && radius >= 0.0,
            Shape::Cuboid { half_extents } => half_extents.is_finite() && half_extents.min_element() >= 0.0,
            Shape::Capsule { half_length, radius } => {
                half_length.is_finite() && radius.is_finite() && half_length >= 0.0 && radius >= 0.0
            }
        };
        sizes && self.center.is_finite() && self.rotation.is_finite()
    }

    /// Signed distance from point `p`.
    pub fn point_distance(&self, p: DVec3) -> f64 {
        let local = self.rotation.inverse() * (p - self.center);
        match self.shape {
            Shape::Sphere { radius } => local.length() - radius,
            Shape::Cuboid { half_extents } => box_sdf(local, half_extents),
            Shape::Capsule { half_length, radius } => {
                let y = local.y.clamp(-half_length, half_length);
                (local - DVec3::new(0.0, y, 0.0)).length() - radius
            }
        }
    }

    /// Closest approach of the segment `a`–`b` (whole segment).
    pub fn segment_contact(&self, a: DVec3, b: DVec3) -> Contact {
        let inv = self.rotation.inverse();
        let (la, lb) = (inv * (a - self.center), inv * (b - self.center));
        let (t, distance, normal) = match self.shape {
            Shape::Sphere { radius } => {
                let t = closest_on_segment(la, lb, DVec3::ZERO);
                let p = la.lerp(lb, t);
                (t, p.length() - radius, unit_or(p, lb - la))
            }
            Shape::Capsule { half_length, radius } => {
                let (t, s) =
                    segment_segment(la, lb, DVec3::new(0.0, -half_length, 0.0), DVec3::new(0.0, half_length, 0.0));
                let p = la.lerp(lb, t);
                let q = DVec3::new(0.0, -half_length + 2.0 * half_length * s, 0.0);
                (t, (p - q).length() - radius, unit_or(p - q, lb - la))
            }
            Shape::Cuboid { half_extents } => {
                let t = minimise_convex(|t| box_sdf(la.lerp(lb, t), half_extents));
                let p = la.lerp(lb, t);
                (t, box_sdf(p, half_extents), box_normal(p, half_extents))
            }
        };
        Contact { distance, point: a.lerp(b, t), t, normal: self.rotation * normal }
    }
}

fn unit_or(v: DVec3, along: DVec3) -> DVec3 {
    v.try_normalize().unwrap_or_else(|| along.any_orthonormal_vector())
}

/// Signed distance to an axis-aligned box at the origin.
#[inline]
fn box_sdf(p: DVec3, h: DVec3) -> f64 {
    let q = p.abs() - h;
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0)
}

fn box_normal(p: DVec3, h: DVec3) -> DVec3 {
    let q = p.abs() - h;
    if q.max_element() > 0.0 {
        let outside = p - p.clamp(-h, h);
        return outside.normalize();
    }
    // Inside: push out through the nearest face.
    let axis = if q.x >= q.y && q.x >= q.z {
        0
    } else if q.y >= q.z {
        1
    } else {
        2
    };
    let mut n = DVec3::ZERO;
    n[axis] = if p[axis] >= 0.0 { 1.0 } else { -1.0 };
    n
}

/// Minimiser over [0, 1] of a convex function (golden-section search).
fn minimise_convex(f: impl Fn(f64) -> f64) -> f64 {
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut x1 = hi - R * (hi - lo);
    let mut x2 = lo + R * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..48 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - R * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + R * (hi - lo);
            f2 = f(x2);
        }
    }
    let mid = 0.5 * (lo + hi);
    // The ends are candidates too (the search never evaluates them exactly).
    let (f0, fm, fe) = (f(0.0), f(mid), f(1.0));
    if f0 <= fm && f0 <= fe {
        0.0
    } else if fe < fm {
        1.0
    } else {
        mid
    }
}

/// Parameter of the point of segment `a`–`b` closest to `p`.
#[inline]
fn closest_on_segment(a: DVec3, b: DVec3, p: DVec3) -> f64 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 <= f64::MIN_POSITIVE { 0.0 } else { ((p - a).dot(d) / len2).clamp(0.0, 1.0) }
}

/// Parameters (s on `p1`–`q1`, t on `p2`–`q2`) of the closest points of two segments.
fn segment_segment(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> (f64, f64) {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    const EPS: f64 = 1e-300;
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let mut s = if denom > 1e-14 * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force minimum of the signed distance along the segment.
    fn brute(o: &Obstacle, a: DVec3, b: DVec3) -> f64 {
        (0..=20000).map(|i| o.point_distance(a.lerp(b, i as f64 / 20000.0))).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn segment_contacts_match_brute_force() {
        let rot = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.5, 0.9);
        let shapes = [
            Obstacle::sphere(DVec3::new(0.1, 0.2, 0.0), 0.5),
            Obstacle {
                shape: Shape::Cuboid { half_extents: DVec3::new(0.3, 0.2, 0.5) },
                center: DVec3::new(0.0, 0.1, 0.2),
                rotation: rot,
            },
            Obstacle::capsule(DVec3::new(-0.2, 0.0, 0.1), rot, 0.4, 0.2),
        ];
        let segs = [
            (DVec3::new(-2.0, 0.3, 0.1), DVec3::new(2.0, 0.5, -0.2)),
            (DVec3::new(1.0, 1.0, 1.0), DVec3::new(0.9, 1.2, 0.8)),
            (DVec3::new(0.05, 0.1, 0.2), DVec3::new(0.1, 0.15, 0.2)),
            (DVec3::new(0.0, -3.0, 0.0), DVec3::new(0.0, 3.0, 0.0)),
        ];
        for o in &shapes {
            for (a, b) in segs {
                let c = o.segment_contact(a, b);
                let want = brute(o, a, b);
                // Never above the sampled minimum, and within the sampling step of it.
                assert!(
                    c.distance <= want + 1e-9 && want - c.distance < 1e-4,
                    "{o:?} {a} {b}: {} vs {want}",
                    c.distance
                );
                assert!((o.point_distance(c.point) - c.distance).abs() < 1e-9);
                // Moving along the normal increases the distance.
                if c.distance > 1e-6 {
                    assert!(o.point_distance(c.point + c.normal * 1e-4) > c.distance);
                }
            }
        }
    }
}
