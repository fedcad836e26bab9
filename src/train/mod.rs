//! Algorithm 1 of the paper: a meta-controller over abstract states and
//! one DQN per option, trained together, call-and-return, against the `room` simulator; and the
//! flat DQN baseline through the same loop.
//!
//! Per episode: the meta-controller picks an option among those that may start in the current
//! abstract state; the option's DQN acts until its subgoal is reached, it times out
//! (`option_timeout` steps) or the episode ends; it learns from its intrinsic reward; when the
//! agent reaches another option's subgoal, the steps since the last subgoal go to that option's
//! buffer too (experience sharing); the meta-controller then learns from the option's
//! discounted extrinsic reward over its duration (SMDP Q-learning). A lost life ends the option
//! ([`life`]).
//!
//! Episodes only begin and end in the training loop, which also writes checkpoints there: at an
//! episode's end the simulator is about to be reset, so the learners, the Q-table, the RNG and the
//! counters are all the state there is, and [`resume`] continues bit for bit.

pub mod best;
pub mod demos;
mod eval;
pub mod life;
pub mod sweep;

pub use eval::{evaluate, Evaluation, Exploration, Networks};

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::dqn::{Dqn, DqnParams, Weights};
use crate::agent::meta::{DemoChoices, FixedController, MetaParams, OptionOutcome, PolicyReuse, QTable};
use crate::agent::replay::{Experience, SharedSegment};
use crate::amdp::{AbstractMdp, SubgoalOption};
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
    /// A folder of demonstration CSVs whose steps the options learn from too (with
    /// `[dqn] demo_fraction`); usually the demos the subgoals came from. With `meta = "flat"`,
    /// the flat learner keeps every demo step (DQfD).
    #[serde(default)]
    pub demos: Option<PathBuf>,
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
    /// Steps between checkpoints (written at the end of the episode that crosses the mark);
    /// 0 writes one only when the run is stopped.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
}

fn default_checkpoint_every() -> u64 {
    250_000
}

fn default_timeout() -> u32 {
    1000
}

fn default_death_penalty() -> f64 {
    10.0
}

impl TrainConfig {
    /// Reads a TOML config; an unknown key, a wrong type or a bad value names the file and key.
    pub fn read(path: &Path) -> Result<Self> {
        Self::read_from(path, true, &[])
    }

    /// Reads a finished or stopped run's config.toml, for using its networks: as [`Self::read`]
    /// but without checking the `demos` folder, which only training reads.
    pub fn read_run(path: &Path) -> Result<Self> {
        Self::read_from(path, false, &[])
    }

    /// Reads a TOML config as [`Self::read`] does, with `overrides` (`KEY=VALUE`, dotted keys
    /// into tables: `seed=3`, `dqn.learning_rate=5e-4`, `run_dir=runs/x`) applied first; a
    /// value that is not TOML is taken as a string. `hsg train --set` and `hsg sweep` use it.
    pub fn read_with_overrides(path: &Path, overrides: &[String]) -> Result<Self> {
        Self::read_from(path, true, overrides)
    }

    fn read_from(path: &Path, check_demos: bool, overrides: &[String]) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
        let located = |e: toml::de::Error| {
            let line = e.span().map_or(1, |s| text[..s.start].matches('\n').count() + 1);
            // Name the key too: the line's text before its `=`.
            let key = text.lines().nth(line - 1).and_then(|l| l.split_once('=')).map(|(k, _)| k.trim());
            let location = match key {
                Some(k) if !k.is_empty() => format!("line {line}, key {k}"),
                _ => format!("line {line}"),
            };
            Error::malformed(path, location, e.message().to_owned())
        };
        let config: TrainConfig = if overrides.is_empty() {
            toml::from_str(&text).map_err(located)?
        } else {
            let mut table: toml::Table = toml::from_str(&text).map_err(located)?;
            for o in overrides {
                apply_override(&mut table, o)?;
            }
            TrainConfig::deserialize(toml::Value::Table(table))
                .map_err(|e| Error::parameter("--set", format!("{}: {}", overrides.join(" "), e.message())))?
        };
        if config.env != "room" {
            return Err(Error::malformed(
                path,
                "env",
                format!("unknown simulator \"{}\"; expected \"room\"", config.env),
            ));
        }
        config.dqn.check().map_err(|(key, message)| Error::malformed(path, format!("dqn.{key}"), message))?;
        config
            .meta_params
            .check()
            .map_err(|(key, message)| Error::malformed(path, format!("meta_params.{key}"), message))?;
        if !(0.0..=1.0).contains(&config.policy_reuse.start) {
            return Err(Error::malformed(path, "policy_reuse.start", "must lie in [0, 1]"));
        }
        if let (Some(folder), true) = (&config.demos, check_demos) {
            demos::demo_files(path, folder)?;
        }
        let features = crate::env::room::FEATURES;
        if let Some(unknown) = config.dqn.ignore_features.iter().find(|n| !features.contains(&n.as_str())) {
            return Err(Error::malformed(
                path,
                "dqn.ignore_features",
                format!("the room simulator has no feature \"{unknown}\"; it has: {}", features.join(", ")),
            ));
        }
        match &config.amdp {
            None if config.meta != MetaKind::Flat => {
                return Err(Error::malformed(path, "amdp", "a hierarchical run needs the amdp.json to train on"));
            }
            Some(amdp) if config.meta != MetaKind::Flat && !amdp.is_file() => {
                return Err(Error::malformed(
                    path,
                    "amdp",
                    format!("no file {} (hsg build writes it)", amdp.display()),
                ));
            }
            _ => {}
        }
        Ok(config)
    }
}

/// Sets `KEY=VALUE` (a dotted key) in `table`; VALUE is read as TOML, else as a string.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let bad = |why: &str| Error::parameter("--set", format!("\"{assignment}\": {why}"));
    let (key, value) = assignment.split_once('=').ok_or_else(|| bad("expected KEY=VALUE"))?;
    let parts: Vec<&str> = key.trim().split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad("empty key"));
    }
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_owned()));
    let mut here = table;
    for part in &parts[..parts.len() - 1] {
        let entry = here.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = entry.as_table_mut().ok_or_else(|| bad(&format!("{part} is not a table")))?;
    }
    here.insert(parts[parts.len() - 1].to_owned(), parsed);
    Ok(())
}

/// The file name (without extension) of an option's learner: its id, `/` made `_`.
fn learner_name(option: &SubgoalOption) -> String {
    option.id.replace('/', "_")
}

impl TrainConfig {
    /// The abstract MDP a hierarchical run trains on (`None` for `flat`), checked against `env`.
    pub fn abstract_mdp(&self, env: &dyn Env) -> Result<Option<AbstractMdp>> {
        match (&self.amdp, self.meta) {
            (_, MetaKind::Flat) => Ok(None),
            (Some(path), _) => {
                let amdp = AbstractMdp::read(path)?;
                amdp.check_env(path, env, &self.env)?;
                Ok(Some(amdp))
            }
            (None, _) => Err(Error::Usage("a hierarchical run needs an amdp.json".into())),
        }
    }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

/// How one call of an option ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OptionEnd {
    /// Its subgoal was reached.
    Reached,
    /// It ran `option_timeout` steps.
    TimedOut,
    /// The agent lost a life.
    LostLife,
    /// The episode ended otherwise (a door opened, or the simulator truncated it).
    EpisodeOver,
    /// The run's step budget ran out.
    Budget,
}

impl OptionEnd {
    fn name(self) -> &'static str {
        match self {
            OptionEnd::Reached => "reached",
            OptionEnd::TimedOut => "timed_out",
            OptionEnd::LostLife => "lost_life",
            OptionEnd::EpisodeOver => "episode_over",
            OptionEnd::Budget => "budget",
        }
    }
}

/// One call of an option during training: a row of options.csv, for seeing which option
/// learns, fails or forgets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptionRecord {
    /// Primitive steps taken in the run when the option ended.
    pub step: u64,
    /// Episode number.
    pub episode: u64,
    /// Index of the option in the amdp.json.
    pub option: usize,
    /// How it ended.
    pub end: OptionEnd,
    /// Its steps (the death animation included).
    pub length: u32,
    /// The fixed sequence's last option acting on after its subgoal, not learning.
    #[serde(default)]
    pub acting_only: bool,
}

/// Receives training progress (the binary draws it) and may ask the run to stop.
pub trait TrainProgress {
    /// An episode ended.
    fn episode(&self, _record: &EpisodeRecord) {}
    /// Checked after every episode: true stops the run there, with a checkpoint that
    /// [`resume`] continues from (the binary's Ctrl-C).
    fn stop_requested(&self) -> bool {
        false
    }
}

/// How a call to [`train`] or [`resume`] ended.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Every episode of the run so far (those before a resume included).
    pub records: Vec<EpisodeRecord>,
    /// Stopped on request before the budget, with a checkpoint in the run directory.
    pub stopped: bool,
}

/// Where a run keeps its checkpoint (removed when the run finishes).
pub fn checkpoint_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint")
}

/// Everything but the learners that the rest of a run depends on, saved at an episode's end.
#[derive(Serialize, Deserialize)]
struct RunState {
    step: u64,
    episode: u64,
    rng: ChaCha8Rng,
    records: Vec<EpisodeRecord>,
    #[serde(default)]
    option_calls: Vec<OptionRecord>,
}

/// checkpoint/state.json: the run's state and the Q-table (nested: serde's flatten cannot carry
/// the RNG's u128 word position).
#[derive(Serialize, Deserialize)]
struct StateFile<S> {
    run: S,
    q_table: Vec<crate::agent::meta::QEntry>,
}

/// What `hsg train` writes into a run directory (eval's outputs included).
const RUN_FILES: [&str; 8] =
    ["config.toml", "metrics.csv", "options.csv", "meta.json", "eval.json", "options", "checkpoint", "checkpoint.tmp"];

/// Trains from scratch as `config` says and writes the run directory. A `run_dir` that already
/// holds a run's files is refused unless `force` (then those files are removed first, and other
/// files, a job's log say, are left): an old run's files, its best networks say, would
/// otherwise mix with the new run's.
pub fn train(config: &TrainConfig, force: bool, progress: &dyn TrainProgress) -> Result<TrainReport> {
    let dir = &config.run_dir;
    let old: Vec<PathBuf> = RUN_FILES.iter().map(|f| dir.join(f)).filter(|p| p.exists()).collect();
    if let Some(first) = old.first() {
        if !force {
            return Err(Error::unusable(
                dir,
                format!(
                    "run_dir already holds a run ({} exists); choose another run_dir, continue it with --resume, or replace it with --force",
                    first.display()
                ),
            ));
        }
        for path in &old {
            let removed = if path.is_dir() { std::fs::remove_dir_all(path) } else { std::fs::remove_file(path) };
            removed.map_err(|source| Error::Write { path: path.clone(), source })?;
        }
    }
    run(config, None, progress)
}

/// Continues the run in `run_dir` from its checkpoint, exactly as if it had not stopped; the
/// run is read from and written to `run_dir`, wherever its config's `run_dir` points.
pub fn resume(run_dir: &Path, progress: &dyn TrainProgress) -> Result<TrainReport> {
    let config_path = run_dir.join("config.toml");
    let mut config = TrainConfig::read(&config_path)?;
    let state = checkpoint_dir(run_dir).join("state.json");
    if !state.exists() {
        let why = if run_dir.join("metrics.csv").exists() { "the run has finished" } else { "no checkpoint" };
        return Err(Error::unusable(run_dir, format!("cannot resume: {why} ({} is missing)", state.display())));
    }
    config.run_dir = run_dir.to_path_buf();
    let saved = checkpoint_dir(run_dir).join("config.toml");
    if saved.exists() {
        let before = TrainConfig::read_run(&saved)?;
        if let Some((key, was, now)) = changed_key(&before, &config)? {
            return Err(Error::malformed(
                &config_path,
                key,
                format!("changed since the checkpoint (was {was}, now {now}); a resumed run needs the config it stopped with"),
            ));
        }
    }
    run(&config, Some(&checkpoint_dir(run_dir)), progress)
}

/// The first key (dotted, `dqn.hidden`) whose value differs between two configs, other than
/// `run_dir`, with both values.
fn changed_key(a: &TrainConfig, b: &TrainConfig) -> Result<Option<(String, String, String)>> {
    fn flatten(prefix: &str, value: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
        match value {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    flatten(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_owned(), other.to_string());
            }
        }
    }
    let table = |c: &TrainConfig| -> Result<std::collections::BTreeMap<String, String>> {
        let value = toml::Value::try_from(c).map_err(|e| Error::Failed(format!("cannot compare configs: {e}")))?;
        let mut out = std::collections::BTreeMap::new();
        flatten("", &value, &mut out);
        out.remove("run_dir");
        Ok(out)
    };
    let (before, after) = (table(a)?, table(b)?);
    let keys: std::collections::BTreeSet<&String> = before.keys().chain(after.keys()).collect();
    let none = || "(unset)".to_owned();
    let changed = keys
        .into_iter()
        .find(|k| before.get(*k) != after.get(*k))
        .map(|k| (k.clone(), before.get(k).cloned().unwrap_or_else(none), after.get(k).cloned().unwrap_or_else(none)));
    Ok(changed)
}

fn run(config: &TrainConfig, from: Option<&Path>, progress: &dyn TrainProgress) -> Result<TrainReport> {
    let mut env = Room::new(config.room.clone());
    let space = env.observation_space();
    let n_actions = match env.action_space() {
        crate::env::ActionSpace::Discrete(names) => names.len(),
        crate::env::ActionSpace::Continuous { .. } => unreachable!("the room is discrete"),
    };
    let mut hierarchy = config.abstract_mdp(&env)?.map(Hierarchy::new);
    // One learner per option, or the flat one; named as their weight files are.
    let names: Vec<String> = match &hierarchy {
        None => vec!["flat".to_owned()],
        Some(h) => h.amdp.options.iter().map(learner_name).collect(),
    };
    // The networks' initial weights, from their own stream of the seed.
    let mut init = ChaCha8Rng::seed_from_u64(config.seed);
    init.set_stream(1);
    let mut learners: Vec<Dqn> =
        names.iter().map(|_| Dqn::new(config.dqn.clone(), &space, n_actions, &mut init)).collect();
    if let Some(h) = &hierarchy {
        let amdp = std::sync::Arc::new(h.amdp.clone());
        for (o, dqn) in learners.iter_mut().enumerate() {
            let amdp = std::sync::Arc::clone(&amdp);
            dqn.set_return_bound(Box::new(move |obs| amdp.options[o].return_bound(&amdp, obs)));
        }
    }
    // Read again on resume: the demonstrations are not part of the checkpoint.
    if let Some(folder) = &config.demos {
        let files = demos::demo_files(&config.run_dir.join("config.toml"), folder)?;
        let read = crate::demo::read_all(&files)?;
        match &hierarchy {
            Some(h) => {
                let experiences = demos::option_experiences(&read, &h.amdp, &env, config.room.actions)?;
                for (dqn, e) in learners.iter_mut().zip(experiences) {
                    dqn.add_demonstrations(e);
                }
            }
            // DQfD: the flat learner keeps every demo step.
            None => learners[0].add_demonstrations(demos::flat_experiences(&read, &env, config.room.actions)?),
        }
    }
    let mut table = QTable::new(names.len());
    let mut state = RunState {
        step: 0,
        episode: 0,
        rng: ChaCha8Rng::seed_from_u64(config.seed),
        records: Vec::new(),
        option_calls: Vec::new(),
    };
    if let Some(dir) = from {
        let saved: StateFile<RunState> = crate::io::read_json(&dir.join("state.json"))?;
        state = saved.run;
        table = QTable::from_entries(names.len(), saved.q_table);
        for (dqn, name) in learners.iter_mut().zip(&names) {
            let path = dir.join("learners").join(format!("{name}.safetensors"));
            dqn.restore(&path)?;
        }
        if let Some(h) = &mut hierarchy {
            for call in state.option_calls.iter().filter(|c| !c.acting_only) {
                h.best.record(call.option, call.end == OptionEnd::Reached);
            }
            for ((kept, name), dqn) in h.kept.iter_mut().zip(&names).zip(&learners) {
                let path = dir.join("learners").join(format!("{name}.best.safetensors"));
                if path.exists() {
                    *kept = Some(dqn.read_weights(&path)?);
                }
            }
        }
    } else {
        write_atomic(&config.run_dir.join("config.toml"), resolved(config)?.as_bytes())?;
    }
    let mut since_checkpoint = 0u64;
    while state.step < config.steps {
        let before = state.step;
        let record = match &mut hierarchy {
            None => flat_episode(config, &mut env, &mut learners[0], &mut state)?,
            Some(h) => options_episode(config, h, &mut env, &mut learners, &mut table, &mut state)?,
        };
        progress.episode(&record);
        state.records.push(record);
        state.episode += 1;
        since_checkpoint += state.step - before;
        let stop = progress.stop_requested() && state.step < config.steps;
        if stop
            || (config.checkpoint_every > 0 && since_checkpoint >= config.checkpoint_every && state.step < config.steps)
        {
            write_checkpoint(config, hierarchy.as_ref(), &names, &learners, &table, &state)?;
            since_checkpoint = 0;
        }
        if stop {
            return Ok(TrainReport { records: state.records, stopped: true });
        }
    }
    write_metrics(config, &state.records)?;
    if let Some(h) = &hierarchy {
        write_option_calls(config, &h.amdp, &state.option_calls)?;
        crate::io::write_json(&config.run_dir.join("meta.json"), &table.to_entries())?;
    }
    for (dqn, name) in learners.iter().zip(&names) {
        dqn.weights().write(&config.run_dir.join("options").join(format!("{name}.safetensors")))?;
    }
    // Each option's best network ([`best`]), for `hsg eval --best`.
    if let Some(h) = &hierarchy {
        write_best(h, &names, &config.run_dir.join("options").join("best"), "")?;
    }
    // Each learner's own steps: its exploration at the end of training (`hsg eval --as-trained`).
    let own_steps: std::collections::BTreeMap<&str, u64> =
        names.iter().map(String::as_str).zip(learners.iter().map(Dqn::steps)).collect();
    crate::io::write_json(&config.run_dir.join("options").join("steps.json"), &own_steps)?;
    let checkpoint = checkpoint_dir(&config.run_dir);
    if checkpoint.exists() {
        std::fs::remove_dir_all(&checkpoint).map_err(|source| Error::Write { path: checkpoint, source })?;
    }
    Ok(TrainReport { records: state.records, stopped: false })
}

/// One episode of the flat DQN baseline.
fn flat_episode(config: &TrainConfig, env: &mut Room, dqn: &mut Dqn, state: &mut RunState) -> Result<EpisodeRecord> {
    env.reset(config.seed.wrapping_add(state.episode));
    let life = LifeWatch::new(env, env.observation());
    let (mut ret, mut length, mut success) = (0.0, 0u64, false);
    loop {
        let obs = env.observation().to_vec();
        let a = dqn.act(&obs, &mut state.rng);
        let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
        let next = env.observation().to_vec();
        // Rewards clipped to their sign and a lost life terminal for the learner, as
        // baselines' Atari wrappers do.
        let reward = clip_reward(s.reward);
        let done = s.terminated || life.lost(&obs, &next);
        dqn.observe(Experience { observation: obs, action: a, reward, next_observation: next, done }, &mut state.rng);
        ret += s.reward;
        length += 1;
        state.step += 1;
        success |= s.reward >= 300.0;
        if s.done() || state.step >= config.steps {
            break;
        }
    }
    Ok(EpisodeRecord {
        step: state.step,
        episode: state.episode,
        ret,
        length,
        success,
        options_run: 0,
        subgoals_reached: 0,
    })
}

/// A reward clipped to its sign: -1, 0 or 1 (baselines' ClipRewardEnv, `np.sign`).
///
/// Regression: this was `f64::signum`, which is 1 for 0.0, so the flat DQN baseline was paid
/// +1 on every step and learned nothing of the key or the doors.
pub fn clip_reward(reward: f64) -> f64 {
    if reward > 0.0 {
        1.0
    } else if reward < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The abstract MDP and what the demonstrations say about it, for the meta-controllers.
struct Hierarchy {
    amdp: AbstractMdp,
    demos: DemoChoices,
    fixed: FixedController,
    best: best::BestNetworks,
    /// Each option's best network so far ([`best`]), once it has one.
    kept: Vec<Option<Weights>>,
}

impl Hierarchy {
    fn new(amdp: AbstractMdp) -> Self {
        let n = amdp.options.len();
        Hierarchy {
            demos: DemoChoices::from_amdp(&amdp),
            fixed: FixedController::from_amdp(&amdp),
            best: best::BestNetworks::new(n),
            kept: (0..n).map(|_| None).collect(),
            amdp,
        }
    }
}

/// One episode of Algorithm 1: the meta-controller calls options until the episode ends.
fn options_episode(
    config: &TrainConfig,
    hierarchy: &mut Hierarchy,
    env: &mut Room,
    options: &mut [Dqn],
    table: &mut QTable,
    run: &mut RunState,
) -> Result<EpisodeRecord> {
    let Hierarchy { amdp, demos, fixed, best, kept } = hierarchy;
    let amdp = &*amdp;
    fixed.restart();
    let mut segment = SharedSegment::default();
    let rng = &mut run.rng;
    env.reset(config.seed.wrapping_add(run.episode));
    let life = LifeWatch::new(env, env.observation());
    let mut state = amdp.next_state(&amdp.start, env.observation());
    let (mut ret, mut length, mut success, mut options_run, mut reached_count) = (0.0, 0u64, false, 0u64, 0u64);
    let mut episode_over = false;
    while !episode_over && run.step < config.steps {
        let allowed = amdp.allowed(&state);
        // After the fixed sequence's last subgoal its option acts on, without learning (its
        // subgoal holds, so its reward would pay the bonus every step), till the episode ends.
        fixed.skip_held(&state);
        let finishing = config.meta == MetaKind::Fixed && fixed.done();
        let choice = match config.meta {
            MetaKind::Fixed if finishing => fixed.finisher(),
            MetaKind::QLearning => table.choose(&config.meta_params, &state, &allowed, rng),
            MetaKind::PolicyReuse => {
                config.policy_reuse.choose(run.step, demos, table, &config.meta_params, &state, &allowed, rng)
            }
            MetaKind::Fixed => fixed.choose(&allowed),
            MetaKind::Flat => unreachable!("flat runs have no options"),
        };
        let Some(o) = choice else { break };
        options_run += 1;
        let start_state = state.clone();
        let (mut discounted, mut k) = (0.0, 0u32);
        let mut reached;
        let mut respawned = false;
        let mut lost_life;
        loop {
            let obs = env.observation().to_vec();
            let a = options[o].act(&obs, rng);
            let s = env.step(&Action::Discrete(a)).map_err(|e| Error::Failed(e.to_string()))?;
            let next = env.observation().to_vec();
            let option = &amdp.options[o];
            reached = option.reached(amdp, &next);
            let lost = life.lost(&obs, &next);
            lost_life = lost;
            let penalty = if lost { config.death_penalty } else { 0.0 };
            let reward = option.intrinsic_reward(amdp, &obs, &next) - penalty;
            if finishing {
                reached = false;
            } else {
                options[o].observe(
                    Experience {
                        observation: obs.clone(),
                        action: a,
                        reward,
                        next_observation: next.clone(),
                        done: reached || s.terminated || lost,
                    },
                    rng,
                );
                segment.record(&obs, a, &next);
                let others: Vec<usize> = amdp.newly_reached(&obs, &next).into_iter().filter(|&p| p != o).collect();
                if !others.is_empty() || reached {
                    share(&mut segment, &others, amdp, options);
                }
            }
            discounted += config.meta_params.gamma.powi(k as i32) * s.reward;
            ret += s.reward;
            success |= s.reward >= 300.0;
            k += 1;
            length += 1;
            run.step += 1;
            state = amdp.next_state(&state, &next);
            if s.done() {
                episode_over = true;
            }
            if lost && !s.done() {
                let (waited, over) = life.wait_out(env)?;
                (k, length, run.step) = (k + waited as u32, length + waited, run.step + waited);
                episode_over |= over;
                state = life.respawned(amdp, &state, env.observation());
                segment.clear();
                respawned = true;
            }
            if reached || lost || s.done() || k >= config.option_timeout || run.step >= config.steps {
                break;
            }
        }
        reached_count += u64::from(reached);
        let end = if reached {
            OptionEnd::Reached
        } else if lost_life {
            OptionEnd::LostLife
        } else if episode_over {
            OptionEnd::EpisodeOver
        } else if k >= config.option_timeout {
            OptionEnd::TimedOut
        } else {
            OptionEnd::Budget
        };
        run.option_calls.push(OptionRecord {
            step: run.step,
            episode: run.episode,
            option: o,
            end,
            length: k,
            acting_only: finishing,
        });
        if !finishing {
            if best.record(o, reached) {
                kept[o] = Some(options[o].weights());
            }
            fixed.finished(reached);
        }
        if respawned {
            fixed.resync(&state);
        }
        let next_allowed = amdp.allowed(&state);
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
    Ok(EpisodeRecord {
        step: run.step,
        episode: run.episode,
        ret,
        length,
        success,
        options_run,
        subgoals_reached: reached_count,
    })
}

/// Writes the checkpoint next to the old one, then swaps them, so a crash mid-write keeps the
/// previous checkpoint; metrics.csv and options.csv are brought up to date too.
fn write_checkpoint(
    config: &TrainConfig,
    hierarchy: Option<&Hierarchy>,
    names: &[String],
    learners: &[Dqn],
    table: &QTable,
    state: &RunState,
) -> Result<()> {
    let dir = checkpoint_dir(&config.run_dir);
    let fresh = config.run_dir.join("checkpoint.tmp");
    fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
        move |source| Error::Write { path: path.to_path_buf(), source }
    }
    if fresh.exists() {
        std::fs::remove_dir_all(&fresh).map_err(io(&fresh))?;
    }
    std::fs::create_dir_all(fresh.join("learners")).map_err(io(&fresh))?;
    for (dqn, name) in learners.iter().zip(names) {
        let path = fresh.join("learners").join(format!("{name}.safetensors"));
        dqn.checkpoint(&path)?;
    }
    if let Some(h) = hierarchy {
        write_best(h, names, &fresh.join("learners"), ".best")?;
    }
    crate::io::write_json(&fresh.join("state.json"), &StateFile { run: state, q_table: table.to_entries() })?;
    // The config the checkpoint belongs to: resume refuses a config.toml edited since.
    write_atomic(&fresh.join("config.toml"), resolved(config)?.as_bytes())?;
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
    }
    std::fs::rename(&fresh, &dir).map_err(io(&dir))?;
    if let Some(h) = hierarchy {
        write_option_calls(config, &h.amdp, &state.option_calls)?;
    }
    write_metrics(config, &state.records)
}

/// The config with every default filled in, as config.toml of the run.
fn resolved(config: &TrainConfig) -> Result<String> {
    let body = toml::to_string(config).map_err(|e| Error::Failed(format!("cannot write the config: {e}")))?;
    Ok(format!("# The resolved config of this run (defaults filled in); `hsg train --resume` reads it.\n{body}"))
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

/// Writes each option's best network kept so far as `dir/NAME{suffix}.safetensors`.
fn write_best(hierarchy: &Hierarchy, names: &[String], dir: &Path, suffix: &str) -> Result<()> {
    for (kept, name) in hierarchy.kept.iter().zip(names) {
        if let Some(weights) = kept {
            weights.write(&dir.join(format!("{name}{suffix}.safetensors")))?;
        }
    }
    Ok(())
}

/// options.csv: one row per option call.
fn write_option_calls(config: &TrainConfig, amdp: &AbstractMdp, calls: &[OptionRecord]) -> Result<()> {
    let mut csv = String::from("step,episode,option,end,length,acting_only\n");
    for c in calls {
        let id = &amdp.options[c.option].id;
        let line = format!("{},{},{id},{},{},{}\n", c.step, c.episode, c.end.name(), c.length, u8::from(c.acting_only));
        csv.push_str(&line);
    }
    write_atomic(&config.run_dir.join("options.csv"), csv.as_bytes())
}

fn write_metrics(config: &TrainConfig, records: &[EpisodeRecord]) -> Result<()> {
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
