//! Training: Algorithm 1 of the paper (a meta-controller over abstract states and one learner
//! per option, trained together, call-and-return) and the flat baselines, in the simulator the
//! config names; then the run directory a user reads.
//!
//! Follow a run through the files: [`config`] (the TOML a user writes, checked key by key),
//! [`learners`] (one DQN or PPO learner per option), `rollout.rs` (the episode runner that
//! training and `eval.rs` share: call-and-return on `num_envs` simulators in lock step),
//! `shaping.rs` (the maze's shaping rewards: toward the goal, the tilt's cost), [`records`]
//! (metrics.csv, options.csv), [`checkpoint`] (what [`resume`] continues from, bit for bit),
//! [`lock`] (one process writes a run folder at a time), [`init`] (starting from a finished
//! run's networks),
//! [`best`] (each option's best network), [`best_eval`] (the agent at its best evaluation while
//! training), [`life`] (lost lives), [`demos`] (the
//! demonstrations as experience), [`tensorboard`] (the curves, live) and [`sweep`] (many runs
//! as one job list).

pub mod best;
pub mod best_eval;
pub mod checkpoint;
pub mod config;
pub mod demos;
mod eval;
pub mod init;
pub mod learners;
pub mod life;
pub mod lock;
pub mod records;
mod rollout;
pub mod route;
mod shaping;
pub mod sweep;
pub mod tensorboard;

pub use crate::env::Simulator;
pub use best_eval::best_eval_dir;
pub use checkpoint::checkpoint_dir;
pub use config::{MetaKind, TrainConfig};
pub use eval::{
    evaluate, evaluate_into, EvalRequest, Evaluation, Exploration, Networks, EVAL_EPSILON, EVAL_SEED, VALIDATION_SEED,
};
pub use lock::RunLock;
pub use records::{
    read_evals, read_metrics, read_option_calls, EpisodeRecord, EvalPoint, OptionCallRow, OptionEnd, OptionRecord,
};
pub use route::{route_text, RouteStep};

use std::path::{Path, PathBuf};

use crate::agent::learner::OptionLearner;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use checkpoint::RunState;
use config::changed_key;
use records::{write_metrics, write_option_calls};
use rollout::{Agent, Mode, Runner, Tally};
use tensorboard::{EventWriter, LEARNER_EVERY};

/// Receives training progress (the binary draws it) and may ask the run to stop.
pub trait TrainProgress {
    /// The run starts (or resumes) toward `budget` primitive steps.
    fn start(&self, _budget: u64) {}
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
    /// The step this call started from (0, or the checkpoint's after a resume).
    pub first_step: u64,
}

/// What `hsg train` writes into a run directory (eval's outputs included).
const RUN_FILES: [&str; 12] = [
    "config.toml",
    "metrics.csv",
    "options.csv",
    "meta.json",
    "eval.json",
    "evals.csv",
    "options",
    "checkpoint",
    "checkpoint.tmp",
    "best-eval",
    "best-eval.tmp",
    tensorboard::EVENT_FILE,
];

/// Trains from scratch as `config` says and writes the run directory. A `run_dir` that already
/// holds a run's files is refused unless `force` (then those files are removed first, and other
/// files, a job's log say, are left): an old run's files, its best networks say, would
/// otherwise mix with the new run's. The run folder is locked ([`RunLock`]) before it is looked
/// at, so two processes given one `run_dir` never both write it.
pub fn train(config: &TrainConfig, force: bool, progress: &dyn TrainProgress) -> Result<TrainReport> {
    let dir = &config.run_dir;
    let lock = RunLock::acquire(dir)?;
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
    let report = run(config, None, progress);
    if report.is_err() {
        lock.release_unused();
    }
    report
}

/// Continues the run in `run_dir` from its checkpoint, exactly as if it had not stopped; the
/// run is read from and written to `run_dir`, wherever its config's `run_dir` points.
pub fn resume(run_dir: &Path, progress: &dyn TrainProgress) -> Result<TrainReport> {
    // (A folder that is not there has nothing to lock: reading its config says so.)
    let _lock = run_dir.is_dir().then(|| RunLock::acquire(run_dir)).transpose()?;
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

/// The run, from its start or from the checkpoint in `from`.
fn run(config: &TrainConfig, from: Option<&Path>, progress: &dyn TrainProgress) -> Result<TrainReport> {
    let mut runner = Runner::new(config.env.open(&config.simulator_settings(), None, config.num_envs)?);
    let learners::Agents { mut hierarchy, names, mut learners } = learners::agents(config, runner.first_env(), true)?;
    if from.is_none() {
        init::load(config, hierarchy.as_mut(), &names, &mut learners)?;
    }
    if config.init.options == init::Reuse::Frozen {
        learners = learners.into_iter().map(|l| Box::new(init::Frozen(l)) as Box<dyn OptionLearner>).collect();
    }
    // Before config.toml is written: a Ctrl-C from then on stops the run with a checkpoint.
    progress.start(config.budget());
    let mut state = match from {
        Some(dir) => checkpoint::restore(dir, &names, &mut learners, hierarchy.as_mut())?,
        None => {
            write_atomic(&config.run_dir.join("config.toml"), config.resolved()?.as_bytes())?;
            RunState::new(config.seed)
        }
    };
    let first_step = state.step;
    let mut checkpointed_at = state.step;
    let mut events = match (config.tensorboard, from) {
        (false, _) => None,
        (true, None) => Some(EventWriter::create(&config.run_dir)?),
        (true, Some(_)) => Some(EventWriter::resume(&config.run_dir, state.step)?),
    };
    // The learners' scalars are written at the first episode end past each multiple of
    // LEARNER_EVERY; a resumed run continues from its last episode's.
    let mut learners_written = state.records.last().map_or(0, |r| r.step / LEARNER_EVERY);
    let mut periodic = eval::PeriodicEval::new(config)?;
    // Set when a checkpoint or an evaluation is due: the running episodes finish, no new ones
    // start.
    let (mut draining, mut checkpoint_due, mut eval_due) = (false, false, false);
    let mut stopping = false;
    loop {
        let mut agent = Agent { config, hierarchy: hierarchy.as_mut(), learners: &mut learners, mode: Mode::Train };
        if !draining {
            let (step, episode) = (state.step, &mut state.episode);
            runner.start_episodes(&mut agent, config.seed, || {
                (step < config.budget()).then(|| {
                    *episode += 1;
                    *episode - 1
                })
            });
        }
        if runner.idle() {
            if state.step >= config.budget() {
                break;
            }
            // The evaluation first: a checkpoint of the same moment holds it.
            if let (Some(p), true) = (&mut periodic, eval_due) {
                evaluate_now(config, p, &mut state, hierarchy.as_mut(), (&names, &mut learners), events.as_mut())?;
            }
            if checkpoint_due {
                checkpoint::write(config, hierarchy.as_ref(), (&names, &learners), &state)?;
                checkpointed_at = state.step;
                if stopping {
                    return Ok(TrainReport { records: state.records, stopped: true, first_step });
                }
            }
            (draining, checkpoint_due, eval_due) = (false, false, false);
            continue;
        }
        let mut tally = Tally {
            step: &mut state.step,
            budget: config.budget(),
            rng: &mut state.rng,
            option_calls: &mut state.option_calls,
        };
        let finished = runner.advance(&mut agent, &mut tally)?;
        if finished.is_empty() {
            continue;
        }
        for f in finished {
            progress.episode(&f.record);
            if let Some(events) = &mut events {
                events.scalars(f.record.step, &tensorboard::episode_scalars(&f.record))?;
                if f.record.step / LEARNER_EVERY > learners_written {
                    learners_written = f.record.step / LEARNER_EVERY;
                    let calls = hierarchy.as_ref().map(|h| &h.best);
                    events.scalars(f.record.step, &tensorboard::learner_scalars(&names, &learners, calls))?;
                }
            }
            state.records.push(f.record);
        }
        if let Some(events) = &mut events {
            events.flush()?;
        }
        if state.step < config.budget() {
            stopping |= progress.stop_requested();
            let due = config.checkpoint_every > 0 && state.step - checkpointed_at >= config.checkpoint_every;
            checkpoint_due |= stopping || due;
            eval_due |= periodic.as_ref().is_some_and(|p| p.due(state.step, &state.evals));
            draining |= checkpoint_due || eval_due;
        }
    }
    // The last evaluation: the networks the run ends with.
    if let Some(p) = &mut periodic {
        if state.evals.last().is_none_or(|e| e.step < state.step) {
            evaluate_now(config, p, &mut state, hierarchy.as_mut(), (&names, &mut learners), events.as_mut())?;
        }
    }
    write_metrics(config, &state.records)?;
    write_agent(&config.run_dir, hierarchy.as_ref(), (&names, &learners))?;
    let options = config.run_dir.join("options");
    if let Some(h) = &hierarchy {
        write_option_calls(config, &h.amdp, &state.option_calls)?;
        // Each option's best network ([`best`]), for `hsg eval --best`.
        checkpoint::write_best(h, &names, &options.join("best"), "")?;
    }
    // Each learner's own steps: its exploration at the end of training (`hsg eval --as-trained`).
    let own_steps: std::collections::BTreeMap<&str, u64> =
        names.iter().map(String::as_str).zip(learners.iter().map(|l| l.steps())).collect();
    crate::io::write_json(&options.join("steps.json"), &own_steps)?;
    let checkpoint = checkpoint_dir(&config.run_dir);
    if checkpoint.exists() {
        std::fs::remove_dir_all(&checkpoint).map_err(|source| Error::Write { path: checkpoint, source })?;
    }
    Ok(TrainReport { records: state.records, stopped: false, first_step })
}

/// Writes what `hsg eval` plays into `dir`: each option's network as options/NAME.safetensors
/// and the meta-controller's files (a table's meta.json); a finished run's folder and its
/// best-eval/ snapshot ([`best_eval`]) hold the same layout.
fn write_agent(
    dir: &Path,
    hierarchy: Option<&rollout::Hierarchy>,
    (names, learners): (&[String], &[Box<dyn OptionLearner>]),
) -> Result<()> {
    let options = dir.join("options");
    for (learner, name) in learners.iter().zip(names) {
        learner.weights().write(&options.join(format!("{name}.safetensors")))?;
    }
    match hierarchy {
        Some(h) => h.meta.save(dir),
        None => Ok(()),
    }
}

/// Plays an evaluation while training at the run's step, keeps it in the run's state and writes
/// evals.csv (and its TensorBoard scalars); the best so far is kept as RUN/best-eval/
/// ([`best_eval`]).
fn evaluate_now(
    config: &TrainConfig,
    periodic: &mut eval::PeriodicEval,
    state: &mut RunState,
    mut hierarchy: Option<&mut rollout::Hierarchy>,
    (names, learners): (&[String], &mut [Box<dyn OptionLearner>]),
    events: Option<&mut EventWriter>,
) -> Result<()> {
    let point = periodic.evaluate(config, state.step, hierarchy.as_deref_mut(), learners)?;
    if best_eval::is_best(&state.evals, &point) {
        best_eval::write(&config.run_dir, hierarchy.as_deref(), (names, learners), &point)?;
    }
    if let Some(events) = events {
        events.scalars(point.step, &tensorboard::eval_scalars(&point))?;
        events.flush()?;
    }
    state.evals.push(point);
    records::write_evals(config, &state.evals)
}

/// What the flat learner is paid for a reward of `simulator` (its own steps' and the demos'): the
/// reward clipped to its sign where the simulator clips ([`Simulator::clips_rewards`]), else as it is.
pub fn flat_learner_reward(simulator: crate::env::Simulator, reward: f64) -> f64 {
    if simulator.clips_rewards() {
        clip_reward(reward)
    } else {
        reward
    }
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
