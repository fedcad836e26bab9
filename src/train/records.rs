//! What a run records: one row per episode (metrics.csv) and one per option call
//! (options.csv), the types and their writers.

use serde::{Deserialize, Serialize};

use super::TrainConfig;
use crate::amdp::AbstractMdp;
use crate::error::Result;
use crate::io::write_atomic;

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
    /// The task was solved ([`crate::env::Env::is_success`]: a door opened, the goal reached).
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
    /// The episode ended in failure without a life to lose (the ant fell).
    Fell,
    /// The episode ended otherwise (a door opened, or the simulator truncated it).
    EpisodeOver,
    /// The run's step budget ran out.
    Budget,
}

impl OptionEnd {
    /// Every way a call ends, as declared (eval.json lists them all for every option).
    pub(super) const ALL: [OptionEnd; 6] = [
        OptionEnd::Reached,
        OptionEnd::TimedOut,
        OptionEnd::LostLife,
        OptionEnd::Fell,
        OptionEnd::EpisodeOver,
        OptionEnd::Budget,
    ];

    pub(super) fn name(self) -> &'static str {
        match self {
            OptionEnd::Reached => "reached",
            OptionEnd::TimedOut => "timed_out",
            OptionEnd::LostLife => "lost_life",
            OptionEnd::Fell => "fell",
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

/// options.csv: one row per option call.
pub(super) fn write_option_calls(config: &TrainConfig, amdp: &AbstractMdp, calls: &[OptionRecord]) -> Result<()> {
    let mut csv = String::from("step,episode,option,end,length,acting_only\n");
    for c in calls {
        let id = &amdp.options[c.option].id;
        let line = format!("{},{},{id},{},{},{}\n", c.step, c.episode, c.end.name(), c.length, u8::from(c.acting_only));
        csv.push_str(&line);
    }
    write_atomic(&config.run_dir.join("options.csv"), csv.as_bytes())
}

/// metrics.csv: one row per episode.
pub(super) fn write_metrics(config: &TrainConfig, records: &[EpisodeRecord]) -> Result<()> {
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
