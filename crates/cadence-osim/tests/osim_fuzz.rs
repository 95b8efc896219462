//! Mutated force, path, wrap-object, constraint and probe sections never make the reader (or
//! the model it builds) panic; every reader error names the file and a line.

mod common;

use cadence_osim::{parse_osim, ReadOptions};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Byte ranges of the sections the mutations target.
fn sections(text: &str) -> Vec<(usize, usize)> {
    let mut out = vec![];
    for (open, close) in [
        ("<ForceSet", "</ForceSet>"),
        ("<ConstraintSet", "</ConstraintSet>"),
        ("<ProbeSet", "</ProbeSet>"),
        ("<WrapObjectSet", "</WrapObjectSet>"),
        ("<SpatialTransform", "</SpatialTransform>"),
        ("<CoordinateSet", "</CoordinateSet>"),
    ] {
        let mut from = 0;
        while let Some(a) = text[from..].find(open).map(|i| i + from) {
            let Some(b) = text[a..].find(close).map(|i| i + a + close.len()) else { break };
            out.push((a, b));
            from = b;
        }
    }
    out
}

const VALUES: [&str; 16] = ["NaN", "inf", "-1", "1e400", "abc", "", "0", "-0.5", "3 4", "1e300", "-1e-300", "2", "q^q^q", "exp(qdot*1e3)", "(q", "min(q)"];
const NAMES: [&str; 4] = ["nowhere", "/bodyset/nowhere", "/jointset/j/nothing", ""];
const TAGS: [(&str, &str); 10] = [
    ("PathPoint", "PathPointX"),
    ("WrapCylinder", "WrapTorus"),
    ("WrapEllipsoid", "WrapSphere"),
    ("MovingPathPoint", "ConditionalPathPoint"),
    ("Millard2012EquilibriumMuscle", "RigidTendonMuscle"),
    ("Thelen2003Muscle", "DeGrooteFregly2016Muscle"),
    ("PointToPointSpring", "PrescribedForce"),
    ("CoordinateCouplerConstraint", "WeldConstraint"),
    ("PathWrap", "PathWrapX"),
    ("SimmSpline", "Constant"),
];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let secs = sections(text);
    if secs.is_empty() {
        return text.to_string();
    }
    let (a, b) = secs[rng.below(secs.len())];
    let mut s = text.to_string();
    let mut pos = a + rng.below(b - a);
    while !s.is_char_boundary(pos) {
        pos -= 1;
    }
    match rng.below(11) {
        7 => {
            // Empty an element: `<x>v</x>` to `<x></x>` or `<x/>`.
            if let Some(gt) = s[pos..b].find('>').map(|i| i + pos + 1) {
                if let Some(lt) = s[gt..].find("</").map(|i| i + gt) {
                    if !s[gt..lt].contains('<') {
                        let open_start = s[..gt].rfind('<').unwrap_or(gt);
                        let tag: String = s[open_start + 1..gt - 1].split_whitespace().next().unwrap_or("").to_string();
                        let close_end = s[lt..].find('>').map_or(lt, |i| lt + i + 1);
                        if rng.below(2) == 0 || tag.is_empty() || tag.starts_with('/') {
                            s.replace_range(gt..lt, "");
                        } else {
                            s.replace_range(open_start..close_end, &format!("<{tag}/>"));
                        }
                    }
                }
            }
        }
        8 => {
            // Colons in an element name, in one tag or both.
            if let Some(i) = s[pos..b].find('<').map(|i| i + pos + 1) {
                if s[i..].starts_with(|c: char| c.is_ascii_alphabetic()) {
                    s.insert_str(i + 1, ["::", ":", "::x::"][rng.below(3)]);
                }
            }
        }
        9 => {
            // Another file version (pre-3.0 reading, the 4.x layout check, refusals).
            if let Some(i) = s.find("Version=\"").map(|i| i + 9) {
                if let Some(j) = s[i..].find('"').map(|j| j + i) {
                    s.replace_range(i..j, ["10600", "10901", "20001", "20301", "20303", "29999", "30000", "30505", "40000", "abc", ""][rng.below(11)]);
                }
            }
        }
        10 => {
            // A transform axis function of slope -1, 1, 2 or 0.
            if let Some(i) = s[pos..b].find("<coefficients>").map(|i| i + pos + 14) {
                if let Some(j) = s[i..].find('<').map(|j| j + i) {
                    s.replace_range(i..j, [" -1 0", " 1 0.2", " 2 0", " 0 0", " -1", ""][rng.below(6)]);
                }
            }
        }
        0 => {
            // Replace the number (or word) at or after pos inside an element's text.
            if let Some(gt) = s[pos..b].find('>').map(|i| i + pos + 1) {
                if let Some(lt) = s[gt..].find('<').map(|i| i + gt) {
                    if lt > gt && !s[gt..lt].contains('\n') {
                        s.replace_range(gt..lt, VALUES[rng.below(VALUES.len())]);
                    }
                }
            }
        }
        1 => {
            // Delete a line.
            let start = s[..pos].rfind('\n').map_or(0, |i| i + 1);
            let end = s[pos..].find('\n').map_or(s.len(), |i| i + pos + 1);
            s.replace_range(start..end, "");
        }
        2 => {
            // Duplicate a line.
            let start = s[..pos].rfind('\n').map_or(0, |i| i + 1);
            let end = s[pos..].find('\n').map_or(s.len(), |i| i + pos + 1);
            let line = s[start..end].to_string();
            s.insert_str(start, &line);
        }
        3 => {
            // Point a reference somewhere else.
            for tag in ["<body>", "<socket_parent_frame>", "<wrap_object>", "<coordinate>", "<socket_x_coordinate>", "<body1>", "<socket_body2>", "<dependent_coordinate_name>"] {
                if let Some(i) = s[pos..b].find(tag).map(|i| i + pos + tag.len()) {
                    if let Some(j) = s[i..].find('<').map(|j| j + i) {
                        s.replace_range(i..j, NAMES[rng.below(NAMES.len())]);
                    }
                    break;
                }
            }
        }
        4 => {
            // Change an element's type.
            let (from, to) = TAGS[rng.below(TAGS.len())];
            if let Some(i) = s[pos..b].find(&format!("<{from}")).map(|i| i + pos) {
                s.replace_range(i + 1..i + 1 + from.len(), to);
                if let Some(j) = s[i..].find(&format!("</{from}>")).map(|j| j + i) {
                    s.replace_range(j + 2..j + 2 + from.len(), to);
                }
            }
        }
        5 => s.truncate(pos),
        _ => {
            // Swap two numbers' signs in the line at pos.
            let start = s[..pos].rfind('\n').map_or(0, |i| i + 1);
            let end = s[pos..].find('\n').map_or(s.len(), |i| i + pos);
            let line = s[start..end].replace(" 0.", " -0.").replace(">0.", ">-0.");
            s.replace_range(start..end, &line);
        }
    }
    s
}

fn fuzz(name: &str, text: &str, cases: usize, seed: u64) {
    let mut rng = Rng(seed);
    let file = Path::new(name);
    let (mut ok, mut err) = (0, 0);
    for case in 0..cases {
        let mut t = text.to_string();
        for _ in 0..1 + rng.below(3) {
            t = mutate(&t, &mut rng);
        }
        let result = catch_unwind(AssertUnwindSafe(|| {
            let r = parse_osim(&t, file, &ReadOptions::default());
            if let Ok(m) = &r {
                // The model built from it, and its paths at the default pose, must not panic either.
                if let Ok(model) = m.to_model() {
                    let mb = &model.multibody;
                    let q: Vec<f64> = mb.coordinates.iter().map(|c| c.default_value).collect();
                    let zero = vec![0.0; mb.nq()];
                    let kin = mb.kinematics(&q, &zero, &zero);
                    for mu in &model.muscles {
                        let _ = mu.path.length(mb, &kin, &q);
                        let _ = mu.path.moment_arms(mb, &kin, &q);
                    }
                    for f in &model.forces {
                        let _ = f.apply(mb, &kin, &q, &zero, 0.5, 0.3);
                    }
                }
            }
            r.map(|_| ())
        }));
        match result {
            Err(_) => panic!("{name} case {case}: the reader panicked"),
            Ok(Ok(())) => ok += 1,
            Ok(Err(e)) => {
                assert_eq!(e.file, file, "{name} case {case}: {e}");
                assert!(e.line.is_some(), "{name} case {case}: no line in '{e}'");
                if err < 4 {
                    println!("  e.g. {e}");
                }
                err += 1;
            }
        }
    }
    println!("{name}: {cases} mutated files, {ok} read, {err} rejected with a located error");
    assert!(ok > 0 && err > 0);
}

#[test]
fn mutated_force_sections_never_panic() {
    let wraps4 = std::fs::read_to_string(common::fixtures().join("wraps4.osim")).unwrap();
    fuzz("wraps4.osim", &wraps4, 400, 1);
    // A 2.x file with '::' names, empty elements, slope -1 axes, a locked coordinate.
    let upgrade = std::fs::read_to_string(common::fixtures().join("upgrade2x.osim")).unwrap();
    fuzz("upgrade2x.osim", &upgrade, 600, 5);
    // Contact, path and expression forces.
    let forces = std::fs::read_to_string(common::fixtures().join("forces4.osim")).unwrap();
    fuzz("forces4.osim", &forces, 300, 6);
    // Several contact parameter sets; welds, couplers and points on lines; a prescribed
    // controller; Schutte 1993 muscles.
    for (name, seed) in [("contact4.osim", 7), ("constraints4.osim", 8), ("controller4.osim", 9), ("schutte4.osim", 10)] {
        let text = std::fs::read_to_string(common::fixtures().join(name)).unwrap();
        fuzz(name, &text, 200, seed);
    }
    let Some(d) = common::shared_data() else { return };
    for (rel, seed) in [("park2020/Pedaling_Model.osim", 2), ("opensim-models/arm26.osim", 3), ("opensim-models/leg6dof9musc.osim", 4)] {
        let text = std::fs::read_to_string(d.join(rel)).unwrap();
        fuzz(rel, &text, 150, seed);
    }
}
