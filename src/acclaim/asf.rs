//! The ASF skeleton reader.

use super::error::{ParseError, ParseErrorKind as K};
use super::lexer::{Line, Lines, Tokens, expect, expect_f64, expect_vec3, parse_f64};
use crate::kinematics::{AxisOrder, Channel};
use std::collections::HashMap;

/// The angle unit of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AngleUnit {
    /// Degrees (the default).
    #[default]
    Degrees,
    /// Radians.
    Radians,
}

impl AngleUnit {
    /// Factor that turns a value in this unit into radians.
    pub fn to_radians(self) -> f64 {
        match self {
            Self::Degrees => std::f64::consts::PI / 180.0,
            Self::Radians => 1.0,
        }
    }
}

/// A `:units` value: a number, or text such as `kg`.
#[derive(Debug, Clone, PartialEq)]
pub enum UnitValue {
    /// A numeric factor.
    Number(f64),
    /// A non-numeric value, kept as written.
    Text(String),
}

/// The `:units` section.
#[derive(Debug, Clone, PartialEq)]
pub struct Units {
    /// `mass`.
    pub mass: UnitValue,
    /// `length`. Informational: the load option `scale` is what multiplies lengths.
    pub length: UnitValue,
    /// `angle`.
    pub angle: AngleUnit,
    /// Other `key value` lines, as written.
    pub other: Vec<(String, String)>,
}

impl Default for Units {
    fn default() -> Self {
        Self {
            mass: UnitValue::Number(1.0),
            length: UnitValue::Number(1.0),
            angle: AngleUnit::Degrees,
            other: Vec::new(),
        }
    }
}

/// The `:root` section.
#[derive(Debug, Clone, PartialEq)]
pub struct AsfRoot {
    /// AMC channels of the root, in file order; rotations apply in this order.
    pub order: Vec<Channel>,
    /// Order of the `orientation` angles.
    pub axis: AxisOrder,
    /// Rest position (raw file units).
    pub position: [f64; 3],
    /// Rest orientation (file angle unit).
    pub orientation: [f64; 3],
}

impl Default for AsfRoot {
    fn default() -> Self {
        use Channel::*;
        Self { order: vec![Tx, Ty, Tz, Rx, Ry, Rz], axis: AxisOrder::XYZ, position: [0.0; 3], orientation: [0.0; 3] }
    }
}

/// One `:bonedata` block, values as written.
#[derive(Debug, Clone, PartialEq)]
pub struct AsfBone {
    /// `id`, if given.
    pub id: Option<i64>,
    /// `name`.
    pub name: String,
    /// `direction`, as written (not normalised).
    pub direction: [f64; 3],
    /// `length` (raw file units).
    pub length: f64,
    /// `axis` angles as written: the i-th belongs to the i-th letter of `axis_order` (file angle unit).
    pub axis: [f64; 3],
    /// `axis` order.
    pub axis_order: AxisOrder,
    /// `dof`, in order.
    pub dofs: Vec<Channel>,
    /// One `(min, max)` per dof (file units); empty means unlimited.
    pub limits: Vec<(f64, f64)>,
    /// `bodymass`, if given.
    pub bodymass: Option<f64>,
    /// `cofmass`, if given.
    pub cofmass: Option<f64>,
    /// Line of the block's `begin`.
    pub line: usize,
}

/// A non-fatal finding, such as an unknown keyword.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// 1-based line.
    pub line: usize,
    /// What was found.
    pub message: String,
}

/// A parsed and validated ASF file.
#[derive(Debug, Clone, PartialEq)]
pub struct Asf {
    /// `:version`, as written.
    pub version: Option<String>,
    /// `:name`.
    pub name: Option<String>,
    /// `:units`.
    pub units: Units,
    /// `:documentation` text, one line per line.
    pub documentation: String,
    /// `:root`.
    pub root: AsfRoot,
    /// `:bonedata` blocks in file order; bone index `i + 1` (0 is the root).
    pub bones: Vec<AsfBone>,
    /// Parent of each bone index (`parents[0]` is `None` for the root).
    pub parents: Vec<Option<usize>>,
    /// Non-fatal findings.
    pub warnings: Vec<Warning>,
}

impl Asf {
    /// Number of bones including the root.
    pub fn bone_count(&self) -> usize {
        self.bones.len() + 1
    }

    /// Name of bone index `i` (0 is `root`).
    pub fn bone_name(&self, i: usize) -> &str {
        if i == 0 { "root" } else { &self.bones[i - 1].name }
    }

    /// Channels of bone index `i`.
    pub fn channels(&self, i: usize) -> &[Channel] {
        if i == 0 { &self.root.order } else { &self.bones[i - 1].dofs }
    }
}

#[derive(Clone, Copy, PartialEq, Default)]
enum Section {
    #[default]
    None,
    Header,
    Units,
    Documentation,
    Root,
    BoneData,
    Hierarchy,
    Skip,
}

struct LimitsState {
    open: bool,
    values: [f64; 2],
    count: usize,
}

/// Parses an ASF file.
pub fn parse_asf(bytes: &[u8]) -> Result<Asf, ParseError> {
    let mut p = AsfParser::default();
    let mut lines = Lines::new(bytes);
    for line in &mut lines {
        p.line(line?)?;
    }
    p.finish(lines.last_number().max(1))
}

#[derive(Default)]
struct AsfParser {
    version: Option<String>,
    name: Option<String>,
    units: Units,
    documentation: String,
    root: AsfRoot,
    bones: Vec<AsfBone>,
    /// The bones' names, for the duplicate check (a scan of `bones` was quadratic).
    names: std::collections::HashSet<String>,
    warnings: Vec<Warning>,
    seen: Vec<&'static str>,
    section: Section,
    bone: Option<(AsfBone, [bool; 3])>,
    limits: Option<LimitsState>,
    hierarchy_open: bool,
    hierarchy_done: bool,
    hierarchy: Vec<(usize, Vec<String>)>,
}

const SECTIONS: [(&str, Section); 8] = [
    ("version", Section::Header),
    ("name", Section::Header),
    ("units", Section::Units),
    ("documentation", Section::Documentation),
    ("root", Section::Root),
    ("bonedata", Section::BoneData),
    ("hierarchy", Section::Hierarchy),
    ("skin", Section::Skip),
];

fn rest_of_line<'a>(tokens: Tokens<'a>) -> String {
    tokens.collect::<Vec<_>>().join(" ")
}

impl AsfParser {
    fn warn(&mut self, line: usize, message: String) {
        self.warnings.push(Warning { line, message });
    }

    fn line(&mut self, line: Line<'_>) -> Result<(), ParseError> {
        let n = line.number;
        let mut tokens = line.tokens();
        let Some(first) = tokens.clone().next() else {
            return Ok(());
        };
        if let Some(keyword) = first.strip_prefix(':') {
            let known = SECTIONS.iter().find(|(k, _)| k.eq_ignore_ascii_case(keyword));
            if self.section == Section::Documentation && known.is_none() {
                self.doc_line(line.text);
                return Ok(());
            }
            tokens.next();
            return self.start_section(n, first, known.copied(), tokens);
        }
        match self.section {
            Section::None | Section::Header => {
                Err(ParseError::at(n, first, K::Unexpected { expected: "a `:section` keyword" }))
            }
            Section::Skip => Ok(()),
            Section::Documentation => {
                self.doc_line(line.text);
                Ok(())
            }
            Section::Units => self.units_line(n, tokens),
            Section::Root => self.root_line(n, tokens),
            Section::BoneData => self.bone_line(n, tokens),
            Section::Hierarchy => self.hierarchy_line(n, tokens),
        }
    }

    fn doc_line(&mut self, text: &str) {
        if !self.documentation.is_empty() {
            self.documentation.push('\n');
        }
        self.documentation.push_str(text.trim());
    }

    fn start_section(
        &mut self,
        n: usize,
        token: &str,
        known: Option<(&'static str, Section)>,
        mut tokens: Tokens<'_>,
    ) -> Result<(), ParseError> {
        self.close_section(n)?;
        let Some((name, section)) = known else {
            self.warn(n, format!("unknown section `{token}` skipped"));
            self.section = Section::Skip;
            return Ok(());
        };
        if self.seen.contains(&name) {
            return Err(ParseError::at(n, token, K::DuplicateSection(name)));
        }
        self.seen.push(name);
        self.section = section;
        match name {
            "version" => self.version = Some(rest_of_line(tokens)),
            "name" => self.name = Some(rest_of_line(tokens)),
            "documentation" => {
                let rest = rest_of_line(tokens);
                if !rest.is_empty() {
                    self.documentation.push_str(&rest);
                }
            }
            _ => {
                if let Some(extra) = tokens.next() {
                    self.warn(n, format!("ignored `{extra}` after `{token}`"));
                }
            }
        }
        Ok(())
    }

    /// Checks that the current section ended cleanly.
    fn close_section(&mut self, n: usize) -> Result<(), ParseError> {
        self.finish_limits(n)?;
        if self.bone.is_some() {
            return Err(ParseError::new(n, K::UnexpectedEof { expected: "`end` of the bone block" }));
        }
        if self.hierarchy_open {
            return Err(ParseError::new(n, K::UnexpectedEof { expected: "`end` of the hierarchy" }));
        }
        Ok(())
    }

    fn units_line(&mut self, n: usize, mut tokens: Tokens<'_>) -> Result<(), ParseError> {
        let key = expect(&mut tokens, n, "a unit name")?;
        let value = expect(&mut tokens, n, "a unit value")?;
        let number = || match value.parse::<f64>() {
            Ok(v) if v.is_finite() => UnitValue::Number(v),
            _ => UnitValue::Text(value.to_string()),
        };
        match key.to_ascii_lowercase().as_str() {
            "mass" => self.units.mass = number(),
            "length" => self.units.length = number(),
            "angle" => {
                self.units.angle = match value.to_ascii_lowercase().as_str() {
                    "deg" | "degree" | "degrees" => AngleUnit::Degrees,
                    "rad" | "radian" | "radians" => AngleUnit::Radians,
                    _ => {
                        return Err(ParseError::at(n, value, K::Unexpected { expected: "`deg` or `rad`" }));
                    }
                }
            }
            _ => self.units.other.push((key.to_string(), value.to_string())),
        }
        Ok(())
    }

    fn root_line(&mut self, n: usize, mut tokens: Tokens<'_>) -> Result<(), ParseError> {
        let key = expect(&mut tokens, n, "a root keyword")?;
        match key.to_ascii_lowercase().as_str() {
            "order" => {
                let mut order = Vec::new();
                for t in tokens {
                    let c = Channel::parse(t).filter(|c| *c != Channel::L && !order.contains(c)).ok_or_else(|| {
                        ParseError::at(
                            n,
                            t,
                            K::Unexpected { expected: "a root channel (TX TY TZ RX RY RZ, each once)" },
                        )
                    })?;
                    order.push(c);
                }
                self.root.order = order;
            }
            "axis" => {
                let t = expect(&mut tokens, n, "an axis order such as XYZ")?;
                self.root.axis = AxisOrder::parse(t)
                    .ok_or_else(|| ParseError::at(n, t, K::Unexpected { expected: "an axis order such as XYZ" }))?;
            }
            "position" => self.root.position = expect_vec3(&mut tokens, n, "three position values")?,
            "orientation" => self.root.orientation = expect_vec3(&mut tokens, n, "three orientation angles")?,
            _ => self.warn(n, format!("unknown root keyword `{key}` ignored")),
        }
        Ok(())
    }

    fn bone_line(&mut self, n: usize, mut tokens: Tokens<'_>) -> Result<(), ParseError> {
        let first = tokens.clone().next().unwrap_or("");
        if self.limits.is_some() {
            if first == "(" || self.limits.as_ref().is_some_and(|l| l.open) {
                return self.limit_tokens(n, tokens);
            }
            self.finish_limits(n)?;
        }
        let key = expect(&mut tokens, n, "a bone keyword")?;
        let lower = key.to_ascii_lowercase();
        let Some((bone, has)) = self.bone.as_mut() else {
            if lower == "begin" {
                self.bone = Some((
                    AsfBone {
                        id: None,
                        name: String::new(),
                        direction: [0.0; 3],
                        length: 0.0,
                        axis: [0.0; 3],
                        axis_order: AxisOrder::XYZ,
                        dofs: Vec::new(),
                        limits: Vec::new(),
                        bodymass: None,
                        cofmass: None,
                        line: n,
                    },
                    [false; 3],
                ));
                return Ok(());
            }
            return Err(ParseError::at(n, key, K::Unexpected { expected: "`begin`" }));
        };
        match lower.as_str() {
            "id" => {
                let t = expect(&mut tokens, n, "a bone id")?;
                bone.id =
                    Some(t.parse().map_err(|_| ParseError::at(n, t, K::BadNumber { expected: "an integer id" }))?);
            }
            "name" => {
                let t = expect(&mut tokens, n, "a bone name")?;
                bone.name = t.to_string();
                has[0] = true;
            }
            "direction" => {
                bone.direction = expect_vec3(&mut tokens, n, "three direction values")?;
                has[1] = true;
            }
            "length" => {
                bone.length = expect_f64(&mut tokens, n, "a length")?;
                if !bone.length.is_finite() {
                    return Err(ParseError::new(n, K::BadNumber { expected: "a finite length" }));
                }
                has[2] = true;
            }
            "axis" => {
                bone.axis = expect_vec3(&mut tokens, n, "three axis angles")?;
                let t = expect(&mut tokens, n, "an axis order such as XYZ")?;
                bone.axis_order = AxisOrder::parse(t)
                    .ok_or_else(|| ParseError::at(n, t, K::Unexpected { expected: "an axis order such as XYZ" }))?;
            }
            "dof" => {
                bone.dofs.clear();
                for t in tokens {
                    let c = Channel::parse(t).filter(|c| !bone.dofs.contains(c)).ok_or_else(|| {
                        ParseError::at(n, t, K::Unexpected { expected: "a dof (rx ry rz tx ty tz l, each once)" })
                    })?;
                    bone.dofs.push(c);
                }
            }
            "limits" => {
                bone.limits.clear();
                self.limits = Some(LimitsState { open: false, values: [0.0; 2], count: 0 });
                return self.limit_tokens(n, tokens);
            }
            "bodymass" => bone.bodymass = Some(expect_f64(&mut tokens, n, "a body mass")?),
            "cofmass" => bone.cofmass = Some(expect_f64(&mut tokens, n, "a centre-of-mass position")?),
            "begin" => {
                return Err(ParseError::at(n, key, K::Unexpected { expected: "`end` before the next `begin`" }));
            }
            "end" => return self.end_bone(n),
            _ => {
                let msg = format!("unknown bone keyword `{key}` ignored");
                self.warn(n, msg);
            }
        }
        Ok(())
    }

    fn limit_tokens(&mut self, n: usize, tokens: Tokens<'_>) -> Result<(), ParseError> {
        let (Some(state), Some((bone, _))) = (self.limits.as_mut(), self.bone.as_mut()) else {
            return Ok(());
        };
        for t in tokens {
            match t {
                "(" if !state.open => {
                    state.open = true;
                    state.count = 0;
                }
                ")" if state.open && state.count == 2 => {
                    state.open = false;
                    bone.limits.push((state.values[0], state.values[1]));
                }
                _ if state.open && state.count < 2 && t != "(" && t != ")" => {
                    state.values[state.count] = parse_f64(t, n, "a limit value")?;
                    state.count += 1;
                }
                _ => {
                    return Err(ParseError::at(n, t, K::Unexpected { expected: "limits as `(min max)` pairs" }));
                }
            }
        }
        Ok(())
    }

    fn finish_limits(&mut self, n: usize) -> Result<(), ParseError> {
        if let Some(state) = self.limits.take()
            && state.open
        {
            return Err(ParseError::new(n, K::Unexpected { expected: "`)` closing the limit pair" }));
        }
        Ok(())
    }

    fn end_bone(&mut self, n: usize) -> Result<(), ParseError> {
        let (bone, has) = self.bone.take().expect("end_bone inside a block");
        if !has[0] {
            return Err(ParseError::new(bone.line, K::MissingField("name")));
        }
        if !has[1] {
            self.warn(bone.line, format!("bone `{}` has no direction; using 0 0 0", bone.name));
        }
        if !has[2] {
            self.warn(bone.line, format!("bone `{}` has no length; using 0", bone.name));
        }
        if !bone.limits.is_empty() && bone.limits.len() != bone.dofs.len() {
            return Err(ParseError::new(
                n,
                K::LimitsCount { bone: bone.name.clone(), dofs: bone.dofs.len(), limits: bone.limits.len() },
            ));
        }
        if bone.name.eq_ignore_ascii_case("root") || !self.names.insert(bone.name.clone()) {
            return Err(ParseError::at(n, &bone.name, K::DuplicateBone(bone.name.clone())));
        }
        self.bones.push(bone);
        Ok(())
    }

    fn hierarchy_line(&mut self, n: usize, mut tokens: Tokens<'_>) -> Result<(), ParseError> {
        let first = expect(&mut tokens, n, "a hierarchy line")?;
        if !self.hierarchy_open {
            if self.hierarchy_done || !first.eq_ignore_ascii_case("begin") {
                return Err(ParseError::at(n, first, K::Unexpected { expected: "`begin` of the hierarchy" }));
            }
            self.hierarchy_open = true;
            return Ok(());
        }
        if first.eq_ignore_ascii_case("end") {
            self.hierarchy_open = false;
            self.hierarchy_done = true;
            return Ok(());
        }
        let children: Vec<String> = tokens.map(str::to_string).collect();
        if children.is_empty() {
            self.warn(n, format!("hierarchy line for `{first}` lists no children"));
        }
        let mut entry = vec![first.to_string()];
        entry.extend(children);
        self.hierarchy.push((n, entry));
        Ok(())
    }

    fn finish(mut self, last_line: usize) -> Result<Asf, ParseError> {
        self.close_section(last_line)?;
        for name in ["root", "bonedata"] {
            if !self.seen.contains(&name) {
                return Err(ParseError::new(last_line, K::MissingSection(name)));
            }
        }
        if !self.bones.is_empty() && !self.seen.contains(&"hierarchy") {
            return Err(ParseError::new(last_line, K::MissingSection("hierarchy")));
        }
        let parents = self.resolve_hierarchy()?;
        Ok(Asf {
            version: self.version,
            name: self.name,
            units: self.units,
            documentation: self.documentation,
            root: self.root,
            bones: self.bones,
            parents,
            warnings: self.warnings,
        })
    }

    fn resolve_hierarchy(&mut self) -> Result<Vec<Option<usize>>, ParseError> {
        let mut index: HashMap<&str, usize> = HashMap::with_capacity(self.bones.len() + 1);
        index.insert("root", 0);
        for (i, b) in self.bones.iter().enumerate() {
            index.insert(b.name.as_str(), i + 1);
        }
        let count = self.bones.len() + 1;
        let mut parents: Vec<Option<usize>> = vec![None; count];
        let mut parent_line = vec![0usize; count];
        for (n, names) in &self.hierarchy {
            let lookup = |name: &str| {
                index
                    .get(name)
                    .copied()
                    .or_else(|| name.eq_ignore_ascii_case("root").then_some(0))
                    .ok_or_else(|| ParseError::at(*n, name, K::UndefinedBone(name.to_string())))
            };
            let parent = lookup(&names[0])?;
            for child in &names[1..] {
                let c = lookup(child)?;
                if c == 0 || c == parent {
                    return Err(ParseError::at(*n, child, K::HierarchyCycle(child.clone())));
                }
                if parents[c].is_some() {
                    return Err(ParseError::at(*n, child, K::DuplicateParent(child.clone())));
                }
                parents[c] = Some(parent);
                parent_line[c] = *n;
            }
        }
        // Every bone must reach the root: each walk up stops at a bone an earlier walk found
        // to reach it (so each bone is walked once), and one that meets its own path again
        // is a cycle.
        let (mut reaches, mut walked) = (vec![false; count], vec![0usize; count]);
        reaches[0] = true;
        #[allow(clippy::needless_range_loop)] // `start` indexes three parallel tables
        for start in 1..count {
            let mut b = start;
            while !reaches[b] {
                if walked[b] == start {
                    let name = self.bones[start - 1].name.clone();
                    return Err(ParseError::at(parent_line[start], &name, K::HierarchyCycle(name.clone())));
                }
                walked[b] = start;
                match parents[b] {
                    Some(p) => b = p,
                    None => break,
                }
            }
            if reaches[b] {
                let mut m = start;
                while !reaches[m] {
                    reaches[m] = true;
                    m = parents[m].unwrap_or(0);
                }
            }
            if !reaches[start] {
                let name = self.bones[start - 1].name.clone();
                let line = if parent_line[start] > 0 { parent_line[start] } else { self.bones[start - 1].line };
                return Err(ParseError::at(line, &name, K::Unreachable(name.clone())));
            }
        }
        Ok(parents)
    }
}
