//! The BVH reader.

use super::{Bvh, BvhChannel, BvhError, BvhJoint};

/// A token and its line.
struct Token<'a> {
    text: &'a str,
    line: usize,
}

/// The file's whitespace-separated tokens, each with its line (a line ends at LF, CR LF or
/// a lone CR), and the last line's number.
fn tokens(text: &str) -> (Vec<Token<'_>>, usize) {
    let mut out = Vec::new();
    let mut line = 1;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if b == b'\n' || b == b'\r' {
            if b == b'\r' && bytes.get(i + 1) == Some(&b'\n') {
                i += 1;
            }
            line += 1;
            i += 1;
        } else if b.is_ascii_whitespace() {
            i += 1;
        } else {
            let start = i;
            while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
                i += 1;
            }
            out.push(Token { text: &text[start..i], line });
        }
    }
    (out, line)
}

/// The line of byte `at` of `bytes`, counted as [`tokens`] counts them.
fn line_at(bytes: &[u8], at: usize) -> usize {
    let ends = bytes[..at]
        .iter()
        .enumerate()
        .filter(|&(i, &b)| b == b'\n' || (b == b'\r' && bytes.get(i + 1) != Some(&b'\n')));
    1 + ends.count()
}

struct Reader<'a> {
    tokens: Vec<Token<'a>>,
    pos: usize,
    last_line: usize,
    /// The joints' names so far (a scan of the joints for each was quadratic).
    names: std::collections::HashSet<String>,
}

impl<'a> Reader<'a> {
    fn peek(&self) -> Option<&Token<'a>> {
        self.tokens.get(self.pos)
    }

    /// The line of the next token, or of the end of the file.
    fn line(&self) -> usize {
        self.peek().map_or(self.last_line, |t| t.line)
    }

    fn next(&mut self, what: &str) -> Result<Token<'a>, BvhError> {
        let line = self.line();
        let t = self
            .tokens
            .get(self.pos)
            .ok_or_else(|| BvhError::new(line, format!("the file ends where {what} should be")))?;
        self.pos += 1;
        Ok(Token { text: t.text, line: t.line })
    }

    fn expect(&mut self, word: &str) -> Result<Token<'a>, BvhError> {
        let t = self.next(&format!("`{word}`"))?;
        if t.text.eq_ignore_ascii_case(word) {
            Ok(t)
        } else {
            Err(BvhError::new(t.line, format!("expected `{word}`, found `{}`", shorten(t.text))))
        }
    }

    fn number(&mut self, what: &str) -> Result<(f64, usize), BvhError> {
        let t = self.next(what)?;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((v, t.line)),
            _ => Err(BvhError::new(t.line, format!("expected {what} (a finite number), found `{}`", shorten(t.text)))),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, BvhError> {
        let t = self.next(what)?;
        t.text.parse::<usize>().map_err(|_| {
            BvhError::new(t.line, format!("expected {what} (a whole number), found `{}`", shorten(t.text)))
        })
    }

    /// The rest of `line` joined by spaces: a joint name, which may hold spaces and colons.
    fn name(&mut self, line: usize, keyword: &str) -> Result<String, BvhError> {
        let mut parts = Vec::new();
        while let Some(t) = self.peek().filter(|t| t.line == line && t.text != "{") {
            parts.push(t.text);
            self.pos += 1;
        }
        if parts.is_empty() {
            return Err(BvhError::new(line, format!("`{keyword}` needs a name")));
        }
        Ok(parts.join(" "))
    }
}

fn shorten(s: &str) -> String {
    s.chars().take(40).collect()
}

/// Parses a BVH file. Errors name the line; no input panics.
pub fn parse_bvh(bytes: &[u8]) -> Result<Bvh, BvhError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes)
        .map_err(|e| BvhError::new(line_at(bytes, e.valid_up_to()), "text is not valid UTF-8"))?;
    let (tokens, last_line) = tokens(text);
    let mut r = Reader { tokens, pos: 0, last_line, names: Default::default() };
    r.expect("HIERARCHY")?;
    let root = r.expect("ROOT")?;
    let mut joints = Vec::new();
    read_joint(&mut r, &mut joints, None, root.line, "ROOT", 0)?;
    if let Some(t) = r.peek().filter(|t| t.text.eq_ignore_ascii_case("ROOT")) {
        return Err(BvhError::new(t.line, "a second ROOT: only one hierarchy is supported"));
    }
    r.expect("MOTION")?;
    let frames_token = r.next("`Frames:`")?;
    let frames = if frames_token.text.eq_ignore_ascii_case("Frames:") {
        r.count("the frame count")?
    } else if let Some(n) = frames_token.text.strip_prefix("Frames:").filter(|n| !n.is_empty()) {
        n.parse().map_err(|_| BvhError::new(frames_token.line, format!("bad frame count `{}`", shorten(n))))?
    } else {
        return Err(BvhError::new(
            frames_token.line,
            format!("expected `Frames:`, found `{}`", shorten(frames_token.text)),
        ));
    };
    r.expect("Frame")?;
    r.expect("Time:")?;
    let (frame_time, line) = r.number("the frame time")?;
    // (A time so small that its rate is infinite is none.)
    if frame_time <= 0.0 || !(1.0 / frame_time).is_finite() {
        return Err(BvhError::new(line, format!("the frame time must be above 0, not {frame_time}")));
    }
    let per: usize = joints.iter().map(|j: &BvhJoint| j.channels.len()).sum();
    // (With no channels a frame is a blank line: no more frames than the lines left.)
    let lines_left = r.last_line.saturating_sub(line);
    if per == 0 && frames > lines_left + 1 {
        return Err(BvhError::new(
            line,
            format!("{frames} frames of no channels, but the file ends {lines_left} lines after this"),
        ));
    }
    // One frame per line, each with every channel (room for no more values than are left).
    let mut values = Vec::with_capacity(frames.saturating_mul(per).min(r.tokens.len() - r.pos));
    // (With no channels at all a frame holds nothing, and its lines are blank.)
    for f in 0..if per == 0 { 0 } else { frames } {
        let Some(first) = r.peek() else {
            return Err(BvhError::new(r.last_line, format!("the file ends after {f} of {frames} frames")));
        };
        let line = first.line;
        let mut n = 0;
        while let Some(t) = r.peek().filter(|t| t.line == line) {
            let v = t.text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                BvhError::new(line, format!("frame {f}: `{}` is not a finite number", shorten(t.text)))
            })?;
            values.push(v);
            n += 1;
            r.pos += 1;
        }
        if n != per {
            return Err(BvhError::new(line, format!("frame {f} has {n} values; the hierarchy has {per} channels")));
        }
    }
    if let Some(t) = r.peek() {
        return Err(BvhError::new(t.line, format!("more values than {frames} frames hold (at `{}`)", shorten(t.text))));
    }
    Ok(Bvh { joints, frame_time, frames, channels_per_frame: per, values })
}

/// Reads a `ROOT` or `JOINT` body (after its keyword, at `line`), with its children.
fn read_joint(
    r: &mut Reader,
    joints: &mut Vec<BvhJoint>,
    parent: Option<usize>,
    line: usize,
    keyword: &str,
    depth: usize,
) -> Result<(), BvhError> {
    if depth > 512 {
        return Err(BvhError::new(line, "the hierarchy nests more than 512 deep"));
    }
    let name = r.name(line, keyword)?;
    if !r.names.insert(name.clone()) {
        return Err(BvhError::new(line, format!("a second joint called `{}`", shorten(&name))));
    }
    r.expect("{")?;
    r.expect("OFFSET")?;
    let offset = [r.number("the offset's x")?.0, r.number("the offset's y")?.0, r.number("the offset's z")?.0];
    let index = joints.len();
    joints.push(BvhJoint { name, parent, offset, channels: Vec::new(), end_site: false, line });
    let mut end_sites = 0;
    loop {
        let t = r.next("`}`")?;
        let word = t.text.to_ascii_uppercase();
        match word.as_str() {
            "CHANNELS" if joints[index].channels.is_empty() && joints.len() == index + 1 => {
                let n = r.count("the channel count")?;
                if n > 6 {
                    return Err(BvhError::new(t.line, format!("{n} channels: at most 6")));
                }
                for _ in 0..n {
                    let c = r.next("a channel name")?;
                    let channel = BvhChannel::parse(c.text)
                        .ok_or_else(|| BvhError::new(c.line, format!("unknown channel `{}`", shorten(c.text))))?;
                    if joints[index].channels.contains(&channel) {
                        return Err(BvhError::new(c.line, format!("channel `{}` twice", channel.name())));
                    }
                    joints[index].channels.push(channel);
                }
            }
            "CHANNELS" => return Err(BvhError::new(t.line, "CHANNELS must come once, before the children")),
            "JOINT" => read_joint(r, joints, Some(index), t.line, "JOINT", depth + 1)?,
            "END" => {
                r.expect("Site")?;
                end_sites += 1;
                if end_sites > 1 {
                    return Err(BvhError::new(t.line, "a second End Site in one joint"));
                }
                r.expect("{")?;
                r.expect("OFFSET")?;
                let offset =
                    [r.number("the offset's x")?.0, r.number("the offset's y")?.0, r.number("the offset's z")?.0];
                r.expect("}")?;
                let name = format!("{}_end", joints[index].name);
                if !r.names.insert(name.clone()) {
                    return Err(BvhError::new(t.line, format!("the End Site's name `{}` is taken", shorten(&name))));
                }
                joints.push(BvhJoint {
                    name,
                    parent: Some(index),
                    offset,
                    channels: Vec::new(),
                    end_site: true,
                    line: t.line,
                });
            }
            "}" => return Ok(()),
            _ => {
                return Err(BvhError::new(
                    t.line,
                    format!("expected `CHANNELS`, `JOINT`, `End Site` or `}}`, found `{}`", shorten(t.text)),
                ));
            }
        }
    }
}
