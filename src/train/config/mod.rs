//! The train config (configs/*.toml): its schema, its layers (`base`, layers.rs), its checks
//! (every bad key named with its file and line), `--set` overrides, the resolved config.toml a
//! run keeps, and the comparison `--resume` makes against the checkpoint's copy.

mod layers;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{demos, shaping};
use crate::agent::dqn::DqnParams;
use crate::agent::hdqn::HdqnParams;
use crate::agent::meta::{MetaParams, PolicyReuseParams};
use crate::agent::ppo::PpoParams;
use crate::amdp::AbstractMdp;
use crate::env::ale::AleConfig;
use crate::env::antmaze::AntMazeConfig;
use crate::env::room::RoomConfig;
use crate::env::{Env, Simulator, SimulatorSettings};
use crate::error::{Error, Result};

/// The config sections (and top-level keys) that belong to another simulator or learner, and
/// why they do not apply to `simulator`.
fn foreign_sections(simulator: Simulator) -> (&'static [&'static str], &'static str) {
    match simulator {
        Simulator::Room => (
            &["antmaze", "ppo", "flat_shaping", "tilt_penalty", "ale"],
            "the room's options are DQN learners ([dqn], [room])",
        ),
        Simulator::AntMaze => {
            (&["room", "dqn", "hdqn", "ale"], "the maze's options are PPO learners ([ppo], [antmaze])")
        }
        Simulator::Ale => (
            &["room", "antmaze", "ppo", "flat_shaping", "tilt_penalty"],
            "the real game's options are DQN learners ([dqn], [ale])",
        ),
        Simulator::Chain => (
            &["room", "antmaze", "ppo", "flat_shaping", "tilt_penalty", "ale"],
            "the chain's options are DQN learners ([dqn]) and it has no settings",
        ),
    }
}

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
    /// h-DQN (Kulkarni et al. 2016): a DQN meta-controller over the subgoals and one controller
    /// DQN shared by all of them (`[hdqn]`; the controller is `[dqn]`).
    Hdqn,
}

/// A training run, as configs/*.toml give it (unknown keys are rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Simulator: `room` (DQN options), `antmaze` (PPO options) or `ale:montezuma_revenge` (the
    /// real game, DQN options; cargo feature `ale`).
    pub env: Simulator,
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
    /// Every option's DQN (and the flat one), in the room.
    #[serde(default)]
    pub dqn: DqnParams,
    /// The tabular meta-controller.
    #[serde(default)]
    pub meta_params: MetaParams,
    /// Policy reuse (meta = "policy_reuse").
    #[serde(default)]
    pub policy_reuse: PolicyReuseParams,
    /// Subtracted from an option's intrinsic reward when it loses a life (the option then ends).
    #[serde(default = "default_death_penalty")]
    pub death_penalty: f64,
    /// Steps between checkpoints (written at the end of the episode that crosses the mark);
    /// 0 writes one only when the run is stopped.
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: u64,
    /// Steps between evaluations while training (0: none): at the first episode end past each
    /// multiple, and at the run's end, `eval_episodes` episodes played as `hsg eval` plays them
    /// (its option epsilon and greedy meta-controller; episodes of their own,
    /// [`crate::train::VALIDATION_SEED`]) with the networks of that moment, a row each in
    /// RUN/evals.csv; the best one's agent is kept in RUN/best-eval/ (`hsg eval --best-eval`).
    /// With one simulator the run learns the same with or without them; with several, each
    /// waits for the running episodes to end, as a checkpoint does.
    #[serde(default)]
    pub eval_every: u64,
    /// Episodes of each evaluation while training (`eval_every`).
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: usize,
    /// Write TensorBoard event files into the run folder while training
    /// (`RUN/events.out.tfevents.hsg`: `tensorboard --logdir runs/` shows the run live).
    #[serde(default = "default_tensorboard")]
    pub tensorboard: bool,
    /// Simulators stepped in parallel, each running its own episode; the learners take their
    /// steps in simulator order, so the same seed and `num_envs` give the same run.
    #[serde(default = "default_num_envs")]
    pub num_envs: usize,
    /// The maze's settings.
    #[serde(default)]
    pub antmaze: AntMazeConfig,
    /// Every option's PPO learner (and the flat one), in the maze.
    #[serde(default)]
    pub ppo: PpoParams,
    /// Flat agents in the maze: the scale of a potential-based shaping reward toward the goal
    /// (Ng et al. 1999: gamma phi(s') - phi(s) with phi = -scale x distance to the goal; 0: the
    /// environment's reward alone).
    #[serde(default)]
    pub flat_shaping: f64,
    /// Every learner in the maze: the cost of a step whose torso leans past the demonstrations'
    /// gait (15 degrees), growing linearly to this value at 90 degrees, where the ant falls
    /// (subtracted from the reward; 0: none). It charges the tilts that lead to falls, and the
    /// near misses that do not, when they happen.
    #[serde(default)]
    pub tilt_penalty: f64,
    /// h-DQN's meta-controller, critic and exploration (meta = "hdqn").
    #[serde(default)]
    pub hdqn: HdqnParams,
    /// The real game's settings.
    #[serde(default)]
    pub ale: AleConfig,
    /// Where the networks start: a finished run's, fine-tuned or frozen ([`super::init`]).
    #[serde(default)]
    pub init: super::init::InitConfig,
}

fn default_num_envs() -> usize {
    1
}

fn default_eval_episodes() -> usize {
    100
}

fn default_checkpoint_every() -> u64 {
    250_000
}

fn default_timeout() -> u32 {
    1000
}

fn default_tensorboard() -> bool {
    true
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

    /// The keys the config at `path` sets, its bases merged under it (`base` taken out), before
    /// defaults and checks.
    pub fn layered(path: &Path) -> Result<toml::Table> {
        Ok(layers::merged(&layers::read(path)?))
    }

    fn read_from(path: &Path, check_demos: bool, overrides: &[String]) -> Result<Self> {
        let layers = layers::read(path)?;
        let file = layers::merged(&layers);
        let mut table = file.clone();
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        // The first file that sets `key`, for the errors of the checks below.
        let setting = |key: &str| layers::setting(&layers, key).unwrap_or(path);
        // The simulator first: it says which sections belong.
        let env = table.get("env").and_then(toml::Value::as_str).unwrap_or_default().to_owned();
        let simulator = Simulator::named(&env).ok_or_else(|| {
            let names: Vec<String> = Simulator::ALL.iter().map(|s| format!("\"{s}\"")).collect();
            let expected = names.join(", ");
            Error::malformed(setting("env"), "env", format!("unknown simulator \"{env}\"; expected one of {expected}"))
        })?;
        if simulator == Simulator::Ale && !cfg!(feature = "ale") {
            return Err(Error::malformed(setting("env"), "env", crate::env::ale::not_built_reason()));
        }
        let (foreign, why) = foreign_sections(simulator);
        if let Some(key) = foreign.iter().find(|k| table.contains_key(**k)) {
            return Err(Error::malformed(setting(key), *key, format!("does not apply to env = \"{env}\": {why}")));
        }
        let meta = table.get("meta").and_then(toml::Value::as_str).unwrap_or_default();
        if table.contains_key("hdqn") && meta != "hdqn" {
            let message = format!("applies to meta = \"hdqn\" only, not \"{meta}\"");
            return Err(Error::malformed(setting("hdqn"), "hdqn", message));
        }
        let config = match serde_path_to_error::deserialize::<_, TrainConfig>(toml::Value::Table(table)) {
            Ok(config) => config,
            Err(e) => {
                let (key, message) = (e.path().to_string(), e.inner().message().to_owned());
                return Err(match breaking_override(&file, overrides) {
                    Some(o) => Error::parameter("--set", format!("\"{o}\": {message}")),
                    // A file's own error, at its line.
                    None if layers::setting(&layers, &key).is_some() || overrides.is_empty() => {
                        layers::error_at(&layers, &key, &message)
                    }
                    None => Error::parameter("--set", format!("{}: {message}", overrides.join(" "))),
                });
            }
        };
        config.check(path, check_demos)?;
        Ok(config)
    }

    /// The primitive steps the run takes in all: `steps`, after h-DQN's pretraining if any.
    pub fn budget(&self) -> u64 {
        match self.meta {
            MetaKind::Hdqn => self.steps.saturating_add(self.hdqn.pretrain_steps),
            _ => self.steps,
        }
    }

    /// The simulator `env` names.
    pub fn simulator(&self) -> Simulator {
        self.env
    }

    /// The settings of the simulators (`[room]`, `[antmaze]`, `[ale]`).
    pub fn simulator_settings(&self) -> SimulatorSettings {
        SimulatorSettings { room: self.room.clone(), antmaze: self.antmaze.clone(), ale: self.ale.clone() }
    }

    /// Checks every value before anything is built; errors name `path` and the key.
    fn check(&self, path: &Path, check_demos: bool) -> Result<()> {
        let config = self;
        config.dqn.check().map_err(|(key, message)| Error::malformed(path, format!("dqn.{key}"), message))?;
        config.ppo.check().map_err(|(key, message)| Error::malformed(path, format!("ppo.{key}"), message))?;
        config.hdqn.check().map_err(|(key, message)| Error::malformed(path, format!("hdqn.{key}"), message))?;
        let (section, settings) = match config.simulator() {
            Simulator::Room => ("room", config.room.check()),
            Simulator::AntMaze => ("antmaze", config.antmaze.check()),
            Simulator::Ale => ("ale", config.ale.check()),
            Simulator::Chain => ("chain", Ok(())),
        };
        settings.map_err(|(key, message)| Error::malformed(path, format!("{section}.{key}"), message))?;
        if config.meta == MetaKind::Hdqn && config.demos.is_some() {
            return Err(Error::malformed(
                path,
                "demos",
                "h-DQN learns without demonstrations (as its paper); remove demos",
            ));
        }
        if !(1..=1024).contains(&config.num_envs) {
            return Err(Error::malformed(path, "num_envs", "must lie in 1..=1024"));
        }
        if config.eval_every > 0 && config.eval_episodes == 0 {
            return Err(Error::malformed(path, "eval_episodes", "must be at least 1 when eval_every is set"));
        }
        if !config.flat_shaping.is_finite() || config.flat_shaping < 0.0 {
            return Err(Error::malformed(path, "flat_shaping", "must be a number >= 0"));
        }
        if !config.tilt_penalty.is_finite() || config.tilt_penalty < 0.0 {
            return Err(Error::malformed(path, "tilt_penalty", "must be a number >= 0"));
        }
        if config.tilt_penalty > 0.0 && config.antmaze.max_tilt_degrees <= shaping::FREE_TILT_DEGREES {
            return Err(Error::malformed(
                path,
                "antmaze.max_tilt_degrees",
                format!(
                    "must exceed {} degrees (the tilt that costs nothing) when tilt_penalty > 0",
                    shaping::FREE_TILT_DEGREES
                ),
            ));
        }
        if config.flat_shaping > 0.0 && config.meta != MetaKind::Flat {
            return Err(Error::malformed(
                path,
                "flat_shaping",
                "shapes the flat agent's reward only (meta = \"flat\")",
            ));
        }
        let uses_demos = config.ppo.bc_epochs > 0 || config.ppo.demo_loss_weight > 0.0;
        if config.simulator() == Simulator::AntMaze && config.demos.is_some() && !uses_demos {
            return Err(Error::malformed(
                path,
                "demos",
                "PPO learners use demonstrations for behaviour cloning or the demo term: set ppo.bc_epochs or ppo.demo_loss_weight",
            ));
        }
        config
            .meta_params
            .check()
            .map_err(|(key, message)| Error::malformed(path, format!("meta_params.{key}"), message))?;
        config.init.check().map_err(|(key, message)| Error::malformed(path, format!("init.{key}"), message))?;
        if !(0.0..=1.0).contains(&config.policy_reuse.start) {
            return Err(Error::malformed(path, "policy_reuse.start", "must lie in [0, 1]"));
        }
        if let (Some(folder), true) = (&config.demos, check_demos) {
            demos::demo_files(path, folder)?;
        }
        let features: &[&str] = match config.simulator() {
            Simulator::Ale => &crate::env::ale::FEATURES,
            _ => &crate::env::room::FEATURES,
        };
        if let (true, Some(unknown)) = (
            config.simulator().has_dqn_options(),
            config.dqn.ignore_features.iter().find(|n| !features.contains(&n.as_str())),
        ) {
            return Err(Error::malformed(
                path,
                "dqn.ignore_features",
                format!("the {} simulator has no feature \"{unknown}\"; it has: {}", config.env, features.join(", ")),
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
                    format!(
                        "no file {} (hsg build writes it; for the shipped configs, {})",
                        amdp.display(),
                        match config.simulator() {
                            Simulator::Room => "make room-amdp",
                            Simulator::AntMaze => "make run-antmaze",
                            Simulator::Ale => "make room-amdp, or segment and build the real-game demos",
                            Simulator::Chain => "make chain-amdp",
                        }
                    ),
                ));
            }
            _ => {}
        }
        Ok(())
    }
}

/// The one of `overrides` without which the config deserializes, so that a bad `--set` is
/// named alone (`None`: no single one, as when the file itself is bad).
fn breaking_override<'a>(file: &toml::Table, overrides: &'a [String]) -> Option<&'a str> {
    let parses_without = |skip: usize| {
        let mut table = file.clone();
        let applied = overrides
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != skip)
            .all(|(_, o)| apply_override(&mut table, o).is_ok());
        applied && TrainConfig::deserialize(toml::Value::Table(table)).is_ok()
    };
    (0..overrides.len()).find(|&i| parses_without(i)).map(|i| overrides[i].as_str())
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

impl TrainConfig {
    /// The abstract MDP a hierarchical run trains on (`None` for `flat`), checked against `env`.
    pub fn abstract_mdp(&self, env: &dyn Env) -> Result<Option<AbstractMdp>> {
        match (&self.amdp, self.meta) {
            (_, MetaKind::Flat) => Ok(None),
            (Some(path), _) => {
                let mut amdp = AbstractMdp::read(path)?;
                amdp.bind(path, env, self.env)?;
                Ok(Some(amdp))
            }
            (None, _) => Err(Error::Usage("a hierarchical run needs an amdp.json".into())),
        }
    }
}

/// The first key (dotted, `dqn.hidden`) whose value differs between two configs, other than
/// `run_dir`, with both values.
pub(super) fn changed_key(a: &TrainConfig, b: &TrainConfig) -> Result<Option<(String, String, String)>> {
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

impl TrainConfig {
    /// The config with every default filled in (its bases merged), as the run's config.toml
    /// records it, its paths made absolute; the sections of the other simulators and learners are
    /// left out.
    pub fn resolved(&self) -> Result<String> {
        resolved(self)
    }
}

fn resolved(config: &TrainConfig) -> Result<String> {
    let failed = |e: &dyn std::fmt::Display| Error::Failed(format!("cannot write the config: {e}"));
    // The paths as this process reads them (a config's are relative to the working folder), so
    // that `--resume` and `eval` of the run work from any folder.
    let absolute = |p: &Path| std::path::absolute(p).map_err(|e| failed(&e));
    let mut config = config.clone();
    config.run_dir = absolute(&config.run_dir)?;
    config.amdp = config.amdp.as_deref().map(absolute).transpose()?;
    config.demos = config.demos.as_deref().map(absolute).transpose()?;
    config.init.from = config.init.from.as_deref().map(absolute).transpose()?;
    let mut table = toml::Table::try_from(&config).map_err(|e| failed(&e))?;
    for key in foreign_sections(config.simulator()).0 {
        table.remove(*key);
    }
    if config.meta != MetaKind::Hdqn {
        table.remove("hdqn");
    }
    let body = toml::to_string(&table).map_err(|e| failed(&e))?;
    Ok(format!("# The resolved config of this run (defaults filled in); `hsg train --resume` reads it.\n{body}"))
}
