//! Lines and tokens of a BVH text: `\n`, `\r\n` and lone `\r` all end a line;
//! tokens are separated by any whitespace (spaces, tabs).

use crate::error::Error;

/// The text split into lines (without terminators); line `i` is `BVH line i + 1`.
pub(super) fn split_lines(text: &str) -> Vec<&str> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let (mut start, mut i) = (0, 0);
    while i < b.len() {
        match b[i] {
            b'\n' => {
                out.push(&text[start..i]);
                start = i + 1;
            }
            b'\r' => {
                out.push(&text[start..i]);
                if b.get(i + 1) == Some(&b'\n') {
                    i += 1;
                }
                start = i + 1;
            }
            _ => {}
        }
        i += 1;
    }
    if start < b.len() {
        out.push(&text[start..]);
    }
    out
}

/// A token and the 1-based line it is on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Tok<'a> {
    /// 1-based line number.
    pub line: usize,
    /// The token text (no whitespace).
    pub s: &'a str,
}

/// All tokens of `lines`, numbering the first line `first_line`.
pub(super) fn tokens<'a>(lines: &[&'a str], first_line: usize) -> Vec<Tok<'a>> {
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        out.extend(l.split_whitespace().map(|s| Tok {
            line: first_line + i,
            s,
        }));
    }
    out
}

/// The context string of an error or warning at 1-based `line`.
pub(super) fn at(line: usize) -> String {
    format!("BVH line {line}")
}

/// `s` cut to at most 40 characters for messages (never splits a character).
pub(super) fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().nth(40).is_some() {
        out.push('…');
    }
    out
}

/// Parses a finite number at `line`; `what` names it in the message.
pub(super) fn number(tok: &str, line: usize, what: &str) -> Result<f64, Error> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(Error::invalid(
            at(line),
            format!("{what} '{}' is not a finite number", excerpt(tok)),
        )),
        Err(_) => Err(Error::parse(
            at(line),
            format!("{what} '{}' is not a number", excerpt(tok)),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_end_at_lf_crlf_and_cr() {
        // Mixed terminators as in dme_cmu_example.bvh (CRLF and LF) plus old-Mac CR.
        assert_eq!(split_lines("a\r\nb\nc\rd"), vec!["a", "b", "c", "d"]);
        assert_eq!(split_lines("a\n\nb\n"), vec!["a", "", "b"]);
        assert_eq!(split_lines(""), Vec::<&str>::new());
    }

    #[test]
    fn numbers_reject_nan_inf_and_garbage_naming_the_line() {
        assert_eq!(number(".0083333", 1, "x").unwrap(), 0.0083333);
        assert_eq!(number("-1e-3", 1, "x").unwrap(), -0.001);
        for bad in ["nan", "NaN", "inf", "-infinity", "1e999"] {
            let e = number(bad, 7, "value").unwrap_err();
            assert_eq!(e.context, "BVH line 7", "{bad}");
        }
        assert!(number("1.#QNAN", 3, "value")
            .unwrap_err()
            .to_string()
            .starts_with("BVH line 3: value"));
    }
}
