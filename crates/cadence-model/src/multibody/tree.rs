//! The tree of rigid bodies and joints: bodies, joints as chains of elementary axes,
//! coordinates, and building the tree ([`Multibody::add_body`]) and walking it.

use crate::function::Function1;
use crate::spatial::Transform;

/// Index of the ground body.
pub const GROUND: usize = 0;

#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the body frame: xx, yy, zz, xy, xz, yz.
    pub inertia: [f64; 6],
}

impl Body {
    pub fn new(name: &str, mass: f64, com: [f64; 3], inertia: [f64; 6]) -> Self {
        Body { name: name.to_string(), mass, com, inertia }
    }
    pub(super) fn inertia_matrix(&self) -> [[f64; 3]; 3] {
        let i = self.inertia;
        [[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]]
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    Rotation,
    Translation,
}

/// One elementary motion of a joint: rotation about, or translation along, a unit axis given in
/// the frame reached by the axes before it. Its amount is `function(q[coordinate])`.
#[derive(Clone, Debug)]
pub struct JointAxis {
    pub motion: Motion,
    pub axis: [f64; 3],
    /// Global coordinate index driving this axis; `None` for a constant offset.
    pub coordinate: Option<usize>,
    pub function: Function1,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Pin,
    Slider,
    Planar,
    Weld,
    Free,
    Ball,
    Universal,
    Custom,
}

#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    /// Joint frame on the parent, in parent-body coordinates.
    pub parent_offset: Transform<f64>,
    /// Joint frame on the child, in child-body coordinates.
    pub child_offset: Transform<f64>,
    pub axes: Vec<JointAxis>,
    /// The child body frame seen from the joint frame (`child_offset` inverted; set by
    /// [`Multibody::add_body`]).
    pub child_in_frame: Transform<f64>,
}

#[derive(Clone, Debug)]
pub struct Coordinate {
    pub name: String,
    pub motion: Motion,
    pub range: [f64; 2],
    pub default_value: f64,
    pub default_speed: f64,
    pub locked: bool,
    pub clamped: bool,
    pub joint: usize,
}

/// Error building a multibody tree.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeError(pub String);

impl std::fmt::Display for TreeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for TreeError {}

#[derive(Clone, Debug)]
pub struct Multibody {
    pub bodies: Vec<Body>,
    /// Joints in topological order (a parent's joint before its children's).
    pub joints: Vec<Joint>,
    pub coordinates: Vec<Coordinate>,
    pub gravity: [f64; 3],
    /// For each body, the joint whose child it is (`None` for ground).
    pub body_joint: Vec<Option<usize>>,
    pub(super) axis_start: Vec<usize>,
}

impl Multibody {
    /// A tree holding only ground.
    pub fn new(gravity: [f64; 3]) -> Self {
        Multibody {
            bodies: vec![Body::new("ground", 0.0, [0.0; 3], [0.0; 6])],
            joints: vec![],
            coordinates: vec![],
            gravity,
            body_joint: vec![None],
            axis_start: vec![0],
        }
    }

    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }

    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinates.iter().position(|c| c.name == name)
    }

    /// Add a body and the joint that connects it to an existing parent. `coords` are the new
    /// coordinates this joint introduces; its axes refer to them by global index (they get the
    /// indices `nq()..nq()+coords.len()` in order) or to earlier coordinates.
    pub fn add_body(
        &mut self,
        body: Body,
        mut joint: Joint,
        coords: Vec<Coordinate>,
    ) -> Result<usize, TreeError> {
        if joint.parent >= self.bodies.len() {
            return Err(TreeError(format!(
                "joint '{}': parent body index {} does not exist (only {} bodies so far)",
                joint.name,
                joint.parent,
                self.bodies.len()
            )));
        }
        if self.body_index(&body.name).is_some() {
            return Err(TreeError(format!("body '{}' is defined twice", body.name)));
        }
        for v in [body.mass].iter().chain(body.com.iter()).chain(body.inertia.iter()) {
            if !v.is_finite() {
                return Err(TreeError(format!("body '{}': mass properties must be finite, found {v}", body.name)));
            }
        }
        if body.mass < 0.0 {
            return Err(TreeError(format!("body '{}': mass must be >= 0, found {}", body.name, body.mass)));
        }
        let child = self.bodies.len();
        let jidx = self.joints.len();
        joint.child = child;
        joint.child_in_frame = joint.child_offset.inverse();
        let first_new = self.coordinates.len();
        for ax in &joint.axes {
            let n = ax.axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(n > 1e-12) || !n.is_finite() {
                return Err(TreeError(format!("joint '{}': axis {:?} has no direction", joint.name, ax.axis)));
            }
            if let Some(c) = ax.coordinate {
                if c >= first_new + coords.len() {
                    return Err(TreeError(format!(
                        "joint '{}': axis refers to coordinate index {c}, but only {} exist",
                        joint.name,
                        first_new + coords.len()
                    )));
                }
            }
        }
        for ax in &mut joint.axes {
            let n = ax.axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            ax.axis = [ax.axis[0] / n, ax.axis[1] / n, ax.axis[2] / n];
        }
        for mut c in coords {
            if self.coordinate_index(&c.name).is_some() {
                return Err(TreeError(format!("coordinate '{}' is defined twice", c.name)));
            }
            c.joint = jidx;
            self.coordinates.push(c);
        }
        self.bodies.push(body);
        self.body_joint.push(Some(jidx));
        let start = *self.axis_start.last().unwrap();
        self.axis_start.push(start + joint.axes.len());
        self.joints.push(joint);
        Ok(child)
    }

    /// Chain of bodies from `body` up to (not including) ground.
    pub fn ancestors(&self, body: usize) -> Vec<usize> {
        let mut out = vec![];
        let mut b = body;
        while let Some(j) = self.body_joint[b] {
            out.push(b);
            b = self.joints[j].parent;
        }
        out
    }

    /// Coordinates that move `body` relative to ground.
    pub fn coordinates_moving(&self, body: usize) -> Vec<usize> {
        let mut out = vec![];
        for b in self.ancestors(body) {
            let j = self.body_joint[b].unwrap();
            for ax in &self.joints[j].axes {
                if let Some(c) = ax.coordinate {
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }
}
