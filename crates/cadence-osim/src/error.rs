//! One error type for every reader and writer in this crate: it names the file, and where known
//! the line and the element, so a user can go straight to the problem.

use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub file: PathBuf,
    /// 1-based line number, when the problem is at a place in the file.
    pub line: Option<usize>,
    /// The element (XML tag and name) or column the problem concerns.
    pub element: Option<String>,
    pub message: String,
}

impl Error {
    pub fn new(file: &Path, line: Option<usize>, element: Option<String>, message: impl Into<String>) -> Self {
        Error { file: file.to_path_buf(), line, element, message: message.into() }
    }
    /// An error about the file as a whole (cannot open, cannot write).
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        Self::new(file, None, None, message)
    }
    pub fn at_line(file: &Path, line: usize, message: impl Into<String>) -> Self {
        Self::new(file, Some(line), None, message)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(e) = &self.element {
            write!(f, ": {e}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
