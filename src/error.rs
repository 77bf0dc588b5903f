//! Errors the user can fix by changing what they asked for: printed as one line, exit code 2.

/// Bad input: a field out of range, an unknown key, a refused output path, ...
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InputError(String);

impl InputError {
    pub fn new(msg: impl Into<String>) -> Self {
        InputError(msg.into())
    }
}
