//! The abstract MDP (amdp.json): subgoals found by `segment` turned into abstract states and
//! options over a simulator's observation.
//!
//! - An **abstract state** holds, per factor, the subgoal of that factor the agent last reached
//!   (or none: the factor's start). The abstract state space is the product of the factors'
//!   subgoals plus each factor's start.
//! - One **option** per subgoal: it may start in every abstract state where its subgoal does not
//!   already hold, and ends when the factor's features come within `threshold` of the subgoal's
//!   centre. Its intrinsic reward is potential-based: `scale` times the reduction in distance to
//!   the centre per step, plus `bonus` on reaching it.
//! - Each demonstration's **option sequence** (the subgoals it reached, in order) drives policy
//!   reuse and the fixed meta-controller.
//! - The **binding** names the simulator and, per factor feature, the index of the observation
//!   value it reads.

mod build;

pub use build::{build, idle_factors, BuildParams};

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::env::Simulator;
use crate::error::{Error, Result};
use crate::io::{read_json, write_json};

/// The version of amdp.json this build reads and writes.
pub const AMDP_VERSION: u32 = 1;

/// The content of amdp.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbstractMdp {
    /// File format version, [`AMDP_VERSION`].
    pub version: u32,
    /// The simulator and where each feature is in its observation.
    pub binding: EnvBinding,
    /// Factors and their subgoals.
    pub factors: Vec<AbstractFactor>,
    /// The abstract state an episode starts in.
    pub start: AbstractState,
    /// One option per subgoal.
    pub options: Vec<SubgoalOption>,
    /// Per demonstration, the options it ran, in order (ids into `options`).
    pub demo_options: Vec<Vec<String>>,
}

/// The simulator an abstract MDP is built for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvBinding {
    /// The simulator, by name (`room`).
    pub env: Simulator,
    /// Per factor, per feature: its index in the simulator's observation.
    pub observation_index: Vec<Vec<usize>>,
}

/// A factor of the abstract MDP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbstractFactor {
    /// Factor name.
    pub name: String,
    /// Its features (observation names).
    pub features: Vec<String>,
    /// Subgoal ids of this factor, in the order of subgoals.json.
    pub subgoals: Vec<String>,
}

/// Per factor, the index (into that factor's `subgoals`) of the subgoal last reached; `None`
/// is the factor's start.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct AbstractState(pub Vec<Option<usize>>);

/// How an option rewards its policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntrinsicReward {
    /// Reward per unit of distance to the target gained in a step.
    pub scale: f64,
    /// Reward on reaching the target.
    pub bonus: f64,
}

/// The option that reaches one subgoal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubgoalOption {
    /// The subgoal id (`factor/K`), also the option's id.
    pub id: String,
    /// Index of its factor.
    pub factor: usize,
    /// Index of its subgoal within the factor.
    pub subgoal: usize,
    /// The subgoal's centre, in the factor's features.
    pub target: Vec<f64>,
    /// Reached when the distance to `target` is below this.
    pub threshold: f64,
    /// Its intrinsic reward.
    pub reward: IntrinsicReward,
}

impl SubgoalOption {
    /// The target's values at their observation indices.
    pub fn target_in_observation<'a>(&'a self, amdp: &'a AbstractMdp) -> impl Iterator<Item = (usize, f64)> + 'a {
        amdp.binding.observation_index[self.factor].iter().copied().zip(self.target.iter().copied())
    }

    /// Distance from the observation's factor features to the target.
    pub fn distance(&self, amdp: &AbstractMdp, observation: &[f64]) -> f64 {
        self.target_in_observation(amdp).map(|(i, c)| (observation[i] - c).powi(2)).sum::<f64>().sqrt()
    }

    /// True when the observation is within the threshold of the target.
    pub fn reached(&self, amdp: &AbstractMdp, observation: &[f64]) -> bool {
        self.distance(amdp, observation) < self.threshold
    }

    /// The most intrinsic return that can still be collected from `observation`, at any
    /// discount in (0, 1]: the bonus plus the scaled distance left (the discounted sum of
    /// distance gains from a state telescopes to at most its distance; penalties only lower it).
    pub fn return_bound(&self, amdp: &AbstractMdp, observation: &[f64]) -> f64 {
        self.reward.bonus + self.reward.scale * self.distance(amdp, observation)
    }

    /// The intrinsic reward of a step from `before` to `after`.
    pub fn intrinsic_reward(&self, amdp: &AbstractMdp, before: &[f64], after: &[f64]) -> f64 {
        let gained = self.distance(amdp, before) - self.distance(amdp, after);
        self.reward.scale * gained + if self.reached(amdp, after) { self.reward.bonus } else { 0.0 }
    }
}

impl AbstractMdp {
    /// The option with id `id`.
    pub fn option(&self, id: &str) -> Option<&SubgoalOption> {
        self.options.iter().find(|o| o.id == id)
    }

    /// True when `option` may start in `state`: its subgoal does not already hold.
    pub fn can_start(&self, state: &AbstractState, option: &SubgoalOption) -> bool {
        state.0[option.factor] != Some(option.subgoal)
    }

    /// The options whose subgoals the step from `before` to `after` reached (they did not hold
    /// before it), by index: the options that experience sharing gives the steps to.
    pub fn newly_reached(&self, before: &[f64], after: &[f64]) -> Vec<usize> {
        (0..self.options.len())
            .filter(|&o| self.options[o].reached(self, after) && !self.options[o].reached(self, before))
            .collect()
    }

    /// The options that may start in `state`, by index.
    pub fn allowed(&self, state: &AbstractState) -> Vec<usize> {
        (0..self.options.len()).filter(|&o| self.can_start(state, &self.options[o])).collect()
    }

    /// The abstract state after observing `observation` in `state`: each factor moves to the
    /// nearest of its subgoals the observation is within the threshold of, if any.
    pub fn next_state(&self, state: &AbstractState, observation: &[f64]) -> AbstractState {
        let mut next = state.clone();
        for (f, _) in self.factors.iter().enumerate() {
            let nearest = self
                .options
                .iter()
                .filter(|o| o.factor == f)
                .map(|o| (o.distance(self, observation), o))
                .filter(|(d, o)| *d < o.threshold)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, o)) = nearest {
                next.0[f] = Some(o.subgoal);
            }
        }
        next
    }

    /// Number of abstract states: the product over factors of (subgoals + 1).
    pub fn n_states(&self) -> usize {
        self.factors.iter().map(|f| f.subgoals.len() + 1).product()
    }

    /// `state` as options.csv and eval write it: per factor the id of the subgoal last reached,
    /// or `-` at the factor's start, separated by spaces (`x+y/3 has_key/0`).
    pub fn state_name(&self, state: &AbstractState) -> String {
        let names: Vec<&str> = self
            .factors
            .iter()
            .zip(&state.0)
            .map(|(factor, s)| s.and_then(|k| factor.subgoals.get(k)).map_or("-", String::as_str))
            .collect();
        names.join(" ")
    }

    /// Reads and validates amdp.json.
    pub fn read(path: &Path) -> Result<Self> {
        let amdp: AbstractMdp = read_json(path)?;
        amdp.validate().map_err(|(field, message)| Error::malformed(crate::io::input_name(path), field, message))?;
        Ok(amdp)
    }

    /// Binds the abstract MDP (read from `path`) to `env`, the `simulator`, then checks it as
    /// [`Self::check_env`] does.
    ///
    /// One pair of simulators shares coordinates: the built-in room reads its features from the
    /// real game's RAM addresses, so an abstract MDP built on the room binds to the real game
    /// (and back), each factor feature found there by name (the question issue 14 asks: does
    /// an abstraction learned in the simulator carry over?).
    pub fn bind(&mut self, path: &Path, env: &dyn crate::env::Env, simulator: Simulator) -> Result<()> {
        let names = env.feature_names();
        let room_or_game = |s: Simulator| matches!(s, Simulator::Room | Simulator::Ale);
        if self.binding.env != simulator && room_or_game(self.binding.env) && room_or_game(simulator) {
            let whose = format!("built for {}: {simulator}", self.binding.env);
            let indices = self
                .factors
                .iter()
                .enumerate()
                .map(|(f, factor)| feature_indices(path, f, &factor.features, names, &whose))
                .collect::<Result<Vec<_>>>()?;
            self.binding = EnvBinding { env: simulator, observation_index: indices };
        }
        self.check_env(path, env, simulator)
    }

    /// Checks that the abstract MDP (read from `path`) was built for `env`, the `simulator`:
    /// the same simulator, and each factor feature where the binding says it is.
    pub fn check_env(&self, path: &Path, env: &dyn crate::env::Env, simulator: Simulator) -> Result<()> {
        if self.binding.env != simulator {
            return Err(Error::malformed(
                path,
                "binding.env",
                format!("built for the {} simulator, not {simulator}", self.binding.env),
            ));
        }
        let names = env.feature_names();
        for (f, factor) in self.factors.iter().enumerate() {
            for (j, feature) in factor.features.iter().enumerate() {
                let i = self.binding.observation_index[f][j];
                if names.get(i) != Some(&feature.as_str()) {
                    return Err(Error::malformed(
                        path,
                        format!("factors[{f}].features[{j}]"),
                        format!(
                            "the {simulator} simulator has no feature \"{feature}\" at observation index {i}; it has: {}",
                            names.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Writes amdp.json atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }

    /// Checks that every part refers to parts that exist; the error names the field.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let fail = |field: String, message: String| Err((field, message));
        if self.version != AMDP_VERSION {
            return fail(
                "version".into(),
                format!("version {} is not supported; this hsg reads version {AMDP_VERSION}", self.version),
            );
        }
        if self.binding.observation_index.len() != self.factors.len() {
            return fail(
                "binding.observation_index".into(),
                format!("{} entries for {} factors", self.binding.observation_index.len(), self.factors.len()),
            );
        }
        for (f, factor) in self.factors.iter().enumerate() {
            if self.binding.observation_index[f].len() != factor.features.len() {
                return fail(
                    format!("binding.observation_index[{f}]"),
                    format!("expected {} indices, one per feature of factor {}", factor.features.len(), factor.name),
                );
            }
        }
        if self.start.0.len() != self.factors.len() {
            return fail("start".into(), format!("expected {} values, one per factor", self.factors.len()));
        }
        for (f, s) in self.start.0.iter().enumerate() {
            if let Some(k) = s {
                if *k >= self.factors[f].subgoals.len() {
                    return fail(
                        format!("start[{f}]"),
                        format!("factor {} has {} subgoals", self.factors[f].name, self.factors[f].subgoals.len()),
                    );
                }
            }
        }
        for (i, o) in self.options.iter().enumerate() {
            let Some(factor) = self.factors.get(o.factor) else {
                return fail(format!("options[{i}].factor"), format!("there are {} factors", self.factors.len()));
            };
            if factor.subgoals.get(o.subgoal) != Some(&o.id) {
                return fail(
                    format!("options[{i}].subgoal"),
                    format!("subgoal {} of factor {} is not {}", o.subgoal, factor.name, o.id),
                );
            }
            if o.target.len() != factor.features.len() || o.target.iter().any(|v| !v.is_finite()) {
                return fail(
                    format!("options[{i}].target"),
                    format!("expected {} finite values", factor.features.len()),
                );
            }
            if !(o.threshold.is_finite() && o.threshold > 0.0) {
                return fail(format!("options[{i}].threshold"), format!("must be > 0, got {}", o.threshold));
            }
            if !(o.reward.scale.is_finite() && o.reward.bonus.is_finite()) {
                return fail(format!("options[{i}].reward"), "expected finite numbers".into());
            }
        }
        for (d, seq) in self.demo_options.iter().enumerate() {
            for (k, id) in seq.iter().enumerate() {
                if self.option(id).is_none() {
                    return fail(format!("demo_options[{d}][{k}]"), format!("no option \"{id}\""));
                }
            }
        }
        Ok(())
    }
}

/// Where each of factor `f`'s `features` lies among a simulator's feature `names`; a missing one
/// is an error naming `path`, the field and `whose` list it is missing from.
pub(crate) fn feature_indices(
    path: &Path,
    f: usize,
    features: &[String],
    names: &[&str],
    whose: &str,
) -> Result<Vec<usize>> {
    features
        .iter()
        .enumerate()
        .map(|(j, feature)| {
            names.iter().position(|n| n == feature).ok_or_else(|| {
                Error::malformed(
                    path,
                    format!("factors[{f}].features[{j}]"),
                    format!("{whose} has no feature \"{feature}\"; it has: {}", names.join(", ")),
                )
            })
        })
        .collect()
}
