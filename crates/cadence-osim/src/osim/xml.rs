//! XML access with errors that name the file, the element and its line.

use crate::error::Error;
use roxmltree::Node;
use std::collections::HashMap;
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
        self.line_at(node.range().start)
    }

    /// 1-based line of a byte offset in the text.
    pub fn line_at(&self, pos: usize) -> usize {
        self.line_starts.partition_point(|&s| s <= pos)
    }

    /// The element's tag as written in the file (see [`escape_colons`]).
    pub fn tag(node: N) -> String {
        restore_colons(node.tag_name().name())
    }

    /// `<Tag name="x">`, or `<tag>` for unnamed elements: how a node is named in messages.
    pub fn describe(node: N) -> String {
        match node.attribute("name") {
            Some(n) => format!("<{} name=\"{}\">", Self::tag(node), n),
            None => format!("<{}>", Self::tag(node)),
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

    /// A child property element that holds a value: `None` if it is absent or empty
    /// (`<x></x>`, `<x/>`, only white space), which OpenSim reads as unset, keeping the default.
    pub fn property<'b, 'i>(node: N<'b, 'i>, tag: &str) -> Option<N<'b, 'i>> {
        Self::child(node, tag).filter(|c| !is_empty(*c))
    }

    /// An error if property `tag` is present but empty: for the few properties that OpenSim's
    /// upgrade of a pre-4.0 file reads as numbers itself (body inertias, joint placements),
    /// where an empty one makes OpenSim 4.6 fail to load the file instead of keeping a default.
    pub fn not_empty_in_upgrade(&self, node: N, tag: &str) -> Result<(), Error> {
        match Self::child(node, tag) {
            Some(c) if is_empty(c) => Err(self.err_in(
                node,
                c,
                format!("<{tag}> is empty; expected numbers (OpenSim 4.6's upgrade of a pre-4.0 file reads it as numbers and refuses it too)"),
            )),
            _ => Ok(()),
        }
    }

    /// Text of a child property, trimmed; `None` if the child is absent or empty.
    pub fn text<'b>(node: N<'b, '_>, tag: &str) -> Option<&'b str> {
        Self::property(node, tag).map(|c| c.text().unwrap_or("").trim())
    }

    pub fn required<'b, 'i>(&self, node: N<'b, 'i>, tag: &str) -> Result<N<'b, 'i>, Error> {
        Self::child(node, tag).ok_or_else(|| self.err(node, format!("missing <{tag}>")))
    }

    /// Whitespace-separated finite numbers of a child property; `None` if absent or empty.
    pub fn numbers(&self, node: N, tag: &str) -> Result<Option<Vec<f64>>, Error> {
        let Some(c) = Self::property(node, tag) else { return Ok(None) };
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

    /// A property of exactly `N` numbers, or `default` when absent or empty.
    pub fn fixed<const K: usize>(&self, node: N, tag: &str, default: Option<[f64; K]>) -> Result<[f64; K], Error> {
        match self.numbers(node, tag)? {
            Some(v) => v.try_into().map_err(|v: Vec<f64>| {
                let c = Self::child(node, tag).expect("numbers() found it");
                self.err_in(node, c, format!("expected {K} numbers, found {}", v.len()))
            }),
            None => default.ok_or_else(|| match Self::child(node, tag) {
                Some(c) => self.err_in(node, c, format!("<{tag}> is empty; expected {K} number(s) (it has no default)")),
                None => self.err(node, format!("missing <{tag}>")),
            }),
        }
    }

    pub fn scalar(&self, node: N, tag: &str, default: Option<f64>) -> Result<f64, Error> {
        Ok(self.fixed::<1>(node, tag, default.map(|d| [d]))?[0])
    }

    pub fn boolean(&self, node: N, tag: &str, default: bool) -> Result<bool, Error> {
        match Self::property(node, tag) {
            None => Ok(default),
            Some(c) => match c.text().unwrap_or("").trim().to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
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

/// The names used so far in one namespace of the model (bodies, joints, coordinates, forces),
/// with the line of each one's definition, so that a second definition is refused naming both.
pub struct Names {
    what: &'static str,
    seen: HashMap<String, usize>,
}

impl Names {
    pub fn new(what: &'static str) -> Self {
        Names { what, seen: HashMap::new() }
    }

    /// Record `name`, defined by `node`; an error at `node` if it was defined before.
    pub fn claim(&mut self, x: &Xml, node: N, name: &str) -> Result<(), Error> {
        let line = x.line(node);
        match self.seen.insert(name.to_string(), line) {
            None => Ok(()),
            Some(first) => {
                self.seen.insert(name.to_string(), first);
                Err(x.err(node, format!("{} '{name}' is defined twice: at line {first} and again at line {line}; names must be unique", self.what)))
            }
        }
    }
}

/// Deepest element nesting accepted. roxmltree parses nested elements recursively, so a file
/// nested thousands of levels deep (or one that opens elements and never closes them) would
/// overflow the stack; OpenSim's own files nest fewer than 20 levels.
pub const MAX_DEPTH: usize = 256;

/// Where `text` nests elements deeper than [`MAX_DEPTH`]: the byte offset of the offending start
/// tag (or entity declaration) and the message. Run before roxmltree, which checks the rest.
///
/// Comments, CDATA, processing instructions and quoted attribute values are skipped. Elements in
/// DTD entity values count too: roxmltree expands references up to 10 deep, so the document's
/// depth plus 11 times the deepest entity value must stay within the limit.
pub fn check_depth(text: &str) -> Result<(), (usize, String)> {
    let b = text.as_bytes();
    let (deepest, entity) = scan_depth(b, true)?;
    if let Some((pos, d)) = entity {
        if deepest + 11 * d > MAX_DEPTH {
            return Err((
                pos,
                format!(
                    "a DTD entity value nests elements {d} deep; expanded (references nest up to 10 deep) inside the document's \
                     {deepest} levels, that could exceed the {MAX_DEPTH} levels accepted"
                ),
            ));
        }
    }
    Ok(())
}

/// The next `<` at or after `i` that opens a tag or a declaration (`<!DOCTYPE`, `<!ENTITY`),
/// past comments, CDATA sections and processing instructions.
fn next_tag(b: &[u8], mut i: usize) -> Option<usize> {
    loop {
        let s = b.get(i..)?.iter().position(|&c| c == b'<')? + i;
        match skip_markup(b, s) {
            Some(end) => i = end,
            None => return Some(s),
        }
    }
}

/// Where a comment, CDATA section or processing instruction that starts at `s` ends (just past
/// it, or the end of `b` if it is not closed); `None` if none starts there.
fn skip_markup(b: &[u8], s: usize) -> Option<usize> {
    let rest = &b[s..];
    let (open, close): (&[u8], &[u8]) = if rest.starts_with(b"<!--") {
        (b"<!--", b"-->")
    } else if rest.starts_with(b"<![CDATA[") {
        (b"<![CDATA[", b"]]>")
    } else if rest.starts_with(b"<?") {
        (b"<?", b"?>")
    } else {
        return None;
    };
    let from = s + open.len();
    let found = b.get(from..).and_then(|r| r.windows(close.len()).position(|w| w == close));
    Some(found.map_or(b.len(), |e| from + e + close.len()))
}

/// The deepest element nesting in `b` and, when `doctype` is allowed, the position and depth of
/// the deepest entity value; an error once a start tag goes past [`MAX_DEPTH`].
fn scan_depth(b: &[u8], doctype: bool) -> Result<(usize, Option<(usize, usize)>), (usize, String)> {
    let (mut depth, mut deepest) = (0usize, 0usize);
    let mut entity: Option<(usize, usize)> = None;
    let mut i = 0;
    while let Some(s) = next_tag(b, i) {
        let rest = &b[s..];
        if rest.starts_with(b"<!") {
            // DOCTYPE (and, inside entity values, anything else starting with `<!`): up to the
            // '>' outside quotes and the internal subset's brackets.
            let (mut k, mut brackets) = (s + 2, 0usize);
            while k < b.len() {
                match b[k] {
                    q @ (b'"' | b'\'') => {
                        let end = b[k + 1..].iter().position(|&c| c == q).map_or(b.len(), |e| k + 1 + e);
                        if doctype {
                            let (d, _) = scan_depth(&b[k + 1..end], false).map_err(|(p, m)| (k + 1 + p, m))?;
                            if d > entity.map_or(0, |(_, e)| e) {
                                entity = Some((k, d));
                            }
                        }
                        k = end;
                    }
                    b'[' => brackets += 1,
                    b']' => brackets = brackets.saturating_sub(1),
                    b'>' if brackets == 0 => break,
                    _ => {}
                }
                k += 1;
            }
            i = k + 1;
        } else {
            // A start or end tag: up to the '>' outside quoted attribute values.
            let mut k = s + 1;
            while k < b.len() && b[k] != b'>' {
                if let q @ (b'"' | b'\'') = b[k] {
                    k = b[k + 1..].iter().position(|&c| c == q).map_or(b.len(), |e| k + 1 + e);
                }
                k += 1;
            }
            if rest.get(1) == Some(&b'/') {
                depth = depth.saturating_sub(1);
            } else if !(k < b.len() && b[k - 1] == b'/') {
                depth += 1;
                deepest = deepest.max(depth);
                if depth > MAX_DEPTH {
                    let name_len = rest[1..].iter().position(|c| c.is_ascii_whitespace() || matches!(c, b'>' | b'/')).unwrap_or(rest.len() - 1);
                    let name = String::from_utf8_lossy(&rest[1..1 + name_len]);
                    return Err((
                        s,
                        format!("elements nest deeper than {MAX_DEPTH} levels (<{name}> opens level {depth}); expected at most {MAX_DEPTH} (an element left unclosed?)"),
                    ));
                }
            }
            i = k + 1;
        }
    }
    Ok((deepest, entity))
}

/// An element with no child elements and only white space as text: an unset property.
fn is_empty(node: N) -> bool {
    !node.children().any(|c| c.is_element() || (c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty())))
}

/// Element names with colons, such as OpenSim's `<HuntCrossleyForce::ContactParametersSet>`:
/// OpenSim's XML reader takes them as plain names, but an XML namespace reader takes the part
/// before a colon for a namespace prefix and refuses the name. Every colon inside an element's
/// name (start and end tags; not attribute values, text, comments, CDATA) becomes a `.`, a name
/// character that OpenSim's names never contain, so the text keeps its length and every byte
/// offset and line; [`restore_colons`] gives the name back for messages. `None` if there is none.
pub fn escape_colons(text: &str) -> Option<String> {
    let b = text.as_bytes();
    let mut out: Option<Vec<u8>> = None;
    let mut i = 0;
    while let Some(s) = next_tag(b, i) {
        let rest = &b[s..];
        if rest.starts_with(b"<!") {
            // A DOCTYPE: its entity values are left as they are.
            i = s + 2;
        } else {
            let start = s + 1 + usize::from(rest.get(1) == Some(&b'/'));
            let end = b[start..].iter().position(|c| c.is_ascii_whitespace() || matches!(c, b'>' | b'/' | b'<')).map_or(b.len(), |e| start + e);
            for k in start..end {
                if b[k] == b':' {
                    out.get_or_insert_with(|| b.to_vec())[k] = b'.';
                }
            }
            i = end;
        }
    }
    // Only ASCII ':' bytes were replaced by ASCII '.', so the text is still UTF-8.
    out.map(|v| String::from_utf8(v).expect("ASCII for ASCII keeps UTF-8"))
}

/// An element name as the file wrote it (see [`escape_colons`]).
pub fn restore_colons(name: &str) -> String {
    name.replace('.', ":")
}

/// Objects of an OpenSim `Set` element (`<XSet><objects>...</objects></XSet>`).
pub fn set_objects<'b, 'i>(set: N<'b, 'i>) -> impl Iterator<Item = N<'b, 'i>> {
    Xml::child(set, "objects").into_iter().flat_map(Xml::elements)
}
