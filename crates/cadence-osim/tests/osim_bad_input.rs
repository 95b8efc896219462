//! Bad `.osim` input of issue 16: each case gets an error (or, for coincident path points, a
//! warning) that names the file, the line and what was found and expected.

mod common;

use cadence_osim::osim::Dialect;
use cadence_osim::{parse_osim, Error, OsimModel, ReadOptions};
use std::path::Path;

fn fixture(name: &str) -> String {
    std::fs::read_to_string(common::fixtures().join(name)).unwrap()
}

fn parse(text: &str, strict: bool) -> Result<OsimModel, Error> {
    parse_osim(text, Path::new("bad.osim"), &ReadOptions { strict, ..Default::default() })
}

/// Line of the first occurrence of `needle` in `text` (1-based).
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap_or_else(|| panic!("{needle} not in text"))].matches('\n').count() + 1
}

/// Line of the `n`th occurrence (1-based) of `needle`.
fn nth_line_of(text: &str, needle: &str, n: usize) -> usize {
    let (i, _) = text.match_indices(needle).nth(n - 1).unwrap_or_else(|| panic!("{needle} not {n} times in text"));
    text[..i].matches('\n').count() + 1
}

/// A model whose `<Model>` holds `levels` nested `<a>` elements, one per line (closed or not).
fn nested(levels: usize, closed: bool) -> String {
    let close = if closed { "</a>".repeat(levels) } else { String::new() };
    format!("<OpenSimDocument Version=\"40000\">\n<Model name=\"deep\">\n{}{close}\n</Model>\n</OpenSimDocument>\n", "<a>\n".repeat(levels))
}

#[test]
fn deeply_nested_or_unclosed_elements_are_refused_not_a_stack_overflow() {
    // OpenSimDocument and Model are levels 1 and 2: 254 <a> reach the limit of 256 and are read.
    let m = parse(&nested(254, true), false).unwrap();
    assert!(m.report.unsupported.iter().any(|n| n.element == "a"), "{}", m.report);
    // The 255th <a> (line 257) opens level 257.
    for closed in [true, false] {
        let text = nested(20_000, closed);
        let e = parse(&text, false).unwrap_err();
        assert_eq!(e.file, Path::new("bad.osim"));
        assert_eq!(e.line, Some(257), "{e}");
        assert_eq!(
            e.message,
            "elements nest deeper than 256 levels (<a> opens level 257); expected at most 256 (an element left unclosed?)"
        );
        assert!(e.to_string().starts_with("bad.osim:257: elements nest deeper than 256 levels"), "{e}");
    }
    // Just past the limit, unclosed.
    assert_eq!(parse(&nested(255, false), false).unwrap_err().line, Some(257));
    // Comments, CDATA and quoted '>' or '/>' do not confuse the count.
    let text = nested(254, true).replacen("<a>", "<a x=\"/>\" y='>'><!-- <c> <d> --><![CDATA[<e><f>]]><?pi <g> ?>", 1);
    parse(&text, false).unwrap();
    // Elements hidden in a DTD entity nest when the entity is expanded.
    let deep = format!("{}{}", "<a>".repeat(20_000), "</a>".repeat(20_000));
    let text = format!("<!DOCTYPE OpenSimDocument [\n<!ENTITY deep \"{deep}\">\n]>\n<OpenSimDocument Version=\"40000\">\n<Model name=\"m\">&deep;</Model>\n</OpenSimDocument>\n");
    let e = parse(&text, false).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.message.starts_with("elements nest deeper than 256 levels"), "{e}");
    let text = text.replace(&deep, &format!("{}{}", "<a>".repeat(30), "</a>".repeat(30)));
    let e = parse(&text, false).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.message.starts_with("a DTD entity value nests elements 30 deep"), "{e}");
}

#[test]
fn unsupported_versions_are_refused_up_front() {
    let text = fixture("joints4.osim");
    let root = "<OpenSimDocument Version=\"40000\">";
    let with = |v: &str| text.replacen(root, &format!("<OpenSimDocument Version=\"{v}\">"), 1);
    let e = parse(&with("990000"), false).unwrap_err();
    assert_eq!(e.line, Some(line_of(&text, root)));
    assert_eq!(e.element.as_deref(), Some("<OpenSimDocument>"));
    assert_eq!(
        e.message,
        "Version=\"990000\" is newer than OpenSim 4.x: supported are Version 10901 to 49999 \
         (2xxxx for OpenSim 2.x, 30000 for 3.x, 305xx for 4.0 prereleases, 40000 and up for 4.x)"
    );
    let e = parse(&with("10600"), false).unwrap_err();
    assert!(e.message.starts_with("Version=\"10600\" is older than OpenSim 1.9.1, which OpenSim 4.6 refuses too"), "{e}");
    // Versions OpenSim writes are read; 4.0 prereleases (305xx) with a JointSet have the 4.x layout.
    for (v, dialect) in [("40000", Dialect::V4), ("40500", Dialect::V4), ("40600", Dialect::V4), ("30516", Dialect::V4)] {
        let m = parse(&with(v), false).unwrap_or_else(|e| panic!("{v}: {e}"));
        assert_eq!((m.version.to_string().as_str(), m.dialect), (v, dialect));
    }
    let m = parse(&fixture("joints3.osim"), false).unwrap();
    assert_eq!((m.version, m.dialect), (30000, Dialect::V3));
}

#[test]
fn duplicate_names_are_refused_naming_both_lines() {
    let v4 = fixture("joints4.osim");
    let expect = |bad: &str, what: &str, name: &str, first: usize, second: usize, element: &str| {
        for strict in [false, true] {
            let e = parse(bad, strict).unwrap_err();
            assert_eq!(e.line, Some(second), "{e}");
            assert_eq!(e.element.as_deref(), Some(element), "{e}");
            assert_eq!(e.message, format!("{what} '{name}' is defined twice: at line {first} and again at line {second}; names must be unique"));
        }
    };
    // Joint: slider_c renamed pin_a.
    let bad = v4.replacen("<SliderJoint name=\"slider_c\">", "<SliderJoint name=\"pin_a\">", 1);
    expect(&bad, "joint", "pin_a", line_of(&bad, "<PinJoint name=\"pin_a\">"), line_of(&bad, "<SliderJoint name=\"pin_a\">"), "<SliderJoint name=\"pin_a\">");
    // Coordinate in two joints: c_x renamed a_q.
    let bad = v4.replacen("<Coordinate name=\"c_x\">", "<Coordinate name=\"a_q\">", 1);
    expect(&bad, "coordinate", "a_q", line_of(&bad, "<Coordinate name=\"a_q\">"), nth_line_of(&bad, "<Coordinate name=\"a_q\">", 2), "<Coordinate name=\"a_q\">");
    // Coordinate twice in one joint.
    let bad = v4.replacen("<Coordinate name=\"d_ty\">", "<Coordinate name=\"d_tx\">", 1);
    expect(&bad, "coordinate", "d_tx", line_of(&bad, "<Coordinate name=\"d_tx\">"), nth_line_of(&bad, "<Coordinate name=\"d_tx\">", 2), "<Coordinate name=\"d_tx\">");
    // Body.
    let bad = v4.replacen("<Body name=\"K\">", "<Body name=\"J\">", 1);
    expect(&bad, "body", "J", line_of(&bad, "<Body name=\"J\">"), nth_line_of(&bad, "<Body name=\"J\">", 2), "<Body name=\"J\">");
    // 3.x: joints held by bodies.
    let v3 = fixture("joints3.osim");
    let bad = v3.replacen("<UniversalJoint name=\"ankle\">", "<UniversalJoint name=\"hip\">", 1);
    expect(&bad, "joint", "hip", line_of(&bad, "<PinJoint name=\"hip\">"), line_of(&bad, "<UniversalJoint name=\"hip\">"), "<UniversalJoint name=\"hip\">");
    // Muscles and other forces share one namespace.
    let w = fixture("wraps4.osim");
    let bad = w.replacen("<DeGrooteFregly2016Muscle name=\"m_cylq\">", "<DeGrooteFregly2016Muscle name=\"m_cyl\">", 1);
    let tag = "<DeGrooteFregly2016Muscle name=\"m_cyl\">";
    expect(&bad, "force", "m_cyl", line_of(&bad, tag), nth_line_of(&bad, tag, 2), tag);
}

#[test]
fn coincident_consecutive_path_points_are_a_warning() {
    let w = fixture("wraps4.osim");
    // m_cyl gets a third point at the place of its first, right after it.
    let first = "<PathPoint name=\"o\">\n\t\t\t\t\t\t\t\t\t<socket_parent_frame>/bodyset/upper</socket_parent_frame>\n\t\t\t\t\t\t\t\t\t<location>0.045 -0.12 0.01</location>\n\t\t\t\t\t\t\t\t</PathPoint>\n";
    assert!(w.contains(first));
    let twin = first.replace("name=\"o\"", "name=\"o_twin\"").replace("0.045 -0.12 0.01", "0.045 -0.120 0.010");
    let bad = w.replacen(first, &format!("{first}\t\t\t\t\t\t\t\t{twin}"), 1);
    for strict in [false, true] {
        let m = parse(&bad, strict).unwrap();
        let notes: Vec<_> = m.report.warnings.iter().filter(|n| n.note.contains("coincide")).collect();
        assert_eq!(notes.len(), 1, "{}", m.report);
        let n = notes[0];
        assert_eq!((n.element.as_str(), n.name.as_str()), ("DeGrooteFregly2016Muscle", "m_cyl"));
        let (a, b) = (line_of(&bad, "<PathPoint name=\"o\">"), line_of(&bad, "<PathPoint name=\"o_twin\">"));
        assert_eq!(n.line, b);
        assert_eq!(
            n.to_string(),
            format!(
                "DeGrooteFregly2016Muscle 'm_cyl' at line {b}: path points 'o' (line {a}) and 'o_twin' (line {b}) coincide \
                 (at [0.045, -0.12, 0.01] on body 'upper'): the segment between them has zero length and no direction, \
                 so path forces and muscle forces are not usable; move or remove one of them"
            )
        );
    }
    // The unchanged model has no such warning.
    assert!(!parse(&w, false).unwrap().report.warnings.iter().any(|n| n.note.contains("coincide")));
}
