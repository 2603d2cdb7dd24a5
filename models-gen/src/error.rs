//! The one error type of the generator: a message naming the offending element.

use std::fmt;

/// A rejected input, with a message that names the file, the element and (where known) the line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GenError {
    /// Human-readable description.
    pub message: String,
}

impl GenError {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

impl fmt::Display for GenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for GenError {}
