//! Meta-controllers: which option to run from an abstract state, and what they learn when a
//! call ends. One trait, [`MetaController`], that the episode runner (`train/rollout.rs`)
//! calls at the two moments of Algorithm 1, and its implementations, a file each:
//!
//! - [`QLearning`] (`q_learning.rs`): the paper's tabular SMDP Q-learning over (abstract state,
//!   option), epsilon-greedy among the options that may start (epsilon 0.1, learning rate 0.2,
//!   gamma 0.99: [`MetaParams`]).
//! - [`PolicyReuse`] (`policy_reuse.rs`): Q-learning that copies the demonstrations' choice with a
//!   probability decayed from 0.9 to 0 (probabilistic policy reuse).
//! - [`Fixed`] (`fixed.rs`): follows the demonstrations' option sequence, no learning.
//! - h-DQN's meta-controller, a DQN over the observation ([`crate::agent::hdqn::HdqnMeta`]).
//!
//! [`DemoChoices`] (`demo_choices.rs`): what the demonstrations chose in each abstract state,
//! which policy reuse copies and Q-learning's `demo_initiation` restricts to.
//!
//! Each simulator of a run is a `stream` (as for the option learners): the fixed sequence keeps
//! its place per stream.

mod demo_choices;
mod fixed;
mod policy_reuse;
mod q_learning;

pub use demo_choices::DemoChoices;
pub use fixed::{DemoSequence, Fixed};
pub use policy_reuse::{PolicyReuse, PolicyReuseParams};
pub use q_learning::{MetaParams, OptionOutcome, QEntry, QLearning, QTable};

use std::path::Path;

use rand_chacha::ChaCha8Rng;

use crate::amdp::{AbstractMdp, AbstractState};
use crate::error::Result;

/// Training (exploring and learning) or eval (playing, with `epsilon` the chance of a random
/// allowed option instead of the greedy one, for the meta-controllers that learn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Training: explore as the meta-controller's own schedule says, and learn.
    Train,
    /// Eval: greedy, or epsilon-greedy with `epsilon` > 0 (`hsg eval --meta-epsilon`).
    Eval {
        /// Probability of a random allowed option.
        epsilon: f64,
    },
}

/// Where an option is to be chosen.
#[derive(Debug, Clone, Copy)]
pub struct Decision<'a> {
    /// The simulator.
    pub stream: usize,
    /// The abstract state.
    pub state: &'a AbstractState,
    /// The simulator's observation (h-DQN chooses from it).
    pub observation: &'a [f64],
    /// The options that may start in `state`.
    pub allowed: &'a [usize],
    /// The option this simulator's last call of the episode ran (`None` at its start): h-DQN's
    /// reference code never calls the same subgoal twice in a row.
    pub previous: Option<usize>,
    /// Primitive steps of the run so far (the schedules of policy reuse and h-DQN).
    pub step: u64,
    /// Training or eval.
    pub phase: Phase,
}

/// The option a meta-controller called, and how the call counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Choice {
    /// The option (index into the abstract MDP's options).
    pub option: usize,
    /// The option acts without learning or counting as a call toward its subgoal: the fixed
    /// sequence's last option acting on after its subgoal (its subgoal holds, so its reward
    /// would pay the bonus every step) until the episode ends.
    pub acting_only: bool,
    /// The meta-controller learns from the call (not when h-DQN's pretraining drew it).
    pub teaches: bool,
}

impl Choice {
    /// An option chosen by the meta-controller, acting and learning as a call does.
    pub fn call(option: usize) -> Self {
        Choice { option, acting_only: false, teaches: true }
    }
}

/// A call that ended, as the meta-controller learns from it.
#[derive(Debug, Clone, Copy)]
pub struct CallOutcome<'a> {
    /// The simulator.
    pub stream: usize,
    /// The abstract MDP (the options allowed where the call ended).
    pub amdp: &'a AbstractMdp,
    /// The choice that started the call.
    pub choice: Choice,
    /// The abstract state and the observation where it started.
    pub start: &'a AbstractState,
    /// The observation where it started.
    pub start_observation: &'a [f64],
    /// It started where `start` is exact: the episode's start or the subgoal the previous call
    /// reached (see [`MetaParams::learn_only_at_subgoals`]).
    pub started_at_subgoal: bool,
    /// It reached its subgoal.
    pub reached: bool,
    /// Extrinsic reward discounted within the call: sum over its steps of gamma^i r_i.
    pub discounted_reward: f64,
    /// Extrinsic reward summed over the call.
    pub extrinsic_reward: f64,
    /// Primitive steps the call lasted.
    pub duration: u32,
    /// The abstract state and the observation where it ended.
    pub next_state: &'a AbstractState,
    /// The observation where it ended.
    pub next_observation: &'a [f64],
    /// The episode terminated with it (the task's end: a door, the goal, a fall, the last life;
    /// not a step limit's truncation, after which the state still has a value).
    pub terminated: bool,
    /// It lost a life (the episode may go on).
    pub lost_life: bool,
    /// The episode is over, terminated or truncated.
    pub over: bool,
    /// Training: the meta-controller learns from it (eval only keeps its place).
    pub learn: bool,
}

/// The meta-controller of call-and-return: asked for an option whenever none is running, told
/// how each call ended. Implementations keep what they learn and save it with the run.
pub trait MetaController: Send {
    /// A new episode starts in simulator `stream`.
    fn start_episode(&mut self, _stream: usize) {}

    /// The option to call (one of `at.allowed`); `None` ends the episode (none may start).
    fn choose(&mut self, at: &Decision<'_>, rng: &mut ChaCha8Rng) -> Option<Choice>;

    /// A call ended (in training and in eval).
    fn call_ended(&mut self, call: &CallOutcome<'_>, rng: &mut ChaCha8Rng);

    /// The agent in `stream` respawned after a lost life, in abstract state `state`.
    fn respawned(&mut self, _stream: usize, _state: &AbstractState) {}

    /// The option the meta-controller picks in abstract state `state` (among `allowed`) when it
    /// plays greedily, with its value where it has one (ties: the lowest index): the greedy
    /// route `hsg eval` reports. `None` where it chooses from the observation (h-DQN).
    fn greedy(&self, _state: &AbstractState, _allowed: &[usize]) -> Option<(usize, Option<f64>)> {
        None
    }

    /// The reward of an option's step when the meta-controller pays its options itself (h-DQN's
    /// internal critic), for a step that `reached` the subgoal or `failed` (a life lost, a
    /// fall); `None`: the abstract MDP's intrinsic reward.
    fn critic(&self, _reached: bool, _failed: bool) -> Option<f64> {
        None
    }

    /// Writes what a resumed run needs into the checkpoint folder `dir`.
    fn checkpoint(&self, _dir: &Path) -> Result<()> {
        Ok(())
    }

    /// Reads back what [`checkpoint`](Self::checkpoint) wrote.
    fn restore(&mut self, _dir: &Path) -> Result<()> {
        Ok(())
    }

    /// Writes what eval plays with into the finished run's folder.
    fn save(&self, _run_dir: &Path) -> Result<()> {
        Ok(())
    }

    /// Reads back what [`save`](Self::save) wrote (eval).
    fn load(&mut self, _run_dir: &Path) -> Result<()> {
        Ok(())
    }
}
