//! Dof channels and Euler axis orders.

/// One degree of freedom of a bone: a translation, a rotation or a change of length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along x.
    Tx,
    /// Translation along y.
    Ty,
    /// Translation along z.
    Tz,
    /// Rotation about x.
    Rx,
    /// Rotation about y.
    Ry,
    /// Rotation about z.
    Rz,
    /// Change of bone length.
    L,
}

impl Channel {
    /// Parses `rx`, `TX`, `l`, … in any case (the ASF spelling).
    pub fn parse(token: &str) -> Option<Self> {
        Some(match token.to_ascii_lowercase().as_str() {
            "tx" => Self::Tx,
            "ty" => Self::Ty,
            "tz" => Self::Tz,
            "rx" => Self::Rx,
            "ry" => Self::Ry,
            "rz" => Self::Rz,
            "l" => Self::L,
            _ => return None,
        })
    }

    /// The rotation axis (0, 1, 2) of a rotational channel.
    pub fn rotation_axis(self) -> Option<usize> {
        match self {
            Self::Rx => Some(0),
            Self::Ry => Some(1),
            Self::Rz => Some(2),
            _ => None,
        }
    }

    /// The translation axis (0, 1, 2) of a translational channel.
    pub fn translation_axis(self) -> Option<usize> {
        match self {
            Self::Tx => Some(0),
            Self::Ty => Some(1),
            Self::Tz => Some(2),
            _ => None,
        }
    }

    /// The lowercase ASF spelling.
    pub fn name(self) -> &'static str {
        ["tx", "ty", "tz", "rx", "ry", "rz", "l"][self as usize]
    }
}

/// An Euler order such as `XYZ`: the axes (0 = x) in the order they are applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AxisOrder(pub [usize; 3]);

impl AxisOrder {
    /// `XYZ`.
    pub const XYZ: Self = Self([0, 1, 2]);

    /// Parses one of the six orders, in any case.
    pub fn parse(token: &str) -> Option<Self> {
        let b = token.as_bytes();
        if b.len() != 3 {
            return None;
        }
        let mut axes = [0usize; 3];
        let mut seen = [false; 3];
        for (i, c) in b.iter().enumerate() {
            let a = match c.to_ascii_lowercase() {
                b'x' => 0,
                b'y' => 1,
                b'z' => 2,
                _ => return None,
            };
            if seen[a] {
                return None;
            }
            seen[a] = true;
            axes[i] = a;
        }
        Some(Self(axes))
    }
}
