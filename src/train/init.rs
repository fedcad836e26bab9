//! Starting a run from a finished one (a config's `[init]`): its option networks, and with
//! `meta = true` its meta-controller, instead of fresh ones, the options fine-tuned or frozen.
//! The paper's reason for options learned from demonstrations is that they "can be reused when
//! solving different tasks within the same environment"; this is how a run reuses them.
//!
//! The two runs must agree on what the networks mean: the same subgoal options (ids, factors,
//! targets, thresholds) and the same inputs; a run that does not is refused, naming the first
//! difference. A reused option explores from `epsilon` (default `[dqn] epsilon_end`), not from
//! 1: it knows its subgoal already. Frozen options act and never learn (their weights files are
//! the source's byte for byte); only the meta-controller learns.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::rollout::Hierarchy;
use super::{MetaKind, TrainConfig};
use crate::agent::dqn::DqnParams;
use crate::agent::learner::{EvalPolicy, OptionLearner, Transition};
use crate::agent::replay::Experience;
use crate::agent::tensors::TensorFile;
use crate::amdp::AbstractMdp;
use crate::env::Action;
use crate::error::{Error, Result};

/// A config's `[init]`: where a run's networks start.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    /// A finished run's folder whose options/ID.safetensors the learners start from (none:
    /// fresh networks from the seed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from: Option<PathBuf>,
    /// What the loaded options do: learn on (`fine_tune`) or only act (`frozen`).
    pub options: Reuse,
    /// Also start the meta-controller from the run's (Q-learning and policy reuse: its
    /// meta.json; the fixed sequence has nothing to load).
    pub meta: bool,
    /// The loaded DQN options' exploration: epsilon from their first step on, decaying to
    /// `[dqn] epsilon_end` as configured (none: `epsilon_end` from the start).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsilon: Option<f64>,
}

/// What loaded options do in the new run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reuse {
    /// They learn on, as fresh options would.
    #[default]
    FineTune,
    /// They act with their loaded networks and never learn.
    Frozen,
}

impl InitConfig {
    /// Checks the settings: `Err((key, what is wrong))`.
    pub fn check(&self) -> std::result::Result<(), (&'static str, String)> {
        if self.from.is_none() && (self.meta || self.epsilon.is_some() || self.options == Reuse::Frozen) {
            return Err((
                "from",
                "init.meta, init.epsilon and init.options need init.from, the run to start from".into(),
            ));
        }
        if let Some(e) = self.epsilon {
            if !(0.0..=1.0).contains(&e) {
                return Err(("epsilon", "must lie in [0, 1]".into()));
            }
        }
        Ok(())
    }

    /// The DQN settings of the run's options: with `from`, epsilon starts at `epsilon` (else
    /// at `epsilon_end`) instead of `epsilon_start`.
    pub fn dqn_params(&self, dqn: &DqnParams) -> DqnParams {
        match self.from {
            Some(_) => DqnParams { epsilon_start: self.epsilon.unwrap_or(dqn.epsilon_end), ..dqn.clone() },
            None => dqn.clone(),
        }
    }
}

/// Loads `config.init.from`'s networks into `learners` (named `names`), and its meta-controller
/// into the hierarchy's with `init.meta`, after checking that the two runs' options agree.
pub(super) fn load(
    config: &TrainConfig,
    hierarchy: Option<&mut Hierarchy>,
    names: &[String],
    learners: &mut [Box<dyn OptionLearner>],
) -> Result<()> {
    let Some(from) = &config.init.from else { return Ok(()) };
    let source_config_path = from.join("config.toml");
    // Named by its key: the config may be layered and `--set`, and the run's own config.toml
    // is not written yet.
    let source = TrainConfig::read_run(&source_config_path).map_err(|e| match e {
        Error::Read { .. } => {
            Error::parameter("init.from", format!("{} is not a run of hsg train (no config.toml)", from.display()))
        }
        other => other,
    })?;
    let differs = |what: String| Error::parameter("init.from", format!("{}: {what}", from.display()));
    if (source.meta == MetaKind::Flat) != (config.meta == MetaKind::Flat) {
        return Err(differs("a flat run's network and a hierarchy's options do not stand in for each other".into()));
    }
    // The source's abstract MDP as written (not bound to its simulator: options trained in the
    // room may play the real game, whose features have the same names).
    if let (Some(h), Some(path)) =
        (hierarchy.as_deref(), source.amdp.as_ref().filter(|_| source.meta != MetaKind::Flat))
    {
        if let Some(what) = options_differ(&AbstractMdp::read(path)?, &h.amdp) {
            return Err(differs(what));
        }
    }
    for (learner, name) in learners.iter_mut().zip(names) {
        let path = from.join("options").join(format!("{name}.safetensors"));
        if !path.exists() {
            return Err(differs(format!("no {} (a finished run's networks)", path.display())));
        }
        let file = TensorFile::read(&path)?;
        let inputs = |f: &TensorFile| f.metadata.get("inputs").cloned().unwrap_or_default();
        let (there, here) = (inputs(&file), inputs(&learner.weights()));
        if there != here {
            return Err(differs(format!("option {name} sees {there} there, {here} here")));
        }
        learner.load(&path)?;
    }
    if let (true, Some(h)) = (config.init.meta, hierarchy) {
        h.meta.load(from)?;
    }
    Ok(())
}

/// The first difference between two abstract MDPs' options, said for a user (`None`: the same).
fn options_differ(there: &AbstractMdp, here: &AbstractMdp) -> Option<String> {
    let ids = |a: &AbstractMdp| a.options.iter().map(|o| o.id.clone()).collect::<Vec<_>>().join(", ");
    if there.options.len() != here.options.len() {
        return Some(format!(
            "its abstract MDP has {} options ({}), this one {} ({})",
            there.options.len(),
            ids(there),
            here.options.len(),
            ids(here)
        ));
    }
    for (a, b) in there.options.iter().zip(&here.options) {
        let close =
            a.target.len() == b.target.len() && a.target.iter().zip(&b.target).all(|(x, y)| (x - y).abs() < 1e-9);
        if a.id != b.id || !close || a.threshold != b.threshold {
            return Some(format!(
                "option {} targets {:?} within {} there, option {} targets {:?} within {} here",
                a.id, a.target, a.threshold, b.id, b.target, b.threshold
            ));
        }
    }
    let features = |a: &AbstractMdp| a.factors.iter().map(|f| f.features.join("+")).collect::<Vec<_>>();
    (features(there) != features(here))
        .then(|| format!("factors {:?} there, {:?} here", features(there), features(here)))
}

/// An option that acts with its network and never learns (`init.options = "frozen"`).
pub struct Frozen(pub Box<dyn OptionLearner>);

impl OptionLearner for Frozen {
    fn act(&mut self, stream: usize, observation: &[f64], rng: &mut rand_chacha::ChaCha8Rng) -> Action {
        self.0.act(stream, observation, rng)
    }

    fn record(&mut self, _stream: usize, _transition: &Transition<'_>, _rng: &mut rand_chacha::ChaCha8Rng) {}

    fn share(&mut self, _experience: Experience) {}

    fn act_eval(&self, observation: &[f64], policy: EvalPolicy, rng: &mut rand_chacha::ChaCha8Rng) -> Action {
        self.0.act_eval(observation, policy, rng)
    }

    fn steps(&self) -> u64 {
        self.0.steps()
    }

    fn weights(&self) -> TensorFile {
        self.0.weights()
    }

    fn load(&mut self, path: &Path) -> Result<()> {
        self.0.load(path)
    }

    fn read_weights(&self, path: &Path) -> Result<TensorFile> {
        self.0.read_weights(path)
    }

    fn checkpoint(&self, path: &Path) -> Result<()> {
        self.0.checkpoint(path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        self.0.restore(path)
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        self.0.scalars()
    }
}
