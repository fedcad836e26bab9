//! subgoals.json: what `hsg segment` finds, the input of `hsg build`.
//!
//! Subgoal ids are `FACTOR/K`, unique across factors, numbered by mean time within each factor,
//! so the same input and seed give the same file byte for byte.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::TscParams;
use crate::error::{Error, Result};
use crate::io::{read_json, to_json, write_json};

/// The version of subgoals.json this build reads and writes.
pub const SUBGOALS_VERSION: u32 = 1;

/// The content of subgoals.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubgoalsFile {
    /// File format version, [`SUBGOALS_VERSION`].
    pub version: u32,
    /// The parameters `segment` ran with.
    pub params: TscParams,
    /// Per factor, its subgoals.
    pub factors: Vec<FactorSubgoals>,
    /// Per demonstration, the subgoal transitions it went through, in time order.
    pub demos: Vec<DemoTransitions>,
}

/// The subgoals of one factor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FactorSubgoals {
    /// Factor name.
    pub name: String,
    /// Its features, the coordinates of each subgoal's centre.
    pub features: Vec<String>,
    /// Subgoals, by mean time.
    pub subgoals: Vec<Subgoal>,
}

/// A subgoal: a cluster of transition states that enough demonstrations pass through.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Subgoal {
    /// `FACTOR/K`.
    pub id: String,
    /// Mean of its transition states, one value per feature of the factor.
    pub center: Vec<f64>,
    /// Root-mean-square distance of its transition states from the centre.
    pub radius: f64,
    /// Fraction of demonstrations with a transition in it.
    pub support: f64,
    /// Mean time step of its transitions.
    pub mean_time: f64,
}

/// The transitions of one demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoTransitions {
    /// The demonstration's file.
    pub file: String,
    /// Its episode, for files with an `episode` column.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episode: Option<i64>,
    /// Number of time steps.
    pub length: usize,
    /// Transitions in time order.
    pub transitions: Vec<Transition>,
}

/// The moment a demonstration reaches a subgoal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transition {
    /// Time step (0-based row of the demonstration).
    pub t: usize,
    /// Factor name.
    pub factor: String,
    /// Subgoal id.
    pub subgoal: String,
}

impl SubgoalsFile {
    /// Every subgoal, factor by factor.
    pub fn subgoals(&self) -> impl Iterator<Item = &Subgoal> {
        self.factors.iter().flat_map(|f| f.subgoals.iter())
    }

    /// The JSON text, pretty-printed, ending in a newline.
    pub fn to_json(&self) -> String {
        to_json(self)
    }

    /// Writes subgoals.json atomically (`-`: to standard output).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }

    /// Reads subgoals.json (`-`: standard input), checking its version.
    pub fn read(path: &Path) -> Result<Self> {
        let file: SubgoalsFile = read_json(path)?;
        if file.version != SUBGOALS_VERSION {
            return Err(Error::malformed(
                crate::io::input_name(path),
                "version",
                format!("version {} is not supported", file.version),
            ));
        }
        Ok(file)
    }
}
