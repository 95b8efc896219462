//! OpenSim `ExternalLoads` files: measured forces (ground reaction forces) applied to named
//! bodies, the `.xml` that names them plus the `.mot` data file it points to.
//!
//! Each `ExternalForce` names the body it acts on, the frames its force and point are expressed
//! in, and the column prefixes of its force (`<id>x`, `<id>y`, `<id>z`), point and torque in the
//! data file. Values between samples are linearly interpolated (the data are sampled far finer
//! than any collocation mesh; OpenSim splines them).

use crate::error::{Error, Result};
use crate::osim::xml::{set_objects, Xml};
use crate::storage::{read_storage, Table};
use std::path::{Path, PathBuf};

/// One `ExternalForce`, its columns resolved in the data table.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalForce {
    pub name: String,
    /// The body the force acts on.
    pub applied_to_body: String,
    /// The body whose axes the force and torque are expressed in (`ground` by default).
    pub force_expressed_in_body: String,
    /// The body in whose frame the point is given (`ground` by default).
    pub point_expressed_in_body: String,
    /// Column indices (x, y, z) in [`ExternalLoads::table`].
    pub force_columns: Option<[usize; 3]>,
    pub point_columns: Option<[usize; 3]>,
    pub torque_columns: Option<[usize; 3]>,
}

/// The loads at one time, in the frames the file names.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalForceValue {
    pub force: [f64; 3],
    /// `None`: the force acts at the body's origin.
    pub point: Option<[f64; 3]>,
    pub torque: [f64; 3],
}

/// An ExternalLoads file with its data.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalLoads {
    pub file: PathBuf,
    pub name: String,
    pub forces: Vec<ExternalForce>,
    pub data_file: PathBuf,
    pub table: Table,
}

/// Read an ExternalLoads `.xml` and the data file it names (relative to the `.xml`'s folder).
pub fn read_external_loads(path: impl AsRef<Path>) -> Result<ExternalLoads> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| Error::file(path, format!("not well-formed XML: {e}")))?;
    let x = Xml::new(path, &text);
    let root = doc.root_element();
    let loads = if root.tag_name().name() == "ExternalLoads" {
        root
    } else {
        Xml::child(root, "ExternalLoads").ok_or_else(|| x.err(root, "expected an <ExternalLoads> element"))?
    };
    let data = Xml::text(loads, "datafile").ok_or_else(|| x.err(loads, "missing <datafile>: the .mot or .sto file with the force data"))?;
    let data_file = path.parent().unwrap_or(Path::new(".")).join(data);
    let table = read_storage(&data_file).map_err(|e| Error::new(path, Some(x.line(loads)), Some("<datafile>".into()), format!("{e}")))?;
    if table.time.len() < 2 {
        return Err(Error::file(&data_file, "the force data need at least two rows"));
    }
    let mut forces = vec![];
    for f in set_objects(loads) {
        if f.tag_name().name() != "ExternalForce" {
            return Err(x.err(f, "expected <ExternalForce> (no other element is read in an ExternalLoads file)"));
        }
        let name = x.name(f)?.to_string();
        let body = Xml::text(f, "applied_to_body").ok_or_else(|| x.err(f, "missing <applied_to_body>"))?.to_string();
        let frame = |tag: &str| Xml::text(f, tag).unwrap_or("ground").to_string();
        // Columns `<identifier>x`, `<identifier>y`, `<identifier>z`.
        let columns = |tag: &str| -> Result<Option<[usize; 3]>> {
            let Some(id) = Xml::text(f, tag) else { return Ok(None) };
            let mut idx = [0; 3];
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                let label = format!("{id}{axis}");
                idx[k] = table
                    .column_index(&label)
                    .ok_or_else(|| x.err(f, format!("<{tag}> is '{id}' but the data file {} has no column '{label}'", data_file.display())))?;
            }
            Ok(Some(idx))
        };
        let force_columns = columns("force_identifier")?;
        if force_columns.is_none() && Xml::text(f, "torque_identifier").is_none() {
            return Err(x.err(f, "neither <force_identifier> nor <torque_identifier> is set: the force applies nothing"));
        }
        forces.push(ExternalForce {
            name,
            applied_to_body: body,
            force_expressed_in_body: frame("force_expressed_in_body"),
            point_expressed_in_body: frame("point_expressed_in_body"),
            force_columns,
            point_columns: columns("point_identifier")?,
            torque_columns: columns("torque_identifier")?,
        });
    }
    if forces.is_empty() {
        return Err(x.err(loads, "no <ExternalForce> in <objects>"));
    }
    Ok(ExternalLoads { file: path.to_path_buf(), name: loads.attribute("name").unwrap_or("").to_string(), forces, data_file, table })
}

impl ExternalLoads {
    /// Time range of the data.
    pub fn time_range(&self) -> [f64; 2] {
        [self.table.time[0], *self.table.time.last().expect("two rows at least")]
    }

    /// Every force at time `t` (linear between samples; `t` must be inside the data's range).
    pub fn at(&self, t: f64) -> std::result::Result<Vec<ExternalForceValue>, String> {
        let Some((i, w)) = crate::storage::bracket(&self.table.time, t) else {
            let [first, last] = self.time_range();
            return Err(format!("time {t} s is outside the force data's range [{first}, {last}] s ({})", self.data_file.display()));
        };
        let value = |c: usize| self.table.columns[c][i] * (1.0 - w) + self.table.columns[c][i + 1] * w;
        let triple = |cols: Option<[usize; 3]>| cols.map(|c| [value(c[0]), value(c[1]), value(c[2])]);
        Ok(self
            .forces
            .iter()
            .map(|f| ExternalForceValue { force: triple(f.force_columns).unwrap_or([0.0; 3]), point: triple(f.point_columns), torque: triple(f.torque_columns).unwrap_or([0.0; 3]) })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    const MOT: &str = "grf\nversion=1\nnRows=2\nnColumns=7\ninDegrees=no\nendheader\ntime\tf_vx\tf_vy\tf_vz\tf_px\tf_py\tf_pz\n0\t0\t100\t0\t1\t0\t0\n1\t10\t300\t0\t2\t0\t0\n";

    #[test]
    fn forces_are_interpolated_between_samples() {
        let dir = std::env::temp_dir().join(format!("cadence-extload-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write(&dir, "grf.mot", MOT);
        let xml = write(
            &dir,
            "grf.xml",
            "<OpenSimDocument><ExternalLoads name=\"g\"><objects><ExternalForce name=\"R\"><applied_to_body>calcn_r</applied_to_body>\
             <force_identifier>f_v</force_identifier><point_identifier>f_p</point_identifier></ExternalForce></objects>\
             <datafile>grf.mot</datafile></ExternalLoads></OpenSimDocument>",
        );
        let loads = read_external_loads(&xml).unwrap();
        assert_eq!(loads.forces[0].applied_to_body, "calcn_r");
        assert_eq!(loads.forces[0].force_expressed_in_body, "ground");
        let v = loads.at(0.25).unwrap();
        assert_eq!(v[0].force, [2.5, 150.0, 0.0]);
        assert_eq!(v[0].point, Some([1.25, 0.0, 0.0]));
        assert_eq!(v[0].torque, [0.0; 3]);
        assert!(loads.at(1.5).unwrap_err().contains("outside the force data's range"));
        // A column the data file does not have is named with the element's line.
        let bad = write(
            &dir,
            "bad.xml",
            "<OpenSimDocument><ExternalLoads><objects>\n<ExternalForce name=\"L\"><applied_to_body>calcn_l</applied_to_body>\
             <force_identifier>g_v</force_identifier></ExternalForce></objects><datafile>grf.mot</datafile></ExternalLoads></OpenSimDocument>",
        );
        let e = read_external_loads(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.xml:2") && e.contains("no column 'g_vx'"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
