//! What a run records: one row per episode (metrics.csv) and one per option call
//! (options.csv), the types, their writers, and the reader of options.csv.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::TrainConfig;
use crate::amdp::{AbstractMdp, AbstractState};
use crate::error::{Error, Result};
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
    /// The abstract state the call started in (the meta-controller's choice was made there).
    #[serde(default)]
    pub state: AbstractState,
}

/// options.csv: one row per option call.
pub(super) fn write_option_calls(config: &TrainConfig, amdp: &AbstractMdp, calls: &[OptionRecord]) -> Result<()> {
    let mut csv = format!("{OPTION_CALLS_HEADER}\n");
    for c in calls {
        let id = &amdp.options[c.option].id;
        let (end, acting_only, state) = (c.end.name(), u8::from(c.acting_only), amdp.state_name(&c.state));
        let line = format!("{},{},{id},{end},{},{acting_only},{state}\n", c.step, c.episode, c.length);
        csv.push_str(&line);
    }
    write_atomic(&config.run_dir.join("options.csv"), csv.as_bytes())
}

/// One row of options.csv read back: an [`OptionRecord`] whose option is named by its subgoal's
/// id, as the file writes it, so that a reader needs no amdp.json.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionCallRow {
    /// Primitive steps taken in the run when the option ended.
    pub step: u64,
    /// Episode number.
    pub episode: u64,
    /// The option's id (its subgoal's) in the amdp.json.
    pub option: String,
    /// How it ended.
    pub end: OptionEnd,
    /// Its steps (the death animation included).
    pub length: u32,
    /// The fixed sequence's last option acting on after its subgoal, not learning.
    pub acting_only: bool,
    /// The abstract state it started in, as [`AbstractMdp::state_name`] writes it (empty in an
    /// options.csv written before the column was).
    pub state: String,
}

/// Reads a run's options.csv (as training writes it); a bad row is named by its line.
pub fn read_option_calls(path: &Path) -> Result<Vec<OptionCallRow>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, header)| header);
    // Runs before the state column have one column fewer.
    let columns = match header {
        Some(OPTION_CALLS_HEADER) => 7,
        Some(h) if Some(h) == OPTION_CALLS_HEADER.strip_suffix(",state") => 6,
        _ => return Err(Error::malformed(path, "line 1", format!("expected the header {OPTION_CALLS_HEADER}"))),
    };
    lines
        .map(|(i, line)| {
            let bad = || Error::malformed(path, format!("line {}", i + 1), format!("expected {OPTION_CALLS_HEADER}"));
            let mut cells: Vec<&str> = line.split(',').collect();
            if cells.len() != columns {
                return Err(bad());
            }
            cells.resize(7, "");
            let [step, episode, option, end, length, acting_only, state] = cells[..] else { return Err(bad()) };
            Ok(OptionCallRow {
                step: step.parse().map_err(|_| bad())?,
                episode: episode.parse().map_err(|_| bad())?,
                option: option.to_owned(),
                end: OptionEnd::ALL.into_iter().find(|e| e.name() == end).ok_or_else(bad)?,
                length: length.parse().map_err(|_| bad())?,
                acting_only: match acting_only {
                    "0" => false,
                    "1" => true,
                    _ => return Err(bad()),
                },
                state: state.to_owned(),
            })
        })
        .collect()
}

/// options.csv's columns.
const OPTION_CALLS_HEADER: &str = "step,episode,option,end,length,acting_only,state";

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_option_calls_reads_each_row_and_names_a_bad_one_by_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("options.csv");
        let header = OPTION_CALLS_HEADER;
        std::fs::write(
            &path,
            format!("{header}\n120,0,x+y/0,reached,120,0,- -\n900,0,x+y/1,timed_out,780,1,x+y/0 -\n"),
        )
        .unwrap();
        let calls = read_option_calls(&path).unwrap();
        assert_eq!(calls.len(), 2);
        assert_eq!((calls[0].step, calls[0].option.as_str(), calls[0].end), (120, "x+y/0", OptionEnd::Reached));
        assert_eq!((calls[1].end, calls[1].length, calls[1].acting_only), (OptionEnd::TimedOut, 780, true));
        assert_eq!((calls[0].state.as_str(), calls[1].state.as_str()), ("- -", "x+y/0 -"));
        // A run written before the state column reads too.
        let old = header.strip_suffix(",state").unwrap();
        std::fs::write(&path, format!("{old}\n120,0,x+y/0,reached,120,0\n")).unwrap();
        assert_eq!(read_option_calls(&path).unwrap()[0].state, "");

        std::fs::write(&path, format!("{header}\n120,0,x+y/0,reached,120,0,-\n900,0,x+y/1,wandered,780,0,-\n"))
            .unwrap();
        let error = read_option_calls(&path).unwrap_err().to_string();
        assert!(error.contains("options.csv:line 3: expected step,episode"), "{error}");
        std::fs::write(&path, format!("{header}\n120,0,x+y/0,reached,120,0\n")).unwrap();
        assert!(read_option_calls(&path).unwrap_err().to_string().contains("line 2"), "a row without its state");
        std::fs::write(&path, "step,episode\n").unwrap();
        assert!(read_option_calls(&path).unwrap_err().to_string().contains("line 1"));
    }
}
