//! DQN, one per option (cargo feature `torch`): an MLP on the simulator's feature observation,
//! its own replay buffer and target network; Huber loss, gradient-norm clipping, optional
//! double DQN. Defaults are the paper's (OpenAI baselines with lr 1e-3, target update 10,000,
//! replay 200,000, epsilon 1 -> 0.1 over 75,000 of the option's own steps, gamma 0.99).

use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

use tch::nn;
use tch::{Device, Kind, Reduction, Tensor};

use super::adam::Adam;
use super::qnet::{PlainCopy, QNetwork};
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
        if self.steps >= self.params.learning_starts && self.steps % self.params.train_freq == 0 {
            self.learn(rng);
            self.acting.refresh(&self.q);
        }
        if self.steps % self.params.target_update == 0 {
            // Copying between two stores of the same layout cannot fail.
            let _ = self.target_vs.copy(&self.vs);
        }
    }

    /// Stores an experience shared by another option (no step of this learner's schedule).
    pub fn share(&mut self, experience: Experience) {
        self.buffer.push(experience);
    }

    /// One gradient step on a minibatch.
    fn learn(&mut self, rng: &mut impl Rng) {
        let n = self.buffer.len();
        if n < self.params.batch_size {
            return;
        }
        let b = self.params.batch_size;
        let from_demos =
            if self.demonstrations.is_empty() { 0 } else { (self.params.demo_fraction * b as f64).round() as usize };
        let (steps, gamma) = (self.params.n_step.max(1), self.params.gamma);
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
        let next = both.narrow(0, b as i64, b as i64);
        let actions = Tensor::from_slice(&batch.iter().map(|s| s.start.action as i64).collect::<Vec<_>>()).unsqueeze(1);
        let rewards = Tensor::from_slice(&batch.iter().map(|s| s.reward as f32).collect::<Vec<_>>());
        let discounts = Tensor::from_slice(&batch.iter().map(|s| s.discount as f32).collect::<Vec<_>>());
        let online =
            if self.params.double { self.q.forward(&both) } else { self.q.forward(&both.narrow(0, 0, b as i64)) };
        let target = tch::no_grad(|| {
            let next_target = self.target.forward(&next);
            let next_value = if self.params.double {
                let best = online.narrow(0, b as i64, b as i64).detach().argmax(1, true);
                next_target.gather(1, &best, false).squeeze_dim(1)
            } else {
                next_target.max_dim(1, false).0
            };
            let next_value = match (&self.return_bound, self.params.bound_targets) {
                (Some(bound), true) => {
                    let caps: Vec<f32> = batch.iter().map(|s| bound(s.next_observation) as f32).collect();
                    next_value.minimum(&Tensor::from_slice(&caps))
                }
                _ => next_value,
            };
            rewards + discounts * next_value
        });
        let q = online.narrow(0, 0, b as i64).gather(1, &actions, false).squeeze_dim(1);
        let td_loss = q.huber_loss(&target.to_kind(Kind::Float), Reduction::Mean, 1.0);
        let loss = if from_demos > 0 && self.params.demo_margin_weight > 0.0 {
            // The demo samples are the first `from_demos` rows.
            let k = from_demos as i64;
            let q_demo = online.narrow(0, 0, k);
            let demo_actions = actions.narrow(0, 0, k);
            let margins = Tensor::full([k, self.n_actions as i64], self.params.demo_margin, (Kind::Float, Device::Cpu))
                .scatter_value(1, &demo_actions, 0.0);
            let best = (&q_demo + margins).max_dim(1, false).0;
            let taken = q.narrow(0, 0, k);
            td_loss + (best - taken).sum(Kind::Float) * (self.params.demo_margin_weight / b as f64)
        } else {
            td_loss
        };
        self.optimizer.step(&loss);
    }

    /// The learner's own steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Loads the online (and target) network saved by [`save`](Self::save).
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

    /// Saves the online network as safetensors.
    pub fn save(&self, path: &Path) -> Result<(), tch::TchError> {
        Self::save_weights(&self.weights(), path)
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
