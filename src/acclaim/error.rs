//! Typed parse errors that name the line.

/// A parse failure, with the 1-based line where it was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {kind}{}", at_token(.token))]
pub struct ParseError {
    /// 1-based line number in the file.
    pub line: usize,
    /// The offending token, where one helps.
    pub token: Option<String>,
    /// What went wrong.
    pub kind: ParseErrorKind,
}

fn at_token(token: &Option<String>) -> String {
    match token {
        Some(t) => format!(" (at `{}`)", t.escape_debug()),
        None => String::new(),
    }
}

impl ParseError {
    /// An error at `line` with no token.
    pub fn new(line: usize, kind: ParseErrorKind) -> Self {
        Self { line, token: None, kind }
    }

    /// An error at `line` on `token`.
    pub fn at(line: usize, token: &str, kind: ParseErrorKind) -> Self {
        // Keep huge garbage tokens readable.
        let token: String = token.chars().take(64).collect();
        Self { line, token: Some(token), kind }
    }
}

/// The kinds of parse failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    /// Bytes outside a comment are not UTF-8.
    #[error("text is not valid UTF-8")]
    InvalidUtf8,
    /// A token is not a number.
    #[error("expected {expected}, found a bad number")]
    BadNumber {
        /// What was expected.
        expected: &'static str,
    },
    /// A token was not what the grammar allows here.
    #[error("expected {expected}")]
    Unexpected {
        /// What was expected.
        expected: &'static str,
    },
    /// The line ended before a required value.
    #[error("line ended early: expected {expected}")]
    MissingValue {
        /// What was expected.
        expected: &'static str,
    },
    /// The file ended inside a block.
    #[error("file ended inside a block: expected {expected}")]
    UnexpectedEof {
        /// What was expected.
        expected: &'static str,
    },
    /// A required section is absent.
    #[error("missing section `{0}`")]
    MissingSection(&'static str),
    /// A section appears twice.
    #[error("section `{0}` appears twice")]
    DuplicateSection(&'static str),
    /// A bone block lacks a required field.
    #[error("bone block has no `{0}`")]
    MissingField(&'static str),
    /// Two bones share a name.
    #[error("duplicate bone name `{0}`")]
    DuplicateBone(String),
    /// `limits` does not give one pair per dof.
    #[error("bone `{bone}` has {dofs} dofs but {limits} limits")]
    LimitsCount {
        /// The bone.
        bone: String,
        /// Its dof count.
        dofs: usize,
        /// Its limit count.
        limits: usize,
    },
    /// The hierarchy names a bone that `:bonedata` never defined.
    #[error("hierarchy names undefined bone `{0}`")]
    UndefinedBone(String),
    /// A bone is given two parents.
    #[error("bone `{0}` is given a second parent")]
    DuplicateParent(String),
    /// The hierarchy contains a cycle.
    #[error("hierarchy has a cycle through `{0}`")]
    HierarchyCycle(String),
    /// A bone cannot be reached from the root.
    #[error("bone `{0}` is not reachable from the root")]
    Unreachable(String),
    /// The AMC names a bone the skeleton lacks.
    #[error("unknown bone `{0}`")]
    UnknownBone(String),
    /// A bone line has the wrong number of values.
    #[error("bone `{bone}` expects {expected} values, found {found}")]
    WrongValueCount {
        /// The bone.
        bone: String,
        /// Its dof count.
        expected: usize,
        /// Values on the line.
        found: usize,
    },
    /// A bone appears twice in one frame.
    #[error("bone `{bone}` appears twice in frame {frame}")]
    DuplicateBoneInFrame {
        /// The bone.
        bone: String,
        /// The frame number as written.
        frame: i64,
    },
    /// A frame lacks a bone that has dofs.
    #[error("frame {frame} is truncated: no line for bone `{missing}`")]
    TruncatedFrame {
        /// The frame number as written.
        frame: i64,
        /// The first missing bone.
        missing: String,
    },
}
