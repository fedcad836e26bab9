//! PPO (Schulman et al. 2017) for continuous actions, as OpenAI baselines' ppo2 runs MuJoCo, which
//! the paper used for the ant's options; one learner per option.
//!
//! Read top to bottom: [`PpoParams`] (baselines' MuJoCo defaults and the paper's per-option
//! learning-rate decay), [`RunningMeanStd`] (their VecNormalize: observations normalised, rewards
//! scaled by the running spread of the discounted return), the learner [`Ppo`] (act, record,
//! learn on each full rollout), and the two pieces with exact tests: [`gae`] and
//! [`minibatch_gradient`] (the clipped surrogate, the clipped value loss and the entropy bonus,
//! differentiated by hand with respect to the networks' outputs; backpropagation does the rest).
//!
//! A rollout is made of the learner's own steps, across its calls: each step says how it ended
//! ([`StepEnd`]): a call that reached its subgoal or fell is terminal (no bootstrap); one that
//! timed out, or a rollout that fills in the middle of a call, bootstraps from the value of the
//! observation it stopped at. Several simulators may run the same option at once (`num_envs`):
//! each is a *stream* with its own pending step, its own running return for reward scaling and
//! its own trajectory; the steps are stored as they come and grouped by stream for GAE.

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use std::path::Path;

use super::adam::Adam;
use super::backend::{Backend, Device, Passes};
use super::learner::StepEnd;
use super::mlp::{Activation, Mlp};
use super::tensors::{Array, TensorFile};
use crate::error::{Error, Result};

/// Hyperparameters of one PPO learner. Defaults: baselines' ppo2 MuJoCo settings (Dhariwal et
/// al. 2017), and the paper's decay of each option's learning rate from 1x to 0.1x over its
/// first 2 million steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoParams {
    /// Widths of the hidden layers of the policy and of the value network (tanh).
    pub hidden: Vec<usize>,
    /// Own steps per rollout (baselines' nsteps x nenvs: 2,048).
    pub rollout_steps: usize,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Minibatches per pass.
    pub minibatches: usize,
    /// Discount.
    pub gamma: f64,
    /// GAE's lambda.
    pub gae_lambda: f64,
    /// Clip range of the probability ratio (and of the value's change).
    pub clip: f64,
    /// Weight of the value loss.
    pub value_coef: f64,
    /// Weight of the entropy bonus (0 for MuJoCo).
    pub entropy_coef: f64,
    /// Adam's step size at the start.
    pub learning_rate: f64,
    /// Adam's epsilon (baselines: 1e-5).
    pub adam_eps: f64,
    /// Largest global L2 norm of a gradient.
    pub max_grad_norm: f64,
    /// Own steps over which the learning rate decays linearly to `lr_final_fraction` of its
    /// start (the paper: each option over its first 2M steps).
    pub lr_decay_steps: u64,
    /// The learning rate's final multiplier.
    pub lr_final_fraction: f64,
    /// The log standard deviation of the policy's Gaussian at the start (baselines: 0, std 1),
    /// the same for every action.
    pub initial_log_std: f64,
    /// Passes of behaviour cloning over the demonstrations' (observation, action) pairs before
    /// training (config `demos`; 0: none, the paper's setting).
    pub bc_epochs: usize,
    /// Adam's step size for behaviour cloning.
    pub bc_learning_rate: f64,
    /// Pairs per behaviour-cloning minibatch (and per demo term of a PPO minibatch).
    pub bc_batch_size: usize,
    /// The least the log standard deviation may become (an update that goes below is clamped;
    /// -20: no floor in practice). With the entropy bonus at 0, PPO shrinks the ant options' std
    /// to about 0.01, after which their success declined.
    pub min_log_std: f64,
    /// Weight of a demo term in every PPO minibatch's loss (Rajeswaran et al. 2018's DAPG, in
    /// its behaviour-cloning form): the mean squared error of the policy's mean on
    /// `bc_batch_size` demonstrated pairs, which keeps the fine-tuned policy near the
    /// demonstrated gait (0: none).
    pub demo_loss_weight: f64,
    /// Each option's (and the flat agent's) target also as the torso sees it: how far ahead
    /// and to its left (two more inputs; [`crate::agent::egocentric`]). Beyond the paper, whose
    /// options see the ant's state alone (false).
    pub egocentric_target: bool,
    /// Normalise observations by their running mean and spread (VecNormalize's `ob`).
    pub normalize_observations: bool,
    /// Divide rewards by the running spread of the discounted return (VecNormalize's `ret`).
    pub scale_rewards: bool,
    /// Scaled rewards are clipped to [-reward_clip, reward_clip] (VecNormalize's `cliprew`, 10).
    /// It bounds a large penalty: the ant's fall (-100, about -50 scaled) counts as -10.
    pub reward_clip: f64,
    /// Where the training passes run: `rust` (default) or `torch` (feature `torch`).
    pub backend: Backend,
    /// `cpu` or, with the torch backend, `cuda`.
    pub device: Device,
}

impl Default for PpoParams {
    fn default() -> Self {
        PpoParams {
            hidden: vec![64, 64],
            rollout_steps: 2048,
            epochs: 10,
            minibatches: 32,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip: 0.2,
            value_coef: 0.5,
            entropy_coef: 0.0,
            learning_rate: 3e-4,
            adam_eps: 1e-5,
            max_grad_norm: 0.5,
            lr_decay_steps: 2_000_000,
            lr_final_fraction: 0.1,
            initial_log_std: 0.0,
            bc_epochs: 0,
            bc_learning_rate: 1e-3,
            bc_batch_size: 64,
            demo_loss_weight: 0.0,
            min_log_std: -20.0,
            egocentric_target: false,
            normalize_observations: true,
            scale_rewards: true,
            reward_clip: 10.0,
            backend: Backend::Rust,
            device: Device::Cpu,
        }
    }
}

impl PpoParams {
    /// Checks the parameters before any learner is made: `Err((key, what is wrong))` names the
    /// first bad one.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        use super::params::{at_least_zero, first_failure, positive, unit, widths};
        let checks: [(&'static str, bool, &str); 20] = [
            ("hidden", widths(&self.hidden), "must list one or more widths > 0"),
            ("rollout_steps", self.rollout_steps > 0, "must be at least 1"),
            ("epochs", self.epochs > 0, "must be at least 1"),
            (
                "minibatches",
                self.minibatches > 0 && self.minibatches <= self.rollout_steps,
                "must lie in 1..=rollout_steps",
            ),
            ("gamma", unit(self.gamma), "must lie in [0, 1]"),
            ("gae_lambda", unit(self.gae_lambda), "must lie in [0, 1]"),
            ("clip", positive(self.clip), "must be a number > 0"),
            ("value_coef", at_least_zero(self.value_coef), "must be a number >= 0"),
            ("entropy_coef", at_least_zero(self.entropy_coef), "must be a number >= 0"),
            ("learning_rate", positive(self.learning_rate), "must be a number > 0"),
            ("adam_eps", positive(self.adam_eps), "must be a number > 0"),
            ("max_grad_norm", positive(self.max_grad_norm), "must be a number > 0"),
            ("lr_decay_steps", self.lr_decay_steps > 0, "must be at least 1"),
            ("lr_final_fraction", unit(self.lr_final_fraction), "must lie in [0, 1]"),
            ("initial_log_std", (-5.0..=2.0).contains(&self.initial_log_std), "must lie in [-5, 2]"),
            ("bc_learning_rate", positive(self.bc_learning_rate), "must be a number > 0"),
            ("bc_batch_size", self.bc_batch_size > 0, "must be at least 1"),
            ("demo_loss_weight", at_least_zero(self.demo_loss_weight), "must be a number >= 0"),
            ("reward_clip", positive(self.reward_clip), "must be a number > 0"),
            (
                "min_log_std",
                self.min_log_std.is_finite() && self.min_log_std <= self.initial_log_std,
                "must be a number <= initial_log_std",
            ),
        ];
        first_failure(&checks)?;
        super::backend::check(self.backend, self.device)
    }

    /// The learning rate after `steps` of the learner's own steps.
    pub fn learning_rate_at(&self, steps: u64) -> f64 {
        super::params::decayed_learning_rate(self.learning_rate, self.lr_final_fraction, self.lr_decay_steps, steps)
    }
}

/// A running mean and variance (Chan et al.'s parallel update), as baselines' RunningMeanStd:
/// the count starts at 1e-4, so the first observation does not divide by zero.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    /// Per dimension, the mean.
    pub mean: Vec<f64>,
    /// Per dimension, the variance.
    pub var: Vec<f64>,
    /// Observations seen (plus 1e-4).
    pub count: f64,
}

impl RunningMeanStd {
    /// Zero mean, unit variance, over `dim` dimensions.
    pub fn new(dim: usize) -> Self {
        RunningMeanStd { mean: vec![0.0; dim], var: vec![1.0; dim], count: 1e-4 }
    }

    /// Adds one observation.
    pub fn update(&mut self, x: &[f64]) {
        let total = self.count + 1.0;
        for ((m, v), &xi) in self.mean.iter_mut().zip(&mut self.var).zip(x) {
            let delta = xi - *m;
            let new_mean = *m + delta / total;
            // M2 of both parts plus the shift between their means (the batch's own M2 is 0).
            let m2 = *v * self.count + delta * delta * self.count / total;
            *m = new_mean;
            *v = m2 / total;
        }
        self.count = total;
    }

    /// `x` normalised and clipped to [-10, 10], as VecNormalize does.
    pub fn normalize(&self, x: &[f64]) -> Vec<f32> {
        x.iter()
            .zip(&self.mean)
            .zip(&self.var)
            .map(|((xi, m), v)| ((xi - m) / (v + 1e-8).sqrt()).clamp(-10.0, 10.0) as f32)
            .collect()
    }
}

/// Generalised advantage estimates and returns (advantage + value) of one rollout.
///
/// `bootstrap[t]` is the value of the observation after step `t`, used where the trajectory is
/// cut there ([`StepEnd::Truncated`], or the rollout's last step when it [`StepEnd::Continues`]);
/// within a trajectory the next step's value is used, and a terminal step has none.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    ends: &[StepEnd],
    bootstrap: &[f64],
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    let mut advantages = vec![0.0; n];
    let mut next_advantage = 0.0;
    for t in (0..n).rev() {
        let last = t + 1 == n;
        let (next_value, chained) = match ends[t] {
            StepEnd::Terminal => (0.0, false),
            StepEnd::Truncated => (bootstrap[t], false),
            StepEnd::Continues if last => (bootstrap[t], false),
            StepEnd::Continues => (values[t + 1], true),
        };
        let delta = rewards[t] + gamma * next_value - values[t];
        advantages[t] = delta + if chained { gamma * lambda * next_advantage } else { 0.0 };
        next_advantage = advantages[t];
    }
    let returns = advantages.iter().zip(values).map(|(a, v)| a + v).collect();
    (advantages, returns)
}

/// One sample of a minibatch, as the loss needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The action taken (before clipping to the simulator's range).
    pub action: Vec<f32>,
    /// Its log-probability under the policy that took it.
    pub old_log_prob: f64,
    /// The value the network gave the observation then.
    pub old_value: f64,
    /// The advantage, normalised over the minibatch.
    pub advantage: f64,
    /// The return target.
    pub ret: f64,
}

/// The log-density of `action` under a diagonal Gaussian.
pub fn log_prob(action: &[f32], mean: &[f32], log_std: &[f32]) -> f64 {
    let half_log_two_pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    action
        .iter()
        .zip(mean)
        .zip(log_std)
        .map(|((&a, &m), &s)| {
            let z = (f64::from(a) - f64::from(m)) / f64::from(s).exp();
            -0.5 * z * z - f64::from(s) - half_log_two_pi
        })
        .sum()
}

/// The loss of ppo2 on a minibatch and its gradient with respect to the policy's means
/// (`[b, actions]`), the log standard deviations and the values (`[b]`):
/// mean over samples of max(-A r, -A clip(r, 1 - c, 1 + c)) + value_coef x 0.5 max((v - R)^2,
/// (v_clipped - R)^2) - entropy_coef x entropy, with r = exp(log p - old log p) and v_clipped =
/// old v + clip(v - old v, -c, c). Returns (loss, d mean, d log_std, d value).
pub fn minibatch_gradient(
    means: &[f32],
    log_std: &[f32],
    values: &[f32],
    samples: &[Sample],
    params: &PpoParams,
) -> (f64, Vec<f32>, Vec<f32>, Vec<f32>) {
    let (b, k) = (samples.len(), log_std.len());
    let inv_b = 1.0 / b as f64;
    let clip = params.clip;
    let mut loss = 0.0;
    let mut d_mean = vec![0f32; b * k];
    let mut d_log_std = vec![0f64; k];
    let mut d_value = vec![0f32; b];
    for (i, s) in samples.iter().enumerate() {
        let mean = &means[i * k..(i + 1) * k];
        let ratio = (log_prob(&s.action, mean, log_std) - s.old_log_prob).exp();
        let (unclipped, clipped) = (-s.advantage * ratio, -s.advantage * ratio.clamp(1.0 - clip, 1.0 + clip));
        // d/d ratio of the larger term: the clipped one is flat where it clips.
        let d_ratio = if unclipped >= clipped { -s.advantage } else { 0.0 };
        loss += unclipped.max(clipped) * inv_b;
        // d ratio / d log p = ratio; d log p / d mean_j = z_j / std_j; / d log_std_j = z_j^2 - 1.
        let g = d_ratio * ratio * inv_b;
        for j in 0..k {
            let std = f64::from(log_std[j]).exp();
            let z = (f64::from(s.action[j]) - f64::from(mean[j])) / std;
            d_mean[i * k + j] = (g * z / std) as f32;
            d_log_std[j] += g * (z * z - 1.0);
        }
        let v = f64::from(values[i]);
        let v_clipped = s.old_value + (v - s.old_value).clamp(-clip, clip);
        let (plain, clipped) = ((v - s.ret).powi(2), (v_clipped - s.ret).powi(2));
        loss += params.value_coef * 0.5 * plain.max(clipped) * inv_b;
        let inside = (v - s.old_value).abs() < clip;
        let dv = if plain >= clipped {
            v - s.ret
        } else if inside {
            v_clipped - s.ret
        } else {
            0.0
        };
        d_value[i] = (params.value_coef * dv * inv_b) as f32;
    }
    // A diagonal Gaussian's entropy: sum_j log_std_j + 0.5 ln(2 pi e), the same for every sample.
    let entropy: f64 =
        log_std.iter().map(|&s| f64::from(s) + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()).sum();
    loss -= params.entropy_coef * entropy;
    let d_log_std = d_log_std.into_iter().map(|d| (d - params.entropy_coef) as f32).collect();
    (loss, d_mean, d_log_std, d_value)
}

/// The steps of the current rollout.
#[derive(Debug, Clone, Default, PartialEq)]
struct Rollout {
    /// Normalised observations, `[n, obs]`.
    observations: Vec<f32>,
    actions: Vec<f32>,
    log_probs: Vec<f64>,
    values: Vec<f64>,
    /// Scaled rewards.
    rewards: Vec<f64>,
    ends: Vec<StepEnd>,
    bootstrap: Vec<f64>,
    /// The stream (simulator) each step was taken in.
    streams: Vec<usize>,
}

impl Rollout {
    fn len(&self) -> usize {
        self.rewards.len()
    }

    /// The steps reordered stream by stream (each stream's steps in their order), so that
    /// consecutive steps of one trajectory are neighbours for [`gae`].
    fn grouped_by_stream(self) -> Rollout {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.streams[i]); // stable: each stream keeps its order
        if order.iter().enumerate().all(|(i, &j)| i == j) {
            return self;
        }
        let (d, k) = (self.observations.len() / self.len().max(1), self.actions.len() / self.len().max(1));
        let mut out = Rollout::default();
        for &i in &order {
            out.observations.extend_from_slice(&self.observations[i * d..(i + 1) * d]);
            out.actions.extend_from_slice(&self.actions[i * k..(i + 1) * k]);
            out.log_probs.push(self.log_probs[i]);
            out.values.push(self.values[i]);
            out.rewards.push(self.rewards[i]);
            out.ends.push(self.ends[i]);
            out.bootstrap.push(self.bootstrap[i]);
            out.streams.push(self.streams[i]);
        }
        out
    }
}

/// One simulator's place in the learner: the step waiting for its reward, the running
/// discounted return of its call (reward scaling) and the trajectory still open in the rollout.
#[derive(Debug, Clone, Default, PartialEq)]
struct Stream {
    pending: Option<Pending>,
    running_return: f64,
    /// The rollout index of its last step while that step's trajectory goes on, and the
    /// observation after it (the bootstrap if the rollout fills first).
    open: Option<(usize, Vec<f64>)>,
}

/// The step [`Ppo::act`] took, waiting for its reward.
#[derive(Debug, Clone, PartialEq)]
struct Pending {
    observation: Vec<f32>,
    action: Vec<f32>,
    log_prob: f64,
    value: f64,
}

/// A PPO learner: a tanh policy network for the Gaussian's mean with a state-independent log
/// standard deviation, a separate tanh value network, one Adam over all of them.
pub struct Ppo {
    params: PpoParams,
    policy: Mlp,
    log_std: Vec<f32>,
    value: Mlp,
    policy_passes: Passes,
    value_passes: Passes,
    optimizer: Adam,
    observation_stats: RunningMeanStd,
    return_stats: RunningMeanStd,
    rollout: Rollout,
    streams: Vec<Stream>,
    /// Demonstrated (observation, action) pairs for the demo term (`demo_loss_weight`).
    demonstrations: Vec<(Vec<f64>, Vec<f64>)>,
    steps: u64,
    updates: u64,
    /// The mean minibatch loss of the last update (TensorBoard's; not checkpointed).
    last_loss: Option<f64>,
}

impl Ppo {
    /// A fresh learner for `observation_dim` inputs and `action_dim` actions, with baselines'
    /// orthogonal initialisation drawn from `rng` (gains sqrt 2 for hidden layers, 0.01 for the
    /// policy's output, 1 for the value's; log std 0).
    pub fn new(params: PpoParams, observation_dim: usize, action_dim: usize, rng: &mut impl Rng) -> Self {
        let sizes = |out: usize| {
            let mut s = vec![observation_dim];
            s.extend(&params.hidden);
            s.push(out);
            s
        };
        let gains = |last: f32| {
            let mut g = vec![std::f32::consts::SQRT_2; params.hidden.len()];
            g.push(last);
            g
        };
        let policy = Mlp::orthogonal(&sizes(action_dim), Activation::Tanh, &gains(0.01), rng);
        let value = Mlp::orthogonal(&sizes(1), Activation::Tanh, &gains(1.0), rng);
        let n = policy.parameters().len() + action_dim + value.parameters().len();
        let mut optimizer = Adam::new(n, params.learning_rate, params.max_grad_norm);
        let initial_log_std = params.initial_log_std as f32;
        optimizer.eps = params.adam_eps;
        Ppo {
            policy_passes: Passes::new(params.backend, params.device, &policy),
            value_passes: Passes::new(params.backend, params.device, &value),
            params,
            log_std: vec![initial_log_std; action_dim],
            policy,
            value,
            optimizer,
            observation_stats: RunningMeanStd::new(observation_dim),
            return_stats: RunningMeanStd::new(1),
            rollout: Rollout::default(),
            streams: Vec::new(),
            demonstrations: Vec::new(),
            steps: 0,
            updates: 0,
            last_loss: None,
        }
    }

    fn normalized(&self, observation: &[f64]) -> Vec<f32> {
        if self.params.normalize_observations {
            self.observation_stats.normalize(observation)
        } else {
            observation.iter().map(|&x| x as f32).collect()
        }
    }

    /// The policy's mean action for `observation` (deterministic; evaluation).
    pub fn mean_action(&self, observation: &[f64]) -> Vec<f64> {
        let x = self.normalized(observation);
        self.policy.forward(&x, 1).into_iter().map(f64::from).collect()
    }

    /// A sampled action for `observation` without learning from it (evaluation).
    pub fn sample_action(&self, observation: &[f64], rng: &mut impl Rng) -> Vec<f64> {
        let mean = self.mean_action(observation);
        mean.iter()
            .zip(&self.log_std)
            .map(|(m, s)| m + f64::from(*s).exp() * rng.sample::<f64, _>(rand_distr::StandardNormal))
            .collect()
    }

    /// Samples an action for `observation` in simulator `stream` and remembers the step until
    /// [`Self::record`] gives its reward. The action is the Gaussian's sample; the simulator
    /// clips it.
    pub fn act(&mut self, stream: usize, observation: &[f64], rng: &mut impl Rng) -> Vec<f64> {
        if self.params.normalize_observations {
            self.observation_stats.update(observation);
        }
        let x = self.normalized(observation);
        let mean = self.policy.forward(&x, 1);
        let action: Vec<f32> = mean
            .iter()
            .zip(&self.log_std)
            .map(|(m, s)| m + s.exp() * rng.sample::<f32, _>(rand_distr::StandardNormal))
            .collect();
        let log_prob = log_prob(&action, &mean, &self.log_std);
        let value = f64::from(self.value.forward(&x, 1)[0]);
        if self.streams.len() <= stream {
            self.streams.resize(stream + 1, Stream::default());
        }
        self.streams[stream].pending = Some(Pending { observation: x, action: action.clone(), log_prob, value });
        action.into_iter().map(f64::from).collect()
    }

    /// The reward of the step [`Self::act`] took in `stream`, how it ended, and the observation
    /// after it; learns when the rollout is full.
    pub fn record(&mut self, stream: usize, reward: f64, end: StepEnd, next_observation: &[f64], rng: &mut impl Rng) {
        let Some(step) = self.streams.get_mut(stream).and_then(|s| s.pending.take()) else { return };
        let reward = if self.params.scale_rewards {
            let running = self.streams[stream].running_return * self.params.gamma + reward;
            self.streams[stream].running_return = running;
            self.return_stats.update(&[running]);
            (reward / (self.return_stats.var[0] + 1e-8).sqrt()).clamp(-self.params.reward_clip, self.params.reward_clip)
        } else {
            reward
        };
        let s = &mut self.streams[stream];
        if end != StepEnd::Continues {
            s.running_return = 0.0;
        }
        let index = self.rollout.len();
        s.open = (end == StepEnd::Continues).then(|| (index, next_observation.to_vec()));
        self.steps += 1;
        let bootstrap = match end {
            StepEnd::Truncated => self.value_of(next_observation),
            _ => 0.0,
        };
        let r = &mut self.rollout;
        r.observations.extend(&step.observation);
        r.actions.extend(&step.action);
        r.log_probs.push(step.log_prob);
        r.values.push(step.value);
        r.rewards.push(reward);
        r.ends.push(end);
        r.bootstrap.push(bootstrap);
        r.streams.push(stream);
        if self.rollout.len() >= self.params.rollout_steps {
            self.close_open_trajectories();
            self.learn(rng);
        }
    }

    /// A full rollout cuts every trajectory still going on: each one's last step bootstraps
    /// from the value of the observation after it (the same as a truncation for [`gae`]).
    fn close_open_trajectories(&mut self) {
        for s in 0..self.streams.len() {
            if let Some((i, next)) = self.streams[s].open.take() {
                self.rollout.bootstrap[i] = self.value_of(&next);
                self.rollout.ends[i] = StepEnd::Truncated;
            }
        }
    }

    /// Keeps demonstrated pairs for the demo term of every PPO update (`demo_loss_weight`);
    /// like the DQN's demonstrations, they are read again on resume, not checkpointed.
    pub fn keep_demonstrations(&mut self, observations: &[Vec<f64>], actions: &[Vec<f64>]) {
        self.demonstrations.extend(observations.iter().cloned().zip(actions.iter().cloned()));
    }

    /// Behaviour cloning before training: the observation statistics take in the
    /// demonstrations' observations (so that the cloned policy sees the normalisation training
    /// starts from), then `bc_epochs` passes of minibatch Adam fit the policy's mean to the
    /// demonstrated actions (mean squared error; the log standard deviation keeps its initial
    /// value, so that training still explores). Returns the final mean squared error.
    pub fn clone_behaviour(&mut self, observations: &[Vec<f64>], actions: &[Vec<f64>], rng: &mut impl Rng) -> f64 {
        let n = observations.len().min(actions.len());
        if n == 0 || self.params.bc_epochs == 0 {
            return 0.0;
        }
        if self.params.normalize_observations {
            for o in &observations[..n] {
                self.observation_stats.update(o);
            }
        }
        let inputs: Vec<Vec<f32>> = observations[..n].iter().map(|o| self.normalized(o)).collect();
        let k = self.log_std.len();
        let mut adam =
            Adam::new(self.policy.parameters().len(), self.params.bc_learning_rate, self.params.max_grad_norm);
        let mut order: Vec<usize> = (0..n).collect();
        let mut error = 0.0;
        for _ in 0..self.params.bc_epochs {
            order.shuffle(rng);
            error = 0.0;
            for batch in order.chunks(self.params.bc_batch_size) {
                let x: Vec<f32> = batch.iter().flat_map(|&i| inputs[i].iter().copied()).collect();
                let targets: Vec<&[f64]> = batch.iter().map(|&i| actions[i].as_slice()).collect();
                let (mut gradient, squares) = self.imitation_gradient(&x, &targets, 1.0);
                error += squares / (n * k) as f64;
                let mut parameters = self.policy.parameters().to_vec();
                adam.step_with(self.params.bc_learning_rate, &mut parameters, &mut gradient);
                self.policy.parameters_mut().copy_from_slice(&parameters);
            }
        }
        error
    }

    /// The policy's parameter gradient of `weight` x the mean squared error between its means on
    /// the normalised inputs `x` (one row per target) and the actions `targets`, and the sum of
    /// the squared errors: behaviour cloning's loss and PPO's demo term.
    fn imitation_gradient(&mut self, x: &[f32], targets: &[&[f64]], weight: f64) -> (Vec<f32>, f64) {
        let (rows, k) = (targets.len(), self.log_std.len());
        let means = self.policy_passes.forward(&self.policy, x, rows);
        let scale = 2.0 * weight as f32 / (rows * k) as f32;
        let mut squares = 0.0;
        let mut d_mean = vec![0f32; rows * k];
        for (r, target) in targets.iter().enumerate() {
            for j in 0..k {
                let gap = means[r * k + j] - target[j] as f32;
                d_mean[r * k + j] = scale * gap;
                squares += f64::from(gap * gap);
            }
        }
        let mut gradient = vec![0f32; self.policy.parameters().len()];
        self.policy_passes.backward(&self.policy, &d_mean, &mut gradient);
        (gradient, squares)
    }

    fn value_of(&self, observation: &[f64]) -> f64 {
        f64::from(self.value.forward(&self.normalized(observation), 1)[0])
    }

    /// Epochs of minibatch updates on the full rollout, then a fresh one.
    fn learn(&mut self, rng: &mut impl Rng) {
        let rollout = std::mem::take(&mut self.rollout).grouped_by_stream();
        let (advantages, returns) = gae(
            &rollout.rewards,
            &rollout.values,
            &rollout.ends,
            &rollout.bootstrap,
            self.params.gamma,
            self.params.gae_lambda,
        );
        let n = rollout.len();
        let (d, k) = (self.policy.sizes()[0], self.log_std.len());
        let size = (n / self.params.minibatches).max(1);
        let learning_rate = self.params.learning_rate_at(self.steps);
        let mut order: Vec<usize> = (0..n).collect();
        let (mut loss_sum, mut minibatches) = (0.0, 0);
        for _ in 0..self.params.epochs {
            order.shuffle(rng);
            for batch in order.chunks(size) {
                // Advantages normalised over the minibatch, as ppo2 does.
                let mean = batch.iter().map(|&i| advantages[i]).sum::<f64>() / batch.len() as f64;
                let var = batch.iter().map(|&i| (advantages[i] - mean).powi(2)).sum::<f64>() / batch.len() as f64;
                let samples: Vec<Sample> = batch
                    .iter()
                    .map(|&i| Sample {
                        action: rollout.actions[i * k..(i + 1) * k].to_vec(),
                        old_log_prob: rollout.log_probs[i],
                        old_value: rollout.values[i],
                        advantage: (advantages[i] - mean) / (var.sqrt() + 1e-8),
                        ret: returns[i],
                    })
                    .collect();
                let x: Vec<f32> =
                    batch.iter().flat_map(|&i| rollout.observations[i * d..(i + 1) * d].iter().copied()).collect();
                let means = self.policy_passes.forward(&self.policy, &x, batch.len());
                let values = self.value_passes.forward(&self.value, &x, batch.len());
                let (loss, d_mean, d_log_std, d_value) =
                    minibatch_gradient(&means, &self.log_std, &values, &samples, &self.params);
                (loss_sum, minibatches) = (loss_sum + loss, minibatches + 1);
                self.step(&d_mean, &d_log_std, &d_value, learning_rate, rng);
            }
        }
        self.last_loss = (minibatches > 0).then(|| loss_sum / f64::from(minibatches));
        self.updates += 1;
    }

    /// One Adam step on all parameters, policy, log std and value end to end (one global norm
    /// to clip, as one optimizer over the joint loss has).
    fn step(&mut self, d_mean: &[f32], d_log_std: &[f32], d_value: &[f32], learning_rate: f64, rng: &mut impl Rng) {
        let (np, nv) = (self.policy.parameters().len(), self.value.parameters().len());
        let k = self.log_std.len();
        let mut gradient = vec![0f32; np + k + nv];
        self.policy_passes.backward(&self.policy, d_mean, &mut gradient[..np]);
        // The demo term, after the PPO backward pass (each pass differentiates its last forward).
        if self.params.demo_loss_weight > 0.0 && !self.demonstrations.is_empty() {
            let b = self.params.bc_batch_size;
            let picks: Vec<usize> = (0..b).map(|_| rng.gen_range(0..self.demonstrations.len())).collect();
            let x: Vec<f32> = picks.iter().flat_map(|&i| self.normalized(&self.demonstrations[i].0)).collect();
            let demos = std::mem::take(&mut self.demonstrations);
            let targets: Vec<&[f64]> = picks.iter().map(|&i| demos[i].1.as_slice()).collect();
            let (demo_gradient, _) = self.imitation_gradient(&x, &targets, self.params.demo_loss_weight);
            self.demonstrations = demos;
            for (g, d) in gradient[..np].iter_mut().zip(demo_gradient) {
                *g += d;
            }
        }
        gradient[np..np + k].copy_from_slice(d_log_std);
        self.value_passes.backward(&self.value, d_value, &mut gradient[np + k..]);
        let mut parameters = Vec::with_capacity(np + k + nv);
        parameters.extend_from_slice(self.policy.parameters());
        parameters.extend_from_slice(&self.log_std);
        parameters.extend_from_slice(self.value.parameters());
        self.optimizer.step_with(learning_rate, &mut parameters, &mut gradient);
        self.policy.parameters_mut().copy_from_slice(&parameters[..np]);
        let floor = self.params.min_log_std as f32;
        for (s, p) in self.log_std.iter_mut().zip(&parameters[np..np + k]) {
            *s = p.max(floor);
        }
        self.value.parameters_mut().copy_from_slice(&parameters[np + k..]);
    }

    /// The learner's own steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Rollouts learned from so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The mean minibatch loss (clipped surrogate, value and entropy terms) of the last update
    /// (none before the first, or since a restore).
    pub fn last_loss(&self) -> Option<f64> {
        self.last_loss
    }

    /// Its hyperparameters.
    pub fn params(&self) -> &PpoParams {
        &self.params
    }

    /// The policy's log standard deviations.
    pub fn log_std(&self) -> &[f32] {
        &self.log_std
    }

    /// The networks as a safetensors file a user can run outside hsg: the policy (`policy.l0.*`
    /// .. `policy.out.*`, tanh, the Gaussian's mean), `log_std`, the value network (`value.*`) and
    /// the observation normalisation (`obs_mean`, `obs_var`: inputs are clip((x - mean) /
    /// sqrt(var + 1e-8), -10, 10)), with metadata saying so.
    pub fn weights_file(&self, input_names: &[String]) -> TensorFile {
        let mut file = TensorFile::default();
        self.policy.write_to(&mut file, "policy.");
        self.value.write_to(&mut file, "value.");
        file.insert("log_std", Array::f32(self.log_std.clone()));
        file.insert("obs_mean", Array::f64(self.observation_stats.mean.clone()));
        file.insert("obs_var", Array::f64(self.observation_stats.var.clone()));
        let sizes = |net: &Mlp| net.sizes().iter().map(ToString::to_string).collect::<Vec<_>>().join(",");
        let normalized = if self.params.normalize_observations {
            "clip((x - obs_mean) / sqrt(obs_var + 1e-8), -10, 10)"
        } else {
            "none: x as it is"
        };
        for (k, v) in [
            ("format", "hsg PPO option policy: a Gaussian with mean policy(x) and std exp(log_std); actions clipped to [-1, 1]".to_owned()),
            ("inputs", input_names.join(",")),
            ("input_scaling", normalized.to_owned()),
            ("activation", "tanh".to_owned()),
            ("policy_sizes", sizes(&self.policy)),
            ("value_sizes", sizes(&self.value)),
        ] {
            file.metadata.insert(k.to_owned(), v);
        }
        file
    }

    /// The networks and normalisation of a weights file ([`Self::weights_file`]), checked
    /// against this learner's shapes.
    fn networks_in(&self, file: &TensorFile) -> std::result::Result<(Mlp, Mlp, Vec<f32>, RunningMeanStd), String> {
        let (mut policy, mut value) = (self.policy.clone(), self.value.clone());
        policy.read_from(file, "policy.").map_err(|e| format!("{e} (hidden changed?)"))?;
        value.read_from(file, "value.").map_err(|e| format!("{e} (hidden changed?)"))?;
        let log_std = file.f32("log_std")?.to_vec();
        let (mean, var) = (file.f64("obs_mean")?.to_vec(), file.f64("obs_var")?.to_vec());
        let d = self.observation_stats.mean.len();
        if log_std.len() != self.log_std.len() || mean.len() != d || var.len() != d {
            return Err("log_std or the observation statistics have another size".into());
        }
        let stats = RunningMeanStd { mean, var, count: self.observation_stats.count };
        Ok((policy, value, log_std, stats))
    }

    /// Loads the networks and the observation normalisation of a weights file (to act with).
    pub fn load(&mut self, file: &TensorFile) -> std::result::Result<(), String> {
        (self.policy, self.value, self.log_std, self.observation_stats) = self.networks_in(file)?;
        Ok(())
    }

    /// Checks that a weights file fits this learner, without loading it.
    pub fn check_weights(&self, file: &TensorFile) -> std::result::Result<(), String> {
        self.networks_in(file).map(|_| ())
    }

    /// Writes everything the learner's future depends on to one safetensors file: networks,
    /// Adam's state, the normalisation statistics, the rollout so far and the counters. Call
    /// between steps (no step waiting for its reward).
    pub fn checkpoint(&self, path: &Path) -> Result<()> {
        let mut file = self.weights_file(&[]);
        self.optimizer.write_to(&mut file);
        file.insert("obs_count", Array::f64(vec![self.observation_stats.count]));
        let r = &self.return_stats;
        file.insert("return_stats", Array::f64(vec![r.mean[0], r.var[0], r.count]));
        // Each stream's running return and open trajectory (none open at an episode's end).
        let d = self.observation_stats.mean.len();
        file.insert("streams.running_return", Array::f64(self.streams.iter().map(|s| s.running_return).collect()));
        let open = |s: &Stream| s.open.as_ref().map_or(-1, |(i, _)| *i as i64);
        file.insert("streams.open", Array::i64(self.streams.iter().map(open).collect()));
        let next = |s: &Stream| s.open.as_ref().map_or_else(|| vec![0.0; d], |(_, x)| x.clone());
        file.insert("streams.open_next", Array::f64(self.streams.iter().flat_map(next).collect()));
        file.insert("rollout.streams", Array::i64(self.rollout.streams.iter().map(|&s| s as i64).collect()));
        let ro = &self.rollout;
        file.insert("rollout.observations", Array::f32(ro.observations.clone()));
        file.insert("rollout.actions", Array::f32(ro.actions.clone()));
        file.insert("rollout.log_probs", Array::f64(ro.log_probs.clone()));
        file.insert("rollout.values", Array::f64(ro.values.clone()));
        file.insert("rollout.rewards", Array::f64(ro.rewards.clone()));
        file.insert("rollout.bootstrap", Array::f64(ro.bootstrap.clone()));
        let end = |e: &StepEnd| match e {
            StepEnd::Continues => 0,
            StepEnd::Terminal => 1,
            StepEnd::Truncated => 2,
        };
        file.insert("rollout.ends", Array::i64(ro.ends.iter().map(end).collect()));
        file.insert("counters", Array::i64(vec![self.steps as i64, self.updates as i64]));
        file.write(path)
    }

    /// Restores a learner written by [`Self::checkpoint`] (same parameters and spaces).
    pub fn restore(&mut self, path: &Path) -> Result<()> {
        let file = TensorFile::read(path)?;
        let bad = |e: String| Error::unusable(path, format!("cannot restore the PPO learner: {e}"));
        let (policy, value, log_std, _) = self.networks_in(&file).map_err(bad)?;
        (self.policy, self.value, self.log_std) = (policy, value, log_std);
        self.optimizer.read_from(&file).map_err(bad)?;
        self.observation_stats.mean = file.f64("obs_mean").map_err(bad)?.to_vec();
        self.observation_stats.var = file.f64("obs_var").map_err(bad)?.to_vec();
        self.observation_stats.count = file.f64("obs_count").map_err(bad)?.first().copied().unwrap_or(1e-4);
        let r = file.f64("return_stats").map_err(bad)?;
        if r.len() != 3 {
            return Err(bad("return_stats needs 3 values".into()));
        }
        self.return_stats = RunningMeanStd { mean: vec![r[0]], var: vec![r[1]], count: r[2] };
        let running = file.f64("streams.running_return").map_err(bad)?;
        let open = file.i64("streams.open").map_err(bad)?;
        let next = file.f64("streams.open_next").map_err(bad)?;
        let d = self.observation_stats.mean.len();
        if open.len() != running.len() || next.len() != running.len() * d {
            return Err(bad("the streams' arrays disagree in length".into()));
        }
        self.streams = (0..running.len())
            .map(|s| Stream {
                pending: None,
                running_return: running[s],
                open: usize::try_from(open[s]).ok().map(|i| (i, next[s * d..(s + 1) * d].to_vec())),
            })
            .collect();
        let end = |e: &i64| match e {
            1 => StepEnd::Terminal,
            2 => StepEnd::Truncated,
            _ => StepEnd::Continues,
        };
        self.rollout = Rollout {
            observations: file.f32("rollout.observations").map_err(bad)?.to_vec(),
            actions: file.f32("rollout.actions").map_err(bad)?.to_vec(),
            log_probs: file.f64("rollout.log_probs").map_err(bad)?.to_vec(),
            values: file.f64("rollout.values").map_err(bad)?.to_vec(),
            rewards: file.f64("rollout.rewards").map_err(bad)?.to_vec(),
            bootstrap: file.f64("rollout.bootstrap").map_err(bad)?.to_vec(),
            ends: file.i64("rollout.ends").map_err(bad)?.iter().map(end).collect(),
            streams: file.i64("rollout.streams").map_err(bad)?.iter().map(|&s| s.max(0) as usize).collect(),
        };
        let n = self.rollout.len();
        let lengths = [
            self.rollout.log_probs.len(),
            self.rollout.values.len(),
            self.rollout.bootstrap.len(),
            self.rollout.ends.len(),
            self.rollout.streams.len(),
        ];
        if lengths.iter().any(|&l| l != n) || self.streams.iter().any(|s| s.open.as_ref().is_some_and(|(i, _)| *i >= n))
        {
            return Err(bad("the rollout's arrays disagree in length".into()));
        }
        let counters = file.i64("counters").map_err(bad)?;
        let counter = |i: usize| counters.get(i).copied().unwrap_or(0).max(0) as u64;
        (self.steps, self.updates) = (counter(0), counter(1));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// GAE worked out by hand: gamma 0.5, lambda 0.5, a terminal end at step 1, a truncated
    /// one at step 3 and a rollout that stops mid-call at step 4.
    #[test]
    fn gae_by_hand() {
        let rewards = [1.0, 2.0, 0.0, 1.0, 3.0];
        let values = [0.5, 1.0, 2.0, 1.0, 0.0];
        let ends = [StepEnd::Continues, StepEnd::Terminal, StepEnd::Continues, StepEnd::Truncated, StepEnd::Continues];
        let bootstrap = [0.0, 0.0, 0.0, 4.0, 2.0];
        let (adv, ret) = gae(&rewards, &values, &ends, &bootstrap, 0.5, 0.5);
        // t4: 3 + 0.5 x 2 - 0 = 4 (bootstrap: the rollout stopped mid-call)
        // t3: 1 + 0.5 x 4 - 1 = 2 (truncated: bootstrap, chain cut)
        // t2: 0 + 0.5 x 1 - 2 = -1.5, + 0.25 x 2 = -1.0
        // t1: 2 + 0 - 1 = 1 (terminal)
        // t0: 1 + 0.5 x 1 - 0.5 = 1, + 0.25 x 1 = 1.25
        let want = [1.25, 1.0, -1.0, 2.0, 4.0];
        for (a, w) in adv.iter().zip(want) {
            assert!((a - w).abs() < 1e-12, "{adv:?}");
        }
        for ((r, a), v) in ret.iter().zip(&adv).zip(values) {
            assert!((r - (a + v)).abs() < 1e-12);
        }
    }

    fn samples(rng: &mut impl Rng, b: usize, k: usize) -> Vec<Sample> {
        (0..b)
            .map(|i| Sample {
                action: (0..k).map(|_| rng.gen_range(-1.5..1.5)).collect(),
                // Old log-probabilities spread so that some ratios clip and some do not.
                old_log_prob: rng.gen_range(-4.0..-1.0),
                old_value: rng.gen_range(-1.0..1.0),
                advantage: if i % 2 == 0 { rng.gen_range(0.1..2.0) } else { -rng.gen_range(0.1..2.0) },
                ret: rng.gen_range(-2.0..2.0),
            })
            .collect()
    }

    /// The hand-written gradient of the clipped surrogate, the clipped value loss and the
    /// entropy bonus against central differences of the loss itself.
    #[test]
    fn the_minibatch_gradient_is_the_finite_difference_gradient_of_the_loss() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (b, k) = (16, 3);
        let params = PpoParams { entropy_coef: 0.01, ..PpoParams::default() };
        let s = samples(&mut rng, b, k);
        let means: Vec<f32> = (0..b * k).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let log_std: Vec<f32> = (0..k).map(|_| rng.gen_range(-0.5..0.3)).collect();
        let values: Vec<f32> = s.iter().map(|x| (x.old_value + rng.gen_range(-0.4..0.4)) as f32).collect();
        let (_, d_mean, d_log_std, d_value) = minibatch_gradient(&means, &log_std, &values, &s, &params);
        let loss = |m: &[f32], l: &[f32], v: &[f32]| minibatch_gradient(m, l, v, &s, &params).0;
        let h = 1e-3f32;
        let numeric = |f: &dyn Fn(f32) -> f64| (f(h) - f(-h)) / (2.0 * f64::from(h));
        let mut clipped_ratios = 0;
        for (i, x) in s.iter().enumerate() {
            let r = (log_prob(&x.action, &means[i * k..(i + 1) * k], &log_std) - x.old_log_prob).exp();
            clipped_ratios += usize::from(!(0.8..=1.2).contains(&r));
        }
        assert!(clipped_ratios > 0 && clipped_ratios < b, "both branches are exercised: {clipped_ratios}");
        for j in 0..b * k {
            let n = numeric(&|e| {
                let mut m = means.clone();
                m[j] += e;
                loss(&m, &log_std, &values)
            });
            assert!((f64::from(d_mean[j]) - n).abs() < 2e-3, "mean {j}: {} vs {n}", d_mean[j]);
        }
        for j in 0..k {
            let n = numeric(&|e| {
                let mut l = log_std.clone();
                l[j] += e;
                loss(&means, &l, &values)
            });
            assert!((f64::from(d_log_std[j]) - n).abs() < 2e-3, "log std {j}: {} vs {n}", d_log_std[j]);
        }
        for i in 0..b {
            let n = numeric(&|e| {
                let mut v = values.clone();
                v[i] += e;
                loss(&means, &log_std, &v)
            });
            assert!((f64::from(d_value[i]) - n).abs() < 2e-3, "value {i}: {} vs {n}", d_value[i]);
        }
        assert!(d_mean.iter().any(|g| g.abs() > 0.01) && d_value.iter().any(|g| g.abs() > 0.01));
    }

    #[test]
    fn running_mean_and_variance_match_the_batch_formulas() {
        let xs = [[1.0, -2.0], [3.0, 0.0], [2.0, 4.0], [6.0, 1.0]];
        let mut stats = RunningMeanStd::new(2);
        for x in &xs {
            stats.update(x);
        }
        for j in 0..2 {
            let mean = xs.iter().map(|x| x[j]).sum::<f64>() / 4.0;
            let var = xs.iter().map(|x| (x[j] - mean).powi(2)).sum::<f64>() / 4.0;
            assert!((stats.mean[j] - mean).abs() < 1e-3 && (stats.var[j] - var).abs() < 1e-3, "{stats:?}");
        }
    }

    /// A point mass on a line, pushed by the action (clipped to [-1, 1]) toward a target drawn
    /// per episode; the reward is the distance gained. Returns the mean return over the last
    /// `tail` episodes.
    fn point_mass(learn: bool, steps: u64, seed: u64) -> f64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let params = PpoParams { rollout_steps: 512, minibatches: 8, lr_decay_steps: steps, ..PpoParams::default() };
        let mut ppo = Ppo::new(params, 2, 1, &mut rng);
        let (mut returns, mut taken) = (Vec::new(), 0u64);
        while taken < steps {
            let target = rng.gen_range(-1.0..1.0);
            let mut position = rng.gen_range(-1.0..1.0);
            let mut ret = 0.0;
            for t in 0..40 {
                let obs = [position, target];
                let action = if learn { ppo.act(0, &obs, &mut rng)[0] } else { rng.gen_range(-1.0..1.0) };
                let before = (position - target).abs();
                position += 0.1 * action.clamp(-1.0, 1.0);
                let reward = before - (position - target).abs();
                ret += reward;
                taken += 1;
                if learn {
                    let end = if t == 39 { StepEnd::Truncated } else { StepEnd::Continues };
                    ppo.record(0, reward, end, &[position, target], &mut rng);
                }
            }
            returns.push(ret);
        }
        let tail = &returns[returns.len() - 50..];
        tail.iter().sum::<f64>() / tail.len() as f64
    }

    #[test]
    fn ppo_drives_a_point_mass_to_its_target_where_random_actions_do_not() {
        let random = point_mass(false, 20_000, 1);
        let learned = point_mass(true, 40_000, 1);
        // The best return is the starting distance, 0.67 on average; random actions drift away.
        assert!(random < 0.05, "random actions: {random}");
        eprintln!("point mass: PPO {learned:.3}, random {random:.3}");
        assert!(learned > 0.45, "PPO: {learned} (random {random})");
    }

    /// Steps of the point-mass task with `ppo` (episodes of 40 steps), continuing `rng`.
    fn point_mass_steps(ppo: &mut Ppo, episodes: usize, rng: &mut rand_chacha::ChaCha8Rng) {
        for _ in 0..episodes {
            let target = rng.gen_range(-1.0..1.0);
            let mut position: f64 = rng.gen_range(-1.0..1.0);
            for t in 0..40 {
                let action = ppo.act(0, &[position, target], rng)[0];
                let before = (position - target).abs();
                position += 0.1 * action.clamp(-1.0, 1.0);
                let end = if (position - target).abs() < 0.02 {
                    StepEnd::Terminal
                } else if t == 39 {
                    StepEnd::Truncated
                } else {
                    StepEnd::Continues
                };
                ppo.record(0, before - (position - target).abs(), end, &[position, target], rng);
                if end == StepEnd::Terminal {
                    break;
                }
            }
        }
    }

    /// Stop (checkpoint mid-rollout), restore into a fresh learner, go on: the same networks,
    /// bit for bit, as a run that never stopped.
    #[test]
    fn a_restored_learner_continues_exactly() {
        let params = PpoParams { rollout_steps: 256, minibatches: 4, ..PpoParams::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let mut straight = Ppo::new(params.clone(), 2, 1, &mut rng.clone());
        let mut stopped = Ppo::new(params.clone(), 2, 1, &mut rng);
        let (mut a, mut b) = (rand_chacha::ChaCha8Rng::seed_from_u64(5), rand_chacha::ChaCha8Rng::seed_from_u64(5));
        point_mass_steps(&mut straight, 30, &mut a);
        point_mass_steps(&mut stopped, 15, &mut b);
        assert!(stopped.updates() > 0 && !stopped.rollout.rewards.is_empty(), "stopped mid-rollout, after an update");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ppo.safetensors");
        stopped.checkpoint(&path).unwrap();
        let mut resumed = Ppo::new(params, 2, 1, &mut rand_chacha::ChaCha8Rng::seed_from_u64(99));
        resumed.restore(&path).unwrap();
        point_mass_steps(&mut resumed, 15, &mut b);
        assert_eq!(resumed.steps(), straight.steps());
        assert_eq!(resumed.updates(), straight.updates());
        assert_eq!(resumed.policy.parameters(), straight.policy.parameters());
        assert_eq!(resumed.value.parameters(), straight.value.parameters());
        assert_eq!(resumed.log_std, straight.log_std);
        assert_eq!(resumed.observation_stats, straight.observation_stats);
        // The weights file says how to use it.
        let w = straight.weights_file(&["position".into(), "target".into()]);
        assert_eq!(w.metadata["inputs"], "position,target");
        assert_eq!(w.arrays["policy.out.weight"].shape, vec![1, 64]);
    }

    /// Behaviour cloning fits the policy's mean to demonstrated actions (here a smooth function of
    /// the observation) and leaves the log std where it started.
    #[test]
    fn behaviour_cloning_fits_the_demonstrated_actions() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let params = PpoParams { bc_epochs: 200, initial_log_std: -1.0, ..PpoParams::default() };
        let mut ppo = Ppo::new(params, 3, 2, &mut rng);
        let expert = |o: &[f64]| vec![(0.8 * o[0] - 0.5 * o[2]).tanh(), (0.6 * o[1]).tanh()];
        let observations: Vec<Vec<f64>> =
            (0..500).map(|_| (0..3).map(|_| rng.gen_range(-2.0..2.0)).collect()).collect();
        let actions: Vec<Vec<f64>> = observations.iter().map(|o| expert(o)).collect();
        let untrained: f64 =
            observations.iter().zip(&actions).map(|(o, a)| (ppo.mean_action(o)[0] - a[0]).powi(2)).sum();
        let error = ppo.clone_behaviour(&observations, &actions, &mut rng);
        assert!(error < 0.005, "mean squared error after cloning {error}");
        let test = [0.5, -1.0, 1.5];
        let (got, want) = (ppo.mean_action(&test), expert(&test));
        assert!((got[0] - want[0]).abs() < 0.1 && (got[1] - want[1]).abs() < 0.1, "{got:?} vs {want:?}");
        assert!(untrained / 500.0 > 10.0 * error, "cloning changed the policy: {untrained} -> {error}");
        assert_eq!(ppo.log_std(), &[-1.0, -1.0]);
    }

    /// The demo term pulls the policy toward the demonstrated actions during PPO updates, even
    /// where the reward says nothing.
    #[test]
    fn the_demo_term_pulls_the_policy_toward_the_demonstrations() {
        let expert = |o: &[f64]| vec![(0.9 * o[0]).tanh()];
        let run = |weight: f64| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
            let params =
                PpoParams { rollout_steps: 256, minibatches: 4, demo_loss_weight: weight, ..PpoParams::default() };
            let mut ppo = Ppo::new(params, 2, 1, &mut rng);
            let observations: Vec<Vec<f64>> =
                (0..300).map(|_| vec![rng.gen_range(-2.0..2.0), rng.gen_range(-1.0..1.0)]).collect();
            let actions: Vec<Vec<f64>> = observations.iter().map(|o| expert(o)).collect();
            ppo.keep_demonstrations(&observations, &actions);
            for t in 0..2048 {
                let o = [rng.gen_range(-2.0..2.0), rng.gen_range(-1.0..1.0)];
                ppo.act(0, &o, &mut rng);
                let end = if t % 64 == 63 { StepEnd::Truncated } else { StepEnd::Continues };
                ppo.record(0, 0.0, end, &o, &mut rng);
            }
            observations.iter().zip(&actions).map(|(o, a)| (ppo.mean_action(o)[0] - a[0]).powi(2)).sum::<f64>() / 300.0
        };
        let (without, with) = (run(0.0), run(1.0));
        assert!(with < 0.05 && with < without / 5.0, "mean squared error: {without} without the term, {with} with");
    }

    /// Two simulators' steps stored as they came: grouped by stream, GAE gives each stream the
    /// advantages it would get alone (no chaining across streams).
    #[test]
    fn interleaved_streams_are_grouped_into_their_own_trajectories_for_gae() {
        let (r0, r1) = ([1.0, 0.0, 2.0], [0.5, 1.5, -1.0]);
        let (v0, v1) = ([0.2, 0.4, 0.1], [1.0, -0.5, 0.3]);
        let mut rollout = Rollout::default();
        for t in 0..3 {
            for (stream, r, v) in [(0, r0[t], v0[t]), (1, r1[t], v1[t])] {
                rollout.observations.extend([stream as f32, t as f32]);
                rollout.actions.push(t as f32);
                rollout.log_probs.push(0.0);
                rollout.values.push(v);
                rollout.rewards.push(r);
                // Stream 0 ends terminally; stream 1 is cut, bootstrapping from 2.0.
                let last = t == 2;
                rollout.ends.push(match (last, stream) {
                    (false, _) => StepEnd::Continues,
                    (true, 0) => StepEnd::Terminal,
                    (true, _) => StepEnd::Truncated,
                });
                rollout.bootstrap.push(if last && stream == 1 { 2.0 } else { 0.0 });
                rollout.streams.push(stream);
            }
        }
        let grouped = rollout.grouped_by_stream();
        assert_eq!(grouped.streams, vec![0, 0, 0, 1, 1, 1]);
        assert_eq!(grouped.observations, vec![0.0, 0.0, 0.0, 1.0, 0.0, 2.0, 1.0, 0.0, 1.0, 1.0, 1.0, 2.0]);
        let (adv, _) = gae(&grouped.rewards, &grouped.values, &grouped.ends, &grouped.bootstrap, 0.9, 0.8);
        let alone = |r: &[f64], v: &[f64], end: StepEnd, boot: f64| {
            let ends = [StepEnd::Continues, StepEnd::Continues, end];
            gae(r, v, &ends, &[0.0, 0.0, boot], 0.9, 0.8).0
        };
        let want: Vec<f64> =
            [alone(&r0, &v0, StepEnd::Terminal, 0.0), alone(&r1, &v1, StepEnd::Truncated, 2.0)].concat();
        for (a, w) in adv.iter().zip(&want) {
            assert!((a - w).abs() < 1e-12, "{adv:?} vs {want:?}");
        }
    }

    /// The point mass shrinks the policy's std as it learns; `min_log_std` holds it at the floor.
    #[test]
    fn the_log_std_stays_above_its_floor() {
        let run = |floor: f64| {
            let params = PpoParams { rollout_steps: 256, minibatches: 4, min_log_std: floor, ..PpoParams::default() };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
            let mut ppo = Ppo::new(params, 2, 1, &mut rng);
            point_mass_steps(&mut ppo, 300, &mut rng);
            ppo.log_std()[0]
        };
        let (free, floored) = (run(-20.0), run(-0.05));
        // The same seed: without the clamp the floored run would end where the free one does.
        assert!(free < -0.05, "without a floor the std shrinks: log std {free}");
        assert!(floored >= -0.05, "log std {floored} under its floor");
    }

    #[test]
    fn bad_parameters_name_their_key() {
        let bad = PpoParams { minibatches: 0, ..PpoParams::default() };
        assert_eq!(bad.check().unwrap_err().0, "minibatches");
        let bad = PpoParams { clip: 0.0, ..PpoParams::default() };
        assert_eq!(bad.check().unwrap_err().0, "clip");
        let bad = PpoParams { reward_clip: -1.0, ..PpoParams::default() };
        assert_eq!(bad.check().unwrap_err().0, "reward_clip");
        assert!(PpoParams::default().check().is_ok());
        let p = PpoParams::default();
        assert!((p.learning_rate_at(0) - 3e-4).abs() < 1e-12);
        assert!((p.learning_rate_at(1_000_000) - 3e-4 * 0.55).abs() < 1e-12);
        assert!((p.learning_rate_at(5_000_000) - 3e-5).abs() < 1e-12);
    }

    /// A penalty far beyond the return's spread is clipped at `reward_clip` once scaled, and
    /// passes whole under a wider clip: 100 calls of ten steps of reward 1, then a fall.
    #[test]
    fn scaled_rewards_are_clipped_at_reward_clip() {
        let scaled = |reward_clip: f64| {
            let params = PpoParams { reward_clip, ..PpoParams::default() };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let mut learner = Ppo::new(params, 1, 1, &mut rng);
            for t in 1..=1001 {
                learner.act(0, &[0.0], &mut rng);
                let (reward, end) = match t {
                    1001 => (-100.0, StepEnd::Terminal),
                    _ if t % 10 == 0 => (1.0, StepEnd::Terminal),
                    _ => (1.0, StepEnd::Continues),
                };
                learner.record(0, reward, end, &[0.0], &mut rng);
            }
            *learner.rollout.rewards.last().unwrap()
        };
        assert_eq!(scaled(10.0), -10.0);
        assert!(scaled(1e6) < -20.0, "{}", scaled(1e6));
    }
}
