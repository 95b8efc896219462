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
    /// prescribed coordinate. With `ReadOptions::strict` they are an error that lists them all.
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

    /// The unsupported entries grouped by element type (in order of first appearance), each
    /// group with its count and every entry's line, name and note: "N unsupported items of K
    /// element types:" then one line per group and one per entry.
    pub fn unsupported_by_element(&self) -> String {
        let mut groups: Vec<(&str, Vec<&Note>)> = vec![];
        for n in &self.unsupported {
            match groups.iter_mut().find(|(e, _)| *e == n.element) {
                Some((_, list)) => list.push(n),
                None => groups.push((&n.element, vec![n])),
            }
        }
        let total = self.unsupported.len();
        let mut out = format!(
            "{total} unsupported item{} of {} element type{}:",
            if total == 1 { "" } else { "s" },
            groups.len(),
            if groups.len() == 1 { "" } else { "s" }
        );
        for (element, list) in &groups {
            out.push_str(&format!("\n  {element} ({}):", list.len()));
            for n in list {
                let name = if n.name.is_empty() { String::new() } else { format!(" '{}'", n.name) };
                out.push_str(&format!("\n    line {}{name}: {}", n.line, n.note));
            }
        }
        out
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
