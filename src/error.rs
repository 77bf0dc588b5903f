//! Errors the user can fix by changing what they asked for: printed as one line, exit code 2.

/// Bad input: a field out of range, an unknown key, a refused output path, ...
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct InputError {
    message: String,
    /// Lines to show under the message: a program's line and a caret under the place.
    excerpt: Option<String>,
}

impl InputError {
    pub fn new(msg: impl Into<String>) -> Self {
        InputError { message: msg.into(), excerpt: None }
    }

    /// The error with lines of the user's text shown under its one line.
    pub fn with_excerpt(self, excerpt: String) -> Self {
        InputError { excerpt: Some(excerpt), ..self }
    }

    pub fn excerpt(&self) -> Option<&str> {
        self.excerpt.as_deref()
    }
}
