//! Demonstrations: trajectories read from CSV, one row per time step.
//!
//! A demonstration CSV has a header row and numeric columns, selected by name. Reserved columns:
//! `episode` (several demonstrations in one file, grouped by its value), `t`, `action` or
//! `action_0..action_k`, `reward`. Every other column is an observation feature.

mod csv_io;
pub mod waypoints;

use std::fmt;
use std::path::{Path, PathBuf};

pub use csv_io::{from_table, read_demonstrations, write_csv};

use crate::error::Result;

/// Where a demonstration came from: its file and, for multi-episode files, its episode.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct DemoSource {
    /// The CSV file, as the user named it.
    pub file: PathBuf,
    /// The value of the `episode` column, when the file holds several demonstrations.
    pub episode: Option<i64>,
}

impl fmt::Display for DemoSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.episode {
            Some(e) => write!(f, "{} (episode {e})", self.file.display()),
            None => write!(f, "{}", self.file.display()),
        }
    }
}

/// One demonstration: a `len x columns` table of finite numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Where it came from.
    pub source: DemoSource,
    columns: Vec<String>,
    values: Vec<f64>,
}

impl Demonstration {
    /// Builds a demonstration from row-major `values` (`columns.len()` per row).
    ///
    /// # Panics
    /// If `values` is not a whole number of rows (a programming error).
    pub fn new(source: DemoSource, columns: Vec<String>, values: Vec<f64>) -> Self {
        assert!(!columns.is_empty() && values.len().is_multiple_of(columns.len()), "values must fill whole rows");
        Demonstration { source, columns, values }
    }

    /// Number of time steps.
    pub fn len(&self) -> usize {
        self.values.len() / self.columns.len()
    }

    /// True when the demonstration has no steps.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Column names, in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Index of the column called `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// Row `t`.
    pub fn row(&self, t: usize) -> &[f64] {
        let w = self.columns.len();
        &self.values[t * w..(t + 1) * w]
    }

    /// The observation columns: every column that is not reserved.
    pub fn observation_columns(&self) -> Vec<&str> {
        self.columns.iter().map(String::as_str).filter(|c| !is_reserved_column(c)).collect()
    }

    /// Writes the demonstration to `path` as CSV, restricted to `columns` (all when `None`).
    pub fn write(&self, path: &Path, columns: Option<&[usize]>) -> Result<()> {
        let all: Vec<usize> = (0..self.columns.len()).collect();
        let cols = columns.unwrap_or(&all);
        let header: Vec<&str> = cols.iter().map(|&c| self.columns[c].as_str()).collect();
        let rows = (0..self.len()).map(|t| cols.iter().map(|&c| self.row(t)[c]).collect::<Vec<_>>());
        write_csv(path, &header, rows)
    }
}

/// True for the columns that are not observations: `episode`, `t`, `reward`, `action`, `action_K`.
pub fn is_reserved_column(name: &str) -> bool {
    matches!(name, "episode" | "t" | "reward" | "action")
        || name.strip_prefix("action_").is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
}

/// Reads every file in `paths`, in order; a multi-episode file contributes one demonstration
/// per episode.
pub fn read_all(paths: &[PathBuf]) -> Result<Vec<Demonstration>> {
    let mut demos = Vec::new();
    for path in paths {
        demos.extend(read_demonstrations(path)?);
    }
    Ok(demos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reserved_columns_are_recognised() {
        for c in ["episode", "t", "reward", "action", "action_0", "action_12"] {
            assert!(is_reserved_column(c), "{c}");
        }
        for c in ["x", "has_key", "action_", "action_x", "actions"] {
            assert!(!is_reserved_column(c), "{c}");
        }
    }
}
