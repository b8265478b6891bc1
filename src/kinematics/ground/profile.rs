//! Ground shaped by a profile along one horizontal direction: flat stretches, slopes and
//! flights of stairs, as a test course or a level's simple terrain.

use super::{GroundHit, GroundQuery};
use glam::DVec3;

/// Ground whose height changes along one horizontal direction only: a polyline of
/// `(distance, height)` points, with vertical risers where two points share a distance.
/// Before its first point and past its last it stays flat.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    origin: DVec3,
    along: DVec3,
    points: Vec<[f64; 2]>,
}

impl Profile {
    /// A profile that starts at `origin` (at its height) and runs along the horizontal
    /// direction `along` (its Y is dropped). Add stretches with [`Profile::flat`],
    /// [`Profile::slope`] and [`Profile::stairs`].
    pub fn new(origin: DVec3, along: DVec3) -> Self {
        let along = DVec3::new(along.x, 0.0, along.z).try_normalize().unwrap_or(DVec3::Z);
        Self { origin, along, points: vec![[0.0, origin.y]] }
    }

    /// Flat ground at `height` everywhere.
    pub fn level(height: f64) -> Self {
        Self::new(DVec3::new(0.0, height, 0.0), DVec3::Z)
    }

    fn last(&self) -> [f64; 2] {
        *self.points.last().expect("a profile has a point")
    }

    /// The profile continued flat for `length`.
    pub fn flat(mut self, length: f64) -> Self {
        let [s, y] = self.last();
        self.points.push([s + length.max(0.0), y]);
        self
    }

    /// The profile continued by a slope of `angle` (radians; negative goes down) over a
    /// horizontal `length`.
    pub fn slope(mut self, angle: f64, length: f64) -> Self {
        let [s, y] = self.last();
        let length = length.max(0.0);
        self.points.push([s + length, y + angle.tan() * length]);
        self
    }

    /// The profile continued by `count` steps, each `rise` high (negative goes down) and
    /// `run` deep. Each step starts with its riser.
    pub fn stairs(mut self, rise: f64, run: f64, count: usize) -> Self {
        for _ in 0..count {
            let [s, y] = self.last();
            self.points.push([s, y + rise]);
            self.points.push([s + run.max(0.0), y + rise]);
        }
        self
    }

    /// Where it starts: the origin of its distances.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// The horizontal unit direction its distances run along.
    pub fn along(&self) -> DVec3 {
        self.along
    }

    /// Its `(distance, height)` points, in order.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Distance of `p` along the profile.
    pub fn distance(&self, p: DVec3) -> f64 {
        (p - self.origin).dot(self.along)
    }

    /// Height and normal at distance `s`. Exactly on a riser, the step after it counts.
    pub fn at(&self, s: f64) -> GroundHit {
        let p = &self.points;
        // The last point at or before `s`: on a riser, its top.
        let i = p.partition_point(|q| q[0] <= s);
        if i == 0 {
            return GroundHit::flat(p[0][1]);
        }
        let a = p[i - 1];
        let Some(b) = p.get(i) else { return GroundHit::flat(a[1]) };
        let slope = (b[1] - a[1]) / (b[0] - a[0]);
        let height = a[1] + slope * (s - a[0]);
        let normal = (DVec3::Y - self.along * slope).normalize();
        GroundHit { height, normal }
    }
}

impl GroundQuery for Profile {
    fn ground(&self, at: DVec3) -> Option<GroundHit> {
        Some(self.at(self.distance(at)))
    }
}
