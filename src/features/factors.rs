//! factors.json: the named groups of features that TSC segments separately.
//!
//! ```json
//! {"version": 1, "factors": [{"name": "position", "features": ["x", "y"]}, {"name": "key", "features": ["has_key"]}]}
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::io::{read_json, write_json};

/// The version of factors.json this build reads and writes.
pub const FACTORS_VERSION: u32 = 1;

/// A factor: features that change together.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Factor {
    /// Name, used in subgoal ids (`position/0`).
    pub name: String,
    /// Feature (column) names.
    pub features: Vec<String>,
}

/// The content of factors.json.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorSet {
    /// File format version, [`FACTORS_VERSION`].
    pub version: u32,
    /// The factors, in order.
    pub factors: Vec<Factor>,
}

impl FactorSet {
    /// Wraps factors in the current version.
    pub fn new(factors: Vec<Factor>) -> Self {
        FactorSet { version: FACTORS_VERSION, factors }
    }

    /// Reads and validates factors.json (version, non-empty names, no feature in two factors).
    pub fn read(path: &Path) -> Result<Self> {
        let set: FactorSet = read_json(path)?;
        set.validate(crate::io::input_name(path))?;
        Ok(set)
    }

    fn validate(&self, path: &Path) -> Result<()> {
        if self.version != FACTORS_VERSION {
            return Err(Error::malformed(
                path,
                "version",
                format!("version {} is not supported; this hsg reads version {FACTORS_VERSION}", self.version),
            ));
        }
        if self.factors.is_empty() {
            return Err(Error::malformed(path, "factors", "expected at least one factor"));
        }
        let mut seen: Vec<&str> = Vec::new();
        for (i, f) in self.factors.iter().enumerate() {
            if f.name.is_empty() || f.name.contains('/') {
                return Err(Error::malformed(
                    path,
                    format!("factors[{i}].name"),
                    "expected a non-empty name without '/'",
                ));
            }
            if self.factors[..i].iter().any(|g| g.name == f.name) {
                return Err(Error::malformed(
                    path,
                    format!("factors[{i}].name"),
                    format!("factor \"{}\" is named twice", f.name),
                ));
            }
            if f.features.is_empty() {
                return Err(Error::malformed(path, format!("factors[{i}].features"), "expected at least one feature"));
            }
            for (j, feat) in f.features.iter().enumerate() {
                if seen.contains(&feat.as_str()) {
                    return Err(Error::malformed(
                        path,
                        format!("factors[{i}].features[{j}]"),
                        format!("feature \"{feat}\" belongs to two factors"),
                    ));
                }
                seen.push(feat);
            }
        }
        Ok(())
    }

    /// Checks that every feature names one of `available`; the error names the JSON field.
    pub fn check_features(&self, path: &Path, available: &[String]) -> Result<()> {
        for (i, f) in self.factors.iter().enumerate() {
            for (j, feat) in f.features.iter().enumerate() {
                if !available.contains(feat) {
                    return Err(Error::malformed(
                        path,
                        format!("factors[{i}].features[{j}]"),
                        format!("unknown feature \"{feat}\"; the demonstrations have: {}", available.join(", ")),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every feature of every factor, in order.
    pub fn features(&self) -> Vec<String> {
        self.factors.iter().flat_map(|f| f.features.iter().cloned()).collect()
    }

    /// Writes factors.json atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_str(s: &str) -> Result<FactorSet> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("factors.json");
        std::fs::write(&p, s).unwrap();
        FactorSet::read(&p).map_err(|e| match e {
            Error::Malformed { location, message, .. } => Error::malformed("f", location, message),
            e => e,
        })
    }

    #[test]
    fn rejects_bad_files_naming_the_field() {
        let err = |s: &str| read_str(s).unwrap_err().to_string();
        assert!(err(r#"{"version": 1, "factors": [{"name": "p", "feat"#).contains("truncated"));
        assert!(err(r#"{"version": 2, "factors": []}"#).contains("f:version: version 2 is not supported"));
        assert!(err(
            r#"{"version": 1, "factors": [{"name": "a", "features": ["x"]}, {"name": "b", "features": ["x"]}]}"#
        )
        .contains("factors[1].features[0]"));
        assert!(err(r#"{"version": 1, "factors": [{"name": "a", "features": ["x"], "extra": 1}]}"#)
            .contains("unknown field"));
    }

    #[test]
    fn unknown_feature_names_the_field() {
        let set = read_str(r#"{"version": 1, "factors": [{"name": "a", "features": ["x", "q"]}]}"#).unwrap();
        let e = set.check_features(Path::new("f.json"), &["x".into(), "y".into()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.json:factors[0].features[1]: unknown feature \"q\"; the demonstrations have: x, y"
        );
    }
}
