//! CSV files through the `csv` crate: rows written from serde structs (numbers formatted by the
//! field's `serialize_with`), tables with columns named at run time (probes), and rows read back
//! into serde structs with the file and line named in errors. Every file is written atomically.

use serde::de::DeserializeOwned;
use serde::{Serialize, Serializer};
use std::path::Path;

/// Serialise a number with `P` digits after the point (`{:.P}`).
pub fn fixed<const P: usize, S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{v:.P$}"))
}

/// Serialise a number in scientific notation with `P` digits after the point (`{:.Pe}`).
pub fn sci<const P: usize, S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{v:.P$e}"))
}

/// Serialise a number in Rust's shortest scientific notation (`{:e}`: `4.2e-3`).
pub fn exp<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(&format_args!("{v:e}"))
}

/// Serialise a number as Rust's `Display` writes it (the shortest text that reads back to the
/// same number: `2`, `0.1`, `NaN`).
pub fn display<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(v)
}

/// [`display`] for an optional number; None is an empty cell.
pub fn display_opt<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => s.collect_str(v),
        None => s.serialize_none(),
    }
}

fn csv_err(e: csv::Error) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// The CSV text of `rows`, with the header from the struct's field names. With no rows the
/// file holds the header only (taken from `T::default()`).
pub fn to_bytes<T: Serialize + Default>(rows: &[T]) -> std::io::Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    if rows.is_empty() {
        w.serialize(T::default()).map_err(csv_err)?;
        let all = w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let end = all
            .iter()
            .position(|&b| b == b'\n')
            .map_or(all.len(), |i| i + 1);
        return Ok(all[..end].to_vec());
    }
    for r in rows {
        w.serialize(r).map_err(csv_err)?;
    }
    w.into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))
}

/// Write `rows` to `path` atomically (see [`to_bytes`]).
pub fn write<T: Serialize + Default>(path: &Path, rows: &[T]) -> std::io::Result<()> {
    crate::io::atomic::write_atomic(path, &to_bytes(rows)?)
}

/// A table whose columns are named at run time: a header and rows of formatted cells (an
/// empty cell for a missing value).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// column names
    pub header: Vec<String>,
    /// rows, each as long as the header
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// The CSV text.
    pub fn to_bytes(&self) -> std::io::Result<Vec<u8>> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header).map_err(csv_err)?;
        for r in &self.rows {
            w.write_record(r).map_err(csv_err)?;
        }
        w.into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }

    /// Write the table to `path` atomically.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        crate::io::atomic::write_atomic(path, &self.to_bytes()?)
    }

    /// Read a CSV file with a header line; every row must have the header's length.
    pub fn read(path: &Path) -> Result<Table, String> {
        Table::read_with(path, csv::ReaderBuilder::new())
    }

    /// Read a reference data file: lines starting with `#` are comments (provenance), fields
    /// are trimmed.
    pub fn read_commented(path: &Path) -> Result<Table, String> {
        let mut b = csv::ReaderBuilder::new();
        b.comment(Some(b'#')).trim(csv::Trim::All);
        Table::read_with(path, b)
    }

    fn read_with(path: &Path, builder: csv::ReaderBuilder) -> Result<Table, String> {
        let mut r = builder
            .from_path(path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let header = r
            .headers()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
            rows.push(rec.iter().map(String::from).collect());
        }
        Ok(Table { header, rows })
    }

    /// Column `col` of every row as numbers (an empty cell is NaN); an error names the file,
    /// the line and the cell.
    pub fn numbers(&self, col: usize, file: &Path) -> Result<Vec<f64>, String> {
        self.rows
            .iter()
            .enumerate()
            .map(|(n, r)| {
                let cell = r.get(col).map(String::as_str).unwrap_or("");
                if cell.is_empty() {
                    return Ok(f64::NAN);
                }
                cell.parse().map_err(|_| {
                    format!(
                        "{}: data row {}: '{cell}' in column '{}' is not a number",
                        file.display(),
                        n + 1,
                        self.header.get(col).map(String::as_str).unwrap_or("?")
                    )
                })
            })
            .collect()
    }

    /// The index of column `name`, or an error naming the file and the columns it has.
    pub fn column(&self, name: &str, file: &Path) -> Result<usize, String> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            format!(
                "{}: no column '{name}' (columns: {})",
                file.display(),
                self.header.join(", ")
            )
        })
    }
}

/// Read the rows of a CSV file with a header line into `T` (columns matched by name); an
/// error names the file and the line.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    read_from(&mut r, &path.display().to_string())
}

/// Read rows from CSV text (`file` names it in errors).
pub fn read_str<T: DeserializeOwned>(text: &str, file: &str) -> Result<Vec<T>, String> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    read_from(&mut r, file)
}

fn read_from<T: DeserializeOwned, R: std::io::Read>(
    r: &mut csv::Reader<R>,
    file: &str,
) -> Result<Vec<T>, String> {
    let mut out = Vec::new();
    for row in r.deserialize() {
        out.push(row.map_err(|e| {
            let line = e.position().map(|p| p.line()).unwrap_or(0);
            format!("{file}: line {line}: {e}")
        })?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Serialize, Deserialize, Default, Debug, PartialEq)]
    struct Row {
        #[serde(serialize_with = "fixed::<3, _>")]
        a: f64,
        #[serde(serialize_with = "sci::<2, _>")]
        b: f64,
        name: String,
    }

    #[test]
    fn rows_round_trip_with_formatting_and_quoting() {
        let rows = vec![Row {
            a: 1.23456,
            b: 12345.0,
            name: "x, \"y\"".into(),
        }];
        let text = String::from_utf8(to_bytes(&rows).unwrap()).unwrap();
        assert_eq!(text, "a,b,name\n1.235,1.23e4,\"x, \"\"y\"\"\"\n");
        let back: Vec<Row> = read_str(&text, "t.csv").unwrap();
        assert_eq!(back[0].name, "x, \"y\"");
        assert!((back[0].a - 1.235).abs() < 1e-12 && back[0].b == 12300.0);
        assert_eq!(
            String::from_utf8(to_bytes::<Row>(&[]).unwrap()).unwrap(),
            "a,b,name\n"
        );
    }

    #[test]
    fn a_bad_row_names_the_file_and_line() {
        let e = read_str::<Row>("a,b,name\n1,2,x\nzz,2,y\n", "t.csv").unwrap_err();
        assert!(e.starts_with("t.csv: line 3"), "{e}");
    }
}
