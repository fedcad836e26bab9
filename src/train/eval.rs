//! `hsg eval`: greedy (small-epsilon) episodes of a trained run, played by the same episode
//! runner as training ([`super::rollout`]) without learning, summarised in eval.json; and the
//! same episodes played while training (`eval_every`, `PeriodicEval`), a row each in
//! evals.csv.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use std::collections::BTreeMap;

use super::learners;
use super::records::{EvalPoint, OptionEnd, OptionRecord};
use super::rollout::{Agent, Finished, Hierarchy, Mode, Runner, Tally};
use super::route::RouteStep;
use super::{Simulator, TrainConfig};
use crate::agent::learner::{EvalPolicy, OptionLearner};
use crate::error::{Error, Result};
use crate::io::read_json;

/// What eval.json holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Episodes played.
    pub episodes: usize,
    /// Mean extrinsic return.
    pub mean_return: f64,
    /// Standard error of the mean return.
    pub stderr_return: f64,
    /// Fraction of episodes that solved the task (a door opened; the goal reached).
    pub success_rate: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Per subgoal id, the fraction of episodes that reached it.
    pub subgoal_reached: BTreeMap<String, f64>,
    /// Per option id, how its calls ended (`reached`, `timed_out`, `lost_life`, `fell`,
    /// `episode_over`, `budget`: as options.csv names them), counted over all episodes: which
    /// option fails, and how. The fixed sequence's last option acting on after its subgoal is
    /// not counted; a flat run has no options and an empty map.
    pub option_ends: BTreeMap<String, BTreeMap<&'static str, usize>>,
    /// The meta-controller's greedy route from the start, with how each of its options ended
    /// from its state in training and in this eval ([`super::route`]); empty for a flat run
    /// and h-DQN.
    pub route: Vec<RouteStep>,
}

/// How the evaluated policies explore.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exploration {
    /// Every DQN learner acts epsilon-greedily with this epsilon; PPO plays its mean action.
    Epsilon(f64),
    /// Each learner explores as at the end of training (from options/steps.json; DQN with its
    /// epsilon then, PPO sampling its Gaussian): what the last training episodes saw, for
    /// telling a weak greedy policy from a broken run.
    AsTrained,
}

/// Which of a run's networks play.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Networks {
    /// The networks the run ended with (options/ID.safetensors).
    Final,
    /// Each option's best network by its recent success rate in training
    /// (options/best/ID.safetensors, see [`super::best`]); the final one where it has none.
    Best,
    /// The whole agent at the run's best evaluation while training, its meta-controller
    /// included (RUN/best-eval/, see [`super::best_eval`]).
    BestEval,
}

/// Plays `episodes` episodes of the run in `run_dir` with `networks`, exploring as
/// `exploration` says, on the run's `num_envs` simulators.
pub fn evaluate(
    run_dir: &Path,
    episodes: usize,
    seed: u64,
    exploration: Exploration,
    networks: Networks,
) -> Result<Evaluation> {
    evaluate_into(run_dir, episodes, seed, exploration, 0.0, networks, None)
}

/// As [`evaluate`], and writes each episode to `trajectories/episode_NNN.csv` when given, as
/// `hsg replay` writes a demonstration (`t`, the simulator's features before each action, the
/// action, `reward`) plus the `option` that acted: `hsg render` draws the agent's paths as it
/// draws the demos', and `hsg replay --seed` (eval's seed plus NNN) plays episode NNN again. A learning meta-controller
/// (Q-learning, policy reuse, h-DQN) picks a random allowed option with probability
/// `meta_epsilon` ([`evaluate`]: 0, greedy): training's own epsilon there tells a greedy loop
/// from bad values.
pub fn evaluate_into(
    run_dir: &Path,
    episodes: usize,
    seed: u64,
    exploration: Exploration,
    meta_epsilon: f64,
    networks: Networks,
    trajectories: Option<&Path>,
) -> Result<Evaluation> {
    EvalRequest { run_dir, episodes, seed, exploration, meta_epsilon, networks, trajectories, env: None }.evaluate()
}

/// Everything `hsg eval` can ask for; [`EvalRequest::evaluate`] plays it.
pub struct EvalRequest<'a> {
    /// The run.
    pub run_dir: &'a Path,
    /// Episodes to play.
    pub episodes: usize,
    /// The first episode's seed (episode i plays seed + i).
    pub seed: u64,
    /// How the options explore.
    pub exploration: Exploration,
    /// A learning meta-controller's chance of a random allowed option.
    pub meta_epsilon: f64,
    /// The final networks, each option's best, or the snapshot of the best evaluation.
    pub networks: Networks,
    /// Where to write each episode as a CSV, if anywhere.
    pub trajectories: Option<&'a Path>,
    /// Another simulator to play the run in than the one it trained in: options trained in the
    /// built-in room played in the real game (`hsg eval RUN --env ale:montezuma_revenge`).
    pub env: Option<Simulator>,
}

impl EvalRequest<'_> {
    /// Plays the episodes and summarises them.
    pub fn evaluate(&self) -> Result<Evaluation> {
        let mut config = TrainConfig::read_run(&self.run_dir.join("config.toml"))?;
        if let Some(env) = self.env {
            retarget(&mut config, env, self.run_dir)?;
        }
        self.on(&config)
    }
}

/// The run's config for playing in `env` instead of the simulator it trained in, the room's and
/// the game's DQN options standing in for each other: the target's settings with the run's
/// task, and the target's features that the networks do not see ignored (they read their
/// inputs by name; the shared features have the same bounds in both). Refused when the networks
/// see a feature the target lacks, naming it and what to train with instead.
fn retarget(config: &mut TrainConfig, env: Simulator, run_dir: &Path) -> Result<()> {
    if env == config.env {
        return Ok(());
    }
    let room_or_game = |s: Simulator| matches!(s, Simulator::Room | Simulator::Ale);
    if !room_or_game(env) || !room_or_game(config.env) {
        return Err(Error::Usage(format!("--env: a run trained in {} cannot play {env}", config.env)));
    }
    let options = run_dir.join("options");
    let first = std::fs::read_dir(&options)
        .map_err(|source| Error::Read { path: options.clone(), source })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .min()
        .ok_or_else(|| Error::unusable(&options, "no networks (options/*.safetensors)"))?;
    let file = crate::agent::tensors::TensorFile::read(&first)?;
    let inputs: Vec<&str> = file.metadata.get("inputs").map_or(Vec::new(), |i| i.split(',').collect());
    let target: &[&str] = match env {
        Simulator::Ale => &crate::env::ale::FEATURES,
        _ => &crate::env::room::FEATURES,
    };
    if let Some(missing) = inputs.iter().find(|i| !target.contains(i)) {
        let lacks: Vec<&str> = crate::env::room::FEATURES
            .iter()
            .chain(&crate::env::ale::FEATURES)
            .copied()
            .filter(|f| !(crate::env::room::FEATURES.contains(f) && crate::env::ale::FEATURES.contains(f)))
            .collect();
        return Err(Error::unusable(
            run_dir,
            format!(
                "its networks see \"{missing}\", which {env} does not have; options that play both are trained \
                 with [dqn] ignore_features = {lacks:?}"
            ),
        ));
    }
    config.dqn.ignore_features = target.iter().filter(|f| !inputs.contains(f)).map(|f| f.to_string()).collect();
    match env {
        Simulator::Ale => config.ale.task = config.room.task,
        _ => config.room.task = config.ale.task,
    }
    config.env = env;
    Ok(())
}

impl EvalRequest<'_> {
    fn on(&self, config: &TrainConfig) -> Result<Evaluation> {
        let mut runner = Runner::new(config.env.open(&config.simulator_settings(), None, config.num_envs)?);
        let learners::Agents { mut hierarchy, names, mut learners } =
            learners::agents(config, runner.first_env(), false)?;
        // The snapshot's folder holds what a finished run's holds: the meta-controller's files
        // and options/.
        let snapshot = super::best_eval_dir(self.run_dir);
        let from = match self.networks {
            // Each learner's own steps (its exploration then) are the final networks'.
            Networks::BestEval if self.exploration == Exploration::AsTrained => {
                return Err(Error::Usage(
                    "--as-trained explores as the final networks did; it cannot play the best-eval snapshot".into(),
                ))
            }
            Networks::BestEval if !snapshot.join("options").is_dir() => {
                return Err(Error::unusable(
                    self.run_dir,
                    "--best-eval: no best-eval/ snapshot (the run was trained without eval_every)",
                ))
            }
            Networks::BestEval => snapshot.as_path(),
            _ => self.run_dir,
        };
        if let Some(h) = &mut hierarchy {
            h.meta.load(from)?;
        }
        let options = self.run_dir.join("options");
        let networks = from.join("options");
        let steps_path = options.join("steps.json");
        let own_steps: Option<BTreeMap<String, u64>> = match self.exploration {
            Exploration::Epsilon(_) => None,
            Exploration::AsTrained => Some(read_json(&steps_path)?),
        };
        let mut policies = Vec::with_capacity(names.len());
        for (learner, name) in learners.iter_mut().zip(&names) {
            let best = options.join("best").join(format!("{name}.safetensors"));
            let path = match self.networks {
                Networks::Best if best.exists() => best,
                _ => networks.join(format!("{name}.safetensors")),
            };
            learner.load(&path)?;
            policies.push(match (self.exploration, &own_steps) {
                (Exploration::Epsilon(e), _) => EvalPolicy::Epsilon(e),
                (Exploration::AsTrained, steps) => {
                    let own = steps.as_ref().and_then(|s| s.get(name)).ok_or_else(|| {
                        Error::malformed(&steps_path, name.as_str(), "no step count for this learner")
                    })?;
                    EvalPolicy::AsTrained { own_steps: *own }
                }
            });
        }
        let game =
            Game { policies: &policies, episodes: self.episodes, seed: self.seed, meta_epsilon: self.meta_epsilon };
        let (played, calls) =
            game.play(config, &mut runner, hierarchy.as_mut(), &mut learners, self.trajectories.is_some())?;
        if let Some(dir) = self.trajectories {
            let mut header = crate::env::step_columns(runner.first_env());
            header.push("option".into());
            let header: Vec<&str> = header.iter().map(String::as_str).collect();
            for f in &played {
                let rows = f
                    .trace
                    .iter()
                    .enumerate()
                    .map(|(t, row)| std::iter::once(t as f64).chain(row.iter().copied()).collect());
                crate::demo::write_csv(&dir.join(format!("episode_{:03}.csv", f.record.episode)), &header, rows)?;
            }
        }
        let summary = Summary::of(&played);
        let n = played.len().max(1) as f64;
        let mut reached: BTreeMap<String, usize> = BTreeMap::new();
        let mut option_ends: BTreeMap<String, BTreeMap<&'static str, usize>> = BTreeMap::new();
        if let Some(h) = &hierarchy {
            for o in played.iter().flat_map(|f| &f.reached) {
                *reached.entry(h.amdp.options[*o].id.clone()).or_insert(0) += 1;
            }
            for (o, option) in h.amdp.options.iter().enumerate() {
                let of_option =
                    |end: OptionEnd| calls.iter().filter(|c| c.option == o && c.end == end && !c.acting_only).count();
                option_ends
                    .insert(option.id.clone(), OptionEnd::ALL.iter().map(|&e| (e.name(), of_option(e))).collect());
            }
        }
        let route = match &hierarchy {
            Some(h) => {
                let options_csv = self.run_dir.join("options.csv");
                let training = if options_csv.exists() { super::read_option_calls(&options_csv)? } else { Vec::new() };
                super::route::greedy_route(&h.amdp, &*h.meta, &training, &calls)
            }
            None => Vec::new(),
        };
        Ok(Evaluation {
            episodes: played.len(),
            mean_return: summary.mean_return,
            stderr_return: summary.stderr_return,
            success_rate: summary.success_rate,
            mean_length: summary.mean_length,
            subgoal_reached: reached.into_iter().map(|(id, c)| (id, c as f64 / n)).collect(),
            option_ends,
            route,
        })
    }
}

/// Episodes to play with networks as they are, and how: what `hsg eval` and the evaluations
/// during training share.
struct Game<'a> {
    /// Per learner, how it acts.
    policies: &'a [EvalPolicy],
    episodes: usize,
    /// Episode i plays seed + i (the simulator's reset), and the choices draw from one RNG
    /// seeded with it.
    seed: u64,
    /// A learning meta-controller's chance of a random allowed option.
    meta_epsilon: f64,
}

impl Game<'_> {
    /// Plays the episodes on `runner`'s simulators (all idle) without learning; returns them in
    /// episode order, and every option call. `trace` keeps each episode's steps.
    fn play(
        &self,
        config: &TrainConfig,
        runner: &mut Runner,
        mut hierarchy: Option<&mut Hierarchy>,
        learners: &mut [Box<dyn OptionLearner>],
        trace: bool,
    ) -> Result<(Vec<Finished>, Vec<OptionRecord>)> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let (mut step, mut calls) = (0u64, Vec::new());
        let mut played = Vec::with_capacity(self.episodes);
        let mut next = 0u64;
        loop {
            let mode = Mode::Eval { policies: self.policies, trace, meta_epsilon: self.meta_epsilon };
            let mut agent = Agent { config, hierarchy: hierarchy.as_deref_mut(), learners, mode };
            runner.start_episodes(&mut agent, self.seed, || {
                ((next as usize) < self.episodes).then(|| {
                    next += 1;
                    next - 1
                })
            });
            if runner.idle() {
                break;
            }
            let mut tally = Tally { step: &mut step, budget: u64::MAX, rng: &mut rng, option_calls: &mut calls };
            played.extend(runner.advance(&mut agent, &mut tally)?);
        }
        played.sort_by_key(|f| f.record.episode);
        Ok((played, calls))
    }
}

/// The numbers of a set of played episodes.
struct Summary {
    mean_return: f64,
    stderr_return: f64,
    success_rate: f64,
    mean_length: f64,
}

impl Summary {
    fn of(played: &[Finished]) -> Self {
        let n = played.len().max(1) as f64;
        let returns: Vec<f64> = played.iter().map(|f| f.record.ret).collect();
        let mean = returns.iter().sum::<f64>() / n;
        let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Summary {
            mean_return: mean,
            stderr_return: (var / n).sqrt(),
            success_rate: played.iter().filter(|f| f.record.success).count() as f64 / n,
            mean_length: played.iter().map(|f| f.record.length as f64).sum::<f64>() / n,
        }
    }
}

/// The seed of `hsg eval`'s episodes unless asked otherwise.
pub const EVAL_SEED: u64 = 12345;

/// The seed of the evaluations while training: episodes of their own, so that a snapshot chosen
/// by them ([`super::best_eval`]) is measured by `hsg eval` on others ([`EVAL_SEED`]'s).
pub const VALIDATION_SEED: u64 = 1_012_345;

/// The options' epsilon in `hsg eval` unless asked otherwise (and in the evaluations while
/// training): baselines' Atari evaluation epsilon.
pub const EVAL_EPSILON: f64 = 0.05;

/// The evaluations while training (`eval_every`): its own simulators, played with the
/// training's networks of the moment as `hsg eval` plays a finished run's, on the episodes of
/// [`VALIDATION_SEED`].
pub(super) struct PeriodicEval {
    runner: Runner,
    every: u64,
    episodes: usize,
}

impl PeriodicEval {
    /// `None` unless the config asks for evaluations.
    pub fn new(config: &TrainConfig) -> Result<Option<Self>> {
        if config.eval_every == 0 {
            return Ok(None);
        }
        let runner = Runner::new(config.env.open(&config.simulator_settings(), None, config.num_envs)?);
        Ok(Some(PeriodicEval { runner, every: config.eval_every, episodes: config.eval_episodes }))
    }

    /// True when the run at `step` has passed a multiple of `eval_every` since the last of
    /// `done`.
    pub fn due(&self, step: u64, done: &[EvalPoint]) -> bool {
        step / self.every > done.last().map_or(0, |e| e.step / self.every)
    }

    /// Plays the evaluation at `step`: the hierarchy and the learners are only read (a
    /// meta-controller's place in its simulators aside, which the next episode resets; no
    /// training episode runs meanwhile).
    pub fn evaluate(
        &mut self,
        config: &TrainConfig,
        step: u64,
        hierarchy: Option<&mut Hierarchy>,
        learners: &mut [Box<dyn OptionLearner>],
    ) -> Result<EvalPoint> {
        let policies = vec![EvalPolicy::Epsilon(EVAL_EPSILON); learners.len()];
        let game = Game { policies: &policies, episodes: self.episodes, seed: VALIDATION_SEED, meta_epsilon: 0.0 };
        let (played, _) = game.play(config, &mut self.runner, hierarchy, learners, false)?;
        let s = Summary::of(&played);
        Ok(EvalPoint {
            step,
            episodes: played.len(),
            mean_return: s.mean_return,
            stderr_return: s.stderr_return,
            success_rate: s.success_rate,
            mean_length: s.mean_length,
        })
    }
}
