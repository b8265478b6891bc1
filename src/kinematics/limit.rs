//! Ranges of dofs: the bound each dof's value is kept within.

/// Range of a dof, in radians for rotations and scaled units for translations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Lower bound (may be `-inf`).
    pub min: f64,
    /// Upper bound (may be `inf`).
    pub max: f64,
}

impl Limit {
    /// No bound.
    pub const FREE: Self = Self { min: f64::NEG_INFINITY, max: f64::INFINITY };

    /// The range between `a` and `b`, in either order.
    pub fn between(a: f64, b: f64) -> Self {
        Self { min: a.min(b), max: a.max(b) }
    }

    /// Clamps `v` into the range.
    #[inline]
    pub fn clamp(self, v: f64) -> f64 {
        v.max(self.min).min(self.max)
    }

    /// Whether `v` is inside the range, bounds included (never for NaN): `clamp(v) == v`.
    #[inline]
    pub fn contains(self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

#[cfg(test)]
mod tests {
    use super::Limit;

    #[test]
    fn a_limit_contains_what_its_clamp_leaves_alone() {
        let inf = f64::INFINITY;
        let limits = [Limit::between(-0.5, 1.25), Limit::between(0.0, 0.0), Limit::between(-inf, 2.0), Limit::FREE];
        let values = [-inf, -1.0, -0.5, -0.0, 0.0, 1e-300, 0.7, 1.25, 1.25 + 1e-15, 2.0, 3.0, inf, f64::NAN];
        for l in limits {
            for v in values {
                assert_eq!(l.contains(v), l.clamp(v) == v, "{l:?} and {v}");
            }
        }
    }
}
