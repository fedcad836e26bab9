//! Checkpoints: at a moment when no simulator is in an episode (an episode's end with one
//! simulator; with several, the runner lets the running episodes finish first), the learners,
//! the meta-controller, the RNG and the counters are all the state there is. `checkpoint/`
//! holds each learner's own checkpoint, the kept best networks, the meta-controller's files
//! (the Q-table's meta.json, h-DQN's network), state.json and the config it belongs to;
//! it is written beside the old one and swapped in, so a crash mid-write keeps the previous one.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::records::{write_metrics, write_option_calls, EpisodeRecord, EvalPoint, OptionEnd, OptionRecord};
use super::rollout::Hierarchy;
use super::TrainConfig;
use crate::agent::learner::OptionLearner;
use crate::error::{Error, Result};
use crate::io::write_atomic;

/// Where a run keeps its checkpoint (removed when the run finishes).
pub fn checkpoint_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint")
}

/// Everything but the learners that the rest of a run depends on.
#[derive(Serialize, Deserialize)]
pub(super) struct RunState {
    /// Primitive steps so far.
    pub step: u64,
    /// Episodes started so far (the next one's number).
    pub episode: u64,
    pub rng: ChaCha8Rng,
    pub records: Vec<EpisodeRecord>,
    #[serde(default)]
    pub option_calls: Vec<OptionRecord>,
    /// The evaluations while training so far (`eval_every`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub evals: Vec<EvalPoint>,
}

impl RunState {
    /// A run's state before its first step.
    pub fn new(seed: u64) -> Self {
        RunState {
            step: 0,
            episode: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            records: Vec::new(),
            option_calls: Vec::new(),
            evals: Vec::new(),
        }
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Write { path: path.to_path_buf(), source }
}

/// Writes the checkpoint; metrics.csv and options.csv are brought up to date too.
pub(super) fn write(
    config: &TrainConfig,
    hierarchy: Option<&Hierarchy>,
    (names, learners): (&[String], &[Box<dyn OptionLearner>]),
    state: &RunState,
) -> Result<()> {
    crate::io::replace_dir(&checkpoint_dir(&config.run_dir), |fresh| {
        std::fs::create_dir_all(fresh.join("learners")).map_err(io(fresh))?;
        for (learner, name) in learners.iter().zip(names) {
            learner.checkpoint(&fresh.join("learners").join(format!("{name}.safetensors")))?;
        }
        if let Some(h) = hierarchy {
            h.meta.checkpoint(fresh)?;
            write_best(h, names, &fresh.join("learners"), ".best")?;
        }
        crate::io::write_json(&fresh.join("state.json"), state)?;
        // The config the checkpoint belongs to: resume refuses a config.toml edited since.
        write_atomic(&fresh.join("config.toml"), config.resolved()?.as_bytes())
    })?;
    if let Some(h) = hierarchy {
        write_option_calls(config, &h.amdp, &state.option_calls)?;
    }
    write_metrics(config, &state.records)
}

/// Reads the checkpoint in `dir` into a run's fresh learners, meta-controller and best
/// networks; returns the run's state.
pub(super) fn restore(
    dir: &Path,
    names: &[String],
    learners: &mut [Box<dyn OptionLearner>],
    hierarchy: Option<&mut Hierarchy>,
) -> Result<RunState> {
    let saved: RunState = crate::io::read_json(&dir.join("state.json"))?;
    for (learner, name) in learners.iter_mut().zip(names) {
        learner.restore(&dir.join("learners").join(format!("{name}.safetensors")))?;
    }
    if let Some(h) = hierarchy {
        h.meta.restore(dir)?;
        for call in saved.option_calls.iter().filter(|c| !c.acting_only) {
            h.best.record(call.option, call.end == OptionEnd::Reached);
        }
        for ((kept, name), learner) in h.kept.iter_mut().zip(names).zip(learners.iter()) {
            let path = dir.join("learners").join(format!("{name}.best.safetensors"));
            if path.exists() {
                *kept = Some(learner.read_weights(&path)?);
            }
        }
    }
    Ok(saved)
}

/// Writes each option's best network kept so far as `dir/NAME{suffix}.safetensors`.
pub(super) fn write_best(hierarchy: &Hierarchy, names: &[String], dir: &Path, suffix: &str) -> Result<()> {
    for (kept, name) in hierarchy.kept.iter().zip(names) {
        if let Some(weights) = kept {
            weights.write(&dir.join(format!("{name}{suffix}.safetensors")))?;
        }
    }
    Ok(())
}
