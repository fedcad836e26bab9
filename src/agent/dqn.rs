//! DQN, one per option (cargo feature `torch`): an MLP on the simulator's feature observation,
//! its own replay buffer and target network; Huber loss, gradient-norm clipping, optional
//! double DQN. Defaults are the paper's (OpenAI baselines with lr 1e-3, target update 10,000,
//! replay 200,000, epsilon 1 -> 0.1 over 75,000 of the option's own steps, gamma 0.99).

use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

use tch::nn;
use tch::{Device, Kind, Tensor};

use super::adam::Adam;
use super::qnet::{first_argmax, PlainCopy, QNetwork};
use super::replay::{multi_step, Experience, MultiStep, ReplayBuffer};
use crate::env::ObservationSpace;

/// Guards libtorch's global RNG, which initialises every network's weights.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Seeds libtorch's global RNG with `seed` and runs `f`, which creates networks, with no other
/// thread of the process creating networks in between: the initial weights then depend on the
/// seed alone, even when several runs share a process (the tests do).
pub fn with_seeded_init<T>(seed: u64, f: impl FnOnce() -> T) -> T {
    let _guard = TORCH_RNG.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    tch::manual_seed(seed as i64);
    f()
}

/// Tells glibc's malloc to keep freed memory instead of returning it to the system.
///
/// Why: the replay buffers grow the heap for most of a run, so the small tensors libtorch
/// allocates and frees on every step sit at its top; glibc then trims the top after each free
/// and the next allocation faults fresh zeroed pages back in: 15-20% of a training run's time
/// (perf: `clear_page_erms`). Called by [`crate::train`]; process-wide and harmless to call
/// again. A no-op off glibc, and moot in the `hsg` binary, whose malloc is mimalloc's
/// (src/main.rs); it still serves the tests and other users of the library.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator thresholds; any value is valid for these two.
    unsafe {
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        // The largest threshold glibc takes on 64-bit (32 MiB): tensors are never mmapped.
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
    }
}

/// Hyperparameters of one DQN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnParams {
    /// Widths of the hidden layers.
    pub hidden: Vec<i64>,
    /// Adam learning rate.
    pub learning_rate: f64,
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
    /// Weight of DQfD's large-margin loss on the demonstration samples of each minibatch
    /// (Hester et al. 2018, lambda_2 = 1; 0 turns it off): max_a [Q(s, a) + margin if a is not
    /// the demo's action] - Q(s, demo action), averaged over the minibatch like the TD loss.
    /// TD targets alone rank the demos' actions only as far as their rewards reach back; the
    /// margin makes the greedy option take them in the demos' states, which is what it needs at a
    /// fatal jump whose bonus comes many steps later.
    pub demo_margin_weight: f64,
    /// DQfD's margin (0.8).
    pub demo_margin: f64,
    /// Steps of reward before bootstrapping (Rainbow's and DQfD's n-step targets; 1: the
    /// paper's one-step DQN). A death or a subgoal several steps after the action that caused
    /// it reaches that action's value in one update instead of n.
    pub n_step: usize,
    /// Observation features the network does not see (say, `lives`: a count that has no
    /// bearing on reaching a subgoal, but whose distribution shifts as other options improve).
    pub ignore_features: Vec<String>,
}

impl Default for DqnParams {
    fn default() -> Self {
        DqnParams {
            hidden: vec![64, 64],
            learning_rate: 1e-3,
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
            demo_margin_weight: 0.0,
            demo_margin: 0.8,
            n_step: 1,
            ignore_features: Vec::new(),
        }
    }
}

impl DqnParams {
    /// Checks the parameters before any learner is made: `Err((key, what is wrong))` names the
    /// first bad one. (A zero `train_freq` or `target_update` used to panic mid-run.)
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let at_least_zero = |x: f64| x.is_finite() && x >= 0.0;
        let checks: [(&'static str, bool, &str); 14] = [
            ("hidden", !self.hidden.is_empty() && self.hidden.iter().all(|&h| h > 0), "must list one or more widths > 0"),
            ("learning_rate", positive(self.learning_rate), "must be a number > 0"),
            ("gamma", unit(self.gamma), "must lie in [0, 1]"),
            ("batch_size", self.batch_size > 0, "must be at least 1"),
            ("buffer_size", self.buffer_size > 0, "must be at least 1"),
            ("train_freq", self.train_freq > 0, "must be at least 1"),
            ("target_update", self.target_update > 0, "must be at least 1"),
            ("epsilon_start", unit(self.epsilon_start), "must lie in [0, 1]"),
            ("epsilon_end", unit(self.epsilon_end), "must lie in [0, 1]"),
            ("max_grad_norm", positive(self.max_grad_norm), "must be a number > 0"),
            ("demo_fraction", unit(self.demo_fraction), "must lie in [0, 1]"),
            ("demo_margin_weight", at_least_zero(self.demo_margin_weight), "must be a number >= 0"),
            ("demo_margin", at_least_zero(self.demo_margin), "must be a number >= 0"),
            ("n_step", self.n_step > 0, "must be at least 1 (1: one-step targets)"),
        ];
        match checks.into_iter().find(|(_, ok, _)| !ok) {
            Some((key, _, message)) => Err((key, message.to_owned())),
            None => Ok(()),
        }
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
    low: Vec<f64>,
    span: Vec<f64>,
    /// Indices of the features the network sees.
    seen: Vec<usize>,
    vs: nn::VarStore,
    q: QNetwork,
    /// The online network's weights, for choosing actions.
    acting: PlainCopy,
    target_vs: nn::VarStore,
    target: QNetwork,
    optimizer: Adam,
    buffer: ReplayBuffer,
    steps: u64,
    /// An upper bound on the return from an observation on (used with `bound_targets`).
    return_bound: Option<ReturnBound>,
    /// Experiences from the demonstrations, kept for the whole run (`demo_fraction`).
    demonstrations: Vec<Experience>,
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
) -> Vec<f32> {
    let (a, b) = (actions, samples.len() as f32);
    let mut grad = vec![0f32; online_q.len()];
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
        grad[i * a + taken] += (row[taken] - target).clamp(-1.0, 1.0) / b;
        if sample.from_demos && margin.1 > 0.0 {
            // The first action of the largest q(a) + margin (a != demo's).
            let with_margin = |k: usize| if k == taken { row[k] } else { row[k] + margin.0 };
            let best = (1..a).fold(0, |best, k| if with_margin(k) > with_margin(best) { k } else { best });
            grad[i * a + best] += margin.1 / b;
            grad[i * a + taken] -= margin.1 / b;
        }
    }
    grad
}

/// An upper bound on a learner's discounted return from an observation on.
pub type ReturnBound = Box<dyn Fn(&[f64]) -> f64 + Send>;

impl Dqn {
    /// A fresh learner over `space` with `n_actions` actions; its initial weights come from
    /// libtorch's global RNG (create learners inside [`with_seeded_init`]).
    pub fn new(params: DqnParams, space: &ObservationSpace, n_actions: usize) -> Result<Self, tch::TchError> {
        let seen: Vec<usize> =
            (0..space.names.len()).filter(|&i| !params.ignore_features.iter().any(|n| n == space.names[i])).collect();
        let inputs = seen.len() as i64;
        let vs = nn::VarStore::new(Device::Cpu);
        let q = QNetwork::new(&vs.root(), inputs, &params.hidden, n_actions as i64);
        let mut target_vs = nn::VarStore::new(Device::Cpu);
        let target = QNetwork::new(&target_vs.root(), inputs, &params.hidden, n_actions as i64);
        target_vs.copy(&vs)?;
        let optimizer = Adam::new(&vs, params.learning_rate, params.max_grad_norm);
        let span = space.low.iter().zip(&space.high).map(|(l, h)| (h - l).max(1e-9)).collect();
        Ok(Dqn {
            buffer: ReplayBuffer::new(params.buffer_size),
            params,
            n_actions,
            low: space.low.clone(),
            span,
            seen,
            vs,
            acting: PlainCopy::of(&q),
            q,
            target_vs,
            target,
            optimizer,
            steps: 0,
            return_bound: None,
            demonstrations: Vec::new(),
        })
    }

    /// Keeps `experiences` (from the demonstrations) for the whole run: each minibatch draws
    /// `demo_fraction` of its samples from them.
    pub fn add_demonstrations(&mut self, experiences: Vec<Experience>) {
        self.demonstrations.extend(experiences);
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

    /// The greedy action (computed on the plain copy of the online network).
    pub fn greedy(&self, observation: &[f64]) -> usize {
        let mut x = Vec::with_capacity(observation.len());
        self.scale_into(observation, &mut x);
        self.acting.greedy(&x)
    }

    /// The online network's Q-values of one observation.
    pub fn q_values(&self, observation: &[f64]) -> Vec<f32> {
        let mut x = Vec::with_capacity(observation.len());
        self.scale_into(observation, &mut x);
        self.acting.q_values(&x)
    }

    /// Epsilon-greedy with the learner's own schedule.
    pub fn act(&self, observation: &[f64], rng: &mut impl Rng) -> usize {
        if rng.gen::<f64>() < self.params.epsilon(self.steps) {
            rng.gen_range(0..self.n_actions)
        } else {
            self.greedy(observation)
        }
    }

    /// Stores an experience of the learner's own and learns on schedule.
    pub fn observe(&mut self, experience: Experience, rng: &mut impl Rng) {
        self.buffer.push(experience);
        self.steps += 1;
        if self.steps >= self.params.learning_starts && self.steps.is_multiple_of(self.params.train_freq) {
            self.learn(rng);
            self.acting.refresh(&self.q);
        }
        if self.steps.is_multiple_of(self.params.target_update) {
            // Copying between two stores of the same layout cannot fail.
            let _ = self.target_vs.copy(&self.vs);
        }
    }

    /// Stores an experience shared by another option (no step of this learner's schedule).
    pub fn share(&mut self, experience: Experience) {
        self.buffer.push(experience);
    }

    /// One gradient step on a minibatch.
    ///
    /// The loss (Huber on the TD errors, mean over the minibatch, plus the margin loss on the
    /// demo samples) and its gradient with respect to the Q-values are computed in plain Rust
    /// on the Q-values copied out of libtorch; the gradient goes back in as `sum(Q * dL/dQ)`,
    /// so that autograd runs through the network alone. Why: written as tensor operations, the
    /// loss was some thirty libtorch calls forward and backward, each a few microseconds of
    /// dispatch on a 32 x 18 tensor, and most of a gradient step.
    fn learn(&mut self, rng: &mut impl Rng) {
        let n = self.buffer.len();
        if n < self.params.batch_size {
            return;
        }
        let b = self.params.batch_size;
        let from_demos =
            if self.demonstrations.is_empty() { 0 } else { (self.params.demo_fraction * b as f64).round() as usize };
        let (steps, gamma) = (self.params.n_step, self.params.gamma);
        let demos = &self.demonstrations;
        let batch: Vec<MultiStep> = (0..b)
            .filter_map(|j| {
                if j < from_demos {
                    multi_step(|k| demos.get(k), rng.gen_range(0..demos.len()), steps, gamma)
                } else {
                    self.buffer.multi_step(rng.gen_range(0..n), steps, gamma)
                }
            })
            .collect();
        // The observations, then the bootstrap observations: one tensor [2b, d], so that double
        // DQN evaluates the online network on both in one pass (fewer libtorch calls).
        let d = self.seen.len();
        let mut rows = Vec::with_capacity(2 * b * d);
        for sample in &batch {
            self.scale_into(&sample.start.observation, &mut rows);
        }
        for sample in &batch {
            self.scale_into(sample.next_observation, &mut rows);
        }
        let both = Tensor::from_slice(&rows).view([2 * b as i64, d as i64]);
        let online_rows = if self.params.double { 2 * b } else { b };
        let online = self.q.forward(&both.narrow(0, 0, online_rows as i64));
        let a = self.n_actions;
        let mut online_q = vec![0f32; online_rows * a];
        online.copy_data(&mut online_q, online_rows * a);
        let mut next_q = vec![0f32; b * a];
        tch::no_grad(|| self.target.forward(&both.narrow(0, b as i64, b as i64))).copy_data(&mut next_q, b * a);

        let bound = self.return_bound.as_ref().filter(|_| self.params.bound_targets);
        let samples: Vec<LossSample> = batch
            .iter()
            .enumerate()
            .map(|(i, s)| LossSample {
                action: s.start.action,
                reward: s.reward as f32,
                discount: s.discount as f32,
                cap: bound.map(|bound| bound(s.next_observation) as f32),
                from_demos: i < from_demos,
            })
            .collect();
        let margin = (self.params.demo_margin as f32, self.params.demo_margin_weight as f32);
        let grad = loss_gradient(&online_q, &next_q, &samples, a, self.params.double, margin);
        let grad = Tensor::from_slice(&grad).view([online_rows as i64, a as i64]);
        self.optimizer.step(&(online * grad).sum(Kind::Float));
    }

    /// The learner's own steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Loads the online (and target) network written by [`save_weights`](Self::save_weights).
    pub fn load(&mut self, path: &std::path::Path) -> Result<(), tch::TchError> {
        self.vs.load(path)?;
        self.acting.refresh(&self.q);
        self.target_vs.copy(&self.vs)
    }

    /// Epsilon-greedy with a fixed epsilon (evaluation).
    pub fn act_with(&self, observation: &[f64], epsilon: f64, rng: &mut impl Rng) -> usize {
        if rng.gen::<f64>() < epsilon {
            rng.gen_range(0..self.n_actions)
        } else {
            self.greedy(observation)
        }
    }

    /// A copy of the online network's weights, by variable name (to keep aside).
    pub fn weights(&self) -> Vec<(String, Tensor)> {
        let mut named: Vec<(String, Tensor)> = self.vs.variables().into_iter().map(|(n, t)| (n, t.copy())).collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        named
    }

    /// Writes weights from [`Self::weights`] as a safetensors file that [`Self::load`] reads.
    pub fn save_weights(weights: &[(String, Tensor)], path: &Path) -> Result<(), tch::TchError> {
        Tensor::write_safetensors(weights, path)
    }

    /// Reads weights written by [`Self::save_weights`] (to keep them aside again on resume).
    pub fn read_weights(path: &Path) -> Result<Vec<(String, Tensor)>, tch::TchError> {
        Tensor::read_safetensors(path)
    }

    /// Writes everything the learner's future depends on to one safetensors file: both
    /// networks, Adam's state, the replay buffer and the step count.
    pub fn checkpoint(&self, path: &Path) -> Result<(), tch::TchError> {
        let mut tensors: Vec<(String, Tensor)> = Vec::new();
        for (prefix, vs) in [("online", &self.vs), ("target", &self.target_vs)] {
            // Copies: the online variables are views into the optimizer's flat tensor.
            tensors.extend(vs.variables().into_iter().map(|(name, t)| (format!("{prefix}.{name}"), t.copy())));
        }
        tensors.extend(self.optimizer.state());
        let n = self.buffer.len();
        let d = self.low.len();
        let column = |f: &dyn Fn(&Experience) -> Vec<f64>| -> Vec<f64> {
            (0..n).flat_map(|i| f(self.buffer.get(i).expect("i < len"))).collect()
        };
        let rows = [n as i64, d as i64];
        tensors.push(("buffer.observation".into(), Tensor::from_slice(&column(&|e| e.observation.clone())).view(rows)));
        tensors.push((
            "buffer.next_observation".into(),
            Tensor::from_slice(&column(&|e| e.next_observation.clone())).view(rows),
        ));
        tensors.push(("buffer.reward".into(), Tensor::from_slice(&column(&|e| vec![e.reward]))));
        let actions: Vec<i64> = (0..n).map(|i| self.buffer.get(i).expect("i < len").action as i64).collect();
        let done: Vec<i64> = (0..n).map(|i| i64::from(self.buffer.get(i).expect("i < len").done)).collect();
        tensors.push(("buffer.action".into(), Tensor::from_slice(&actions)));
        tensors.push(("buffer.done".into(), Tensor::from_slice(&done)));
        tensors.push(("steps".into(), Tensor::from_slice(&[self.steps as i64])));
        Tensor::write_safetensors(&tensors, path)
    }

    /// Restores a learner written by [`Self::checkpoint`] (same parameters and spaces).
    pub fn restore(&mut self, path: &Path) -> Result<(), String> {
        let tensors: HashMap<String, Tensor> =
            Tensor::read_safetensors(path).map_err(|e| e.to_string())?.into_iter().collect();
        let get = |key: &str| tensors.get(key).ok_or_else(|| format!("no tensor \"{key}\""));
        tch::no_grad(|| -> Result<(), String> {
            for (prefix, vs) in [("online", &self.vs), ("target", &self.target_vs)] {
                for (name, mut var) in vs.variables() {
                    var.copy_(get(&format!("{prefix}.{name}"))?);
                }
            }
            Ok(())
        })?;
        self.acting.refresh(&self.q);
        self.optimizer.restore(&tensors)?;
        let obs = Vec::<f64>::try_from(get("buffer.observation")?.flatten(0, -1)).map_err(|e| e.to_string())?;
        let next = Vec::<f64>::try_from(get("buffer.next_observation")?.flatten(0, -1)).map_err(|e| e.to_string())?;
        let reward = Vec::<f64>::try_from(get("buffer.reward")?).map_err(|e| e.to_string())?;
        let action = Vec::<i64>::try_from(get("buffer.action")?).map_err(|e| e.to_string())?;
        let done = Vec::<i64>::try_from(get("buffer.done")?).map_err(|e| e.to_string())?;
        let d = self.low.len();
        self.buffer = ReplayBuffer::new(self.params.buffer_size);
        for i in 0..action.len() {
            self.buffer.push(Experience {
                observation: obs[i * d..(i + 1) * d].to_vec(),
                action: action[i] as usize,
                reward: reward[i],
                next_observation: next[i * d..(i + 1) * d].to_vec(),
                done: done[i] != 0,
            });
        }
        self.steps = get("steps")?.int64_value(&[0]) as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::room::{Room, RoomConfig};
    use crate::env::Env;
    use rand::SeedableRng;

    #[test]
    fn an_ignored_feature_changes_no_action() {
        let space = Room::new(RoomConfig::default()).observation_space();
        let lives = space.names.iter().position(|n| *n == "lives").unwrap();
        let params = DqnParams { ignore_features: vec!["lives".into()], ..DqnParams::default() };
        let dqn = with_seeded_init(5, || Dqn::new(params, &space, 18)).unwrap();
        let seeing = with_seeded_init(5, || Dqn::new(DqnParams::default(), &space, 18)).unwrap();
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

    /// The same loss written as libtorch operations (as learn() once did) and differentiated
    /// by autograd: Huber on the TD errors with double or plain targets, caps, a terminal
    /// sample, and the margin loss on the first three samples.
    #[test]
    fn the_loss_gradient_is_autograds_of_the_huber_and_margin_loss() {
        use tch::Reduction;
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
            let grad = loss_gradient(&online_q, &next_q, &samples, a, double, (0.8, 1.5));

            let (bi, ai) = (b as i64, a as i64);
            let q = Tensor::from_slice(&online_q).view([rows as i64, ai]).set_requires_grad(true);
            let next = Tensor::from_slice(&next_q).view([bi, ai]);
            let next_value = if double {
                next.gather(1, &q.narrow(0, bi, bi).detach().argmax(1, true), false).squeeze_dim(1)
            } else {
                next.max_dim(1, false).0
            };
            let column = |f: &dyn Fn(&LossSample) -> f32| Tensor::from_slice(&samples.iter().map(f).collect::<Vec<_>>());
            let caps = column(&|s| s.cap.unwrap_or(f32::INFINITY));
            let target = column(&|s| s.reward) + column(&|s| s.discount) * next_value.minimum(&caps);
            let actions = Tensor::from_slice(&samples.iter().map(|s| s.action as i64).collect::<Vec<_>>()).unsqueeze(1);
            let taken = q.narrow(0, 0, bi).gather(1, &actions, false).squeeze_dim(1);
            let huber = taken.huber_loss(&target, Reduction::Mean, 1.0);
            let margins = Tensor::full([bi, ai], 0.8, (Kind::Float, Device::Cpu)).scatter_value(1, &actions, 0.0);
            let best = (q.narrow(0, 0, bi) + margins).max_dim(1, false).0;
            let demo = column(&|s| f32::from(u8::from(s.from_demos)));
            let loss = huber + ((best - &taken) * demo).sum(Kind::Float) * (1.5 / b as f64);
            let want = Vec::<f32>::try_from(&Tensor::run_backward(&[loss], &[&q], false, false)[0].view([-1])).unwrap();
            assert_eq!(grad.len(), want.len());
            for (k, (g, w)) in grad.iter().zip(&want).enumerate() {
                assert!((g - w).abs() < 1e-6, "double {double}, entry {k}: {g} vs autograd's {w}");
            }
            assert!(want.iter().any(|w| w.abs() > 0.1), "the loss has a gradient to compare");
        }
    }

    /// Twenty states, each a one-step episode of reward 0 whatever the action: TD targets rank no
    /// action above another, so only the margin loss can make the greedy action the demo's.
    /// Returns how many of the states' greedy actions are the demo's.
    fn demo_actions_taken(demo_margin_weight: f64) -> usize {
        let space = Room::new(RoomConfig::default()).observation_space();
        let params = DqnParams { learning_starts: 100, demo_fraction: 0.5, demo_margin_weight, ..DqnParams::default() };
        let mut dqn = with_seeded_init(4, || Dqn::new(params, &space, 18)).unwrap();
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
        for i in 0..4000 {
            let obs = &states[i % states.len()].0;
            let a = dqn.act(obs, &mut rng);
            dqn.observe(one_step(obs, a), &mut rng);
        }
        states.iter().filter(|(obs, a)| dqn.greedy(obs) == *a).count()
    }

    #[test]
    fn the_margin_loss_makes_the_demos_actions_greedy() {
        assert_eq!(demo_actions_taken(1.0), 20);
        let without = demo_actions_taken(0.0);
        assert!(without < 10, "TD alone took the demo's action in {without} of 20 states (so the check above can fail)");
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
        let mut dqn = with_seeded_init(2, || Dqn::new(params, &space, 18)).unwrap();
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
