//! DQN, one per option: an MLP on the simulator's feature observation, its own replay buffer
//! and target network; Huber loss, gradient-norm clipping, optional double DQN, and DQfD's demo
//! terms. Defaults are the paper's (OpenAI baselines with lr 1e-3, target update 10,000, replay
//! 200,000, epsilon 1 -> 0.1 over 75,000 of the option's own steps, gamma 0.99). The network and
//! Adam are plain Rust ([`super::mlp`], [`super::adam`]); `backend = "torch"` runs the training
//! passes on libtorch instead.

use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::Path;

use super::adam::Adam;
use super::backend::{Backend, Device, Passes};
use super::mlp::{first_argmax, Activation, Mlp};
use super::replay::{multi_step, Experience, MultiStep, ReplayBuffer};
use super::tensors::{Array, TensorFile};
use crate::env::ObservationSpace;
use crate::error::{Error, Result};

/// Hyperparameters of one DQN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnParams {
    /// Widths of the hidden layers.
    pub hidden: Vec<usize>,
    /// Adam learning rate (at the start, when it decays).
    pub learning_rate: f64,
    /// Own steps over which the learning rate falls linearly to `lr_final_fraction` of its start,
    /// then stays (as [`super::ppo::PpoParams`]' schedule; baselines' DQN keeps it constant).
    pub lr_decay_steps: u64,
    /// The learning rate's final multiplier (1: constant, the default).
    pub lr_final_fraction: f64,
    /// Discount.
    pub gamma: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Replay capacity.
    pub buffer_size: usize,
    /// Own steps before learning starts.
    pub learning_starts: u64,
    /// Own steps between gradient steps.
    pub train_freq: u64,
    /// Own steps between target network updates.
    pub target_update: u64,
    /// Exploration at the start.
    pub epsilon_start: f64,
    /// Exploration at the end of the schedule.
    pub epsilon_end: f64,
    /// Own steps of the linear exploration schedule.
    pub epsilon_steps: u64,
    /// Largest L2 norm of the gradient.
    pub max_grad_norm: f64,
    /// Double DQN targets.
    pub double: bool,
    /// Caps each bootstrapped value at the most the learner's reward can still pay from that
    /// state, when the learner has such a bound (options do: [`Dqn::set_return_bound`]). Without
    /// it, overestimates in states the agent wanders between feed on each other, up to
    /// 1 / (1 - gamma) times the per-update bias, and can exceed the subgoal's bonus, so that a
    /// greedy option avoids its own subgoal.
    pub bound_targets: bool,
    /// The share of each minibatch drawn from the learner's demonstration experiences (when it
    /// has any: `demos` in the train config); the rest comes from its replay buffer.
    pub demo_fraction: f64,
    /// The share of each minibatch drawn from the learner's own experiences that paid a
    /// positive reward (when it has any; 0: none). h-DQN's meta-controller replay: their
    /// reference code (TransitionTable_priority.lua) draws a fifth of its samples from the
    /// episodes that earned extrinsic reward; without it the few calls that earned the key
    /// are a sliver of a uniform batch.
    pub rewarded_fraction: f64,
    /// Weight of DQfD's large-margin loss on the demonstration samples of each minibatch
    /// (Hester et al. 2018, lambda_2 = 1; 0 turns it off): max_a [Q(s, a) + margin if a is not
    /// the demo's action] - Q(s, demo action), averaged over the minibatch like the TD loss.
    /// TD targets alone rank the demos' actions only as far as their rewards reach back; the
    /// margin makes the greedy option take them in the demos' states, which is what it needs at a
    /// fatal jump whose bonus comes many steps later.
    pub demo_margin_weight: f64,
    /// DQfD's margin (0.8).
    pub demo_margin: f64,
    /// DQfD's pre-training: gradient steps on minibatches of the demonstrations alone, made
    /// when they are added, before the learner acts (Hester et al. 2018: 750k; 0: none). An
    /// option first called late in the run starts from the demos' actions instead of its
    /// initial weights. On a resume the checkpoint's networks replace what it made.
    pub demo_pretrain_steps: u64,
    /// Steps of reward before bootstrapping (Rainbow's and DQfD's n-step targets; 1: the
    /// paper's one-step DQN). A death or a subgoal several steps after the action that caused
    /// it reaches that action's value in one update instead of n.
    pub n_step: usize,
    /// Weight of the one-step TD loss added beside the n-step one (DQfD adds both, weight 1
    /// each; 0: the n-step loss alone, as Rainbow). Only with `n_step` > 1.
    pub one_step_weight: f64,
    /// DQfD's L2 regularisation (1e-5; 0: none): `l2_weight` times each parameter is added to
    /// its gradient (biases included) before clipping.
    pub l2_weight: f64,
    /// Observation features the network does not see (say, `lives`: a count that has no
    /// bearing on reaching a subgoal, but whose distribution shifts as other options improve).
    pub ignore_features: Vec<String>,
    /// Where the training passes run: `rust` (default) or `torch` (feature `torch`).
    pub backend: Backend,
    /// `cpu` or, with the torch backend, `cuda`.
    pub device: Device,
}

impl Default for DqnParams {
    fn default() -> Self {
        DqnParams {
            hidden: vec![64, 64],
            learning_rate: 1e-3,
            lr_decay_steps: 1_000_000,
            lr_final_fraction: 1.0,
            gamma: 0.99,
            batch_size: 32,
            buffer_size: 200_000,
            learning_starts: 1_000,
            train_freq: 4,
            target_update: 10_000,
            epsilon_start: 1.0,
            epsilon_end: 0.1,
            epsilon_steps: 75_000,
            max_grad_norm: 10.0,
            double: false,
            bound_targets: false,
            demo_fraction: 0.0,
            rewarded_fraction: 0.0,
            demo_margin_weight: 0.0,
            demo_margin: 0.8,
            demo_pretrain_steps: 0,
            n_step: 1,
            one_step_weight: 0.0,
            l2_weight: 0.0,
            ignore_features: Vec::new(),
            backend: Backend::Rust,
            device: Device::Cpu,
        }
    }
}

impl DqnParams {
    /// Checks the parameters before any learner is made: `Err((key, what is wrong))` names the
    /// first bad one. (A zero `train_freq` or `target_update` used to panic mid-run.)
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        use super::params::{at_least_zero, first_failure, positive, unit, widths};
        let checks: [(&'static str, bool, &str); 20] = [
            ("hidden", widths(&self.hidden), "must list one or more widths > 0"),
            ("learning_rate", positive(self.learning_rate), "must be a number > 0"),
            ("lr_decay_steps", self.lr_decay_steps > 0, "must be at least 1"),
            ("lr_final_fraction", unit(self.lr_final_fraction), "must lie in [0, 1]"),
            ("gamma", unit(self.gamma), "must lie in [0, 1]"),
            ("batch_size", self.batch_size > 0, "must be at least 1"),
            ("buffer_size", self.buffer_size > 0, "must be at least 1"),
            ("train_freq", self.train_freq > 0, "must be at least 1"),
            ("target_update", self.target_update > 0, "must be at least 1"),
            ("epsilon_start", unit(self.epsilon_start), "must lie in [0, 1]"),
            ("epsilon_end", unit(self.epsilon_end), "must lie in [0, 1]"),
            ("max_grad_norm", positive(self.max_grad_norm), "must be a number > 0"),
            ("demo_fraction", unit(self.demo_fraction), "must lie in [0, 1]"),
            ("rewarded_fraction", unit(self.rewarded_fraction), "must lie in [0, 1]"),
            (
                "rewarded_fraction",
                self.demo_fraction + self.rewarded_fraction <= 1.0,
                "with demo_fraction must come to at most 1",
            ),
            ("demo_margin_weight", at_least_zero(self.demo_margin_weight), "must be a number >= 0"),
            ("demo_margin", at_least_zero(self.demo_margin), "must be a number >= 0"),
            ("n_step", self.n_step > 0, "must be at least 1 (1: one-step targets)"),
            ("one_step_weight", at_least_zero(self.one_step_weight), "must be a number >= 0"),
            ("l2_weight", at_least_zero(self.l2_weight), "must be a number >= 0"),
        ];
        first_failure(&checks)?;
        super::backend::check(self.backend, self.device)
    }

    /// The learning rate after `steps` of the learner's own steps.
    pub fn learning_rate_at(&self, steps: u64) -> f64 {
        super::params::decayed_learning_rate(self.learning_rate, self.lr_final_fraction, self.lr_decay_steps, steps)
    }

    /// Exploration after `steps` of the learner's own steps.
    pub fn epsilon(&self, steps: u64) -> f64 {
        let f = (steps as f64 / self.epsilon_steps.max(1) as f64).min(1.0);
        self.epsilon_start + f * (self.epsilon_end - self.epsilon_start)
    }
}

/// A DQN learner.
pub struct Dqn {
    params: DqnParams,
    n_actions: usize,
    /// The observation space's feature names and ranges (inputs are scaled to [-1, 1]).
    names: Vec<String>,
    low: Vec<f64>,
    span: Vec<f64>,
    /// Indices of the features the network sees.
    seen: Vec<usize>,
    online: Mlp,
    target: Mlp,
    passes: Passes,
    optimizer: Adam,
    /// The gradient of the last step (kept: one allocation per run, not per step).
    gradient: Vec<f32>,
    buffer: ReplayBuffer,
    /// Experiences ever pushed into `buffer`, and the push numbers of those held that paid a
    /// positive reward (`rewarded_fraction`), oldest first; both follow from the buffer, so a
    /// checkpoint needs neither.
    pushed: u64,
    rewarded: VecDeque<u64>,
    steps: u64,
    /// An upper bound on the return from an observation on (used with `bound_targets`).
    return_bound: Option<ReturnBound>,
    /// Experiences from the demonstrations, kept for the whole run (`demo_fraction`).
    demonstrations: Vec<Experience>,
    /// The loss of the last minibatch learned from (TensorBoard's; not checkpointed, so a
    /// resumed run reports none until it learns again).
    last_loss: Option<f32>,
}

/// What the loss needs to know of one minibatch sample besides its Q-values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LossSample {
    action: usize,
    /// The discounted rewards up to the bootstrap observation.
    reward: f32,
    /// gamma^steps, 0 when the option ended on the way.
    discount: f32,
    /// The cap on the bootstrapped value (`bound_targets`).
    cap: Option<f32>,
    /// A demonstration's step (gets the margin loss).
    from_demos: bool,
}

/// The gradient of the minibatch loss with respect to the online Q-values `online_q`
/// (row-major `[b, actions]`, or `[2b, actions]` with double DQN, whose last b rows, of the
/// bootstrap observations, choose the target network's action; they get no gradient).
/// `next_q` holds the target network's Q-values of the bootstrap observations. The loss: the
/// Huber loss (delta 1) of each TD error, averaged over the minibatch, plus `margin.1` times
/// DQfD's margin loss of the demo samples, max_a [q(a) + `margin.0` if a is not the demo's] -
/// q(demo's action), also divided by the minibatch size.
fn loss_gradient(
    online_q: &[f32],
    next_q: &[f32],
    samples: &[LossSample],
    actions: usize,
    double: bool,
    margin: (f32, f32),
) -> (Vec<f32>, f32) {
    let (a, b) = (actions, samples.len() as f32);
    let mut grad = vec![0f32; online_q.len()];
    let mut loss = 0f32;
    for (i, sample) in samples.iter().enumerate() {
        let next = &next_q[i * a..(i + 1) * a];
        let mut next_value = if double {
            let k = samples.len() + i;
            next[first_argmax(&online_q[k * a..(k + 1) * a])]
        } else {
            next.iter().copied().fold(f32::NEG_INFINITY, f32::max)
        };
        if let Some(cap) = sample.cap {
            next_value = next_value.min(cap);
        }
        let target = sample.reward + sample.discount * next_value;
        let row = &online_q[i * a..(i + 1) * a];
        let taken = sample.action;
        let error = row[taken] - target;
        loss += if error.abs() <= 1.0 { 0.5 * error * error } else { error.abs() - 0.5 } / b;
        grad[i * a + taken] += error.clamp(-1.0, 1.0) / b;
        if sample.from_demos && margin.1 > 0.0 {
            // The first action of the largest q(a) + margin (a != demo's).
            let with_margin = |k: usize| if k == taken { row[k] } else { row[k] + margin.0 };
            let best = (1..a).fold(0, |best, k| if with_margin(k) > with_margin(best) { k } else { best });
            loss += margin.1 * (with_margin(best) - row[taken]) / b;
            grad[i * a + best] += margin.1 / b;
            grad[i * a + taken] -= margin.1 / b;
        }
    }
    (grad, loss)
}

/// An upper bound on a learner's discounted return from an observation on.
pub type ReturnBound = Box<dyn Fn(&[f64]) -> f64 + Send>;

/// A copy of a learner's online network (to keep aside, or to write as a weights file).
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    network: Mlp,
    metadata: std::collections::BTreeMap<String, String>,
}

impl Weights {
    /// Writes the network as a safetensors file (`l0.weight`, `l0.bias`, .., `out.bias`, as
    /// PyTorch's `nn.Linear` layers name them) with metadata that says how to use it outside hsg:
    /// the input features in order, their ranges (inputs are scaled as 2 (x - low) / (high - low)
    /// - 1), the activation, the layer widths and what the outputs are.
    pub fn write(&self, path: &Path) -> Result<()> {
        self.to_file().write(path)
    }

    /// The weights file's contents.
    pub fn to_file(&self) -> TensorFile {
        let mut file = TensorFile { metadata: self.metadata.clone(), ..TensorFile::default() };
        self.network.write_to(&mut file, "");
        file
    }

    /// The network's parameters.
    pub fn parameters(&self) -> &[f32] {
        self.network.parameters()
    }
}

impl Dqn {
    /// A fresh learner over `space` with `n_actions` actions, its initial weights drawn from
    /// `rng` (PyTorch's default initialisation of `nn.Linear`).
    pub fn new(params: DqnParams, space: &ObservationSpace, n_actions: usize, rng: &mut impl Rng) -> Self {
        let names: Vec<String> = space.names.iter().map(|n| n.to_string()).collect();
        Self::with_inputs(params, &names, &space.low, &space.high, n_actions, rng)
    }

    /// A fresh learner whose inputs are the features `names` with ranges `low..high` (an
    /// observation space's, or one with more inputs: h-DQN's goal).
    pub fn with_inputs(
        params: DqnParams,
        names: &[String],
        low: &[f64],
        high: &[f64],
        n_actions: usize,
        rng: &mut impl Rng,
    ) -> Self {
        let seen: Vec<usize> = (0..names.len()).filter(|&i| !params.ignore_features.contains(&names[i])).collect();
        let mut sizes = vec![seen.len()];
        sizes.extend(&params.hidden);
        sizes.push(n_actions);
        let online = Mlp::new(&sizes, Activation::Relu, rng);
        let span = low.iter().zip(high).map(|(l, h)| (h - l).max(1e-9)).collect();
        Dqn {
            buffer: ReplayBuffer::new(params.buffer_size),
            pushed: 0,
            rewarded: VecDeque::new(),
            passes: Passes::new(params.backend, params.device, &online),
            optimizer: Adam::new(online.parameters().len(), params.learning_rate, params.max_grad_norm),
            gradient: vec![0.0; online.parameters().len()],
            params,
            n_actions,
            names: names.to_vec(),
            low: low.to_vec(),
            span,
            seen,
            target: online.clone(),
            online,
            steps: 0,
            return_bound: None,
            demonstrations: Vec::new(),
            last_loss: None,
        }
    }

    /// Keeps `experiences` (from the demonstrations) for the whole run: each minibatch draws
    /// `demo_fraction` of its samples from them.
    pub fn add_demonstrations(&mut self, experiences: Vec<Experience>) {
        self.demonstrations.extend(experiences);
    }

    /// DQfD's pre-training ([`DqnParams::demo_pretrain_steps`]): gradient steps on minibatches
    /// of the demonstrations alone, the target network updated on its schedule and at the end.
    /// Nothing without demonstrations.
    pub fn pretrain(&mut self, rng: &mut impl Rng) {
        if self.demonstrations.is_empty() {
            return;
        }
        for i in 1..=self.params.demo_pretrain_steps {
            self.learn_on(rng, self.params.batch_size, 0);
            if i.is_multiple_of(self.params.target_update) || i == self.params.demo_pretrain_steps {
                self.target.parameters_mut().copy_from_slice(self.online.parameters());
            }
        }
    }

    /// Gives the learner an upper bound on its return from an observation on, which caps its
    /// bootstrapped targets when `bound_targets` is set.
    pub fn set_return_bound(&mut self, bound: ReturnBound) {
        self.return_bound = Some(bound);
    }

    /// Appends `observation` scaled to [-1, 1] by the observation space's ranges.
    fn scale_into(&self, observation: &[f64], out: &mut Vec<f32>) {
        out.extend(self.seen.iter().map(|&i| (2.0 * (observation[i] - self.low[i]) / self.span[i] - 1.0) as f32));
    }

    /// The greedy action.
    pub fn greedy(&self, observation: &[f64]) -> usize {
        first_argmax(&self.q_values(observation))
    }

    /// The online network's Q-values of one observation.
    pub fn q_values(&self, observation: &[f64]) -> Vec<f32> {
        let mut x = Vec::with_capacity(observation.len());
        self.scale_into(observation, &mut x);
        self.online.forward(&x, 1)
    }

    /// Epsilon-greedy with the learner's own schedule.
    pub fn act(&self, observation: &[f64], rng: &mut impl Rng) -> usize {
        self.act_with(observation, self.params.epsilon(self.steps), rng)
    }

    /// Epsilon-greedy with a fixed epsilon (evaluation).
    pub fn act_with(&self, observation: &[f64], epsilon: f64, rng: &mut impl Rng) -> usize {
        if rng.gen::<f64>() < epsilon {
            rng.gen_range(0..self.n_actions)
        } else {
            self.greedy(observation)
        }
    }

    /// Stores an experience of the learner's own and learns on schedule.
    pub fn observe(&mut self, experience: Experience, rng: &mut impl Rng) {
        self.push(experience);
        self.steps += 1;
        if self.steps >= self.params.learning_starts && self.steps.is_multiple_of(self.params.train_freq) {
            self.learn(rng);
        }
        if self.steps.is_multiple_of(self.params.target_update) {
            self.target.parameters_mut().copy_from_slice(self.online.parameters());
        }
    }

    /// Stores an experience shared by another option (no step of this learner's schedule).
    pub fn share(&mut self, experience: Experience) {
        self.push(experience);
    }

    /// Adds an experience to the replay buffer, noting it if it paid a positive reward.
    fn push(&mut self, experience: Experience) {
        if experience.reward > 0.0 {
            self.rewarded.push_back(self.pushed);
        }
        self.buffer.push(experience);
        self.pushed += 1;
        let oldest = self.oldest_push();
        while self.rewarded.front().is_some_and(|&k| k < oldest) {
            self.rewarded.pop_front();
        }
    }

    /// The push number of the buffer's oldest experience (its index 0).
    fn oldest_push(&self) -> u64 {
        self.pushed - self.buffer.len() as u64
    }

    /// One gradient step on a minibatch.
    ///
    /// The loss (Huber on the TD errors, mean over the minibatch, plus the margin loss on the
    /// demo samples) and its gradient with respect to the Q-values are computed directly
    /// ([`loss_gradient`]); backpropagation takes it through the network.
    fn learn(&mut self, rng: &mut impl Rng) {
        if self.buffer.len() < self.params.batch_size {
            return;
        }
        let b = self.params.batch_size;
        let share = |fraction: f64, any: bool| if any { (fraction * b as f64).round() as usize } else { 0 };
        let from_demos = share(self.params.demo_fraction, !self.demonstrations.is_empty());
        let from_rewarded = share(self.params.rewarded_fraction, !self.rewarded.is_empty());
        self.learn_on(rng, from_demos, from_rewarded);
    }

    /// A minibatch's samples, each (from the demos, its index there or in the replay buffer):
    /// the first `from_demos` from the demonstrations, the next `from_rewarded` from the own
    /// experiences that paid a positive reward, the rest from the whole buffer.
    fn draw(&self, rng: &mut impl Rng, from_demos: usize, from_rewarded: usize) -> Vec<(bool, usize)> {
        let (n, oldest) = (self.buffer.len(), self.oldest_push());
        (0..self.params.batch_size)
            .map(|j| match j {
                j if j < from_demos => (true, rng.gen_range(0..self.demonstrations.len())),
                j if j < from_demos + from_rewarded => {
                    (false, (self.rewarded[rng.gen_range(0..self.rewarded.len())] - oldest) as usize)
                }
                _ => (false, rng.gen_range(0..n)),
            })
            .collect()
    }

    /// One gradient step on a minibatch whose first `from_demos` samples are demonstration
    /// experiences, the next `from_rewarded` the learner's own that paid a positive reward and
    /// the rest any of its own: the n-step loss with the margin, plus the one-step loss of the
    /// same samples when `one_step_weight` asks for it, plus L2.
    fn learn_on(&mut self, rng: &mut impl Rng, from_demos: usize, from_rewarded: usize) {
        let b = self.params.batch_size;
        let (steps, gamma) = (self.params.n_step, self.params.gamma);
        let one_step = steps > 1 && self.params.one_step_weight > 0.0;
        let demos = &self.demonstrations;
        // Drawn first so that both targets view the same samples.
        let picks = self.draw(rng, from_demos, from_rewarded);
        let buffer = &self.buffer;
        let view = |&(demo, i): &(bool, usize), steps: usize| {
            if demo {
                multi_step(|k| demos.get(k), i, steps, gamma)
            } else {
                buffer.multi_step(i, steps, gamma)
            }
        };
        let batch: Vec<MultiStep> = picks.iter().filter_map(|p| view(p, steps)).collect();
        let single: Vec<MultiStep> =
            if one_step { picks.iter().filter_map(|p| view(p, 1)).collect() } else { Vec::new() };
        // The observations, then the bootstrap observations (n-step, then one-step), so that
        // double DQN evaluates the online network on all of them in one pass.
        let d = self.seen.len();
        let boots = 1 + usize::from(one_step);
        let mut rows = Vec::with_capacity((1 + boots) * b * d);
        for sample in &batch {
            self.scale_into(&sample.start.observation, &mut rows);
        }
        for sample in batch.iter().chain(&single) {
            self.scale_into(sample.next_observation, &mut rows);
        }
        let online_rows = if self.params.double { (1 + boots) * b } else { b };
        let online_q = self.passes.forward(&self.online, &rows[..online_rows * d], online_rows);
        let next_q = self.target.forward(&rows[b * d..], boots * b);

        let bound = self.return_bound.as_ref().filter(|_| self.params.bound_targets);
        let samples_of = |batch: &[MultiStep], demos_margin: bool| -> Vec<LossSample> {
            batch
                .iter()
                .enumerate()
                .map(|(i, s)| LossSample {
                    action: s.start.action,
                    reward: s.reward as f32,
                    discount: s.discount as f32,
                    cap: bound.map(|bound| bound(s.next_observation) as f32),
                    from_demos: demos_margin && i < from_demos,
                })
                .collect()
        };
        let margin = (self.params.demo_margin as f32, self.params.demo_margin_weight as f32);
        let a = self.n_actions;
        let online_n = &online_q[..if self.params.double { 2 * b * a } else { b * a }];
        let (mut q_gradient, mut loss) =
            loss_gradient(online_n, &next_q[..b * a], &samples_of(&batch, true), a, self.params.double, margin);
        if one_step {
            // The same observations' rows with the one-step bootstrap rows after them.
            let mut online_1 = online_q[..b * a].to_vec();
            if self.params.double {
                online_1.extend_from_slice(&online_q[2 * b * a..3 * b * a]);
            }
            let (grad_1, loss_1) = loss_gradient(
                &online_1,
                &next_q[b * a..],
                &samples_of(&single, false),
                a,
                self.params.double,
                (0.0, 0.0),
            );
            let w = self.params.one_step_weight as f32;
            q_gradient.resize(online_rows * a, 0.0);
            for (g, g1) in q_gradient[..b * a].iter_mut().zip(&grad_1[..b * a]) {
                *g += w * g1;
            }
            loss += w * loss_1;
        }
        self.last_loss = Some(loss);
        self.passes.backward(&self.online, &q_gradient, &mut self.gradient);
        if self.params.l2_weight > 0.0 {
            let l2 = self.params.l2_weight as f32;
            for (g, p) in self.gradient.iter_mut().zip(self.online.parameters()) {
                *g += l2 * p;
            }
        }
        let learning_rate = self.params.learning_rate_at(self.steps);
        self.optimizer.step_with(learning_rate, self.online.parameters_mut(), &mut self.gradient);
    }

    /// The learner's own steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Its hyperparameters.
    pub fn params(&self) -> &DqnParams {
        &self.params
    }

    /// The loss of the last minibatch it learned from (none before the first, or since a
    /// restore).
    pub fn last_loss(&self) -> Option<f32> {
        self.last_loss
    }

    /// The features the network reads, in order, comma-separated (its weights file's `inputs`).
    fn input_names(&self) -> String {
        self.seen.iter().map(|&i| self.names[i].as_str()).collect::<Vec<_>>().join(",")
    }

    /// A copy of the online network, with what a user of its weights file needs to know.
    pub fn weights(&self) -> Weights {
        let sizes: Vec<String> = self.online.sizes().iter().map(ToString::to_string).collect();
        let seen = |values: &[f64]| self.seen.iter().map(|&i| values[i].to_string()).collect::<Vec<_>>().join(",");
        let high: Vec<f64> = self.low.iter().zip(&self.span).map(|(l, s)| l + s).collect();
        let metadata = [
            ("format", "hsg DQN option network: an MLP from scaled features to Q-values".to_owned()),
            ("inputs", self.input_names()),
            ("input_low", seen(&self.low)),
            ("input_high", seen(&high)),
            ("input_scaling", "2 * (x - input_low) / (input_high - input_low) - 1".to_owned()),
            ("activation", self.online.activation().name().to_owned()),
            ("sizes", sizes.join(",")),
            ("outputs", format!("Q-values of the {} actions, by action index", self.n_actions)),
        ];
        Weights {
            network: self.online.clone(),
            metadata: metadata.into_iter().map(|(k, v)| (k.to_owned(), v)).collect(),
        }
    }

    /// Loads the online (and target) network from a weights file ([`Weights::write`]); the
    /// file must hold a network of this learner's shape.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let network = self.read_network(path)?;
        self.online.parameters_mut().copy_from_slice(network.parameters());
        self.target.parameters_mut().copy_from_slice(network.parameters());
        Ok(())
    }

    /// Reads a weights file as a network of this learner's (to keep aside again on resume).
    pub fn read_weights(&self, path: &Path) -> Result<Weights> {
        Ok(Weights { network: self.read_network(path)?, ..self.weights() })
    }

    /// The network in a weights file, checked against this learner's network's shapes and, where
    /// the file names them, its inputs (a network of the same width that reads other features
    /// would load and act on the wrong numbers).
    fn read_network(&self, path: &Path) -> Result<Mlp> {
        let file = TensorFile::read(path)?;
        let here = self.input_names();
        if let Some(there) = file.metadata.get("inputs").filter(|there| **there != here) {
            return Err(Error::unusable(
                path,
                format!("the network reads the inputs {there}, this learner's are {here} (the run's ignore_features?)"),
            ));
        }
        let mut network = self.online.clone();
        network
            .read_from(&file, "")
            .map_err(|e| Error::unusable(path, format!("{e} (the run's hidden and ignore_features?)")))?;
        Ok(network)
    }

    /// Writes everything the learner's future depends on to one safetensors file: both
    /// networks, Adam's state, the replay buffer and the step count.
    pub fn checkpoint(&self, path: &Path) -> Result<()> {
        let mut file = TensorFile::default();
        file.insert("online", Array::f32(self.online.parameters().to_vec()));
        file.insert("target", Array::f32(self.target.parameters().to_vec()));
        self.optimizer.write_to(&mut file);
        let n = self.buffer.len();
        let d = self.low.len();
        let experiences = || (0..n).map(|i| self.buffer.get(i).expect("i < len"));
        let rows = vec![n, d];
        file.insert(
            "buffer.observation",
            Array::f64(experiences().flat_map(|e| e.observation.clone()).collect()).shaped(rows.clone()),
        );
        file.insert(
            "buffer.next_observation",
            Array::f64(experiences().flat_map(|e| e.next_observation.clone()).collect()).shaped(rows),
        );
        file.insert("buffer.reward", Array::f64(experiences().map(|e| e.reward).collect()));
        file.insert("buffer.action", Array::i64(experiences().map(|e| e.action as i64).collect()));
        file.insert("buffer.done", Array::i64(experiences().map(|e| i64::from(e.done)).collect()));
        file.insert("steps", Array::i64(vec![self.steps as i64]));
        file.metadata
            .insert("sizes".into(), self.online.sizes().iter().map(ToString::to_string).collect::<Vec<_>>().join(","));
        file.write(path)
    }

    /// Restores a learner written by [`Self::checkpoint`] (same parameters and spaces).
    pub fn restore(&mut self, path: &Path) -> Result<()> {
        let file = TensorFile::read(path)?;
        let bad = |e: String| Error::unusable(path, format!("cannot restore the learner: {e}"));
        let count = self.online.parameters().len();
        let online = file.f32("online").map_err(bad)?;
        let target = file.f32("target").map_err(bad)?;
        if online.len() != count || target.len() != count {
            return Err(bad(format!(
                "its networks have {} parameters, this learner's {count} (the config's hidden or ignore_features changed?)",
                online.len()
            )));
        }
        self.online.parameters_mut().copy_from_slice(online);
        self.target.parameters_mut().copy_from_slice(target);
        self.optimizer.read_from(&file).map_err(bad)?;
        let obs = file.f64("buffer.observation").map_err(bad)?;
        let next = file.f64("buffer.next_observation").map_err(bad)?;
        let reward = file.f64("buffer.reward").map_err(bad)?;
        let action = file.i64("buffer.action").map_err(bad)?;
        let done = file.i64("buffer.done").map_err(bad)?;
        let d = self.low.len();
        if obs.len() != action.len() * d
            || next.len() != obs.len()
            || reward.len() != action.len()
            || done.len() != action.len()
        {
            return Err(bad("its replay buffer's arrays disagree in length".into()));
        }
        if let Some(a) = action.iter().find(|&&a| a < 0 || a as usize >= self.n_actions) {
            return Err(bad(format!(
                "its replay buffer holds action {a}; this learner has {} actions",
                self.n_actions
            )));
        }
        self.buffer = ReplayBuffer::new(self.params.buffer_size);
        (self.pushed, self.rewarded) = (0, VecDeque::new());
        for i in 0..action.len() {
            self.push(Experience {
                observation: obs[i * d..(i + 1) * d].to_vec(),
                action: action[i] as usize,
                reward: reward[i],
                next_observation: next[i * d..(i + 1) * d].to_vec(),
                done: done[i] != 0,
            });
        }
        self.steps = file.i64("steps").map_err(bad)?.first().copied().unwrap_or(0) as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::room::{Room, RoomConfig};
    use crate::env::{Env, ObservationSpace};
    use rand::SeedableRng;

    #[test]
    fn an_ignored_feature_changes_no_action() {
        let space = Room::new(RoomConfig::default()).observation_space();
        let lives = space.names.iter().position(|n| *n == "lives").unwrap();
        let params = DqnParams { ignore_features: vec!["lives".into()], ..DqnParams::default() };
        let dqn = Dqn::new(params, &space, 18, &mut rand_chacha::ChaCha8Rng::seed_from_u64(5));
        let seeing = Dqn::new(DqnParams::default(), &space, 18, &mut rand_chacha::ChaCha8Rng::seed_from_u64(5));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let (mut differs, mut seen_differs) = (0, 0);
        for _ in 0..200 {
            let mut obs: Vec<f64> = space.low.iter().zip(&space.high).map(|(l, h)| rng.gen_range(*l..=*h)).collect();
            obs[lives] = space.low[lives];
            let (a, b) = (dqn.greedy(&obs), seeing.greedy(&obs));
            obs[lives] = space.high[lives];
            differs += usize::from(dqn.greedy(&obs) != a);
            seen_differs += usize::from(seeing.greedy(&obs) != b);
        }
        assert_eq!(differs, 0);
        assert!(seen_differs > 0, "a network that sees lives acts on it (so the check above can fail)");
    }

    /// Regression (issue 34's review): a weights file was checked only for its shapes, so a
    /// network of the same width that reads other features loaded and acted on the wrong numbers.
    #[test]
    fn a_network_that_reads_other_inputs_is_refused_naming_both() {
        let space = Room::new(RoomConfig::default()).observation_space();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let without = |feature: &str| DqnParams { ignore_features: vec![feature.into()], ..DqnParams::default() };
        let saver = Dqn::new(without("lives"), &space, 18, &mut rng);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.safetensors");
        saver.weights().write(&path).unwrap();
        // The same width, another input: refused, naming both lists.
        let mut other = Dqn::new(without("dying"), &space, 18, &mut rng);
        let e = other.load(&path).unwrap_err().to_string();
        assert!(e.contains("w.safetensors") && e.contains(",dying,") && e.contains(",lives,"), "{e}");
        // The same inputs: loaded, and it acts as the saver.
        let mut same = Dqn::new(without("lives"), &space, 18, &mut rng);
        same.load(&path).unwrap();
        let obs: Vec<f64> = space.low.iter().zip(&space.high).map(|(l, h)| (l + h) / 2.0).collect();
        assert_eq!(same.greedy(&obs), saver.greedy(&obs));
    }

    /// The loss written out in f64 (Huber on the TD errors with double or plain targets and
    /// caps, mean over the minibatch, plus the margin loss of the demo samples), for checking
    /// [`loss_gradient`] by finite differences.
    fn loss_value(
        online_q: &[f64],
        next_q: &[f64],
        samples: &[LossSample],
        a: usize,
        double: bool,
        margin: (f64, f64),
    ) -> f64 {
        let b = samples.len();
        let mut loss = 0.0;
        for (i, s) in samples.iter().enumerate() {
            let next = &next_q[i * a..(i + 1) * a];
            let mut value = if double {
                let row: Vec<f32> = online_q[(b + i) * a..(b + i + 1) * a].iter().map(|&v| v as f32).collect();
                next[first_argmax(&row)]
            } else {
                next.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            };
            if let Some(cap) = s.cap {
                value = value.min(f64::from(cap));
            }
            let target = f64::from(s.reward) + f64::from(s.discount) * value;
            let row = &online_q[i * a..(i + 1) * a];
            let e = row[s.action] - target;
            loss += if e.abs() <= 1.0 { 0.5 * e * e } else { e.abs() - 0.5 } / b as f64;
            if s.from_demos {
                let best = (0..a)
                    .map(|k| row[k] + if k == s.action { 0.0 } else { margin.0 })
                    .fold(f64::NEG_INFINITY, f64::max);
                loss += margin.1 * (best - row[s.action]) / b as f64;
            }
        }
        loss
    }

    /// [`loss_gradient`] against central differences of the loss (and its loss against the
    /// loss): plain and double targets,
    /// caps, a terminal sample, and the margin loss on the first three samples.
    #[test]
    fn the_loss_gradient_is_the_finite_difference_gradient_of_the_loss() {
        let (b, a) = (6usize, 5usize);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for double in [false, true] {
            let rows = if double { 2 * b } else { b };
            let online_q: Vec<f32> = (0..rows * a).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let next_q: Vec<f32> = (0..b * a).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let samples: Vec<LossSample> = (0..b)
                .map(|i| LossSample {
                    action: rng.gen_range(0..a),
                    reward: rng.gen_range(-2.0..2.0),
                    discount: if i == 2 { 0.0 } else { 0.9 },
                    cap: (i % 2 == 0).then_some(0.5),
                    from_demos: i < 3,
                })
                .collect();
            let (grad, loss) = loss_gradient(&online_q, &next_q, &samples, a, double, (0.8, 1.5));
            let q64: Vec<f64> = online_q.iter().map(|&v| f64::from(v)).collect();
            let n64: Vec<f64> = next_q.iter().map(|&v| f64::from(v)).collect();
            // The loss it reports (TensorBoard's option/*/loss) is the loss it differentiates.
            let exact = loss_value(&q64, &n64, &samples, a, double, (0.8, 1.5));
            assert!((f64::from(loss) - exact).abs() < 1e-4 * exact.abs().max(1.0), "loss {loss} vs {exact}");
            assert_eq!(grad.len(), online_q.len());
            for k in 0..online_q.len() {
                let h = 1e-4;
                let (mut up, mut down) = (q64.clone(), q64.clone());
                up[k] += h;
                down[k] -= h;
                let numeric = (loss_value(&up, &n64, &samples, a, double, (0.8, 1.5))
                    - loss_value(&down, &n64, &samples, a, double, (0.8, 1.5)))
                    / (2.0 * h);
                assert!(
                    (f64::from(grad[k]) - numeric).abs() < 1e-4,
                    "double {double}, entry {k}: {} vs {numeric}",
                    grad[k]
                );
            }
            assert!(grad.iter().any(|g| g.abs() > 0.1), "the loss has a gradient to compare");
        }
    }

    /// Twenty states, each a one-step episode of reward 0 whatever the action: TD targets rank no
    /// action above another, so only the margin loss can make the greedy action the demo's. A
    /// learner with `params` gets them as demonstrations (and its pre-training), then takes
    /// `own_steps` steps of its own among them. Returns how many of the states' greedy actions
    /// are the demo's, and the learner's own step count.
    fn demo_actions_taken(params: DqnParams, own_steps: usize) -> (usize, u64) {
        let space = Room::new(RoomConfig::default()).observation_space();
        let mut dqn = Dqn::new(params, &space, 18, &mut rand_chacha::ChaCha8Rng::seed_from_u64(4));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let states: Vec<(Vec<f64>, usize)> = (0..20)
            .map(|_| {
                let obs = space.low.iter().zip(&space.high).map(|(l, h)| rng.gen_range(*l..=*h)).collect();
                (obs, rng.gen_range(0..18))
            })
            .collect();
        let one_step = |observation: &Vec<f64>, action| Experience {
            observation: observation.clone(),
            action,
            reward: 0.0,
            next_observation: observation.clone(),
            done: true,
        };
        dqn.add_demonstrations(states.iter().map(|(obs, a)| one_step(obs, *a)).collect());
        dqn.pretrain(&mut rng);
        for i in 0..own_steps {
            let obs = &states[i % states.len()].0;
            let a = dqn.act(obs, &mut rng);
            dqn.observe(one_step(obs, a), &mut rng);
        }
        (states.iter().filter(|(obs, a)| dqn.greedy(obs) == *a).count(), dqn.steps())
    }

    /// DQfD's pre-training alone, before a single step of the learner's own, makes the demos'
    /// actions greedy in the demos' states; without it the initial network takes few of them.
    #[test]
    fn pretraining_makes_the_demos_actions_greedy_before_any_own_step() {
        let taken = |demo_pretrain_steps| {
            let params = DqnParams { demo_margin_weight: 1.0, demo_pretrain_steps, ..DqnParams::default() };
            let (taken, own_steps) = demo_actions_taken(params, 0);
            assert_eq!(own_steps, 0, "pre-training takes no step of the learner's own");
            taken
        };
        assert_eq!(taken(1000), 20);
        let without = taken(0);
        assert!(without < 5, "the initial network took the demo's action in {without} of 20 states");
    }

    /// The schedule reaches the optimiser: a learner whose rate has decayed to 0 by its first
    /// gradient step learns nothing from its own steps, the same learner at the constant default
    /// rate does; halfway the rate is halfway to its final fraction.
    #[test]
    fn a_learning_rate_decayed_to_zero_leaves_the_network_as_it_was() {
        let space = Room::new(RoomConfig::default()).observation_space();
        let learn = |params: DqnParams| {
            let params = DqnParams { learning_starts: 32, ..params };
            let mut dqn = Dqn::new(params, &space, 18, &mut rand_chacha::ChaCha8Rng::seed_from_u64(4));
            let before = dqn.weights().parameters().to_vec();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
            for _ in 0..200 {
                let observation: Vec<f64> =
                    space.low.iter().zip(&space.high).map(|(l, h)| rng.gen_range(*l..=*h)).collect();
                let action = dqn.act(&observation, &mut rng);
                let experience = Experience {
                    observation: observation.clone(),
                    action,
                    reward: 1.0,
                    next_observation: observation,
                    done: true,
                };
                dqn.observe(experience, &mut rng);
            }
            before == dqn.weights().parameters()
        };
        assert!(learn(DqnParams { lr_decay_steps: 32, lr_final_fraction: 0.0, ..DqnParams::default() }));
        assert!(!learn(DqnParams::default()), "at a constant rate the same steps change the network");
        let p = DqnParams { lr_decay_steps: 1_000, lr_final_fraction: 0.1, ..DqnParams::default() };
        assert!((p.learning_rate_at(500) - 1e-3 * 0.55).abs() < 1e-12);
        assert!((p.learning_rate_at(5_000) - 1e-4).abs() < 1e-12);
        assert_eq!(DqnParams::default().learning_rate_at(5_000_000), 1e-3);
    }

    /// A learner pre-trained for one step on 20 demonstration experiences, each ending its
    /// option (`done`) or leading to the next (a chain, reward 1 a step): its network's
    /// parameters before and after, and the loss of that step.
    fn one_demo_step(params: DqnParams, done: bool) -> (Vec<f32>, Vec<f32>, f32) {
        let space = Room::new(RoomConfig::default()).observation_space();
        let mut dqn = Dqn::new(
            DqnParams { demo_pretrain_steps: 1, batch_size: 16, ..params },
            &space,
            18,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(4),
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let states: Vec<Vec<f64>> =
            (0..21).map(|_| space.low.iter().zip(&space.high).map(|(l, h)| rng.gen_range(*l..=*h)).collect()).collect();
        let chain = (0..20)
            .map(|k| Experience {
                observation: states[k].clone(),
                action: k % 18,
                reward: 1.0,
                next_observation: states[k + 1].clone(),
                done,
            })
            .collect();
        dqn.add_demonstrations(chain);
        let before = dqn.online.parameters().to_vec();
        dqn.pretrain(&mut rng);
        (before, dqn.online.parameters().to_vec(), dqn.last_loss().unwrap())
    }

    /// DQfD's one-step loss beside the n-step one: where every step ends the option the two
    /// targets agree, so the loss is (1 + weight) times the n-step loss alone; along a chain
    /// they differ.
    #[test]
    fn the_one_step_loss_is_added_to_the_n_step_loss_of_the_same_samples() {
        let loss = |one_step_weight, done| {
            one_demo_step(DqnParams { n_step: 5, one_step_weight, ..DqnParams::default() }, done).2
        };
        let alone = loss(0.0, true);
        assert!(alone > 0.0);
        assert_eq!(loss(1.0, true), 2.0 * alone);
        assert_eq!(loss(0.5, true), 1.5 * alone);
        let (chain_alone, chain_both) = (loss(0.0, false), loss(1.0, false));
        assert!((chain_both - 2.0 * chain_alone).abs() > 1e-3, "{chain_both} vs 2 x {chain_alone}");
        // With one-step targets there is nothing to add.
        let single = |one_step_weight| one_demo_step(DqnParams { one_step_weight, ..DqnParams::default() }, false).2;
        assert_eq!(single(1.0), single(0.0));
    }

    /// DQfD's L2 term: made large, Adam's first step shrinks almost every parameter toward 0;
    /// without it about half grow.
    #[test]
    fn the_l2_term_pulls_the_parameters_toward_zero() {
        let shrunk = |l2_weight| {
            let (before, after, _) = one_demo_step(DqnParams { l2_weight, ..DqnParams::default() }, false);
            let n = before.iter().zip(&after).filter(|(b, a)| a.abs() < b.abs()).count();
            n as f64 / before.len() as f64
        };
        let (with, without) = (shrunk(1e3), shrunk(0.0));
        assert!(with > 0.99, "{with}");
        assert!(without < 0.7, "{without}");
    }

    /// A learner over one feature `x` in [0, 1] with two actions, and the stream it was made from.
    fn one_feature_learner(params: DqnParams, seed: u64) -> (Dqn, rand_chacha::ChaCha8Rng) {
        let space = ObservationSpace { names: &["x"], low: vec![0.0], high: vec![1.0] };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (Dqn::new(params, &space, 2, &mut rng), rng)
    }

    /// A one-feature step from `x` back to `x` that ends the learner's trajectory.
    fn last_step(x: f64, action: usize, reward: f64) -> Experience {
        Experience { observation: vec![x], action, reward, next_observation: vec![x], done: true }
    }

    /// h-DQN's meta-controller replay: one rewarded experience among 10,000 that paid nothing.
    /// With a quarter of each batch from the rewarded ones, 8 of every 32 samples are it (a
    /// uniform batch holds it once in about 300); a restored learner draws the same.
    #[test]
    fn a_rewarded_share_of_each_batch_draws_the_rare_reward() {
        let (mut dqn, mut rng) = one_feature_learner(DqnParams { rewarded_fraction: 0.25, ..DqnParams::default() }, 5);
        for i in 0..10_000 {
            dqn.share(last_step(0.0, 1, 0.0));
            if i == 500 {
                dqn.share(last_step(1.0, 1, 1.0));
            }
        }
        let dir = tempfile::tempdir().unwrap();
        dqn.checkpoint(&dir.path().join("c.safetensors")).unwrap();
        let (mut back, _) = one_feature_learner(dqn.params().clone(), 8);
        back.restore(&dir.path().join("c.safetensors")).unwrap();
        let rewarded_in = |picks: Vec<(bool, usize)>| picks.iter().filter(|&&(_, i)| i == 501).count();
        for learner in [&dqn, &back] {
            assert_eq!(learner.buffer.get(501).unwrap().reward, 1.0);
            let picks = learner.draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(7), 0, 8);
            assert_eq!(picks[..8], [(false, 501); 8]);
            assert!(rewarded_in(picks) >= 8);
        }
        let uniform: usize = (0..100).map(|_| rewarded_in(dqn.draw(&mut rng, 0, 0))).sum();
        assert!(uniform < 5, "{uniform} in 100 uniform batches");
    }

    /// The rewarded experiences leave with the buffer's oldest.
    #[test]
    fn rewarded_experiences_leave_the_buffer_with_the_rest() {
        let (mut dqn, _) = one_feature_learner(DqnParams { buffer_size: 10, ..DqnParams::default() }, 6);
        for i in 0..25 {
            dqn.share(last_step(0.0, 0, if i % 4 == 0 { 1.0 } else { 0.0 }));
        }
        // Held: pushes 15-24; rewarded among them 16 and 20 and 24.
        assert_eq!(dqn.rewarded.iter().copied().collect::<Vec<_>>(), vec![16, 20, 24]);
        let oldest = dqn.oldest_push();
        assert!(dqn.rewarded.iter().all(|&k| dqn.buffer.get((k - oldest) as usize).unwrap().reward == 1.0));
    }

    #[test]
    fn the_margin_loss_makes_the_demos_actions_greedy() {
        let taken = |demo_margin_weight| {
            let params =
                DqnParams { learning_starts: 100, demo_fraction: 0.5, demo_margin_weight, ..DqnParams::default() };
            demo_actions_taken(params, 4000).0
        };
        assert_eq!(taken(1.0), 20);
        let without = taken(0.0);
        assert!(
            without < 10,
            "TD alone took the demo's action in {without} of 20 states (so the check above can fail)"
        );
    }

    /// Reward 1 on every step of an endless loop: the values head for 1 / (1 - gamma) = 10;
    /// with a bound of 2 on the return after each step, for at most 1 + 0.9 x 2 = 2.8.
    fn loop_values(bound_targets: bool) -> f32 {
        let space = Room::new(RoomConfig::default()).observation_space();
        let params = DqnParams {
            gamma: 0.9,
            learning_starts: 100,
            target_update: 100,
            epsilon_steps: 1,
            bound_targets,
            ..DqnParams::default()
        };
        let mut dqn = Dqn::new(params, &space, 18, &mut rand_chacha::ChaCha8Rng::seed_from_u64(2));
        dqn.set_return_bound(Box::new(|_| 2.0));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let obs: Vec<f64> = space.low.iter().zip(&space.high).map(|(l, h)| (l + h) / 2.0).collect();
        for _ in 0..6000 {
            let a = dqn.act(&obs, &mut rng);
            let e = Experience {
                observation: obs.clone(),
                action: a,
                reward: 1.0,
                next_observation: obs.clone(),
                done: false,
            };
            dqn.observe(e, &mut rng);
        }
        dqn.q_values(&obs).into_iter().fold(f32::MIN, f32::max)
    }

    #[test]
    fn bounded_targets_keep_values_under_the_return_bound() {
        let (bounded, free) = (loop_values(true), loop_values(false));
        assert!(bounded < 3.0, "bounded: {bounded}");
        assert!(free > 4.0, "unbounded: {free} (so the check above can fail)");
    }
}
