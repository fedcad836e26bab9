//! Layered configs: a config may name a `base` config (a path relative to its own folder, as
//! cargo reads paths in a manifest) and set only what differs from it; a base may name its own.
//! The layers merge table by table, each key from the nearest file that sets it; the resolved
//! config a run records (RUN/config.toml) is the merge, without `base`.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The most bases a config may stand on (a cycle is refused before this).
const MAX_DEPTH: usize = 16;

/// One file of a config and what it sets.
pub(super) struct Layer {
    pub path: PathBuf,
    text: String,
    table: toml::Table,
}

/// The config at `path`, then its base, its base's base...: each parsed, `base` taken out.
pub(super) fn read(path: &Path) -> Result<Vec<Layer>> {
    let mut layers: Vec<Layer> = Vec::new();
    let mut next = Some(path.to_path_buf());
    while let Some(path) = next {
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Read { path: path.clone(), source })?;
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| located(&path, &text, &e))?;
        next = match table.remove("base") {
            None => None,
            Some(toml::Value::String(base)) => {
                let base = path.parent().unwrap_or(Path::new("")).join(base);
                let seen = |p: &Path| p == base || same_file(p, &base);
                if seen(&path) || layers.iter().any(|l| seen(&l.path)) {
                    return Err(Error::malformed(&path, "base", format!("{} is a base of itself", base.display())));
                }
                if layers.len() + 1 >= MAX_DEPTH {
                    return Err(Error::malformed(&path, "base", format!("more than {MAX_DEPTH} configs deep")));
                }
                if !base.is_file() {
                    return Err(Error::malformed(&path, "base", format!("no file {}", base.display())));
                }
                Some(base)
            }
            Some(other) => {
                let what = other.type_str();
                return Err(Error::malformed(&path, "base", format!("expected a path (a string), found a {what}")));
            }
        };
        layers.push(Layer { path, text, table });
    }
    Ok(layers)
}

fn same_file(a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

/// The layers merged: the deepest base first, each nearer file's keys over it.
pub(super) fn merged(layers: &[Layer]) -> toml::Table {
    let mut table = toml::Table::new();
    for layer in layers.iter().rev() {
        merge(&mut table, &layer.table);
    }
    table
}

fn merge(into: &mut toml::Table, over: &toml::Table) {
    for (key, value) in over {
        match (into.get_mut(key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(over)) => merge(inner, over),
            _ => {
                into.insert(key.clone(), value.clone());
            }
        }
    }
}

/// The file that sets `key` (dotted, `dqn.learning_rate`), nearest first: where an error in
/// its value is reported.
pub(super) fn setting<'a>(layers: &'a [Layer], key: &str) -> Option<&'a Path> {
    layers.iter().find(|l| sets(&l.table, key)).map(|l| l.path.as_path())
}

/// True when `table` sets dotted `key`.
fn sets(table: &toml::Table, key: &str) -> bool {
    let parts: Vec<&str> = key.split('.').collect();
    let mut here = table;
    for (i, part) in parts.iter().enumerate() {
        match here.get(*part) {
            Some(toml::Value::Table(inner)) if i + 1 < parts.len() => here = inner,
            Some(_) => return i + 1 == parts.len(),
            None => return false,
        }
    }
    false
}

/// A deserialization error of the merged config at dotted `key`, reported in the file that
/// sets it, with the key's line (else in the config itself, `layers[0]`).
pub(super) fn error_at(layers: &[Layer], key: &str, message: &str) -> Error {
    let Some(layer) = layers.iter().find(|l| sets(&l.table, key)) else {
        let name = if key.is_empty() || key == "." { "config" } else { key };
        return Error::malformed(&layers[0].path, name, message.to_owned());
    };
    let (section, last) = key.rsplit_once('.').unwrap_or(("", key));
    let mut current = String::new();
    for (i, line) in layer.text.lines().enumerate() {
        let trimmed = line.trim();
        if let Some(header) = trimmed.strip_prefix('[').and_then(|h| h.split(']').next()) {
            current = header.trim().to_owned();
        } else if current == section && trimmed.split('=').next().map(|k| k.trim().trim_matches('"')) == Some(last) {
            return Error::malformed(&layer.path, format!("line {}, key {last}", i + 1), message.to_owned());
        }
    }
    Error::malformed(&layer.path, key, message.to_owned())
}

/// A TOML error of the file `path` holding `text`, at its line and key.
pub(super) fn located(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let line = e.span().map_or(1, |s| text[..s.start].matches('\n').count() + 1);
    // Name the key too: the line's text before its `=`.
    let key = text.lines().nth(line - 1).and_then(|l| l.split_once('=')).map(|(k, _)| k.trim());
    let location = match key {
        Some(k) if !k.is_empty() => format!("line {line}, key {k}"),
        _ => format!("line {line}"),
    };
    Error::malformed(path, location, e.message().to_owned())
}
