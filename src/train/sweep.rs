//! `hsg sweep`: the `hsg train` commands of a sweep over configs and seeds, one per line, for the
//! engines people already run: GNU parallel on one machine (`parallel -j 2 < jobs.txt`) or a SLURM
//! array on a cluster (`--emit slurm`). hsg schedules nothing itself.
//!
//! Each job trains one config with one seed into `RUNS/CONFIG-seedS` (CONFIG: the config file's
//! stem), through `hsg train --set`, so the config files stay as they are.

use std::path::{Path, PathBuf};

use super::TrainConfig;
use crate::error::{Error, Result};

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// The config file.
    pub config: PathBuf,
    /// Its seed.
    pub seed: u64,
    /// Where the run is written.
    pub run_dir: PathBuf,
    /// The shell command that trains it.
    pub command: String,
}

/// Seeds as a user writes them: `0-4`, `1,3,8`, `0-2,7`, `5`.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>> {
    let bad = |why: String| Error::parameter("--seeds", why);
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let number =
            |s: &str| s.trim().parse::<u64>().map_err(|_| bad(format!("\"{s}\" is not a seed (a whole number >= 0)")));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if a > b {
                    return Err(bad(format!("{part}: the range runs backwards (write {b}-{a})")));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(number(part)?),
        }
    }
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if sorted.windows(2).any(|w| w[0] == w[1]) {
        return Err(bad(format!("\"{text}\" names a seed twice")));
    }
    Ok(seeds)
}

/// The jobs of `configs` x `seeds`, each config checked first (with the `sets` overrides, as
/// `hsg train --set` takes them), so that a bad config fails the sweep, not its jobs.
pub fn jobs(hsg: &str, configs: &[PathBuf], seeds: &[u64], sets: &[String], runs: &Path) -> Result<Vec<Job>> {
    let mut out = Vec::new();
    for config in configs {
        TrainConfig::read_with_overrides(config, sets)?;
        let stem = config.file_stem().map_or_else(|| "run".to_owned(), |s| s.to_string_lossy().into_owned());
        for &seed in seeds {
            let run_dir = runs.join(format!("{stem}-seed{seed}"));
            let mut words = vec![
                quote(hsg),
                "train".to_owned(),
                "--config".to_owned(),
                quote(&config.display().to_string()),
                "--set".to_owned(),
                format!("seed={seed}"),
                "--set".to_owned(),
                quote(&format!("run_dir={}", run_dir.display())),
            ];
            for set in sets {
                words.push("--set".to_owned());
                words.push(quote(set));
            }
            words.push("-q".to_owned());
            out.push(Job { config: config.clone(), seed, run_dir, command: words.join(" ") });
        }
    }
    Ok(out)
}

/// One command per line (GNU parallel, xargs, a shell loop).
pub fn job_lines(jobs: &[Job]) -> String {
    jobs.iter().map(|j| format!("{}\n", j.command)).collect()
}

/// An sbatch script that runs job `$SLURM_ARRAY_TASK_ID` of the list, one CPU each, logs in RUNS.
pub fn slurm_script(jobs: &[Job], runs: &Path) -> String {
    let mut s = String::from("#!/bin/bash\n");
    s.push_str("# hsg sweep --emit slurm: one hsg train per config and seed. Submit with: sbatch THIS_FILE\n");
    s.push_str("#SBATCH --job-name=hsg-sweep\n");
    s.push_str(&format!("#SBATCH --array=0-{}\n", jobs.len().saturating_sub(1)));
    s.push_str("#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!("#SBATCH --output={}\n", runs.join("slurm-%A_%a.out").display()));
    s.push_str("set -euo pipefail\n");
    s.push_str("jobs=(\n");
    for j in jobs {
        s.push_str(&format!("  {}\n", quote(&j.command)));
    }
    s.push_str(")\n");
    s.push_str("eval \"${jobs[$SLURM_ARRAY_TASK_ID]}\"\n");
    s
}

/// `word` as one shell word: as it is when it is plain, else in single quotes.
fn quote(word: &str) -> String {
    let plain = !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=+,:@%".contains(c));
    if plain {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_parse_as_written_and_backward_ranges_are_refused() {
        assert_eq!(parse_seeds("0-4").unwrap(), [0, 1, 2, 3, 4]);
        assert_eq!(parse_seeds("1,3, 8").unwrap(), [1, 3, 8]);
        assert_eq!(parse_seeds("0-2,7").unwrap(), [0, 1, 2, 7]);
        let e = parse_seeds("5-2").unwrap_err().to_string();
        assert!(e.contains("--seeds") && e.contains("backwards"), "{e}");
        assert!(parse_seeds("a").is_err() && parse_seeds("1,1").is_err() && parse_seeds("").is_err());
    }

    #[test]
    fn words_are_quoted_only_when_they_need_it() {
        assert_eq!(quote("runs/room-seed0"), "runs/room-seed0");
        assert_eq!(quote("my runs/x"), "'my runs/x'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
