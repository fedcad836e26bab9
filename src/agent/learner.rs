//! The one interface between Algorithm 1 ([`crate::train`]) and the learner of an option (or of
//! the flat agent): act, record a step's outcome, learn (each learner on its own schedule,
//! inside `record`), share experience where the learner can, save and load weights files,
//! checkpoint and restore. DQN ([`Dqn`]) serves the room's discrete actions, PPO
//! ([`PpoOption`]) the ant's continuous ones; the training loop, eval, metrics and checkpoints
//! are written once against this trait.

use std::path::Path;

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::dqn::Dqn;
use super::egocentric::EgocentricTarget;
use super::ppo::Ppo;
use super::replay::Experience;
use super::tensors::TensorFile;
use crate::env::Action;
use crate::error::{Error, Result};

/// How a step of a learner's own trajectory ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepEnd {
    /// The call goes on.
    Continues,
    /// The call ended in a terminal state (its subgoal reached, the robot fell, a life lost):
    /// worth nothing after.
    Terminal,
    /// The call was cut short (timed out, the episode truncated, the budget ran out): the rest
    /// is the value's guess.
    Truncated,
}

/// The outcome of one step a learner chose, as it learns from it.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// The observation the action was chosen at.
    pub observation: &'a [f64],
    /// The action, as the learner returned it.
    pub action: &'a Action,
    /// The learner's reward (an option's intrinsic reward; the flat agent's extrinsic one).
    pub reward: f64,
    /// The observation after the step.
    pub next_observation: &'a [f64],
    /// Whether the learner's trajectory ends here.
    pub end: StepEnd,
}

/// How a learner acts in evaluation (`hsg eval`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvalPolicy {
    /// DQN: epsilon-greedy with this epsilon. PPO: its mean action, whatever the epsilon
    /// (what baselines evaluate; epsilon-greedy means nothing for a Gaussian policy).
    Epsilon(f64),
    /// As at the end of training, after `own_steps` of the learner's own steps (`hsg eval
    /// --as-trained`): DQN with its epsilon then, PPO sampling from its Gaussian.
    AsTrained {
        /// The learner's own steps in training (options/steps.json).
        own_steps: u64,
    },
}

/// A learner of one option: what call-and-return, experience sharing, checkpoints and eval
/// need of it. `stream` names the simulator a step is taken in (several may run at once,
/// `num_envs`): a learner with per-trajectory state (PPO) keeps one per stream.
pub trait OptionLearner: Send {
    /// The action for `observation` in training, exploring as the learner does.
    fn act(&mut self, stream: usize, observation: &[f64], rng: &mut ChaCha8Rng) -> Action;
    /// The outcome of the last action [`Self::act`] returned for `stream`; learns on schedule.
    fn record(&mut self, stream: usize, transition: &Transition<'_>, rng: &mut ChaCha8Rng);
    /// Whether the learner takes steps another option took (the paper's experience sharing;
    /// off-policy learners only).
    fn accepts_shared(&self) -> bool {
        false
    }
    /// Stores a step another option took (with this option's reward for it).
    fn share(&mut self, _experience: Experience) {}
    /// A call of this option in training ended, reaching its subgoal or not (h-DQN's
    /// controller sets its exploration from this).
    fn call_ended(&mut self, _reached: bool) {}
    /// The action in evaluation, as `policy` says.
    fn act_eval(&self, observation: &[f64], policy: EvalPolicy, rng: &mut ChaCha8Rng) -> Action;
    /// Its own steps so far.
    fn steps(&self) -> u64;
    /// Its networks as a weights file that says how to use them outside hsg (inputs, their
    /// scaling, the action space), to write or to keep aside as the best so far.
    fn weights(&self) -> TensorFile;
    /// Loads a weights file [`Self::weights`] wrote (checked against the learner's shapes).
    fn load(&mut self, path: &Path) -> Result<()>;
    /// Reads a weights file of this learner's shape without loading it (a kept best network).
    fn read_weights(&self, path: &Path) -> Result<TensorFile>;
    /// Writes everything its future depends on (between episodes).
    fn checkpoint(&self, path: &Path) -> Result<()>;
    /// Restores what [`Self::checkpoint`] wrote.
    fn restore(&mut self, path: &Path) -> Result<()>;
    /// What the learner is doing now, as (name, value) pairs for TensorBoard: its exploration
    /// and its last loss, where it has them.
    fn scalars(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
}

impl OptionLearner for Dqn {
    fn act(&mut self, _stream: usize, observation: &[f64], rng: &mut ChaCha8Rng) -> Action {
        Action::Discrete(Dqn::act(self, observation, rng))
    }

    fn record(&mut self, _stream: usize, t: &Transition<'_>, rng: &mut ChaCha8Rng) {
        let Action::Discrete(action) = *t.action else { return };
        let experience = Experience {
            observation: t.observation.to_vec(),
            action,
            reward: t.reward,
            next_observation: t.next_observation.to_vec(),
            done: t.end == StepEnd::Terminal,
        };
        self.observe(experience, rng);
    }

    fn accepts_shared(&self) -> bool {
        true
    }

    fn share(&mut self, experience: Experience) {
        Dqn::share(self, experience);
    }

    fn act_eval(&self, observation: &[f64], policy: EvalPolicy, rng: &mut ChaCha8Rng) -> Action {
        let epsilon = match policy {
            EvalPolicy::Epsilon(epsilon) => epsilon,
            EvalPolicy::AsTrained { own_steps } => self.params().epsilon(own_steps),
        };
        Action::Discrete(self.act_with(observation, epsilon, rng))
    }

    fn steps(&self) -> u64 {
        Dqn::steps(self)
    }

    fn weights(&self) -> TensorFile {
        Dqn::weights(self).to_file()
    }

    fn load(&mut self, path: &Path) -> Result<()> {
        Dqn::load(self, path)
    }

    fn read_weights(&self, path: &Path) -> Result<TensorFile> {
        Ok(Dqn::read_weights(self, path)?.to_file())
    }

    fn checkpoint(&self, path: &Path) -> Result<()> {
        Dqn::checkpoint(self, path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        Dqn::restore(self, path)
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        let mut out = vec![("epsilon", self.params().epsilon(Dqn::steps(self)))];
        out.extend(self.last_loss().map(|loss| ("loss", f64::from(loss))));
        out
    }
}

/// A PPO learner as an option of a simulator with continuous actions in `[low, high]`: the
/// Gaussian's sample is what it learns from, its clipped value is what the simulator gets
/// (baselines' ppo2 clips at the environment too).
pub struct PpoOption {
    /// The learner.
    pub ppo: Ppo,
    /// The observation's feature names (the weights file's `inputs`).
    pub inputs: Vec<String>,
    /// The action range.
    pub low: f64,
    /// The action range.
    pub high: f64,
    /// The target as the robot sees it, appended to every observation (`[ppo] egocentric_target`).
    pub target: Option<EgocentricTarget>,
}

impl PpoOption {
    fn clipped(&self, action: Vec<f64>) -> Action {
        Action::Continuous(action.into_iter().map(|a| a.clamp(self.low, self.high)).collect())
    }

    /// What the networks see of `observation`.
    fn input<'a>(&self, observation: &'a [f64]) -> std::borrow::Cow<'a, [f64]> {
        match &self.target {
            Some(t) => t.extend(observation).into(),
            None => observation.into(),
        }
    }
}

impl OptionLearner for PpoOption {
    fn act(&mut self, stream: usize, observation: &[f64], rng: &mut ChaCha8Rng) -> Action {
        let input = self.input(observation);
        let action = self.ppo.act(stream, &input, rng);
        self.clipped(action)
    }

    fn record(&mut self, stream: usize, t: &Transition<'_>, rng: &mut ChaCha8Rng) {
        let next = self.input(t.next_observation);
        self.ppo.record(stream, t.reward, t.end, &next, rng);
    }

    fn act_eval(&self, observation: &[f64], policy: EvalPolicy, rng: &mut ChaCha8Rng) -> Action {
        let input = self.input(observation);
        self.clipped(match policy {
            EvalPolicy::Epsilon(_) => self.ppo.mean_action(&input),
            EvalPolicy::AsTrained { .. } => self.ppo.sample_action(&input, rng),
        })
    }

    fn steps(&self) -> u64 {
        self.ppo.steps()
    }

    fn weights(&self) -> TensorFile {
        let mut file = self.ppo.weights_file(&self.inputs);
        file.metadata.insert("action_range".into(), format!("{},{}", self.low, self.high));
        file
    }

    fn load(&mut self, path: &Path) -> Result<()> {
        self.ppo.load(&TensorFile::read(path)?).map_err(|e| Error::unusable(path, e))
    }

    fn read_weights(&self, path: &Path) -> Result<TensorFile> {
        let file = TensorFile::read(path)?;
        self.ppo.check_weights(&file).map_err(|e| Error::unusable(path, e))?;
        Ok(file)
    }

    fn checkpoint(&self, path: &Path) -> Result<()> {
        self.ppo.checkpoint(path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        self.ppo.restore(path)
    }

    fn scalars(&self) -> Vec<(&'static str, f64)> {
        let log_std = self.ppo.log_std();
        let std = log_std.iter().map(|s| f64::from(*s).exp()).sum::<f64>() / log_std.len().max(1) as f64;
        let mut out =
            vec![("learning_rate", self.ppo.params().learning_rate_at(self.ppo.steps())), ("action_std", std)];
        out.extend(self.ppo.last_loss().map(|loss| ("loss", loss)));
        out
    }
}
