//! OpenSim storage files (`.sto`, `.mot`): a header ending in `endheader`, a line of column labels,
//! then rows of numbers whose first column is time.
//!
//! Two header dialects exist and both are read:
//! - version 1 (OpenSim 3.x `Storage`): a name line, then `version=1`, `nRows=`, `nColumns=` (counting
//!   the time column), `inDegrees=yes|no`, free text;
//! - OpenSim 4.x (`STOFileAdapter`): `key=value` lines only (`inDegrees`, `DataType=double`,
//!   `version=3`, `OpenSimVersion`), no name line, no row or column count.
//!
//! The writer emits a version-1 header plus `DataType=double`, which both OpenSim 3.3 and 4.x read.
//!
//! Checked on reading: every row has one value per column label, labels are unique, and time is
//! finite and increases strictly. NaN (and infinite) data values are read as they are: OpenSim
//! writes them (a MocoTrajectory file holds its parameters in the first row and NaN in the
//! others; missing marker or force data are NaN), so the caller decides whether a column may
//! hold them.

use crate::error::{Error, Result};
use std::path::Path;

/// A table of time series. `columns[j][i]` is the value of column `labels[j]` at `time[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// First header line of a version-1 file (empty for a 4.x file without one).
    pub name: String,
    /// Label of the independent column, normally `time`.
    pub time_label: String,
    /// Data column labels, without the time column.
    pub labels: Vec<String>,
    pub time: Vec<f64>,
    pub columns: Vec<Vec<f64>>,
    /// Rotational columns are in degrees. Converting them is the caller's job, since only the
    /// model knows which columns are rotational (see [`Table::convert_degrees_to_radians`]).
    pub in_degrees: bool,
    /// Every other `key=value` header line, in file order (`version`, `DataType`, ...).
    pub metadata: Vec<(String, String)>,
    /// Header lines that are not `key=value` (free text such as "Units are S.I. units").
    pub comments: Vec<String>,
}

impl Table {
    /// An empty table with the given data column labels.
    pub fn new(name: &str, labels: Vec<String>) -> Self {
        let n = labels.len();
        Table {
            name: name.to_string(),
            time_label: "time".to_string(),
            labels,
            time: vec![],
            columns: vec![vec![]; n],
            in_degrees: false,
            metadata: vec![],
            comments: vec![],
        }
    }

    pub fn nrows(&self) -> usize {
        self.time.len()
    }

    /// Number of data columns (time not counted).
    pub fn ncols(&self) -> usize {
        self.labels.len()
    }

    pub fn column_index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    pub fn column(&self, label: &str) -> Option<&[f64]> {
        self.column_index(label).map(|j| self.columns[j].as_slice())
    }

    pub fn column_mut(&mut self, label: &str) -> Option<&mut Vec<f64>> {
        self.column_index(label).map(move |j| &mut self.columns[j])
    }

    /// The data values of row `i` (time excluded).
    pub fn row(&self, i: usize) -> Vec<f64> {
        self.columns.iter().map(|c| c[i]).collect()
    }

    pub fn push_row(&mut self, time: f64, values: &[f64]) -> std::result::Result<(), String> {
        if values.len() != self.labels.len() {
            return Err(format!("row has {} values but the table has {} columns", values.len(), self.labels.len()));
        }
        self.time.push(time);
        for (c, v) in self.columns.iter_mut().zip(values) {
            c.push(*v);
        }
        Ok(())
    }

    /// Value of a `key=value` header line other than the ones with fields of their own.
    pub fn metadata(&self, key: &str) -> Option<&str> {
        self.metadata.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// Multiply the columns for which `is_rotational(label)` holds by pi/180 and clear
    /// `in_degrees`. Does nothing if the table is not in degrees.
    pub fn convert_degrees_to_radians(&mut self, is_rotational: impl Fn(&str) -> bool) {
        if !self.in_degrees {
            return;
        }
        for (label, col) in self.labels.iter().zip(&mut self.columns) {
            if is_rotational(label) {
                col.iter_mut().for_each(|v| *v = v.to_radians());
            }
        }
        self.in_degrees = false;
    }
}

/// Rows `i` and `i + 1` around `t` in strictly increasing `times`, with the weight `w` of row
/// `i + 1` (linear interpolation: `(1 - w) y_i + w y_{i+1}`); `None` outside the range or with
/// fewer than two rows.
pub fn bracket(times: &[f64], t: f64) -> Option<(usize, f64)> {
    let (first, last) = (*times.first()?, *times.last()?);
    if times.len() < 2 || !(t >= first && t <= last) {
        return None;
    }
    let i = times.partition_point(|&x| x <= t).saturating_sub(1).min(times.len() - 2);
    Some((i, (t - times[i]) / (times[i + 1] - times[i])))
}

/// Read a `.sto` or `.mot` file.
pub fn read_storage(path: impl AsRef<Path>) -> Result<Table> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    parse_storage(&text, path)
}

/// Parse storage text; `path` is only used in error messages.
pub fn parse_storage(text: &str, path: &Path) -> Result<Table> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches(['\r', '\t', ' '])));
    let mut table = Table::new("", vec![]);
    // (count, header line) of nRows and nColumns.
    let mut n_rows: Option<(usize, usize)> = None;
    let mut n_columns: Option<(usize, usize)> = None;
    let mut found_end = false;
    let mut first = true;
    for (ln, line) in lines.by_ref() {
        let trimmed = line.trim();
        if trimmed == "endheader" {
            found_end = true;
            break;
        }
        let kv = trimmed.split_once('=').map(|(k, v)| (k.trim(), v.trim()));
        match kv {
            None if first => table.name = trimmed.to_string(),
            None => {
                if !trimmed.is_empty() {
                    table.comments.push(trimmed.to_string());
                }
            }
            Some((key, value)) => match key {
                "nRows" => n_rows = Some((parse_count(path, ln, key, value)?, ln)),
                "nColumns" => n_columns = Some((parse_count(path, ln, key, value)?, ln)),
                "inDegrees" => {
                    table.in_degrees = match value.to_ascii_lowercase().as_str() {
                        "yes" | "true" => true,
                        "no" | "false" => false,
                        _ => return Err(Error::at_line(path, ln, format!("inDegrees must be yes or no, found '{value}'"))),
                    }
                }
                "DataType" if value != "double" => {
                    return Err(Error::at_line(
                        path,
                        ln,
                        format!("only DataType=double is supported, found DataType={value}"),
                    ))
                }
                _ => table.metadata.push((key.to_string(), value.to_string())),
            },
        }
        first = false;
    }
    if !found_end {
        return Err(Error::file(path, "no 'endheader' line: expected a header ending with a line 'endheader'"));
    }
    let (label_line, labels_text) = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some(x) => break x,
            None => return Err(Error::file(path, "no column labels after 'endheader'")),
        }
    };
    let mut labels = split_labels(labels_text);
    if let Some(j) = labels.iter().position(|l| l.is_empty()) {
        return Err(Error::at_line(path, label_line, format!("column label {} is empty", j + 1)));
    }
    // A count that disagrees with the labels is not an error: OpenSim 4.6 reads such files
    // (Storage warns, TimeSeriesTable is silent), and Moco's own example3DWalking
    // coordinates.sto says nColumns=40 over 32 labels. Each row is still checked against the
    // labels below.
    let _ = n_columns;
    for (j, l) in labels.iter().enumerate() {
        if let Some(first) = labels[..j].iter().position(|p| p == l) {
            return Err(Error::at_line(
                path,
                label_line,
                format!("column label '{l}' appears twice (columns {} and {}); labels must be unique", first + 1, j + 1),
            ));
        }
    }
    table.time_label = labels.remove(0);
    table.columns = vec![vec![]; labels.len()];
    table.labels = labels;
    let width = table.labels.len() + 1;
    let mut values = Vec::with_capacity(width);
    // Time and line of the previous row.
    let mut previous: Option<(f64, usize)> = None;
    for (ln, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        values.clear();
        for (j, field) in line.split_whitespace().enumerate() {
            let v = parse_number(field).ok_or_else(|| {
                let col = if j == 0 { table.time_label.as_str() } else { table.labels.get(j - 1).map_or("?", |s| s) };
                Error::new(path, Some(ln), Some(format!("column '{col}'")), format!("expected a number, found '{field}'"))
            })?;
            values.push(v);
        }
        if values.len() != width {
            return Err(Error::at_line(
                path,
                ln,
                format!("expected {width} values (one per column label on line {label_line}), found {}", values.len()),
            ));
        }
        let t = values[0];
        let time_error = |m: String| Error::new(path, Some(ln), Some(format!("column '{}'", table.time_label)), m);
        if !t.is_finite() {
            return Err(time_error(format!("time must be a finite number, found {t}")));
        }
        if let Some((prev, prev_ln)) = previous {
            if t <= prev {
                return Err(time_error(format!("time {t} does not come after {prev} (line {prev_ln}): time must increase strictly")));
            }
        }
        previous = Some((t, ln));
        table.push_row(values[0], &values[1..]).expect("row width was checked");
    }
    if let Some((n, ln)) = n_rows {
        if n != table.nrows() {
            return Err(Error::at_line(
                path,
                ln,
                format!("nRows={n} but the file has {} data rows (truncated file?)", table.nrows()),
            ));
        }
    }
    Ok(table)
}

fn parse_count(path: &Path, line: usize, key: &str, value: &str) -> Result<usize> {
    value
        .parse()
        .map_err(|_| Error::at_line(path, line, format!("{key} must be a non-negative integer, found '{value}'")))
}

/// Labels are tab-separated (a label may contain spaces); files without tabs use any whitespace.
fn split_labels(line: &str) -> Vec<String> {
    if line.contains('\t') {
        line.split('\t').map(|s| s.trim().to_string()).collect()
    } else {
        line.split_whitespace().map(str::to_string).collect()
    }
}

/// A number as OpenSim, MATLAB or C print them, including the NaN spellings they use.
pub(crate) fn parse_number(s: &str) -> Option<f64> {
    if let Ok(v) = s.parse::<f64>() {
        return Some(v);
    }
    match s.to_ascii_lowercase().as_str() {
        "nan" | "-nan" | "-nan(ind)" | "nan(ind)" | "1.#qnan" | "-1.#ind" | "1.#ind" => Some(f64::NAN),
        "1.#inf" => Some(f64::INFINITY),
        "-1.#inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// Shortest text that reads back to the same value; exponent form for very small or large values,
/// since plain notation would spell out every zero.
pub(crate) fn format_number(v: f64) -> String {
    if v.is_nan() {
        "NaN".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "Inf" } else { "-Inf" }.to_string()
    } else if v == 0.0 || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The text of a storage file for `table`.
pub fn format_storage(table: &Table) -> String {
    let mut out = String::new();
    let name = if table.name.trim().is_empty() { "table" } else { table.name.trim() };
    out.push_str(name);
    out.push('\n');
    out.push_str("version=1\n");
    out.push_str(&format!("nRows={}\n", table.nrows()));
    out.push_str(&format!("nColumns={}\n", table.ncols() + 1));
    out.push_str(&format!("inDegrees={}\n", if table.in_degrees { "yes" } else { "no" }));
    out.push_str("DataType=double\n");
    for (k, v) in &table.metadata {
        // These are written above (or describe the 4.x dialect, which this header is not).
        if !matches!(k.as_str(), "version" | "nRows" | "nColumns" | "inDegrees" | "DataType") {
            out.push_str(&format!("{k}={v}\n"));
        }
    }
    for c in &table.comments {
        out.push_str(c);
        out.push('\n');
    }
    out.push_str("endheader\n");
    out.push_str(&table.time_label);
    for l in &table.labels {
        out.push('\t');
        out.push_str(l);
    }
    out.push('\n');
    for i in 0..table.nrows() {
        out.push_str(&format_number(table.time[i]));
        for c in &table.columns {
            out.push('\t');
            out.push_str(&format_number(c[i]));
        }
        out.push('\n');
    }
    out
}

/// Write `table` as a storage file that OpenSim 3.x and 4.x read.
pub fn write_storage(table: &Table, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    check_writable(table).map_err(|m| Error::file(path, m))?;
    std::fs::write(path, format_storage(table)).map_err(|e| Error::file(path, format!("cannot write: {e}")))
}

/// A table whose labels or column lengths would make an unreadable file.
fn check_writable(table: &Table) -> std::result::Result<(), String> {
    if table.columns.len() != table.labels.len() {
        return Err(format!("table has {} labels but {} columns", table.labels.len(), table.columns.len()));
    }
    for (l, c) in table.labels.iter().zip(&table.columns) {
        if c.len() != table.time.len() {
            return Err(format!("column '{l}' has {} values but there are {} times", c.len(), table.time.len()));
        }
    }
    for l in std::iter::once(&table.time_label).chain(&table.labels) {
        if l.is_empty() || l.contains(['\t', '\n', '\r']) {
            return Err(format!("column label {l:?} is empty or contains a tab or line break"));
        }
    }
    if table.name.contains(['\n', '=']) || table.comments.iter().any(|c| c.contains(['\n', '=']) || c == "endheader") {
        return Err("table name and comments must be single lines without '=' or 'endheader'".to_string());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.sto")
    }

    #[test]
    fn reads_version1_header() {
        let t = parse_storage("walk\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nUnits are S.I.\nendheader\ntime\ta\tb\n0 1 2\n0.5\t3\t4\n", p())
            .unwrap();
        assert_eq!(t.name, "walk");
        assert!(t.in_degrees);
        assert_eq!(t.labels, ["a", "b"]);
        assert_eq!(t.column("b").unwrap(), &[2.0, 4.0]);
        assert_eq!(t.time, [0.0, 0.5]);
        assert_eq!(t.comments, ["Units are S.I."]);
        assert_eq!(t.metadata("version"), Some("1"));
    }

    #[test]
    fn reads_opensim4_header() {
        let t = parse_storage("inDegrees=no\nDataType=double\nversion=3\nOpenSimVersion=4.6\nendheader\ntime\ta b\n0\t1.5\n", p()).unwrap();
        assert_eq!(t.name, "");
        assert_eq!(t.labels, ["a b"]);
        assert_eq!(t.metadata("OpenSimVersion"), Some("4.6"));
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_storage("x\nnRows=2\nendheader\ntime\ta\n0 1\n", p()).unwrap_err();
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("nRows=2"), "{e}");
        let e = parse_storage("x\nendheader\ntime\ta\n0 1\n0.1 abc\n", p()).unwrap_err();
        assert_eq!(e.line, Some(5));
        assert!(e.to_string().contains("column 'a'") && e.to_string().contains("'abc'"), "{e}");
        let e = parse_storage("x\nendheader\ntime\ta\n0 1 2\n", p()).unwrap_err();
        assert!(e.message.contains("expected 2 values"), "{e}");
        let e = parse_storage("x\nversion=1\n", p()).unwrap_err();
        assert!(e.message.contains("endheader"), "{e}");
        let e = parse_storage("x\nDataType=Vec3\nendheader\ntime\ta\n", p()).unwrap_err();
        assert!(e.message.contains("Vec3"), "{e}");
        // nColumns disagreeing with the labels is read as OpenSim 4.6 reads it: by the labels.
        let t = parse_storage("x\nnColumns=3\nendheader\ntime\ta\n0 1\n", p()).unwrap();
        assert_eq!(t.labels, vec!["a".to_string()]);
    }

    #[test]
    fn round_trip_is_exact() {
        let mut t = Table::new("rt", vec!["q".into(), "q dot".into()]);
        t.in_degrees = true;
        t.metadata.push(("source".into(), "test".into()));
        for (i, v) in [0.1, 1.0 / 3.0, -2.5e-9, 7.0e20, 0.0, f64::NAN].iter().enumerate() {
            t.push_row(i as f64 * 0.01, &[*v, -v * 1.1]).unwrap();
        }
        let back = parse_storage(&format_storage(&t), p()).unwrap();
        assert_eq!(back.labels, t.labels);
        assert_eq!(back.metadata("source"), Some("test"));
        assert!(back.in_degrees);
        for j in 0..2 {
            for i in 0..t.nrows() {
                let (a, b) = (t.columns[j][i], back.columns[j][i]);
                assert!(a == b || (a.is_nan() && b.is_nan()), "{a} vs {b}");
            }
        }
        assert_eq!(back.time, t.time);
    }

    #[test]
    fn degrees_conversion_only_touches_rotational_columns() {
        let mut t = Table::new("", vec!["knee".into(), "pelvis_tx".into()]);
        t.in_degrees = true;
        t.push_row(0.0, &[180.0, 1.0]).unwrap();
        t.convert_degrees_to_radians(|l| !l.ends_with("_tx"));
        assert!((t.columns[0][0] - std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(t.columns[1][0], 1.0);
        assert!(!t.in_degrees);
    }
}
