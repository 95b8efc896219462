//! Marker trajectories in the `.trc` format (tab-separated):
//!
//! ```text
//! PathFileType  4  (X/Y/Z)  walk.trc
//! DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
//! 60        60          151        41          mm     60            1                   151
//! Frame#  Time  R.ASIS        L.ASIS ...
//!               X1  Y1  Z1    X2  Y2  Z2 ...
//! 1       0.0   ...
//! ```
//! An empty field is a missing marker and reads as NaN.

use crate::error::{Error, Result};
use crate::storage::parse_number;
use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct MarkerTable {
    /// The keys of header line 2 with the values of line 3 (DataRate, Units, ...), in order.
    pub metadata: Vec<(String, String)>,
    /// Length unit as written (`mm`, `m`, ...); positions are as in the file, not converted.
    pub units: String,
    pub data_rate: f64,
    pub marker_names: Vec<String>,
    pub frame: Vec<i64>,
    pub time: Vec<f64>,
    /// `positions[m][i]`: marker `m` at frame `i`, NaN where missing.
    pub positions: Vec<Vec<[f64; 3]>>,
}

impl MarkerTable {
    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.marker_names.iter().position(|m| m == name)
    }
    pub fn marker(&self, name: &str) -> Option<&[[f64; 3]]> {
        self.marker_index(name).map(|m| self.positions[m].as_slice())
    }
    pub fn metadata(&self, key: &str) -> Option<&str> {
        self.metadata.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
    /// Factor that converts the file's positions to metres.
    pub fn to_metres(&self) -> Option<f64> {
        match self.units.trim().to_ascii_lowercase().as_str() {
            "m" => Some(1.0),
            "cm" => Some(0.01),
            "mm" => Some(0.001),
            _ => None,
        }
    }
}

pub fn read_trc(path: impl AsRef<Path>) -> Result<MarkerTable> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    parse_trc(&text, path)
}

fn fields(line: &str) -> Vec<&str> {
    line.trim_end_matches(['\r', '\n']).split('\t').map(str::trim).collect()
}

pub fn parse_trc(text: &str, path: &Path) -> Result<MarkerTable> {
    let lines: Vec<&str> = text.lines().collect();
    let need = |i: usize, what: &str| -> Result<&str> {
        lines.get(i).copied().ok_or_else(|| Error::at_line(path, i + 1, format!("file ends early: expected {what}")))
    };
    let first = need(0, "'PathFileType' header line")?;
    if !first.trim_start().starts_with("PathFileType") {
        return Err(Error::at_line(path, 1, format!("expected a line starting 'PathFileType', found '{}'", first.trim())));
    }
    let keys = fields(need(1, "header keys (DataRate, CameraRate, ...)")?);
    let values = fields(need(2, "header values")?);
    let keys: Vec<&str> = keys.into_iter().filter(|k| !k.is_empty()).collect();
    if values.len() < keys.len() {
        return Err(Error::at_line(path, 3, format!("expected {} header values (one per key on line 2), found {}", keys.len(), values.len())));
    }
    let metadata: Vec<(String, String)> = keys.iter().zip(&values).map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let get = |k: &str| metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
    let number = |k: &str| -> Result<f64> {
        let v = get(k).ok_or_else(|| Error::at_line(path, 2, format!("header has no '{k}' key")))?;
        parse_number(v).ok_or_else(|| Error::at_line(path, 3, format!("{k} must be a number, found '{v}'")))
    };
    let data_rate = number("DataRate")?;
    let n_markers = number("NumMarkers")?;
    let n_frames = number("NumFrames")?;
    let units = get("Units").unwrap_or("").to_string();

    let names_line = fields(need(3, "the line 'Frame#  Time  marker names'")?);
    if names_line.len() < 2 || !names_line[0].starts_with("Frame") {
        return Err(Error::at_line(path, 4, "expected 'Frame#', 'Time' and the marker names"));
    }
    // Each name heads three columns; the two empty fields after it are its Y and Z.
    let marker_names: Vec<String> = names_line[2..].iter().filter(|s| !s.is_empty()).map(|s| s.to_string()).collect();
    if marker_names.len() as f64 != n_markers {
        return Err(Error::at_line(
            path,
            4,
            format!("header says NumMarkers={n_markers} but {} marker names are listed", marker_names.len()),
        ));
    }
    let nm = marker_names.len();
    let mut table = MarkerTable {
        metadata: metadata.clone(),
        units,
        data_rate,
        marker_names,
        frame: vec![],
        time: vec![],
        positions: vec![vec![]; nm],
    };
    // Line 5 holds the X1 Y1 Z1 ... labels; data may follow a blank line.
    need(4, "the X1 Y1 Z1 ... column labels")?;
    for (i, line) in lines.iter().enumerate().skip(5) {
        let ln = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let f = fields(line);
        // Trailing tabs after the last column are common; anything beyond is an error.
        if f.len() < 2 + 3 * nm || f[2 + 3 * nm..].iter().any(|s| !s.is_empty()) {
            return Err(Error::at_line(path, ln, format!("expected {} fields (frame, time, 3 per marker), found {}", 2 + 3 * nm, f.len())));
        }
        let frame = f[0]
            .parse::<f64>()
            .ok()
            .filter(|v| v.fract() == 0.0)
            .ok_or_else(|| Error::at_line(path, ln, format!("frame number must be an integer, found '{}'", f[0])))?;
        let time = parse_number(f[1]).ok_or_else(|| Error::at_line(path, ln, format!("time must be a number, found '{}'", f[1])))?;
        table.frame.push(frame as i64);
        table.time.push(time);
        for m in 0..nm {
            let mut p = [f64::NAN; 3];
            for (k, pk) in p.iter_mut().enumerate() {
                let s = f[2 + 3 * m + k];
                if !s.is_empty() {
                    *pk = parse_number(s).ok_or_else(|| {
                        Error::new(path, Some(ln), Some(format!("marker '{}'", table.marker_names[m])), format!("expected a number, found '{s}'"))
                    })?;
                }
            }
            table.positions[m].push(p);
        }
    }
    if table.time.len() as f64 != n_frames {
        return Err(Error::at_line(path, 3, format!("NumFrames={n_frames} but the file has {} frames (truncated file?)", table.time.len())));
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRC: &str = "PathFileType\t4\t(X/Y/Z)\tt.trc\n\
DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
100\t100\t2\t2\tmm\t100\t0\t2\n\
Frame#\tTime\tM1\t\t\tM2\t\t\t\n\
\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n\
\n\
1\t0\t1\t2\t3\t4\t5\t6\t\n\
2\t0.01\t1.5\t2\t3\t\t\t\t\n";

    #[test]
    fn reads_markers_and_missing_values() {
        let t = parse_trc(TRC, Path::new("t.trc")).unwrap();
        assert_eq!(t.marker_names, ["M1", "M2"]);
        assert_eq!(t.units, "mm");
        assert_eq!(t.to_metres(), Some(0.001));
        assert_eq!(t.data_rate, 100.0);
        assert_eq!(t.frame, [1, 2]);
        assert_eq!(t.marker("M2").unwrap()[0], [4.0, 5.0, 6.0]);
        assert!(t.marker("M2").unwrap()[1][0].is_nan());
        assert_eq!(t.marker("M1").unwrap()[1], [1.5, 2.0, 3.0]);
    }

    #[test]
    fn truncated_trc_is_an_error() {
        let cut = &TRC[..TRC.rfind("2\t0.01").unwrap()];
        let e = parse_trc(cut, Path::new("t.trc")).unwrap_err();
        assert!(e.message.contains("NumFrames=2"), "{e}");
        let e = parse_trc(&TRC.replace("\t1.5\t", "\tx\t"), Path::new("t.trc")).unwrap_err();
        assert_eq!(e.line, Some(8));
        assert!(e.to_string().contains("marker 'M1'"), "{e}");
    }
}
