//! Line and token splitting shared by the ASF and AMC readers.
//!
//! Lines end in LF, CRLF or a lone CR. `#` starts a comment to the end of the
//! line; comment bytes need not be UTF-8. Tokens are split on ASCII
//! whitespace, and `(`/`)` are tokens of their own.

use super::error::{ParseError, ParseErrorKind};

/// One logical line, comment stripped.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line<'a> {
    /// 1-based line number.
    pub number: usize,
    /// The text before any comment.
    pub text: &'a str,
}

impl<'a> Line<'a> {
    /// Tokens of the line.
    pub fn tokens(&self) -> Tokens<'a> {
        Tokens { rest: self.text.as_bytes(), text: self.text, pos: 0 }
    }
}

/// Iterator over the lines of a file.
pub(crate) struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    number: usize,
}

impl<'a> Lines<'a> {
    /// Lines of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        // A UTF-8 byte-order mark is not content.
        let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        Self { bytes, pos: 0, number: 0 }
    }

    /// Number of the last line returned (0 before the first).
    pub fn last_number(&self) -> usize {
        self.number
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = Result<Line<'a>, ParseError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n' || b == b'\r').unwrap_or(rest.len());
        let raw = &rest[..end];
        let mut next = self.pos + end;
        if next < self.bytes.len() {
            next += if self.bytes[next] == b'\r' && self.bytes.get(next + 1) == Some(&b'\n') { 2 } else { 1 };
        }
        self.pos = next;
        self.number += 1;
        let content = match raw.iter().position(|&b| b == b'#') {
            Some(c) => &raw[..c],
            None => raw,
        };
        Some(match std::str::from_utf8(content) {
            Ok(text) => Ok(Line { number: self.number, text }),
            Err(_) => Err(ParseError::new(self.number, ParseErrorKind::InvalidUtf8)),
        })
    }
}

/// Iterator over the tokens of one line.
#[derive(Clone)]
pub(crate) struct Tokens<'a> {
    rest: &'a [u8],
    text: &'a str,
    pos: usize,
}

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a str;

    #[inline]
    fn next(&mut self) -> Option<&'a str> {
        let bytes = self.rest;
        let mut i = self.pos;
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() {
            self.pos = i;
            return None;
        }
        let start = i;
        if bytes[i] == b'(' || bytes[i] == b')' {
            i += 1;
        } else {
            while i < bytes.len() && !bytes[i].is_ascii_whitespace() && bytes[i] != b'(' && bytes[i] != b')' {
                i += 1;
            }
        }
        self.pos = i;
        // Splits fall on ASCII bytes, so these are char boundaries.
        Some(&self.text[start..i])
    }
}

/// Parses a float token, accepting `inf`/`-inf` and three-digit exponents.
#[inline]
pub(crate) fn parse_f64(token: &str, line: usize, expected: &'static str) -> Result<f64, ParseError> {
    match token.parse::<f64>() {
        // Rust accepts "nan"/"infinity" spellings; only inf is meaningful here.
        Ok(v) if !v.is_nan() => Ok(v),
        _ => Err(ParseError::at(line, token, ParseErrorKind::BadNumber { expected })),
    }
}

/// Takes the next token or reports what was expected.
#[inline]
pub(crate) fn expect<'a>(tokens: &mut Tokens<'a>, line: usize, expected: &'static str) -> Result<&'a str, ParseError> {
    tokens.next().ok_or_else(|| ParseError::new(line, ParseErrorKind::MissingValue { expected }))
}

/// Takes the next token as a float.
#[inline]
pub(crate) fn expect_f64(tokens: &mut Tokens<'_>, line: usize, expected: &'static str) -> Result<f64, ParseError> {
    let t = expect(tokens, line, expected)?;
    parse_f64(t, line, expected)
}

/// Reads three finite floats (`inf` is refused, naming the token).
pub(crate) fn expect_vec3(
    tokens: &mut Tokens<'_>,
    line: usize,
    expected: &'static str,
) -> Result<[f64; 3], ParseError> {
    let mut v = [0.0; 3];
    for x in &mut v {
        let t = expect(tokens, line, expected)?;
        *x = parse_f64(t, line, expected)?;
        if !x.is_finite() {
            return Err(ParseError::at(line, t, ParseErrorKind::BadNumber { expected }));
        }
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixed_line_endings_and_comments() {
        let src = b"a b\r\nc\td # x\xE9\rlimits (-1 2)\n\n";
        let lines: Vec<_> = Lines::new(src).map(|l| l.unwrap()).collect();
        assert_eq!(lines.len(), 4);
        assert_eq!(lines[1].tokens().collect::<Vec<_>>(), ["c", "d"]);
        assert_eq!(lines[2].number, 3);
        assert_eq!(lines[2].tokens().collect::<Vec<_>>(), ["limits", "(", "-1", "2", ")"]);
        assert_eq!(lines[3].tokens().count(), 0);
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_f64("7.6e-016", 1, "x").unwrap(), 7.6e-16);
        assert_eq!(parse_f64("-inf", 1, "x").unwrap(), f64::NEG_INFINITY);
        assert!(parse_f64("nan", 1, "x").is_err());
        assert!(parse_f64("1.2.3", 4, "x").unwrap_err().line == 4);
    }

    #[test]
    fn non_utf8_outside_comment_is_an_error() {
        let e = Lines::new(b"ok\nbad\xff\n").nth(1).unwrap().unwrap_err();
        assert_eq!(e.line, 2);
        assert_eq!(e.kind, ParseErrorKind::InvalidUtf8);
    }
}
