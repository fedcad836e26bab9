//! Feature selection and factors: which columns of a demonstration TSC looks at (named by the
//! user, or chosen from the demos by [`select_features`]), and how they split into factors
//! (features that change together, segmented separately).

mod factors;
mod identify;
mod select;

pub use factors::{Factor, FactorSet, FACTORS_VERSION};
pub use identify::{identify_factors, FactorParams};
pub use select::{select_features, Dropped, SelectParams, Selection};

use crate::demo::Demonstration;
use crate::error::{Error, Result};

/// The selected feature columns of a set of demonstrations.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureSet {
    /// Feature names, in selection order.
    pub names: Vec<String>,
    /// One trajectory per demonstration.
    pub demos: Vec<FeatureTrajectory>,
}

/// One demonstration's selected features: `len x names.len()`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureTrajectory {
    /// Where it came from.
    pub source: crate::demo::DemoSource,
    /// Time steps.
    pub len: usize,
    /// Values, row-major.
    pub values: Vec<f64>,
}

impl FeatureTrajectory {
    /// Feature `f` at time `t`.
    pub fn at(&self, t: usize, f: usize, width: usize) -> f64 {
        self.values[t * width + f]
    }
}

impl FeatureSet {
    /// Selects the columns `names` from every demonstration. A missing column is an error naming
    /// the file and the column; `None` selects every observation column of the first demo.
    pub fn select(demos: &[Demonstration], names: Option<&[String]>) -> Result<Self> {
        let first = demos.first().ok_or_else(|| Error::Usage("no demonstrations given".into()))?;
        let names: Vec<String> = match names {
            Some(n) => n.to_vec(),
            None => first.observation_columns().into_iter().map(str::to_owned).collect(),
        };
        if names.is_empty() {
            return Err(Error::unusable(&first.source.file, "no observation columns to use as features"));
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(Error::parameter("--features", format!("feature \"{n}\" is named twice")));
            }
        }
        let demos = demos
            .iter()
            .map(|d| {
                let idx: Vec<usize> = names
                    .iter()
                    .map(|n| {
                        d.column_index(n).ok_or_else(|| {
                            Error::malformed(
                                &d.source.file,
                                "line 1",
                                format!("no column \"{n}\"; the header has: {}", d.columns().join(", ")),
                            )
                        })
                    })
                    .collect::<Result<_>>()?;
                let values = (0..d.len()).flat_map(|t| idx.iter().map(move |&c| d.row(t)[c])).collect();
                Ok(FeatureTrajectory { source: d.source.clone(), len: d.len(), values })
            })
            .collect::<Result<_>>()?;
        Ok(FeatureSet { names, demos })
    }

    /// Index of feature `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}
