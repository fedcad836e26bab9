//! Reading and writing demonstration CSVs, with errors that name the file, line and column.

use std::path::Path;

use super::{DemoSource, Demonstration};
use crate::error::{Error, Result};
use crate::io::write_atomic;

/// Reads one CSV file (standard input for `-`): one demonstration, or one per value of its
/// `episode` column (in order of first appearance).
pub fn read_demonstrations(path: &Path) -> Result<Vec<Demonstration>> {
    let bytes = crate::io::read_input(path)?;
    parse(crate::io::input_name(path), &bytes)
}

fn parse(path: &Path, bytes: &[u8]) -> Result<Vec<Demonstration>> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::unusable(
            path,
            "empty file: expected a header row of column names and one row per time step",
        ));
    }
    let mut reader = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(bytes);
    let header = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    let columns: Vec<String> = header.iter().map(str::to_owned).collect();
    check_columns(path, "line 1", &columns)?;
    let width = columns.len();
    let mut values = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(path, &e)),
        }
        let line = record.position().map_or(0, |p| p.line());
        for (field, name) in record.iter().zip(&columns) {
            let value: f64 = field.parse().map_err(|_| {
                Error::malformed(
                    path,
                    format!("line {line}, column \"{name}\""),
                    format!("expected a number, found \"{field}\""),
                )
            })?;
            if !value.is_finite() {
                return Err(Error::malformed(
                    path,
                    format!("line {line}, column \"{name}\""),
                    format!("expected a finite number, found {field}"),
                ));
            }
            values.push(value);
        }
    }
    if values.is_empty() {
        return Err(Error::unusable(path, "header only: expected at least one row of data after the header"));
    }
    demonstrations(path, columns, values, width)
}

/// A table of `columns` and row-major `values` that did not come from a CSV (an array handed to
/// `hsg.segment` from Python, named `name`), checked as a CSV's would be: one demonstration, or
/// one per value of its `episode` column. Errors name the row (from 0) and the column.
pub fn from_table(name: &Path, columns: Vec<String>, values: Vec<f64>) -> Result<Vec<Demonstration>> {
    check_columns(name, "columns", &columns)?;
    let width = columns.len();
    if values.is_empty() || !values.len().is_multiple_of(width) {
        return Err(Error::unusable(
            name,
            format!("expected rows of {width} values (one per column), got {} values", values.len()),
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::malformed(
            name,
            format!("row {}, column \"{}\"", i / width, columns[i % width]),
            format!("expected a finite number, found {}", values[i]),
        ));
    }
    demonstrations(name, columns, values, width)
}

/// Column names are not empty and not repeated; `place` says where they were given.
fn check_columns(path: &Path, place: &str, columns: &[String]) -> Result<()> {
    if columns.is_empty() {
        return Err(Error::malformed(path, place, "no columns"));
    }
    for (i, name) in columns.iter().enumerate() {
        if name.is_empty() {
            return Err(Error::malformed(path, place, format!("column {} has an empty name", i + 1)));
        }
        if columns[..i].contains(name) {
            return Err(Error::malformed(path, place, format!("duplicate column name \"{name}\"")));
        }
    }
    Ok(())
}

/// The demonstrations of a checked table: one, or one per `episode`.
fn demonstrations(path: &Path, columns: Vec<String>, values: Vec<f64>, width: usize) -> Result<Vec<Demonstration>> {
    let source = DemoSource { file: path.to_path_buf(), episode: None };
    let Some(ep) = columns.iter().position(|c| c == "episode") else {
        return Ok(vec![Demonstration::new(source, columns, values)]);
    };
    split_episodes(path, columns, values, width, ep)
}

fn split_episodes(
    path: &Path,
    columns: Vec<String>,
    values: Vec<f64>,
    width: usize,
    ep: usize,
) -> Result<Vec<Demonstration>> {
    let mut episodes: Vec<(i64, Vec<f64>)> = Vec::new();
    for (r, row) in values.chunks_exact(width).enumerate() {
        let e = row[ep];
        if e.fract() != 0.0 || e.abs() > 2f64.powi(53) {
            return Err(Error::malformed(
                path,
                format!("line {}, column \"episode\"", r + 2),
                format!("expected an integer episode number, found {e}"),
            ));
        }
        let e = e as i64;
        match episodes.iter_mut().find(|(k, _)| *k == e) {
            Some((_, rows)) => rows.extend_from_slice(row),
            None => episodes.push((e, row.to_vec())),
        }
    }
    Ok(episodes
        .into_iter()
        .map(|(e, rows)| {
            Demonstration::new(DemoSource { file: path.to_path_buf(), episode: Some(e) }, columns.clone(), rows)
        })
        .collect())
}

fn csv_error(path: &Path, e: &csv::Error) -> Error {
    let line = e.position().map_or(0, |p| p.line());
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => Error::malformed(
            path,
            format!("line {line}"),
            format!("ragged row: {len} fields where the header has {expected_len}"),
        ),
        csv::ErrorKind::Utf8 { .. } => Error::malformed(path, format!("line {line}"), "not valid UTF-8 text"),
        _ => Error::malformed(path, format!("line {line}"), e.to_string()),
    }
}

/// Writes a CSV with `header` and numeric `rows` to `path`, atomically. Integers are written
/// without a fractional part.
pub fn write_csv(path: &Path, header: &[&str], rows: impl IntoIterator<Item = Vec<f64>>) -> Result<()> {
    let mut out = String::new();
    out.push_str(&header.join(","));
    out.push('\n');
    for row in rows {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            if v.fract() == 0.0 && v.abs() < 1e15 {
                out.push_str(&format!("{}", *v as i64));
            } else {
                out.push_str(&format!("{v}"));
            }
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(s: &str) -> Result<Vec<Demonstration>> {
        parse(Path::new("d.csv"), s.as_bytes())
    }

    #[test]
    fn reads_columns_and_rows() {
        let demos = parse_str("x,y\n1,2\n3,4.5\n").unwrap();
        assert_eq!(demos.len(), 1);
        assert_eq!(demos[0].len(), 2);
        assert_eq!(demos[0].row(1), &[3.0, 4.5]);
    }

    #[test]
    fn splits_episodes_in_order_of_appearance() {
        let demos = parse_str("episode,x\n7,1\n7,2\n3,5\n").unwrap();
        assert_eq!(demos.len(), 2);
        assert_eq!(demos[0].source.episode, Some(7));
        assert_eq!(demos[0].len(), 2);
        assert_eq!(demos[1].source.episode, Some(3));
    }

    #[test]
    fn bad_inputs_name_line_and_column() {
        let msg = |s: &str| parse_str(s).unwrap_err().to_string();
        assert!(msg("").contains("empty file"));
        assert!(msg("x,y\n").contains("header only"));
        assert_eq!(msg("x,y\n1,2\n1,zz\n"), "d.csv:line 3, column \"y\": expected a number, found \"zz\"");
        assert!(msg("x,y\n1,2\n1\n").starts_with("d.csv:line 3: ragged row: 1 fields where the header has 2"));
        assert!(msg("x,y\n1,NaN\n").contains("line 2, column \"y\": expected a finite number"));
        assert!(msg("x,y\n1,inf\n").contains("finite"));
        assert!(msg("x,x\n1,2\n").contains("duplicate column name \"x\""));
        assert!(msg("episode,x\n1.5,2\n").contains("integer episode"));
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_csv(&p, &["t", "x"], vec![vec![0.0, 1.25], vec![1.0, -3.0]]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,x\n0,1.25\n1,-3\n");
        assert_eq!(read_demonstrations(&p).unwrap()[0].row(0), &[0.0, 1.25]);
    }
}
