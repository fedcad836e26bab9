//! File I/O shared by the stages: JSON files read with errors that say where and what, and
//! atomic writes (a temporary file beside the target, then a rename), so a killed run never
//! leaves a half-written output.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// Reads a JSON file into `T`; a syntax or shape error names the line and column.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    serde_json::from_str(&text).map_err(|e| {
        let what = match e.classify() {
            serde_json::error::Category::Eof => "the file ends early (truncated?)".to_owned(),
            _ => e.to_string().split(" at line").next().unwrap_or_default().to_owned(),
        };
        Error::malformed(path, format!("line {}, column {}", e.line(), e.column()), what)
    })
}

/// Writes `value` as pretty-printed JSON ending in a newline, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, to_json(value).as_bytes())
}

/// `value` as pretty-printed JSON ending in a newline.
pub fn to_json<T: serde::Serialize>(value: &T) -> String {
    let mut s = serde_json::to_string_pretty(value).expect("hsg's file types always serialise");
    s.push('\n');
    s
}

/// Writes `bytes` to `path` atomically, creating missing parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let write_err = |source| Error::Write { path: path.to_path_buf(), source };
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if parent.exists() && !parent.is_dir() {
        return Err(Error::unusable(path, format!("cannot write: {} is a file, not a folder", parent.display())));
    }
    std::fs::create_dir_all(parent).map_err(write_err)?;
    let mut tmp = tempfile_in(parent, path).map_err(write_err)?;
    tmp.1.write_all(bytes).map_err(write_err)?;
    tmp.1.sync_all().map_err(write_err)?;
    drop(tmp.1);
    std::fs::rename(&tmp.0, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp.0);
        write_err(e)
    })
}

/// Opens a fresh temporary file in `dir` named after `target`.
fn tempfile_in(dir: &Path, target: &Path) -> std::io::Result<(std::path::PathBuf, std::fs::File)> {
    let stem = target.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    for attempt in 0..100u32 {
        let candidate = dir.join(format!(".{stem}.{}.{attempt}.tmp", std::process::id()));
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&candidate) {
            Ok(f) => return Ok((candidate, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::new(std::io::ErrorKind::AlreadyExists, "no free temporary file name"))
}
