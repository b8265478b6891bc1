//! Random but valid Acclaim skeleton (ASF) and motion (AMC) text for tests, with an
//! independent forward-kinematics reference.
//!
//! Include it from a test crate with
//! `#[path = "support/random_acclaim.rs"] mod random_acclaim;`. It uses only `proptest`
//! and std, never the crate itself.
//!
//! Every file is built to parse without errors or warnings. The files vary the tree
//! shape, the hierarchy layout (children split over several lines, lines in any order),
//! `angle deg`/`angle rad`, the root `order` (translations and rotations mixed), all six
//! axis orders in either case, dof subsets and orders (sometimes with `tx ty tz l` on
//! non-root bones), single- and multi-line limits with `-inf`/`inf`, the order of lines
//! inside root and bone blocks, number formats (shortest, `%.6f`, three-digit exponents),
//! tabs and spaces, LF/CRLF/lone CR endings, `#` comments (also trailing, with non-ASCII
//! text), optional `:FULLY-SPECIFIED` and `:DEGREES`/`:RADIANS`, and shuffled AMC bone lines.
#![allow(dead_code)]

use proptest::prelude::*;
use std::f64::consts::PI;

/// A generated skeleton and motion.
#[derive(Clone)]
pub struct Generated {
    /// The ASF text.
    pub asf: String,
    /// The AMC text, a motion of [`Generated::asf`].
    pub amc: String,
    /// Number of `:bonedata` blocks, the root not counted (the parsed skeleton has `bones + 1`).
    pub bones: usize,
    /// Number of AMC frames, numbered `1..=frames`.
    pub frames: usize,
    /// What was written, with every number as it parses back.
    model: Model,
}

impl std::fmt::Debug for Generated {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Generated")
            .field("bones", &self.bones)
            .field("frames", &self.frames)
            .field("asf", &self.asf)
            .field("amc", &self.amc)
            .finish_non_exhaustive()
    }
}

/// Generates a skeleton of 2..=24 bones under `root` and a motion of 1..=6 frames,
/// both chosen from `seed`. The same seed always gives the same files.
pub fn generate(seed: u64) -> Generated {
    let mut r = Rng(seed);
    let bones = 2 + r.below(23);
    let frames = 1 + r.below(6);
    generate_sized(seed, bones, frames)
}

/// Generates files with exactly `bones` bones under `root` (at least 1) and `frames`
/// frames (at least 1); everything else comes from `seed`.
pub fn generate_sized(seed: u64, bones: usize, frames: usize) -> Generated {
    let (bones, frames) = (bones.max(1), frames.max(1));
    let rng = Rng(seed ^ 0x5EED_ACC1_A1A0_0001);
    let mut g = Gen { rng, out: String::new(), eol: 0, sep: 0, indent: "", comments: 0.0 };
    let mut model = random_model(&mut g.rng, bones);
    g.restyle();
    write_asf(&mut g, &mut model, seed);
    let asf = g.finish();
    g.restyle();
    write_amc(&mut g, &mut model, frames);
    let amc = g.finish();
    Generated { asf, amc, bones, frames, model }
}

/// A proptest strategy of generated files. It shrinks towards fewer bones (down to 2),
/// fewer frames (down to 1) and seed 0.
pub fn acclaim_files() -> impl Strategy<Value = Generated> {
    (any::<u64>(), 2usize..=24, 1usize..=6).prop_map(|(seed, bones, frames)| generate_sized(seed, bones, frames))
}

/// Forward kinematics of `g`, written from the README's "Conventions" only (scale 1).
///
/// Returns, per frame, per bone (root at index 0, then the bones in `:bonedata` order),
/// `(start, end)` in raw file units:
/// - an order string lists rotations in the order applied and the numbers follow the
///   letters: `axis a b c XYZ` gives `C = Rz(c)·Ry(b)·Rx(a)`, `dof rx ry rz` gives
///   `M = Rz·Ry·Rx`; the root's `orientation` uses its `axis` order the same way;
/// - `W_root = O·M_root`; the root's start and end are `position + (tx, ty, tz)`;
/// - `W_bone = W_parent·C·M·Cᵀ`; a bone starts at its parent's end plus `W_parent·C·t`
///   for its `tx ty tz` dofs, and ends at `start + W·normalize(direction)·(length + l)`
///   (a zero direction adds nothing).
///
/// Note: `AsfBone::axis` in `src/acclaim/asf.rs` is documented as "angles for x, y, z",
/// while the README and `kinematics::rotation::euler` pair the numbers with the letters.
/// This follows the README; the two readings differ only for orders other than `XYZ`.
pub fn reference_fk(g: &Generated) -> Vec<Vec<([f64; 3], [f64; 3])>> {
    let m = &g.model;
    let k = if m.radians { 1.0 } else { PI / 180.0 };
    let rad = |v: V3| v.map(|a| a * k);
    let n = m.bones.len() + 1;
    m.motion
        .iter()
        .map(|values| {
            let mut world = vec![I3; n];
            let mut out = vec![([0.0; 3], [0.0; 3]); n];
            let (rot, t, _) = dof_motion(&m.root_order, &values[0], k);
            world[0] = mul(&euler(m.root_axis, rad(m.root_orientation)), &rot);
            let p = add(m.root_position, t);
            out[0] = (p, p);
            for &i in &m.topo {
                let b = &m.bones[i - 1];
                let c = euler(b.order, rad(b.axis));
                let frame = mul(&world[b.parent], &c);
                let (rot, t, dl) = dof_motion(&b.dofs, &values[i], k);
                let start = add(out[b.parent].1, apply(&frame, t));
                world[i] = mul(&mul(&frame, &rot), &transpose(&c));
                let end = add(start, apply(&world[i], normalize(b.direction).map(|x| x * (b.length + dl))));
                out[i] = (start, end);
            }
            out
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Model

/// One degree of freedom: translation or rotation about axis 0..3, or a length change.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Dof {
    T(usize),
    R(usize),
    L,
}

#[derive(Debug, Clone)]
struct BoneModel {
    name: String,
    /// Parent index: 0 is the root, `i` is `bones[i - 1]`.
    parent: usize,
    direction: V3,
    length: f64,
    /// Angles in the file unit, in the positions of `order`'s letters.
    axis: V3,
    order: [usize; 3],
    dofs: Vec<Dof>,
    /// One `(lo, hi)` per dof in the file unit (`lo <= hi`), or empty for none.
    limits: Vec<(f64, f64)>,
}

#[derive(Debug, Clone)]
struct Model {
    /// `:units angle rad` (the AMC, if it says, says the same).
    radians: bool,
    root_order: Vec<Dof>,
    root_axis: [usize; 3],
    root_position: V3,
    root_orientation: V3,
    bones: Vec<BoneModel>,
    /// Bone indices (1-based), every parent before its children.
    topo: Vec<usize>,
    /// `motion[frame][bone]`: values in channel order (file units); bone 0 is the root.
    motion: Vec<Vec<Vec<f64>>>,
}

/// Bone names are one of these plus the bone's number, so never `root`, `begin`, `end` or a number.
const WORDS: [&str; 8] = ["lfemur", "rtibia", "thorax", "lhand", "neck", "rclavicle", "Head", "thumb"];

fn random_order(r: &mut Rng) -> [usize; 3] {
    let mut o = [0, 1, 2];
    r.shuffle(&mut o);
    o
}

fn random_model(r: &mut Rng, bones: usize) -> Model {
    let radians = r.chance(0.4);
    let unit = if radians { PI / 180.0 } else { 1.0 };
    let angle = |r: &mut Rng| r.range(-180.0, 180.0) * unit;
    let mut root_order = vec![Dof::T(0), Dof::T(1), Dof::T(2), Dof::R(0), Dof::R(1), Dof::R(2)];
    match r.below(4) {
        0 | 1 => {}
        2 => r.shuffle(&mut root_order[3..]),
        _ => r.shuffle(&mut root_order),
    }
    let root_axis = random_order(r);
    let root_position = std::array::from_fn(|_| r.range(-10.0, 10.0));
    let root_orientation = if r.chance(0.3) { [0.0; 3] } else { std::array::from_fn(|_| angle(r)) };
    // A random tree whose parent-first order differs from the `:bonedata` order.
    let mut topo: Vec<usize> = (1..=bones).collect();
    r.shuffle(&mut topo);
    let mut parent = vec![0usize; bones + 1];
    for k in 1..bones {
        if !r.chance(0.2) {
            parent[topo[k]] = topo[if r.chance(0.5) { k - 1 } else { r.below(k) }];
        }
    }
    let bones = (1..=bones)
        .map(|i| {
            let kind = r.below(10);
            let v = loop {
                let v: V3 = std::array::from_fn(|_| r.range(-3.0, 3.0));
                if norm(v) > 0.1 {
                    break v;
                }
            };
            let direction = match kind {
                0 => [0.0; 3],
                1..=3 => normalize(v),
                _ => v,
            };
            let length = if r.chance(0.05) { 0.0 } else { r.range(0.0, 3.0) };
            let axis = if r.chance(0.2) { [0.0; 3] } else { std::array::from_fn(|_| angle(r)) };
            let mut dofs = vec![Dof::R(0), Dof::R(1), Dof::R(2)];
            r.shuffle(&mut dofs);
            dofs.truncate([0, 1, 2, 2, 3, 3, 3, 3][r.below(8)]);
            if r.chance(0.12) {
                let mut extra = vec![Dof::T(0), Dof::T(1), Dof::T(2), Dof::L];
                r.shuffle(&mut extra);
                extra.truncate(1 + r.below(4));
                dofs.extend(extra);
                r.shuffle(&mut dofs);
            }
            let limits = if dofs.is_empty() || r.chance(0.1) {
                Vec::new()
            } else {
                dofs.iter().map(|&d| random_limit(r, d, unit)).collect()
            };
            let name = format!("{}{i}", WORDS[r.below(WORDS.len())]);
            BoneModel { name, parent: parent[i], direction, length, axis, order: random_order(r), dofs, limits }
        })
        .collect();
    Model { radians, root_order, root_axis, root_position, root_orientation, bones, topo, motion: Vec::new() }
}

fn random_limit(r: &mut Rng, d: Dof, unit: f64) -> (f64, f64) {
    if r.chance(0.03) {
        return (0.0, 0.0);
    }
    let (factor, span) = match d {
        Dof::R(_) => (unit, 180.0),
        Dof::T(_) => (1.0, 2.0),
        Dof::L => (1.0, 1.0),
    };
    let lo = if r.chance(0.1) { f64::NEG_INFINITY } else { -r.range(0.0, span) * factor };
    let hi = if r.chance(0.1) { f64::INFINITY } else { r.range(0.0, span) * factor };
    (lo, hi)
}

// ---------------------------------------------------------------------------------------
// Text

fn dof_name(d: Dof, upper: bool) -> String {
    let s = match d {
        Dof::T(a) => ["tx", "ty", "tz"][a],
        Dof::R(a) => ["rx", "ry", "rz"][a],
        Dof::L => "l",
    };
    if upper { s.to_ascii_uppercase() } else { s.to_string() }
}

fn words(first: &str, rest: impl IntoIterator<Item = String>) -> Vec<String> {
    std::iter::once(first.to_string()).chain(rest).collect()
}

fn bone_name(m: &Model, i: usize) -> &str {
    if i == 0 { "root" } else { &m.bones[i - 1].name }
}

fn write_asf(g: &mut Gen, m: &mut Model, seed: u64) {
    g.leading_comments();
    if g.rng.chance(0.9) {
        g.line(0, ":version 1.10");
    }
    if g.rng.chance(0.9) {
        let s = g.join(&[":name".to_string(), format!("gen{seed:016x}")]);
        g.line(0, &s);
    }
    let (mass, length) = (0.5 + g.rng.unit(), 0.1 + g.rng.unit());
    let mass = if g.rng.chance(0.2) { "kg".to_string() } else { g.num(mass) };
    let length = g.num(length);
    let mut units = vec![
        g.join(&["mass", mass.as_str()]),
        g.join(&["length", length.as_str()]),
        g.join(&["angle", if m.radians { "rad" } else { "deg" }]),
    ];
    g.rng.shuffle(&mut units);
    g.line(0, ":units");
    g.lines(1, &units);
    if g.rng.chance(0.5) {
        g.line(0, ":documentation");
        g.line(1, "Random skeleton written by tests/support/random_acclaim.rs");
        g.line(1, &format!("seed {seed} bones {}", m.bones.len()));
    }

    let upper = g.rng.chance(0.7);
    let order = words("order", m.root_order.iter().map(|&d| dof_name(d, upper)));
    let axis = g.order_name(m.root_axis);
    let position = words("position", g.num3(&mut m.root_position));
    let orientation = words("orientation", g.num3(&mut m.root_orientation));
    let mut root = vec![g.join(&order), g.join(&["axis", axis.as_str()]), g.join(&position), g.join(&orientation)];
    if g.rng.chance(0.5) {
        g.rng.shuffle(&mut root);
    }
    g.line(0, ":root");
    g.lines(1, &root);

    g.line(0, ":bonedata");
    for (i, b) in m.bones.iter_mut().enumerate() {
        let mut items: Vec<Vec<String>> = Vec::new();
        if g.rng.chance(0.8) {
            items.push(vec![g.join(&["id".to_string(), (i + 1).to_string()])]);
        }
        items.push(vec![g.join(&["name", b.name.as_str()])]);
        let direction = if b.direction == [0.0; 3] { vec!["0".to_string(); 3] } else { g.num3(&mut b.direction) };
        items.push(vec![g.join(&words("direction", direction))]);
        let length = g.num_mut(&mut b.length);
        items.push(vec![g.join(&["length", length.as_str()])]);
        let mut axis = g.num3(&mut b.axis);
        axis.push(g.order_name(b.order));
        items.push(vec![g.join(&words("axis", axis))]);
        if !b.dofs.is_empty() {
            let upper = g.rng.chance(0.15);
            items.push(vec![g.join(&words("dof", b.dofs.iter().map(|&d| dof_name(d, upper))))]);
        }
        if !b.limits.is_empty() {
            items.push(g.limit_lines(&mut b.limits));
        }
        if g.rng.chance(0.3) {
            g.rng.shuffle(&mut items);
        }
        g.line(1, "begin");
        for item in &items {
            g.lines(2, item);
        }
        g.line(1, "end");
    }

    let mut children = vec![Vec::new(); m.bones.len() + 1];
    for (i, b) in m.bones.iter().enumerate() {
        children[b.parent].push(i + 1);
    }
    let mut lines = Vec::new();
    for p in std::iter::once(0).chain(m.topo.iter().copied()) {
        let mut c = std::mem::take(&mut children[p]);
        if c.is_empty() {
            continue;
        }
        g.rng.shuffle(&mut c);
        let pieces = if g.rng.chance(0.25) { 1 + g.rng.below(c.len()) } else { 1 };
        for chunk in c.chunks(c.len().div_ceil(pieces)) {
            let line = words(bone_name(m, p), chunk.iter().map(|&i| bone_name(m, i).to_string()));
            lines.push(g.join(&line));
        }
    }
    if g.rng.chance(0.5) {
        g.rng.shuffle(&mut lines);
    }
    g.line(0, ":hierarchy");
    g.line(1, "begin");
    g.lines(2, &lines);
    g.line(1, "end");
}

fn write_amc(g: &mut Gen, m: &mut Model, frames: usize) {
    g.leading_comments();
    if g.rng.chance(0.8) {
        g.line(0, ":FULLY-SPECIFIED");
    }
    // Without a header the AMC takes the ASF's unit, which is the same.
    if g.rng.chance(0.85) {
        g.line(0, if m.radians { ":RADIANS" } else { ":DEGREES" });
    }
    let unit = if m.radians { PI / 180.0 } else { 1.0 };
    let n = m.bones.len();
    for f in 1..=frames {
        g.line(0, &f.to_string());
        let mut values = vec![Vec::new(); n + 1];
        let mut order: Vec<usize> = (0..=n).filter(|&i| i == 0 || !m.bones[i - 1].dofs.is_empty()).collect();
        if g.rng.chance(0.7) {
            g.rng.shuffle(&mut order);
        }
        for &i in &order {
            let bone = i.checked_sub(1).map(|b| &m.bones[b]);
            let dofs = bone.map_or(&m.root_order[..], |b| &b.dofs[..]);
            let limits = bone.map_or(&[][..], |b| &b.limits[..]);
            let mut line = vec![bone_name(m, i).to_string()];
            for (k, &d) in dofs.iter().enumerate() {
                let (lo, hi) = limits.get(k).copied().unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                let span = match d {
                    Dof::R(_) => 180.0 * unit,
                    Dof::T(_) if i == 0 => 5.0,
                    Dof::T(_) => 1.0,
                    Dof::L => 0.5,
                };
                let (a, b) = match (lo.is_finite(), hi.is_finite()) {
                    (true, true) => (lo, hi),
                    (true, false) => (lo, lo + span),
                    (false, true) => (hi - span, hi),
                    (false, false) => (-span, span),
                };
                let raw = g.rng.range(a, b);
                let mut v = raw;
                let mut s = g.num_mut(&mut v);
                if !(lo..=hi).contains(&v) {
                    // Rounding left the range: write the clamped value exactly.
                    v = raw.clamp(lo, hi);
                    s = format!("{v}");
                }
                line.push(s);
                values[i].push(v);
            }
            let s = g.join(&line);
            g.line(0, &s);
        }
        m.motion.push(values);
    }
}

/// splitmix64.
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            v.swap(i, self.below(i + 1));
        }
    }
}

/// Comment and blank lines; none has a token outside the comment.
const COMMENTS: [&str; 6] = ["# random_acclaim", "#", "\t# (1 2) :root begin end", "# caf\u{e9} 90\u{b0}", "", " \t "];

/// The random source and the text being written, with its per-file style.
struct Gen {
    rng: Rng,
    out: String,
    /// 0 LF, 1 CRLF, 2 each line LF, CRLF or CR.
    eol: usize,
    /// 0 one space, 1 one tab, 2 a random run of spaces and tabs.
    sep: usize,
    indent: &'static str,
    /// Chance of a comment line before each line (half of it for a trailing comment).
    comments: f64,
}

impl Gen {
    fn restyle(&mut self) {
        self.eol = [0, 0, 1, 2][self.rng.below(4)];
        self.sep = self.rng.below(3);
        self.indent = ["", "  ", "\t", "   "][self.rng.below(4)];
        self.comments = [0.0, 0.05, 0.2][self.rng.below(3)];
    }

    /// The text written so far, sometimes without its last line ending.
    fn finish(&mut self) -> String {
        if self.rng.chance(0.2) {
            let keep = self.out.trim_end_matches(['\r', '\n']).len();
            self.out.truncate(keep);
        }
        std::mem::take(&mut self.out)
    }

    fn sep(&mut self) -> &'static str {
        match self.sep {
            0 => " ",
            1 => "\t",
            _ => [" ", "  ", "\t", " \t", "\t "][self.rng.below(5)],
        }
    }

    fn join<S: AsRef<str>>(&mut self, parts: &[S]) -> String {
        let mut s = String::new();
        for (i, p) in parts.iter().enumerate() {
            if i > 0 {
                let sep = self.sep();
                s.push_str(sep);
            }
            s.push_str(p.as_ref());
        }
        s
    }

    fn eol(&mut self) {
        let e = match self.eol {
            0 => "\n",
            1 => "\r\n",
            _ => ["\n", "\r\n", "\r"][self.rng.below(3)],
        };
        self.out.push_str(e);
    }

    fn leading_comments(&mut self) {
        for _ in 0..self.rng.below(3) {
            self.out.push_str(COMMENTS[self.rng.below(COMMENTS.len())]);
            self.eol();
        }
    }

    /// Writes one line at indent `depth`, maybe after a comment line or with a trailing comment.
    fn line(&mut self, depth: usize, body: &str) {
        if self.rng.chance(self.comments) {
            self.out.push_str(COMMENTS[self.rng.below(COMMENTS.len())]);
            self.eol();
        }
        for _ in 0..depth {
            self.out.push_str(self.indent);
        }
        self.out.push_str(body);
        if self.rng.chance(self.comments / 2.0) {
            let sep = self.sep();
            self.out.push_str(sep);
            self.out.push_str("# trailing (1 2) d\u{e9}j\u{e0}");
        }
        self.eol();
    }

    fn lines(&mut self, depth: usize, bodies: &[String]) {
        for b in bodies {
            self.line(depth, b);
        }
    }

    /// A number in a random format: shortest round-trip, `%.6f`, `%.10f` or `%.6e` with a
    /// signed three-digit exponent (`1.500000e-002`); infinities as `inf`/`-inf`.
    fn num(&mut self, v: f64) -> String {
        if v.is_infinite() {
            return if v > 0.0 { "inf" } else { "-inf" }.to_string();
        }
        match self.rng.below(6) {
            0 | 1 => format!("{v}"),
            2 | 3 => format!("{v:.6}"),
            4 => format!("{v:.10}"),
            _ => {
                let e = format!("{v:.6e}");
                let (mantissa, exp) = e.split_once('e').expect("an exponent");
                let (sign, digits) = exp.strip_prefix('-').map_or(("+", exp), |d| ("-", d));
                format!("{mantissa}e{sign}{digits:0>3}")
            }
        }
    }

    /// [`Gen::num`], replacing `v` by the value the text parses back to.
    fn num_mut(&mut self, v: &mut f64) -> String {
        let s = self.num(*v);
        *v = s.parse().expect("a generated number parses");
        s
    }

    fn num3(&mut self, v: &mut V3) -> Vec<String> {
        v.iter_mut().map(|x| self.num_mut(x)).collect()
    }

    /// An axis order such as `XYZ`, `xzy` or `yXz`.
    fn order_name(&mut self, o: [usize; 3]) -> String {
        let style = self.rng.below(10);
        o.iter()
            .map(|&a| {
                let c = b"XYZ"[a] as char;
                if style >= 8 || (style == 7 && self.rng.chance(0.5)) { c.to_ascii_lowercase() } else { c }
            })
            .collect()
    }

    /// The `limits` line and its continuation lines: all pairs on one line, one pair per
    /// line, or breaks anywhere (even inside a pair, or right after `limits`).
    fn limit_lines(&mut self, limits: &mut [(f64, f64)]) -> Vec<String> {
        let mut tokens = Vec::new();
        for (lo, hi) in limits.iter_mut() {
            tokens.push("(".to_string());
            tokens.push(self.num_mut(lo));
            tokens.push(self.num_mut(hi));
            tokens.push(")".to_string());
        }
        let mode = self.rng.below(3);
        let compact = self.rng.chance(0.7);
        let mut lines = Vec::new();
        let mut cur = String::from("limits");
        let mut prev = String::new();
        for (k, t) in tokens.into_iter().enumerate() {
            let split = match mode {
                0 => false,
                1 => t == "(" && k > 0,
                _ => self.rng.chance(0.25),
            };
            if split {
                lines.push(std::mem::take(&mut cur));
            }
            if !cur.is_empty() && !(compact && (prev == "(" || t == ")")) {
                let sep = self.sep();
                cur.push_str(sep);
            }
            cur.push_str(&t);
            prev = t;
        }
        lines.push(cur);
        lines
    }
}

// ---------------------------------------------------------------------------------------
// 3×3 maths, row-major, column vectors.

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

const I3: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Right-handed rotation by `angle` radians about axis 0 (x), 1 (y) or 2 (z).
fn axis_rotation(axis: usize, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

/// `order = [a, b, c]`, angles following the letters: `R_c(angles[2])·R_b(angles[1])·R_a(angles[0])`.
fn euler(order: [usize; 3], angles: V3) -> M3 {
    let cb = mul(&axis_rotation(order[2], angles[2]), &axis_rotation(order[1], angles[1]));
    mul(&cb, &axis_rotation(order[0], angles[0]))
}

/// Rotation `M` (dofs applied in listed order), translation and length change of one bone's values.
fn dof_motion(dofs: &[Dof], values: &[f64], k: f64) -> (M3, V3, f64) {
    let (mut rot, mut t, mut dl) = (I3, [0.0; 3], 0.0);
    for (&d, &v) in dofs.iter().zip(values) {
        match d {
            Dof::R(a) => rot = mul(&axis_rotation(a, v * k), &rot),
            Dof::T(a) => t[a] += v,
            Dof::L => dl += v,
        }
    }
    (rot, t, dl)
}

fn mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c]))
}

fn apply(a: &M3, v: V3) -> V3 {
    std::array::from_fn(|r| a[r][0] * v[0] + a[r][1] * v[1] + a[r][2] * v[2])
}

fn transpose(a: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[c][r]))
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn norm(v: V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// `v / |v|`, or zero for a zero (or non-finite) vector.
fn normalize(v: V3) -> V3 {
    let n = norm(v);
    if n > 0.0 && n.is_finite() { v.map(|x| x / n) } else { [0.0; 3] }
}
