//! The AMC writer: motions back into the format, so edits (a baked IK reach) can be saved.

use super::asf::AngleUnit;
use super::{Amc, Asf, channel_offsets};
use crate::kinematics::{LoadOptions, Motion};
use std::fmt::Write;

impl Amc {
    /// The file values of `motion` (model units, as read by
    /// [`motion_from_amc`](super::motion_from_amc) with `options`) for `asf`:
    /// angles back in the ASF's unit, translations divided by the scale.
    pub fn from_motion(motion: &Motion, asf: &Asf, options: &LoadOptions) -> Self {
        let angle = asf.units.angle.to_radians();
        let factors: Vec<f64> = (0..asf.bone_count())
            .flat_map(|i| asf.channels(i).iter())
            .map(|c| if c.rotation_axis().is_some() { 1.0 / angle } else { 1.0 / options.scale })
            .collect();
        let per = factors.len();
        let values = if per == 0 {
            Vec::new()
        } else {
            motion.values.chunks_exact(per).flat_map(|f| f.iter().zip(&factors).map(|(v, k)| v * k)).collect()
        };
        Self {
            fully_specified: true,
            angle: asf.units.angle,
            frame_numbers: motion.frame_numbers.clone(),
            channels_per_frame: per,
            values,
            warnings: Vec::new(),
        }
    }
}

/// Writes `amc` as AMC text for the bones of `asf` (which it must have been read or made
/// against): `:FULLY-SPECIFIED`, the angle unit, then each frame's number and one line per
/// bone with channels, the root first. Every value is written so that it reads back exactly.
pub fn write_amc(amc: &Amc, asf: &Asf) -> String {
    let (offsets, per) = channel_offsets(asf);
    let mut out = String::with_capacity(amc.values.len() * 12 + 64);
    out.push_str("# written by bevy_acclaim_ik\n:FULLY-SPECIFIED\n");
    out.push_str(match amc.angle {
        AngleUnit::Degrees => ":DEGREES\n",
        AngleUnit::Radians => ":RADIANS\n",
    });
    if per == 0 {
        return out;
    }
    // (Only the frames the values hold, and that fit the skeleton: an `Amc` whose fields
    // disagree writes what they agree on.)
    for (number, values) in amc.frame_numbers.iter().zip(amc.values.chunks_exact(per)) {
        let _ = writeln!(out, "{number}");
        for (i, &offset) in offsets.iter().enumerate() {
            let n = asf.channels(i).len();
            if n == 0 {
                continue;
            }
            out.push_str(asf.bone_name(i));
            for v in &values[offset..offset + n] {
                out.push(' ');
                push_number(&mut out, *v);
            }
            out.push('\n');
        }
    }
    out
}

/// The shortest text that reads back as `v`: plain for ordinary sizes, else with an exponent.
pub(crate) fn push_number(out: &mut String, v: f64) {
    let a = v.abs();
    if v == 0.0 {
        out.push('0');
    } else if (1e-5..1e15).contains(&a) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}
