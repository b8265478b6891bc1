//! The skeleton model built from an ASF file.

use super::rotation::euler;
use crate::acclaim::{Asf, Channel, Units};
use glam::{DMat3, DVec3};

/// Options applied when turning file data into a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Multiplies raw ASF/AMC lengths and translations (`:units length` is not applied).
    pub scale: f64,
    /// Frames per second of the motion (not stored in AMC files).
    pub frame_rate: f64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { scale: 1.0, frame_rate: 120.0 }
    }
}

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

    /// Clamps `v` into the range.
    #[inline]
    pub fn clamp(self, v: f64) -> f64 {
        v.max(self.min).min(self.max)
    }

    /// Whether `v` lies inside (inclusive).
    #[inline]
    pub fn contains(self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }
}

/// One bone; index 0 of a [`Skeleton`] is the root.
#[derive(Debug, Clone, PartialEq)]
pub struct Bone {
    /// Name as in the ASF.
    pub name: String,
    /// Parent bone index (`None` for the root).
    pub parent: Option<usize>,
    /// Children in hierarchy order.
    pub children: Vec<usize>,
    /// Rest direction, normalised (zero for a zero direction).
    pub direction: DVec3,
    /// Scaled length.
    pub length: f64,
    /// Axis rotation `C` (for the root: its `orientation`).
    pub axis: DMat3,
    /// Dofs in channel order.
    pub dofs: Vec<Channel>,
    /// Index of the first dof in a pose.
    pub dof_offset: usize,
    /// One limit per dof.
    pub limits: Vec<Limit>,
}

/// A skeleton: bones, hierarchy and rest data, in model units.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// `:name`, if any.
    pub name: Option<String>,
    /// Bones; 0 is the root, then `:bonedata` order.
    pub bones: Vec<Bone>,
    /// Bone indices with every parent before its children.
    pub order: Vec<usize>,
    /// Scaled root rest position.
    pub root_position: DVec3,
    /// The file's units, as written.
    pub units: Units,
    /// The scale used at load.
    pub scale: f64,
    /// Dofs in a pose.
    pub dof_count: usize,
    /// Depth-first entry and exit numbers, for O(1) ancestor tests.
    span: Vec<(u32, u32)>,
    /// Identity of this model (clones share it), for caches keyed by skeleton.
    uid: u64,
}

impl Skeleton {
    /// Builds the model from a parsed ASF.
    pub fn from_asf(asf: &Asf, options: &LoadOptions) -> Self {
        let angle = asf.units.angle.to_radians();
        let scale = options.scale;
        let count = asf.bone_count();
        let mut bones = Vec::with_capacity(count);
        let mut offset = 0;
        for i in 0..count {
            let dofs = asf.channels(i).to_vec();
            let (direction, length, axis, raw_limits) = if i == 0 {
                let o = asf.root.orientation.map(|a| a * angle);
                (DVec3::ZERO, 0.0, euler(asf.root.axis, o), &[][..])
            } else {
                let b = &asf.bones[i - 1];
                let d = DVec3::from_array(b.direction);
                let len = d.length();
                let dir = if len > 0.0 && len.is_finite() { d / len } else { DVec3::ZERO };
                (dir, b.length * scale, euler(b.axis_order, b.axis.map(|a| a * angle)), &b.limits[..])
            };
            let limits = (0..dofs.len())
                .map(|k| match raw_limits.get(k) {
                    None => Limit::FREE,
                    Some(&(lo, hi)) => {
                        let f = if dofs[k].rotation_axis().is_some() { angle } else { scale };
                        let (lo, hi) = (lo * f, hi * f);
                        // A reversed pair is read as the same range.
                        Limit { min: lo.min(hi), max: lo.max(hi) }
                    }
                })
                .collect();
            let n = dofs.len();
            bones.push(Bone {
                name: asf.bone_name(i).to_string(),
                parent: asf.parents[i],
                children: Vec::new(),
                direction,
                length,
                axis,
                dofs,
                dof_offset: offset,
                limits,
            });
            offset += n;
        }
        for i in 1..count {
            if let Some(p) = bones[i].parent {
                bones[p].children.push(i);
            }
        }
        let mut order = Vec::with_capacity(count);
        order.push(0);
        let mut k = 0;
        while k < order.len() {
            let b = order[k];
            order.extend_from_slice(&bones[b].children);
            k += 1;
        }
        let mut span = vec![(0u32, 0u32); count];
        let mut clock = 0u32;
        let mut stack = vec![(0usize, false)];
        while let Some((b, done)) = stack.pop() {
            if done {
                span[b].1 = clock;
            } else {
                span[b].0 = clock;
                clock += 1;
                stack.push((b, true));
                stack.extend(bones[b].children.iter().rev().map(|&c| (c, false)));
            }
        }
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Self {
            span,
            uid: NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            name: asf.name.clone(),
            bones,
            order,
            root_position: DVec3::from_array(asf.root.position) * scale,
            units: asf.units.clone(),
            scale,
            dof_count: offset,
        }
    }

    /// Identity of this model: equal for clones, different for every `from_asf`.
    pub fn uid(&self) -> u64 {
        self.uid
    }

    /// Index of the bone called `name`.
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// Whether `ancestor` is `bone` or one of its ancestors.
    #[inline]
    pub fn is_ancestor_or_self(&self, ancestor: usize, bone: usize) -> bool {
        let (a, q) = (self.span[ancestor], self.span[bone]);
        a.0 <= q.0 && q.1 <= a.1
    }

    /// Limit of every dof, in pose order.
    pub fn limits(&self) -> impl Iterator<Item = Limit> + '_ {
        self.bones.iter().flat_map(|b| b.limits.iter().copied())
    }
}
