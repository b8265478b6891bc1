//! The BVH writer.

use super::Bvh;
use crate::acclaim::push_number;
use std::fmt::Write;

/// Writes `bvh` as BVH text: tabs for indents, LF line ends, one frame per line, and every
/// number as the shortest text that reads back as it.
pub fn write_bvh(bvh: &Bvh) -> String {
    let mut out = String::with_capacity(bvh.values.len() * 10 + bvh.joints.len() * 80);
    out.push_str("HIERARCHY\n");
    // Joints are in file order: close each one's braces when the next is not below it.
    let depth_of = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = bvh.joints[j].parent {
            j = p;
            d += 1;
        }
        d
    };
    let mut open: Vec<usize> = Vec::new();
    for (i, j) in bvh.joints.iter().enumerate() {
        while open.last().is_some_and(|&o| Some(o) != j.parent) {
            open.pop();
            let _ = writeln!(out, "{}}}", "\t".repeat(open.len()));
        }
        let tabs = "\t".repeat(depth_of(i));
        let keyword = if j.parent.is_none() {
            "ROOT "
        } else if j.end_site {
            "End Site"
        } else {
            "JOINT "
        };
        let name = if j.end_site { "" } else { j.name.as_str() };
        let _ = writeln!(out, "{tabs}{keyword}{name}\n{tabs}{{");
        let _ = write!(out, "{tabs}\tOFFSET");
        for v in j.offset {
            out.push(' ');
            push_number(&mut out, v);
        }
        out.push('\n');
        if !j.end_site {
            let _ = write!(out, "{tabs}\tCHANNELS {}", j.channels.len());
            for c in &j.channels {
                let _ = write!(out, " {}", c.name());
            }
            out.push('\n');
        }
        open.push(i);
    }
    while open.pop().is_some() {
        let _ = writeln!(out, "{}}}", "\t".repeat(open.len()));
    }
    // (Only the frames the values hold: a `frames` beyond them is not written.)
    let per = bvh.channels_per_frame;
    let frames = bvh.values.len().checked_div(per).map_or(bvh.frames, |held| bvh.frames.min(held));
    let _ = writeln!(out, "MOTION\nFrames: {frames}");
    out.push_str("Frame Time: ");
    push_number(&mut out, bvh.frame_time);
    out.push('\n');
    for f in 0..frames {
        for (k, v) in bvh.values[f * per..(f + 1) * per].iter().enumerate() {
            if k > 0 {
                out.push(' ');
            }
            push_number(&mut out, *v);
        }
        out.push('\n');
    }
    out
}
