//! The AMC motion reader.

use super::asf::{AngleUnit, Asf, Warning};
use super::error::{ParseError, ParseErrorKind as K};
use super::lexer::{Lines, parse_f64};
use std::collections::HashMap;

/// A parsed AMC file: raw values as written, frame-major.
///
/// Frame `f` holds `channels_per_frame` values: the root's channels in its
/// `order`, then each bone's `dof` values in `:bonedata` order.
#[derive(Debug, Clone, PartialEq)]
pub struct Amc {
    /// Whether `:FULLY-SPECIFIED` was present.
    pub fully_specified: bool,
    /// Angle unit of the values: the `:DEGREES`/`:RADIANS` header, else the ASF's unit.
    pub angle: AngleUnit,
    /// Frame numbers as written.
    pub frame_numbers: Vec<i64>,
    /// Values per frame.
    pub channels_per_frame: usize,
    /// All values, frame-major.
    pub values: Vec<f64>,
    /// Non-fatal findings.
    pub warnings: Vec<Warning>,
}

impl Amc {
    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frame_numbers.len()
    }

    /// Values of frame index `f`.
    pub fn frame(&self, f: usize) -> &[f64] {
        &self.values[f * self.channels_per_frame..(f + 1) * self.channels_per_frame]
    }
}

/// Channel offset of each bone in a frame, plus the total.
pub fn channel_offsets(asf: &Asf) -> (Vec<usize>, usize) {
    let mut offsets = Vec::with_capacity(asf.bone_count());
    let mut total = 0;
    for i in 0..asf.bone_count() {
        offsets.push(total);
        total += asf.channels(i).len();
    }
    (offsets, total)
}

struct Frame {
    number: i64,
    seen: usize,
}

/// Parses an AMC file against its skeleton.
pub fn parse_amc(bytes: &[u8], asf: &Asf) -> Result<Amc, ParseError> {
    let (offsets, per_frame) = channel_offsets(asf);
    let bones = asf.bone_count();
    let index: HashMap<&str, usize> = (0..bones).map(|i| (asf.bone_name(i), i)).collect();
    let needed = (0..bones).filter(|&i| !asf.channels(i).is_empty()).count();
    // Frame stamp of the last frame that set each bone: duplicate check without clearing.
    let mut stamp = vec![usize::MAX; bones];
    let mut amc = Amc {
        fully_specified: false,
        angle: asf.units.angle,
        frame_numbers: Vec::new(),
        channels_per_frame: per_frame,
        values: Vec::with_capacity(bytes.len() / 10),
        warnings: Vec::new(),
    };
    let mut frame: Option<Frame> = None;
    let mut lines = Lines::new(bytes);
    let mut guess = 0usize;
    for line in lines.by_ref() {
        let line = line?;
        let n = line.number;
        let mut tokens = line.tokens();
        let Some(first) = tokens.next() else { continue };
        if let Some(header) = first.strip_prefix(':') {
            if frame.is_some() {
                return Err(ParseError::at(
                    n,
                    first,
                    K::Unexpected { expected: "a bone line or frame number, not a header after frames" },
                ));
            }
            match header.to_ascii_uppercase().as_str() {
                "FULLY-SPECIFIED" => amc.fully_specified = true,
                "DEGREES" => amc.angle = AngleUnit::Degrees,
                "RADIANS" => amc.angle = AngleUnit::Radians,
                _ => amc.warnings.push(Warning { line: n, message: format!("unknown header `{first}` ignored") }),
            }
            continue;
        }
        let lead = first.as_bytes()[0];
        // (A bone may be named with digits: its line carries values, a frame number's none.)
        let bone_named_so = || index.contains_key(first) && tokens.clone().next().is_some();
        if (lead.is_ascii_digit() || (lead == b'-' && first.len() > 1))
            && let Ok(number) = first.parse::<i64>()
            && !bone_named_so()
        {
            if let Some(extra) = tokens.next() {
                return Err(ParseError::at(n, extra, K::Unexpected { expected: "only a frame number on this line" }));
            }
            if let Some(f) = frame.take() {
                close_frame(&f, n, needed, &stamp, asf, amc.frame_numbers.len() - 1)?;
            }
            amc.frame_numbers.push(number);
            amc.values.resize(amc.values.len() + per_frame, 0.0);
            frame = Some(Frame { number, seen: 0 });
            continue;
        }
        let Some(f) = frame.as_mut() else {
            return Err(ParseError::at(n, first, K::Unexpected { expected: "a frame number before bone lines" }));
        };
        // Bones usually come in the same order each frame: try the next one first.
        let bone = if guess < bones && asf.bone_name(guess) == first {
            guess
        } else {
            *index.get(first).ok_or_else(|| ParseError::at(n, first, K::UnknownBone(first.to_string())))?
        };
        guess = bone + 1;
        let frame_index = amc.frame_numbers.len() - 1;
        if stamp[bone] == frame_index {
            return Err(ParseError::at(n, first, K::DuplicateBoneInFrame { bone: first.to_string(), frame: f.number }));
        }
        stamp[bone] = frame_index;
        let expected = asf.channels(bone).len();
        if expected > 0 {
            f.seen += 1;
        }
        let base = frame_index * per_frame + offsets[bone];
        let mut found = 0;
        for t in tokens {
            if found < expected {
                amc.values[base + found] = parse_f64(t, n, "a channel value")?;
                if !amc.values[base + found].is_finite() {
                    return Err(ParseError::at(n, t, K::BadNumber { expected: "a finite channel value" }));
                }
            }
            found += 1;
        }
        if found != expected {
            return Err(ParseError::at(n, first, K::WrongValueCount { bone: first.to_string(), expected, found }));
        }
    }
    if let Some(f) = frame.take() {
        let last = lines.last_number().max(1);
        close_frame(&f, last, needed, &stamp, asf, amc.frame_numbers.len() - 1)?;
    }
    Ok(amc)
}

fn close_frame(
    f: &Frame,
    line: usize,
    needed: usize,
    stamp: &[usize],
    asf: &Asf,
    frame_index: usize,
) -> Result<(), ParseError> {
    if f.seen == needed {
        return Ok(());
    }
    let missing = (0..asf.bone_count())
        .find(|&i| !asf.channels(i).is_empty() && stamp[i] != frame_index)
        .map(|i| asf.bone_name(i).to_string())
        .unwrap_or_default();
    Err(ParseError::new(line, K::TruncatedFrame { frame: f.number, missing }))
}
