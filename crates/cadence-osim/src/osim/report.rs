//! What the reader did not turn into model parts, so that nothing is dropped silently.

use std::fmt;

/// One element the reader passed over or could only partly honour.
#[derive(Clone, Debug, PartialEq)]
pub struct Note {
    /// XML tag, e.g. `Thelen2003Muscle`.
    pub element: String,
    /// Its `name` attribute (empty if it has none).
    pub name: String,
    pub line: usize,
    pub note: String,
}

impl fmt::Display for Note {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} '{}' at line {}", self.element, self.name, self.line)?;
        if !self.note.is_empty() {
            write!(f, ": {}", self.note)?;
        }
        Ok(())
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Elements that change the dynamics but are not (fully) represented in the model, e.g. a
    /// locked or prescribed coordinate. With `ReadOptions::strict` the first one is an error.
    pub unsupported: Vec<Note>,
    /// Components this version does not read yet (forces, muscles, constraints, probes,
    /// controllers, markers, wrap objects, contact geometry): every one is listed.
    pub ignored: Vec<Note>,
    /// Things read in a way the user may want to check (a coordinate created because a
    /// transform axis names it but the joint does not list it, a socket found by name only).
    pub warnings: Vec<Note>,
}

impl Report {
    pub fn is_clean(&self) -> bool {
        self.unsupported.is_empty() && self.ignored.is_empty() && self.warnings.is_empty()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (label, notes) in [("unsupported", &self.unsupported), ("ignored", &self.ignored), ("warning", &self.warnings)] {
            for n in notes {
                writeln!(f, "{label}: {n}")?;
            }
        }
        Ok(())
    }
}
