//! XML access with errors that name the file, the element and its line.

use crate::error::Error;
use roxmltree::Node;
use std::path::Path;

pub type N<'a, 'i> = Node<'a, 'i>;

/// The document being read, with what is needed to place a node in the file.
pub struct Xml<'a> {
    pub path: &'a Path,
    line_starts: Vec<usize>,
}

impl<'a> Xml<'a> {
    pub fn new(path: &'a Path, text: &str) -> Self {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Xml { path, line_starts }
    }

    /// 1-based line of the node's start tag.
    pub fn line(&self, node: N) -> usize {
        let pos = node.range().start;
        self.line_starts.partition_point(|&s| s <= pos)
    }

    /// `<Tag name="x">`, or `<tag>` for unnamed elements: how a node is named in messages.
    pub fn describe(node: N) -> String {
        match node.attribute("name") {
            Some(n) => format!("<{} name=\"{}\">", node.tag_name().name(), n),
            None => format!("<{}>", node.tag_name().name()),
        }
    }

    pub fn err(&self, node: N, message: impl Into<String>) -> Error {
        Error::new(self.path, Some(self.line(node)), Some(Self::describe(node)), message)
    }

    /// An error about `child` (a property element) that also names the object that owns it.
    pub fn err_in(&self, owner: N, child: N, message: impl Into<String>) -> Error {
        let element = format!("{} {}", Self::describe(owner), Self::describe(child));
        Error::new(self.path, Some(self.line(child)), Some(element), message)
    }

    /// First child element with this tag.
    pub fn child<'b, 'i>(node: N<'b, 'i>, tag: &str) -> Option<N<'b, 'i>> {
        node.children().find(|c| c.is_element() && c.tag_name().name() == tag)
    }

    pub fn elements<'b, 'i>(node: N<'b, 'i>) -> impl Iterator<Item = N<'b, 'i>> {
        node.children().filter(|c| c.is_element())
    }

    /// Text of a child property, trimmed; `None` if the child is absent.
    pub fn text<'b>(node: N<'b, '_>, tag: &str) -> Option<&'b str> {
        Self::child(node, tag).map(|c| c.text().unwrap_or("").trim())
    }

    pub fn required<'b, 'i>(&self, node: N<'b, 'i>, tag: &str) -> Result<N<'b, 'i>, Error> {
        Self::child(node, tag).ok_or_else(|| self.err(node, format!("missing <{tag}>")))
    }

    /// Whitespace-separated finite numbers of a child property.
    pub fn numbers(&self, node: N, tag: &str) -> Result<Option<Vec<f64>>, Error> {
        let Some(c) = Self::child(node, tag) else { return Ok(None) };
        let text = c.text().unwrap_or("");
        let mut out = vec![];
        for tok in text.split_whitespace() {
            match tok.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push(v),
                Ok(v) => return Err(self.err_in(node, c, format!("value {v} is not finite"))),
                Err(_) => return Err(self.err_in(node, c, format!("expected numbers, found '{tok}'"))),
            }
        }
        Ok(Some(out))
    }

    /// A property of exactly `N` numbers, or `default` when absent.
    pub fn fixed<const K: usize>(&self, node: N, tag: &str, default: Option<[f64; K]>) -> Result<[f64; K], Error> {
        match self.numbers(node, tag)? {
            Some(v) => v.try_into().map_err(|v: Vec<f64>| {
                let c = Self::child(node, tag).expect("numbers() found it");
                self.err_in(node, c, format!("expected {K} numbers, found {}", v.len()))
            }),
            None => default.ok_or_else(|| self.err(node, format!("missing <{tag}>"))),
        }
    }

    pub fn scalar(&self, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
        Ok(self.fixed::<1>(node, tag, default.map(|d| [d]))?[0])
    }

    pub fn boolean(&self, node: N, tag: &str, default: bool) -> Result<bool, Error> {
        match Self::child(node, tag) {
            None => Ok(default),
            Some(c) => match c.text().unwrap_or("").trim().to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                "" => Ok(default),
                other => Err(self.err_in(node, c, format!("expected true or false, found '{other}'"))),
            },
        }
    }

    /// The `name` attribute, required for objects that are referred to by name.
    pub fn name<'b>(&self, node: N<'b, '_>) -> Result<&'b str, Error> {
        match node.attribute("name") {
            Some(n) if !n.trim().is_empty() => Ok(n),
            _ => Err(self.err(node, "missing name attribute")),
        }
    }
}

/// Objects of an OpenSim `Set` element (`<XSet><objects>...</objects></XSet>`).
pub fn set_objects<'b, 'i>(set: N<'b, 'i>) -> impl Iterator<Item = N<'b, 'i>> {
    Xml::child(set, "objects").into_iter().flat_map(Xml::elements)
}
