//! `[[model.knee_cuff]]`: a cuff that limits a joint's flexion (Chen et al.'s restrictive knee
//! cuff), as a smooth contact between the cuff's distal end and the shank.
//!
//! The law is OpenSim's `SmoothSphereHalfSpaceForce` (smoothed Hertz with Hunt-Crossley
//! dissipation, Serrancoli et al. 2019; no friction): a sphere on the child body at
//! `shank_distance_m` from the joint centre along the child's -y axis (mid-shank), against a
//! half-space fixed on the parent body (the cuff, on the thigh). The half-space's surface is the
//! plane the sphere's centre sweeps through at the coordinate value `limit_deg`, so the sphere
//! reaches it exactly there, and its solid lies on the far side (past the limit, away from the
//! coordinate's default value). Past the limit by `d` the indentation is about
//! `shank_distance_m * sin(d)`; with the defaults (stiffness 1e6 N/m^2, radius 0.03 m, 0.2 m) the
//! cuff pushes back about 83 N (17 N m about the knee) at 2.9 deg past the limit (1 cm) and 230 N
//! (46 N m) at 5.7 deg (2 cm).

use cadence_model::force::{ContactFriction, ForceElement, SmoothSphereHalfSpaceForce, SphereOnHalfSpace};
use cadence_model::model::Model;
use cadence_model::spatial::{Mat3, Transform, Vec3};
use crate::gait::blocks::unit;
use serde::{Deserialize, Serialize};

/// One `[[model.knee_cuff]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KneeCuff {
    /// A joint with one rotational coordinate (`knee_l`).
    pub joint: String,
    /// The coordinate value (deg) where the cuff starts to push back (`-30` for 30 deg of knee
    /// flexion on an OpenSim knee, whose flexion is negative).
    pub limit_deg: f64,
    #[serde(default = "default_distance")]
    pub shank_distance_m: f64,
    #[serde(default = "default_radius")]
    pub radius_m: f64,
    #[serde(default = "default_stiffness")]
    pub stiffness: f64,
    #[serde(default = "default_dissipation")]
    pub dissipation: f64,
}

fn default_distance() -> f64 {
    0.2
}
fn default_radius() -> f64 {
    0.03
}
fn default_stiffness() -> f64 {
    1e6
}
fn default_dissipation() -> f64 {
    2.0
}

/// Add the cuff's contact force to `model` (named `<joint>_cuff`).
pub fn add_knee_cuff(model: &mut Model, cuff: &KneeCuff) -> Result<(), String> {
    let key = "model.knee_cuff";
    for (k, v, lo, hi) in [("shank_distance_m", cuff.shank_distance_m, 0.01, 1.0), ("radius_m", cuff.radius_m, 0.001, 0.5), ("stiffness", cuff.stiffness, 1.0, 1e9), ("dissipation", cuff.dissipation, 1e-3, 1e3), ("limit_deg", cuff.limit_deg, -360.0, 360.0)] {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(format!("{key}.{k} = {v} is out of range: expected a number in [{lo}, {hi}]"));
        }
    }
    let mb = &model.multibody;
    let j = mb.joints.iter().position(|j| j.name == cuff.joint).ok_or_else(|| {
        let names: Vec<&str> = mb.joints.iter().map(|j| j.name.as_str()).collect();
        format!("{key}.joint: the model has no joint '{}' (it has {})", cuff.joint, names.join(", "))
    })?;
    let coords: Vec<usize> = (0..mb.nq()).filter(|&c| mb.coordinates[c].joint == j).collect();
    let [c] = coords[..] else {
        return Err(format!("{key}.joint: '{}' has {} coordinates; a cuff needs a joint with one rotational coordinate", cuff.joint, coords.len()));
    };
    if !matches!(mb.coordinates[c].motion, cadence_model::multibody::Motion::Rotation) {
        return Err(format!("{key}.joint: '{}' moves by translation; a cuff needs a rotational coordinate", cuff.joint));
    }
    let joint = &mb.joints[j];
    let (parent, child) = (joint.parent, joint.child);
    let limit = cuff.limit_deg.to_radians();
    let default = mb.coordinates[c].default_value;
    if (limit - default).abs() < 1e-9 {
        return Err(format!("{key}.limit_deg = {} is the coordinate's default value: the cuff needs a side to push from", cuff.limit_deg));
    }
    // The sphere: on the child's joint frame -y axis, in the child body's frame.
    let station = joint.child_offset.apply(&Vec3::cst([0.0, -cuff.shank_distance_m, 0.0])).values();
    // Where that point is in the parent body's frame at the limit, and which way it moves past it.
    let at = |v: f64| {
        let mut q: Vec<f64> = mb.coordinates.iter().map(|k| k.default_value).collect();
        q[c] = v;
        let z = vec![0.0; q.len()];
        let kin = mb.kinematics(&q, &z, &z);
        let p = mb.point_position(&kin, child, &Vec3::cst(station));
        kin.pose[parent].inverse().apply(&p).values()
    };
    let p = at(limit);
    let h = 1e-6;
    let (a, b) = (at(limit + h), at(limit - h));
    let past = (limit - default).signum();
    let n = unit([0, 1, 2].map(|i| past * (a[i] - b[i])));
    if !n.iter().all(|v| v.is_finite()) {
        return Err(format!("{key}: the shank point does not move with '{}'", mb.coordinates[c].name));
    }
    // The half-space frame: x along n (into the solid), its origin `radius` past the sphere's
    // centre at the limit so the surface touches the sphere there.
    let helper = if n[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] };
    let ey = unit(Vec3::<f64>::cst(helper).cross(&Vec3::cst(n)).values());
    let ez = Vec3::<f64>::cst(n).cross(&Vec3::cst(ey)).values();
    let rot = Mat3([[n[0], ey[0], ez[0]], [n[1], ey[1], ez[1]], [n[2], ey[2], ez[2]]]);
    let origin = [0, 1, 2].map(|i| p[i] + cuff.radius_m * n[i]);
    let name = format!("{}_cuff", cuff.joint);
    model.forces.push(ForceElement::SmoothSphereHalfSpaceForce(SmoothSphereHalfSpaceForce {
        name,
        geometry: SphereOnHalfSpace { sphere_body: child, sphere_location: station, radius: cuff.radius_m, half_space_body: parent, half_space_frame: Transform { rot, pos: Vec3::cst(origin) } },
        stiffness: cuff.stiffness,
        dissipation: cuff.dissipation,
        friction: ContactFriction { static_friction: 0.0, dynamic_friction: 0.0, viscous_friction: 0.0, transition_velocity: 0.2, kink_smoothing: None },
        // OpenSim's defaults.
        constant_contact_force: 1e-5,
        hertz_smoothing: 300.0,
        hunt_crossley_smoothing: 50.0,
    }));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the 2-D walker: no force well inside the limit, a growing extension moment past it.
    #[test]
    fn the_cuff_pushes_back_only_past_its_limit() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/moco-examples/example2DWalking/2D_gait.osim");
        if !path.is_file() {
            println!("skipped: {} is missing", path.display());
            return;
        }
        let mut model = cadence_osim::read_osim(&path, &Default::default()).unwrap().to_model().unwrap();
        add_knee_cuff(&mut model, &KneeCuff { joint: "knee_l".into(), limit_deg: -30.0, shank_distance_m: 0.2, radius_m: 0.03, stiffness: 1e6, dissipation: 2.0 }).unwrap();
        let k = model.forces.len() - 1;
        let mb = &model.multibody;
        let c = mb.coordinate_index("knee_angle_l").unwrap();
        let moment = |deg: f64| {
            let mut q: Vec<f64> = mb.coordinates.iter().map(|k| k.default_value).collect();
            q[c] = deg.to_radians();
            let z = vec![0.0; q.len()];
            let kin = mb.kinematics(&q, &z, &z);
            let mut tau = vec![0.0; q.len()];
            model.forces[k].apply(mb, &kin, &q, &z, 0.0, 0.0).add_generalized(mb, &kin, &mut tau);
            tau[c]
        };
        assert!(moment(-20.0).abs() < 1e-3, "{}", moment(-20.0));
        assert!(moment(-29.0).abs() < 1.0, "{}", moment(-29.0));
        // Past the limit (more flexion, more negative) the cuff extends the knee: a positive moment.
        let (m32, m35) = (moment(-32.0), moment(-35.0));
        assert!(m32 > 5.0 && m35 > 3.0 * m32, "{m32} {m35}");
        // The stated figures: about 17 N m at 2.9 deg and 46 N m at 5.7 deg past the limit
        // (Hertz: (4/3) k sqrt(R k) d^1.5, k = stiffness^(2/3) / 2, d = 0.2 m x sin).
        assert!((moment(-32.9) - 17.0).abs() < 2.0, "{}", moment(-32.9));
        assert!((moment(-35.7) - 46.0).abs() < 5.0, "{}", moment(-35.7));
    }
}
