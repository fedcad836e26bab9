//! Algorithm 1 of the paper (cargo feature `torch`): a meta-controller over abstract states and
//! one DQN per option, trained together, call-and-return, against the `room` simulator; and the
//! flat DQN baseline through the same loop.
//!
//! Per episode: the meta-controller picks an option among those that may start in the current
//! abstract state; the option's DQN acts until its subgoal is reached, it times out
//! (`option_timeout` steps) or the episode ends; it learns from its intrinsic reward; when the
//! agent reaches another option's subgoal, the steps since the last subgoal go to that option's
//! buffer too (experience sharing); the meta-controller then learns from the option's
//! discounted extrinsic reward over its duration (SMDP Q-learning).

mod eval;
mod life;

pub use eval::{evaluate, Evaluation};

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::dqn::{Dqn, DqnParams};
use crate::agent::meta::{DemoChoices, FixedController, MetaParams, OptionOutcome, PolicyReuse, QTable};
use crate::agent::replay::{Experience, SharedSegment};
use crate::amdp::AbstractMdp;
use crate::env::room::{Room, RoomConfig};
use crate::env::{Action, Env};
use crate::error::{Error, Result};
use crate::io::write_atomic;
use life::LifeWatch;

/// Which controller chooses options (or `flat`: one DQN on the extrinsic reward, no options).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetaKind {
    /// Tabular SMDP Q-learning.
    QLearning,
    /// Q-learning with probabilistic reuse of the demonstrations' choices.
    PolicyReuse,
    /// The demonstrations' option sequence, no learning at the meta level.
    Fixed,
    /// No hierarchy: the flat DQN baseline.
    Flat,
}

/// A training run, as configs/*.toml give it (unknown keys are rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Simulator (`room`).
    pub env: String,
    /// The abstract MDP (not used by `flat`).
    #[serde(default)]
    pub amdp: Option<PathBuf>,
    /// The meta-controller.
    pub meta: MetaKind,
    /// Primitive steps to train for.
    pub steps: u64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Where the run is written.
    pub run_dir: PathBuf,
    /// Steps after which an option gives up.
    #[serde(default = "default_timeout")]
    pub option_timeout: u32,
    /// The room's settings.
    #[serde(default)]
    pub room: RoomConfig,
    /// Every option's DQN (and the flat one).
    #[serde(default)]
    pub dqn: DqnParams,
    /// The tabular meta-controller.
    #[serde(default)]
    pub meta_params: MetaParams,
    /// Policy reuse (meta = "policy_reuse").
    #[serde(default)]
    pub policy_reuse: PolicyReuse,
    /// Subtracted from an option's intrinsic reward when it loses a life (the option then ends).
    #[serde(default = "default_death_penalty")]
    pub death_penalty: f64,
}

fn default_timeout() -> u32 {
    1000
}

fn default_death_penalty() -> f64 {
    10.0
}

impl TrainConfig {
    /// Reads a TOML config; an unknown key or a wrong type names the file and key.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
        let config: TrainConfig = toml::from_str(&text).map_err(|e| {
            let line = e.span().map_or(1, |s| text[..s.start].matches('\n').count() + 1);
            Error::malformed(path, format!("line {line}"), e.message().to_owned())
        })?;
        if config.env != "room" {
            return Err(Error::malformed(
                path,
                "env",
                format!("unknown simulator \"{}\"; expected \"room\"", config.env),
            ));
        }
        if config.meta != MetaKind::Flat && config.amdp.is_none() {
            return Err(Error::malformed(path, "amdp", "a hierarchical run needs the amdp.json to train on"));
        }
        Ok(config)
    }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// Primitive steps taken so far in the run.
    pub step: u64,
    /// Episode number.
    pub episode: u64,
    /// Extrinsic return.
    pub ret: f64,
    /// Steps in the episode.
    pub length: u64,
    /// A door opened.
    pub success: bool,
    /// Options started.
    pub options_run: u64,
    /// Subgoals reached.
    pub subgoals_reached: u64,
}

/// Receives training progress (the binary draws it).
pub trait TrainProgress {
    /// An episode ended.
    fn episode(&self, _record: &EpisodeRecord) {}
}

/// Trains as `config` says and writes the run directory; returns the episodes.
pub fn train(config: &TrainConfig, config_text: &str, progress: &dyn TrainProgress) -> Result<Vec<EpisodeRecord>> {
    tch::manual_seed(config.seed as i64);
    tch::set_num_threads(1);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut env = Room::new(config.room.clone());
    let space = env.observation_space();
    let n_actions = match env.action_space() {
        crate::env::ActionSpace::Discrete(names) => names.len(),
        crate::env::ActionSpace::Continuous { .. } => unreachable!("the room is discrete"),
    };
    let learner = |params: &DqnParams| {
        Dqn::new(params.clone(), &space, n_actions).map_err(|e| Error::Failed(format!("libtorch: {e}")))
    };
    let amdp = match (&config.amdp, config.meta) {
        (_, MetaKind::Flat) => None,
        (Some(p), _) => Some(AbstractMdp::read(p)?),
        (None, _) => return Err(Error::Usage("a hierarchical run needs an amdp.json".into())),
    };
    let mut records = Vec::new();
    let mut step = 0u64;
    let mut episode = 0u64;
    match &amdp {
        None => {
            let mut dqn = learner(&config.dqn)?;
            while step < config.steps {
                env.reset(config.seed.wrapping_add(episode));
                let life = LifeWatch::new(&env, env.observation());
                let (mut ret, mut length, mut success) = (0.0, 0u64, false);
                loop {
                    let obs = env.observation().to_vec();
                    let a = dqn.act(&obs, &mut rng);
                    let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
                    let next = env.observation().to_vec();
                    // Rewards clipped to their sign and a lost life terminal for the learner, as
                    // baselines' Atari wrappers do.
                    let reward = s.reward.signum();
                    let done = s.terminated || life.lost(&obs, &next);
                    dqn.observe(
                        Experience { observation: obs, action: a, reward, next_observation: next, done },
                        &mut rng,
                    );
                    ret += s.reward;
                    length += 1;
                    step += 1;
                    success |= s.reward >= 300.0;
                    if s.done() || step >= config.steps {
                        break;
                    }
                }
                let record = EpisodeRecord { step, episode, ret, length, success, options_run: 0, subgoals_reached: 0 };
                progress.episode(&record);
                records.push(record);
                episode += 1;
            }
            write_run(config, config_text, &records)?;
            save(&dqn, &config.run_dir.join("options").join("flat.safetensors"))?;
        }
        Some(amdp) => {
            let mut options: Vec<Dqn> = amdp.options.iter().map(|_| learner(&config.dqn)).collect::<Result<_>>()?;
            let mut table = QTable::new(amdp.options.len());
            let demos = DemoChoices::from_amdp(amdp);
            let mut fixed = FixedController::from_amdp(amdp);
            let mut segment = SharedSegment::default();
            while step < config.steps {
                env.reset(config.seed.wrapping_add(episode));
                fixed.restart();
                segment.clear();
                let life = LifeWatch::new(&env, env.observation());
                let mut state = amdp.next_state(&amdp.start, env.observation());
                let (mut ret, mut length, mut success, mut options_run, mut reached_count) =
                    (0.0, 0u64, false, 0u64, 0u64);
                let mut episode_over = false;
                while !episode_over && step < config.steps {
                    let allowed: Vec<usize> =
                        (0..amdp.options.len()).filter(|&o| amdp.can_start(&state, &amdp.options[o])).collect();
                    let choice = match config.meta {
                        MetaKind::QLearning => table.choose(&config.meta_params, &state, &allowed, &mut rng),
                        MetaKind::PolicyReuse => config.policy_reuse.choose(
                            step,
                            &demos,
                            &table,
                            &config.meta_params,
                            &state,
                            &allowed,
                            &mut rng,
                        ),
                        MetaKind::Fixed => {
                            fixed.current().filter(|o| allowed.contains(o)).or_else(|| allowed.first().copied())
                        }
                        MetaKind::Flat => unreachable!("handled above"),
                    };
                    let Some(o) = choice else { break };
                    options_run += 1;
                    let start_state = state.clone();
                    let (mut discounted, mut k) = (0.0, 0u32);
                    let mut reached;
                    loop {
                        let obs = env.observation().to_vec();
                        let a = options[o].act(&obs, &mut rng);
                        let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
                        let next = env.observation().to_vec();
                        let option = &amdp.options[o];
                        reached = option.reached(amdp, &next);
                        let lost = life.lost(&obs, &next);
                        let penalty = if lost { config.death_penalty } else { 0.0 };
                        let reward = option.intrinsic_reward(amdp, &obs, &next) - penalty;
                        options[o].observe(
                            Experience {
                                observation: obs.clone(),
                                action: a,
                                reward,
                                next_observation: next.clone(),
                                done: reached || s.terminated || lost,
                            },
                            &mut rng,
                        );
                        segment.record(&obs, a, &next);
                        let others: Vec<usize> = (0..amdp.options.len())
                            .filter(|&p| {
                                p != o && amdp.options[p].reached(amdp, &next) && !amdp.options[p].reached(amdp, &obs)
                            })
                            .collect();
                        if !others.is_empty() || reached {
                            share(&mut segment, &others, amdp, &mut options);
                        }
                        discounted += config.meta_params.gamma.powi(k as i32) * s.reward;
                        ret += s.reward;
                        success |= s.reward >= 300.0;
                        k += 1;
                        length += 1;
                        step += 1;
                        state = amdp.next_state(&state, &next);
                        if s.done() {
                            episode_over = true;
                        }
                        if lost && !s.done() {
                            let (waited, over) = life.wait_out(&mut env)?;
                            (k, length, step) = (k + waited as u32, length + waited, step + waited);
                            episode_over |= over;
                            state = life.respawned(amdp, &state, env.observation());
                            segment.clear();
                        }
                        if reached || lost || s.done() || k >= config.option_timeout || step >= config.steps {
                            break;
                        }
                    }
                    reached_count += u64::from(reached);
                    fixed.finished(reached);
                    let next_allowed: Vec<usize> =
                        (0..amdp.options.len()).filter(|&p| amdp.can_start(&state, &amdp.options[p])).collect();
                    if config.meta != MetaKind::Fixed {
                        table.update(
                            &config.meta_params,
                            &OptionOutcome {
                                state: &start_state,
                                option: o,
                                discounted_reward: discounted,
                                duration: k,
                                next_state: &state,
                                terminal: episode_over,
                                next_allowed: &next_allowed,
                            },
                        );
                    }
                }
                let record =
                    EpisodeRecord { step, episode, ret, length, success, options_run, subgoals_reached: reached_count };
                progress.episode(&record);
                records.push(record);
                episode += 1;
            }
            write_run(config, config_text, &records)?;
            crate::io::write_json(&config.run_dir.join("meta.json"), &table.to_entries())?;
            for (o, dqn) in options.iter().enumerate() {
                let id = amdp.options[o].id.replace('/', "_");
                save(dqn, &config.run_dir.join("options").join(format!("{id}.safetensors")))?;
            }
        }
    }
    Ok(records)
}

/// Gives the steps since the last subgoal to every option in `to` (with its intrinsic reward).
fn share(segment: &mut SharedSegment, to: &[usize], amdp: &AbstractMdp, options: &mut [Dqn]) {
    let mut shared: Vec<(usize, Experience)> = Vec::new();
    segment.share_with(
        to,
        |o, e| shared.push((o, e)),
        |o, before, after| amdp.options[o].intrinsic_reward(amdp, before, after),
    );
    for (o, e) in shared {
        options[o].share(e);
    }
}

fn save(dqn: &Dqn, path: &Path) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.to_path_buf(), source })?;
    }
    dqn.save(path).map_err(|e| Error::Failed(format!("{}: {e}", path.display())))
}

fn write_run(config: &TrainConfig, config_text: &str, records: &[EpisodeRecord]) -> Result<()> {
    write_atomic(&config.run_dir.join("config.toml"), config_text.as_bytes())?;
    let mut csv = String::from("step,episode,return,length,success,options_run,subgoals_reached\n");
    for r in records {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            r.step,
            r.episode,
            r.ret,
            r.length,
            u8::from(r.success),
            r.options_run,
            r.subgoals_reached
        ));
    }
    write_atomic(&config.run_dir.join("metrics.csv"), csv.as_bytes())
}
