//! `hsg report`'s table: per run and per config (runs named `CONFIG-seedS`), the first training
//! episode that succeeded, the success rate in training, and the eval return, read from the
//! runs' metrics.csv, eval.json, evals.csv and best-eval/eval.json only (no simulator, no
//! networks).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// What one run's files say.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunSummary {
    /// The run directory.
    pub run: PathBuf,
    /// Its config: the directory's name without `-seedS`.
    pub config: String,
    /// Its seed, from the name.
    pub seed: Option<u64>,
    /// Primitive steps trained (the last episode's step).
    pub steps: u64,
    /// Episodes in training.
    pub episodes: u64,
    /// The step at which the first successful episode ended.
    pub first_success: Option<u64>,
    /// Fraction of training episodes that succeeded.
    pub success_rate: f64,
    /// eval.json's mean return, if the run was evaluated.
    pub eval_return: Option<f64>,
    /// eval.json's success rate (the maze's return is 0 or 1, so this is what tells its runs
    /// apart), if it has one.
    pub eval_success: Option<f64>,
    /// The step of the first evaluation while training (evals.csv, `eval_every`) that solved
    /// the task in at least [`SOLVED`] of its episodes: the run's steps to a solution, measured
    /// the same way for every run; `None` without evals.csv or before.
    pub first_solved_eval: Option<u64>,
    /// The run evaluated itself while training (it has an evals.csv).
    pub evaluated_while_training: bool,
    /// The mean return of the agent at its best evaluation while training
    /// (RUN/best-eval/eval.json, `hsg eval --best-eval`), if that was evaluated.
    pub best_eval_return: Option<f64>,
    /// That evaluation's success rate.
    pub best_eval_success: Option<f64>,
}

/// The success rate of an evaluation that counts as solving the task: 99 episodes in 100 (a
/// return of 400 in the room but for one episode).
pub const SOLVED: f64 = 0.99;

/// Reads `run`'s metrics.csv (and eval.json when there is one).
pub fn read_run(run: &Path) -> Result<RunSummary> {
    if !run.is_dir() {
        return Err(Error::unusable(run, "no such run directory"));
    }
    let metrics = run.join("metrics.csv");
    if !metrics.is_file() {
        let why = "no metrics.csv: not a run of hsg train (or one stopped before its first checkpoint)";
        return Err(Error::unusable(run, why));
    }
    let records = crate::train::read_metrics(&metrics)?;
    let steps = records.last().map_or(0, |r| r.step);
    let episodes = records.len() as u64;
    let successes = records.iter().filter(|r| r.success).count() as u64;
    let first_success = records.iter().find(|r| r.success).map(|r| r.step);
    let eval_of = |path: &Path| -> Result<(Option<f64>, Option<f64>)> {
        if !path.exists() {
            return Ok((None, None));
        }
        let eval: serde_json::Value = crate::io::read_json(path)?;
        let mean =
            eval["mean_return"].as_f64().ok_or_else(|| Error::malformed(path, "mean_return", "expected a number"))?;
        Ok((Some(mean), eval["success_rate"].as_f64()))
    };
    let (eval_return, eval_success) = eval_of(&run.join("eval.json"))?;
    let (best_eval_return, best_eval_success) = eval_of(&crate::train::best_eval_dir(run).join("eval.json"))?;
    let evals_path = run.join("evals.csv");
    let evaluated_while_training = evals_path.exists();
    let first_solved_eval = if evaluated_while_training {
        let evals = crate::train::read_evals(&evals_path)?;
        evals.iter().find(|e| e.success_rate >= SOLVED).map(|e| e.step)
    } else {
        None
    };
    let name = run.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let (config, seed) = match name.rsplit_once("-seed") {
        Some((config, seed)) if seed.parse::<u64>().is_ok() => (config.to_owned(), seed.parse().ok()),
        _ => (name.clone(), None),
    };
    Ok(RunSummary {
        run: run.to_path_buf(),
        config,
        seed,
        steps,
        episodes,
        first_success,
        success_rate: if episodes == 0 { 0.0 } else { successes as f64 / episodes as f64 },
        eval_return,
        eval_success,
        first_solved_eval,
        evaluated_while_training,
        best_eval_return,
        best_eval_success,
    })
}

/// The per-run table and, below it, one row per config (mean and spread over its seeds), as
/// markdown.
pub fn markdown(runs: &[RunSummary]) -> String {
    let mut s = String::from(
        "| run | steps | episodes | first success (step) | success in training | eval return | eval success | first eval at 99% (step) | best-eval return |\n|:--|--:|--:|--:|--:|--:|--:|--:|--:|\n",
    );
    let rate = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |e| format!("{e:.2}"));
    let groups = by_config(runs);
    for r in runs {
        let group = groups.iter().find(|(c, _)| *c == r.config).map(|(_, g)| g.as_slice()).unwrap_or_default();
        let d = decimals(group);
        let value = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |e| format!("{e:.d$}"));
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {} | {} | {} | {} |\n",
            r.run.display(),
            r.steps,
            r.episodes,
            r.first_success.map_or_else(|| "never".to_owned(), |s| s.to_string()),
            r.success_rate,
            value(r.eval_return),
            rate(r.eval_success),
            first_solved(r),
            value(r.best_eval_return),
        ));
    }
    s.push_str("\n| config | runs | eval return, mean | sd | min | max | runs with a success in training | eval success, mean | runs solved in eval (99%) | best-eval snapshots solved |\n|:--|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
    for (config, group) in groups {
        let d = decimals(&group);
        let evals: Vec<f64> = group.iter().filter_map(|r| r.eval_return).collect();
        let (mean, sd) = mean_sd(&evals);
        let (min, max) = evals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| (a.min(e), b.max(e)));
        let stat = |x: f64| if evals.is_empty() { "-".to_owned() } else { format!("{x:.d$}") };
        let successes: Vec<f64> = group.iter().filter_map(|r| r.eval_success).collect();
        let success = (!successes.is_empty()).then(|| mean_sd(&successes).0);
        s.push_str(&format!(
            "| {config} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            group.len(),
            stat(mean),
            stat(sd),
            stat(min),
            stat(max),
            group.iter().filter(|r| r.first_success.is_some()).count(),
            rate(success),
            successes.iter().filter(|&&x| x >= SOLVED).count(),
            snapshots_solved(&group),
        ));
    }
    s
}

/// Decimals of a config's returns in the tables: one (the room's 397.0), three where every return
/// of its runs lies below 10 (the maze's and the chain's lie in [0, 1], where one decimal would
/// show 0.17 as 0.2).
fn decimals(group: &[&RunSummary]) -> usize {
    let most =
        group.iter().flat_map(|r| [r.eval_return, r.best_eval_return]).flatten().fold(0.0, |m: f64, x| m.max(x.abs()));
    if most < 10.0 {
        3
    } else {
        1
    }
}

/// How many of `group`'s best-eval snapshots solved the task in eval ("-" when none was
/// evaluated: runs without `eval_every`).
fn snapshots_solved(group: &[&RunSummary]) -> String {
    let evaluated: Vec<f64> = group.iter().filter_map(|r| r.best_eval_success).collect();
    if evaluated.is_empty() {
        "-".to_owned()
    } else {
        evaluated.iter().filter(|&&x| x >= SOLVED).count().to_string()
    }
}

/// A run's first solved evaluation as the table shows it: its step, "never" (evaluated while
/// training, never solved) or "-" (not evaluated while training).
fn first_solved(r: &RunSummary) -> String {
    match (r.first_solved_eval, r.evaluated_while_training) {
        (Some(step), _) => step.to_string(),
        (None, true) => "never".to_owned(),
        (None, false) => "-".to_owned(),
    }
}

/// The per-run table as CSV.
pub fn csv(runs: &[RunSummary]) -> String {
    let mut s = String::from(
        "run,config,seed,steps,episodes,first_success,success_rate,eval_return,eval_success,first_solved_eval,best_eval_return\n",
    );
    for r in runs {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            r.run.display(),
            r.config,
            r.seed.map_or_else(String::new, |x| x.to_string()),
            r.steps,
            r.episodes,
            r.first_success.map_or_else(String::new, |x| x.to_string()),
            r.success_rate,
            r.eval_return.map_or_else(String::new, |x| x.to_string()),
            r.eval_success.map_or_else(String::new, |x| x.to_string()),
            r.first_solved_eval.map_or_else(String::new, |x| x.to_string()),
            r.best_eval_return.map_or_else(String::new, |x| x.to_string()),
        ));
    }
    s
}

/// Runs grouped by config, in order of first appearance.
pub fn by_config(runs: &[RunSummary]) -> Vec<(String, Vec<&RunSummary>)> {
    let mut groups: Vec<(String, Vec<&RunSummary>)> = Vec::new();
    for r in runs {
        match groups.iter_mut().find(|(c, _)| *c == r.config) {
            Some((_, g)) => g.push(r),
            None => groups.push((r.config.clone(), vec![r])),
        }
    }
    groups
}

/// Mean and sample standard deviation (0 for one value).
fn mean_sd(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0).max(1.0);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(config: &str, eval_return: f64) -> RunSummary {
        RunSummary { config: config.into(), eval_return: Some(eval_return), ..RunSummary::default() }
    }

    /// A config's returns below 10 keep three decimals, a room's one, in both tables; the runs
    /// solved are counted per config, final networks and best-eval snapshots.
    #[test]
    fn small_returns_keep_three_decimals_and_the_rooms_one() {
        let runs = [run("chain", 0.17433), run("chain", 0.0), run("room", 397.0), run("room", 0.0)];
        let md = markdown(&runs);
        assert!(md.contains("| 0.174 |") && md.contains("| 0.000 |"), "{md}");
        assert!(md.contains("| 397.0 |") && md.contains("| 0.0 |"), "{md}");
        assert!(md.contains("| chain | 2 | 0.087 | 0.123 | 0.000 | 0.174 |"), "{md}");
        assert!(md.contains("| room | 2 | 198.5 | 280.7 | 0.0 | 397.0 |"), "{md}");
        // Solved: 99 eval episodes in 100 or more.
        let solved = |eval_success| RunSummary { eval_success: Some(eval_success), ..run("maze", 0.99) };
        let md = markdown(&[solved(0.99), solved(0.985), solved(1.0)]);
        assert!(md.contains("| maze | 3 | 0.990 | 0.000 | 0.990 | 0.990 | 0 | 0.99 | 2 | - |"), "{md}");
        // The snapshots' count, where they were evaluated.
        let snapshot = |x| RunSummary { best_eval_success: Some(x), ..solved(0.5) };
        let md = markdown(&[snapshot(1.0), snapshot(0.98), solved(0.5)]);
        assert!(md.contains("| 0 | 0.50 | 0 | 1 |"), "{md}");
    }
}
