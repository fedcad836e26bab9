//! File I/O shared by the stages: JSON files read with errors that say where and what, and
//! atomic writes (a temporary file beside the target, then a rename), so a killed run never
//! leaves a half-written output. A path of `-` is standard input or output, as Unix tools take
//! it, so that stages chain in pipes.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// True for `-`: standard input (read) or standard output (written) instead of a file.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// How errors name a path: `-` is `<stdin>`.
pub fn input_name(path: &Path) -> &Path {
    if is_stdio(path) {
        Path::new("<stdin>")
    } else {
        path
    }
}

/// The whole content of a file, or of standard input for `-`.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    let read_err = |source| Error::Read { path: input_name(path).to_path_buf(), source };
    if is_stdio(path) {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin().lock(), &mut bytes).map_err(read_err)?;
        Ok(bytes)
    } else {
        std::fs::read(path).map_err(read_err)
    }
}

/// Reads a JSON file (or standard input for `-`) into `T`; a syntax or shape error names the
/// line and column.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = read_input(path)?;
    let text =
        String::from_utf8(bytes).map_err(|_| Error::malformed(input_name(path), "line 1", "not valid UTF-8 text"))?;
    let path = input_name(path);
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

/// Writes `bytes` to `path` atomically, creating missing parent folders; `-` writes them to
/// standard output.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if is_stdio(path) {
        let mut out = std::io::stdout().lock();
        let stdout_err = |source| Error::Write { path: "<stdout>".into(), source };
        return out.write_all(bytes).and_then(|()| out.flush()).map_err(stdout_err);
    }
    let write_err = |source| Error::Write { path: path.to_path_buf(), source };
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if parent.exists() && !parent.is_dir() {
        return Err(Error::unusable(path, format!("cannot write: {} is a file, not a folder", parent.display())));
    }
    std::fs::create_dir_all(parent).map_err(write_err)?;
    let (tmp_path, mut tmp) = tempfile_in(parent, path).map_err(write_err)?;
    let written = tmp.write_all(bytes).and_then(|()| tmp.sync_all());
    drop(tmp);
    // A failed write (a full disk) leaves no temporary file behind.
    written.and_then(|()| std::fs::rename(&tmp_path, path)).map_err(|e| {
        let _ = std::fs::remove_file(&tmp_path);
        write_err(e)
    })
}

/// Replaces the folder `dir` with one that `fill` writes, built beside it as `DIR.tmp` and
/// swapped in, so that a crash or a failed write (a full disk) mid-way keeps the old folder
/// whole and leaves no temporary one.
pub fn replace_dir(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::Write { path, source }
    };
    let mut name = dir.file_name().unwrap_or_default().to_owned();
    name.push(".tmp");
    let fresh = dir.with_file_name(name);
    if fresh.exists() {
        std::fs::remove_dir_all(&fresh).map_err(io(&fresh))?;
    }
    let written = std::fs::create_dir_all(&fresh).map_err(io(&fresh)).and_then(|()| fill(&fresh));
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&fresh);
        return Err(e);
    }
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::rename(&fresh, dir).map_err(io(dir))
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
