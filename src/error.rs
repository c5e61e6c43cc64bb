//! The crate's one error type: every failure caused by a file, a stream or a
//! user's input names *what* went wrong and *where* (file kind, line, node,
//! accessor, bone…), so a user can fix it.

use std::fmt;

/// What kind of failure an [`Error`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The bytes are not a valid file of the claimed format (syntax, truncation, bad numbers).
    Parse,
    /// The file is valid but uses something selftouch cannot decode (an extension, a channel type…).
    Unsupported,
    /// The content is well formed but unusable (bad indices, missing required bones, NaN…).
    Invalid,
    /// Reading or writing a file failed at the operating-system level.
    Io,
}

/// An error naming what went wrong and where.
///
/// `Display` prints `"{context}: {message}"`, e.g.
/// `BVH line 12: expected 6 channel values, found 5`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// The kind of failure.
    pub kind: ErrorKind,
    /// Where: the format and position (e.g. `"BVH line 12"`, `"glTF node 7 'LeftHand'"`).
    pub context: String,
    /// What: a sentence a user can act on.
    pub message: String,
}

impl Error {
    /// Makes an error of `kind` at `context` with `message`.
    pub fn new(kind: ErrorKind, context: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            kind,
            context: context.into(),
            message: message.into(),
        }
    }
    /// A [`ErrorKind::Parse`] error.
    pub fn parse(context: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Parse, context, message)
    }
    /// An [`ErrorKind::Unsupported`] error.
    pub fn unsupported(context: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Unsupported, context, message)
    }
    /// An [`ErrorKind::Invalid`] error.
    pub fn invalid(context: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Invalid, context, message)
    }
    /// The same error with `file` (a file name or path) at the front of its
    /// context, unless the context already names it.
    pub fn in_file(mut self, file: &str) -> Self {
        if !file.is_empty() && !self.context.contains(file) {
            self.context = if self.context.is_empty() {
                file.to_string()
            } else {
                format!("{file}: {}", self.context)
            };
        }
        self
    }
    /// An [`ErrorKind::Io`] error for `path`.
    pub fn io(path: impl Into<String>, err: &std::io::Error) -> Self {
        Self::new(ErrorKind::Io, path, err.to_string())
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.context.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.context, self.message)
        }
    }
}

impl std::error::Error for Error {}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A non-fatal problem found while reading input, and the repair applied
/// (e.g. NaN skin weights replaced). Readers collect these instead of failing.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Warning {
    /// Where, in the same form as [`Error::context`].
    pub context: String,
    /// What was found and what was done about it.
    pub message: String,
}

impl Warning {
    /// Makes a warning at `context` with `message`.
    pub fn new(context: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            context: context.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.context, self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_context_and_message() {
        let e = Error::parse("BVH line 12", "expected 6 channel values, found 5");
        assert_eq!(
            e.to_string(),
            "BVH line 12: expected 6 channel values, found 5"
        );
        assert_eq!(Error::invalid("", "empty").to_string(), "empty");
    }
}
