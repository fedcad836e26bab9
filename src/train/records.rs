//! What a run records: one row per episode (metrics.csv) and one per option call
//! (options.csv), the types, their writers, and the reader of options.csv.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::TrainConfig;
use crate::amdp::{AbstractMdp, AbstractState};
use crate::error::{Error, Result};
use crate::io::write_atomic;

/// One finished episode: a row of metrics.csv (and of the checkpoint's state.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Primitive steps taken so far in the run.
    pub step: u64,
    /// Episode number.
    pub episode: u64,
    /// Extrinsic return.
    #[serde(rename = "return", serialize_with = "number")]
    pub ret: f64,
    /// Steps in the episode.
    pub length: u64,
    /// The task was solved ([`crate::env::Env::is_success`]: a door opened, the goal reached).
    #[serde(with = "flag")]
    pub success: bool,
    /// Options started.
    pub options_run: u64,
    /// Subgoals reached.
    pub subgoals_reached: u64,
}

/// One evaluation while training (`eval_every`): a row of evals.csv (and of the checkpoint's
/// state.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalPoint {
    /// Primitive steps of training when it was played.
    pub step: u64,
    /// Episodes played.
    pub episodes: usize,
    /// Mean extrinsic return.
    #[serde(serialize_with = "number")]
    pub mean_return: f64,
    /// Standard error of the mean return.
    #[serde(serialize_with = "number")]
    pub stderr_return: f64,
    /// Fraction of the episodes that solved the task.
    #[serde(serialize_with = "number")]
    pub success_rate: f64,
    /// Mean episode length.
    #[serde(serialize_with = "number")]
    pub mean_length: f64,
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
    let rows = calls.iter().map(|c| OptionCallRow {
        step: c.step,
        episode: c.episode,
        option: amdp.options[c.option].id.clone(),
        end: c.end,
        length: c.length,
        acting_only: c.acting_only,
        state: amdp.state_name(&c.state),
    });
    write_rows(&config.run_dir.join("options.csv"), OPTION_CALLS_HEADER, rows)
}

/// One row of options.csv: an [`OptionRecord`] whose option is named by its subgoal's id and
/// its state by [`AbstractMdp::state_name`], as the file holds them, so that a reader needs no
/// amdp.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// The fixed sequence's last option acting on after its subgoal, not learning (`0`, `1`).
    #[serde(with = "flag")]
    pub acting_only: bool,
    /// The abstract state it started in, as [`AbstractMdp::state_name`] writes it (empty in an
    /// options.csv written before the column was).
    #[serde(default)]
    pub state: String,
}

/// Reads a run's options.csv (as training writes it); a bad row is named by its line.
pub fn read_option_calls(path: &Path) -> Result<Vec<OptionCallRow>> {
    read_rows(path, &[OPTION_CALLS_HEADER, OPTION_CALLS_HEADER.trim_end_matches(",state")])
}

/// options.csv's columns (runs before the state column lack it).
const OPTION_CALLS_HEADER: &str = "step,episode,option,end,length,acting_only,state";

/// metrics.csv's columns.
const METRICS_HEADER: &str = "step,episode,return,length,success,options_run,subgoals_reached";

/// metrics.csv: one row per episode.
pub(super) fn write_metrics(config: &TrainConfig, records: &[EpisodeRecord]) -> Result<()> {
    write_rows(&config.run_dir.join("metrics.csv"), METRICS_HEADER, records.iter())
}

/// The header of evals.csv.
const EVALS_HEADER: &str = "step,episodes,mean_return,stderr_return,success_rate,mean_length";

/// Writes evals.csv: every evaluation so far, in order.
pub(super) fn write_evals(config: &TrainConfig, evals: &[EvalPoint]) -> Result<()> {
    write_rows(&config.run_dir.join("evals.csv"), EVALS_HEADER, evals.iter())
}

/// Reads a run's evals.csv (as training writes it); a bad row is named by its line.
pub fn read_evals(path: &Path) -> Result<Vec<EvalPoint>> {
    read_rows(path, &[EVALS_HEADER])
}

/// Reads a run's metrics.csv (as training writes it); a bad row is named by its line.
pub fn read_metrics(path: &Path) -> Result<Vec<EpisodeRecord>> {
    read_rows(path, &[METRICS_HEADER])
}

/// Writes `rows` as CSV (a header of the field names, then a line each) to `path`, atomically
/// (`header` alone when there is none).
fn write_rows<T: Serialize>(path: &Path, header: &str, rows: impl Iterator<Item = T>) -> Result<()> {
    let failed = |e: csv::Error| Error::Failed(format!("{}: cannot write: {e}", path.display()));
    let mut out = csv::Writer::from_writer(Vec::new());
    for row in rows {
        out.serialize(row).map_err(failed)?;
    }
    let mut bytes = out.into_inner().map_err(|e| failed(e.into_error().into()))?;
    if bytes.is_empty() {
        bytes = format!("{header}\n").into_bytes();
    }
    write_atomic(path, &bytes)
}

/// Reads the CSV at `path` whose header is one of `headers`; a bad row is named by its line.
fn read_rows<T: serde::de::DeserializeOwned>(path: &Path, headers: &[&str]) -> Result<Vec<T>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let header = text.lines().next().unwrap_or_default();
    if !headers.contains(&header) {
        return Err(Error::malformed(path, "line 1", format!("expected the header {}", headers[0])));
    }
    let names = csv::StringRecord::from(header.split(',').collect::<Vec<_>>());
    let mut reader = csv::ReaderBuilder::new().flexible(true).from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        let bad = || Error::malformed(path, format!("line {line}"), format!("expected {header}"));
        let record = record.map_err(|_| bad())?;
        if record.len() != names.len() {
            return Err(bad());
        }
        rows.push(record.deserialize(Some(&names)).map_err(|_| bad())?);
    }
    Ok(rows)
}

/// A number written as metrics.csv always has: a whole one without a fraction (`400`, not
/// `400.0`), any other in its shortest form (`-1.5`).
fn number<S: serde::Serializer>(value: &f64, serializer: S) -> std::result::Result<S::Ok, S::Error> {
    if value.fract() == 0.0 && value.abs() < 2f64.powi(53) {
        serializer.serialize_i64(*value as i64)
    } else {
        serializer.serialize_f64(*value)
    }
}

/// A flag as `0` or `1`.
mod flag {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(value: &bool, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_u8(u8::from(*value))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<bool, D::Error> {
        match u8::deserialize(deserializer)? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(serde::de::Error::custom(format!("expected 0 or 1, found {other}"))),
        }
    }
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

    /// metrics.csv through its one writer and its one reader: the bytes as they always were
    /// (`400`, not `400.0`; flags 0 and 1), and the records back.
    #[test]
    fn metrics_write_as_before_and_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let config = TrainConfig::read_run(&write_config(dir.path())).unwrap();
        let records = vec![
            EpisodeRecord {
                step: 120,
                episode: 0,
                ret: 0.0,
                length: 120,
                success: false,
                options_run: 3,
                subgoals_reached: 1,
            },
            EpisodeRecord {
                step: 900,
                episode: 1,
                ret: 400.0,
                length: 780,
                success: true,
                options_run: 9,
                subgoals_reached: 8,
            },
            EpisodeRecord {
                step: 950,
                episode: 2,
                ret: -1.5,
                length: 50,
                success: false,
                options_run: 0,
                subgoals_reached: 0,
            },
        ];
        write_metrics(&config, &records).unwrap();
        let path = config.run_dir.join("metrics.csv");
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{METRICS_HEADER}\n120,0,0,120,0,3,1\n900,1,400,780,1,9,8\n950,2,-1.5,50,0,0,0\n")
        );
        assert_eq!(read_metrics(&path).unwrap(), records);
        write_metrics(&config, &[]).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{METRICS_HEADER}\n"), "the header alone");
        std::fs::write(&path, format!("{METRICS_HEADER}\n120,0,0,120,2,3,1\n")).unwrap();
        assert!(read_metrics(&path).unwrap_err().to_string().contains("metrics.csv:line 2"));
    }

    /// A flat room config whose run folder is in `dir`.
    fn write_config(dir: &Path) -> std::path::PathBuf {
        let path = dir.join("config.toml");
        let run = dir.join("run");
        std::fs::write(&path, format!("env = \"room\"\nmeta = \"flat\"\nsteps = 10\nseed = 0\nrun_dir = {run:?}\n"))
            .unwrap();
        path
    }
}
