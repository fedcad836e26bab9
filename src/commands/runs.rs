//! `hsg train`, `hsg eval`, `hsg report` and `hsg sweep`: runs and what is read off them.

use std::path::PathBuf;
use std::time::Instant;

use super::{output_name, Outcome};
use crate::cli::{EvalArgs, ReportArgs, SweepArgs, SweepEmit, TrainArgs};
use crate::error::{Error, Result};
use crate::train::{self, TrainProgress};

/// `hsg train`: trains from a config (or resumes a run) into its run folder; a run stopped on
/// request says how to continue it.
pub fn train(args: TrainArgs, progress: &dyn TrainProgress) -> Result<Outcome> {
    let config = match (&args.config, &args.resume) {
        (Some(path), _) => train::TrainConfig::read_with_overrides(path, &args.set)?,
        (None, Some(run)) => train::TrainConfig::read(&run.join("config.toml"))?,
        (None, None) => return Err(Error::Usage("hsg train needs --config FILE or --resume RUN".into())),
    };
    if args.print_config {
        return Ok(Outcome { stdout: Some(config.resolved()?), ..Outcome::default() });
    }
    let started = Instant::now();
    let report = match &args.resume {
        Some(run) => train::resume(run, progress)?,
        None => train::train(&config, args.force, progress)?,
    };
    let run_dir = args.resume.as_ref().unwrap_or(&config.run_dir).display();
    let records = &report.records;
    let last_step = records.last().map_or(0, |r| r.step);
    if report.stopped {
        let note = format!("hsg: stopped at step {last_step}; continue with: hsg train --resume {run_dir}");
        return Ok(Outcome { notes: vec![note], interrupted: true, ..Outcome::default() });
    }
    let last: Vec<_> = records.iter().rev().take(20).collect();
    let mean = last.iter().map(|r| r.ret).sum::<f64>() / last.len().max(1) as f64;
    let seconds = started.elapsed().as_secs_f64();
    let steps = last_step - report.first_step;
    Ok(Outcome::summary(format!(
        "{} episodes, mean return of the last {}: {mean:.1}; {steps} steps in {seconds:.1} s ({:.0} steps/s) -> {run_dir}",
        records.len(),
        last.len(),
        steps as f64 / seconds.max(1e-9),
    )))
}

/// `hsg eval`: plays a trained run, eval.json.
pub fn eval(args: EvalArgs) -> Result<Outcome> {
    let exploration =
        if args.as_trained { train::Exploration::AsTrained } else { train::Exploration::Epsilon(args.epsilon) };
    let networks = match (args.best, args.best_eval) {
        (true, _) => train::Networks::Best,
        (_, true) => train::Networks::BestEval,
        _ => train::Networks::Final,
    };
    // eval.json goes into the run: no training of it may be writing there meanwhile.
    let _lock = (args.output.is_none() && args.run.is_dir()).then(|| train::RunLock::acquire(&args.run)).transpose()?;
    let evaluation = train::EvalRequest {
        run_dir: &args.run,
        episodes: args.episodes as usize,
        seed: args.seed,
        exploration,
        meta_epsilon: args.meta_epsilon,
        networks,
        trajectories: args.trajectories.as_deref(),
        env: args.env,
    }
    .evaluate()?;
    // The snapshot's eval goes beside it, so that the final networks' eval.json stays.
    let default = if args.best_eval { train::best_eval_dir(&args.run) } else { args.run.clone() };
    let path = args.output.clone().unwrap_or_else(|| default.join("eval.json"));
    crate::io::write_json(&path, &evaluation)?;
    if args.json && !crate::io::is_stdio(&path) {
        return Ok(Outcome { stdout: Some(crate::io::to_json(&evaluation)), ..Outcome::default() });
    }
    let mut summary = format!(
        "{} episodes: mean return {:.1} +- {:.1}, success {:.0}% -> {}",
        evaluation.episodes,
        evaluation.mean_return,
        evaluation.stderr_return,
        100.0 * evaluation.success_rate,
        output_name(&path)
    );
    if args.route {
        summary += &match evaluation.route.as_slice() {
            [] => "\nno greedy route: the meta-controller does not choose by abstract state".to_owned(),
            route => format!("\ngreedy route:\n{}", train::route_text(route).trim_end()),
        };
    }
    Ok(Outcome::summary(summary))
}

/// `hsg report`: the runs' table (markdown and CSV), learning curves, the options' success and
/// the subgoal map.
pub fn report(args: ReportArgs) -> Result<Outcome> {
    use crate::report::{curves, map, table};
    let runs = args.runs.iter().map(|r| table::read_run(r)).collect::<Result<Vec<_>>>()?;
    crate::io::write_atomic(&args.output.join("table.md"), table::markdown(&runs).as_bytes())?;
    crate::io::write_atomic(&args.output.join("table.csv"), table::csv(&runs).as_bytes())?;
    let groups: Vec<(String, Vec<PathBuf>)> = table::by_config(&runs)
        .into_iter()
        .map(|(config, group)| (config, group.iter().map(|r| r.run.clone()).collect()))
        .collect();
    let drawn = curves::curves(&groups)?;
    let demos = runs.iter().find_map(|r| curves::demos_return(&r.run));
    curves::draw(&drawn, demos, &args.output)?;
    let option_figures = curves::draw_option_success(&groups, &args.output)?;
    let evaluated = curves::eval_curves(&groups)?;
    if !evaluated.is_empty() {
        curves::draw_evals(&evaluated, demos, &args.output)?;
    }
    // The map of the first run that has an abstract MDP: a flat baseline listed first has none.
    let mut drew_map = false;
    for run in &runs {
        if map::draw_subgoal_map(&run.run, &args.output)? {
            drew_map = true;
            break;
        }
    }
    let mut routes = 0;
    for run in &runs {
        routes += usize::from(map::draw_route_map(&run.run, &args.output)?);
    }
    let mut written = String::from("table.md, table.csv, curves.png/svg");
    if !evaluated.is_empty() {
        written += ", eval-curves.png/svg";
    }
    if option_figures > 0 {
        written += &format!(", options-CONFIG.png/svg for {option_figures} configs");
    }
    if drew_map {
        written += ", subgoals.png";
    }
    if routes > 0 {
        written += &format!(", route-RUN.png for {routes} runs");
    }
    Ok(Outcome::summary(format!(
        "{} runs, {} configs -> {} ({written})",
        runs.len(),
        groups.len(),
        args.output.display()
    )))
}

/// `hsg sweep`: the jobs' commands, as lines or an sbatch script.
pub fn sweep(args: SweepArgs) -> Result<Outcome> {
    use crate::train::sweep;
    let seeds = sweep::parse_seeds(&args.seeds)?;
    let hsg = match args.hsg {
        Some(path) => path,
        None => std::env::current_exe().map(|p| p.display().to_string()).unwrap_or_else(|_| "hsg".to_owned()),
    };
    let jobs = sweep::jobs(&hsg, &args.config, &seeds, &args.set, &args.runs)?;
    let text = match args.emit {
        SweepEmit::Lines => sweep::job_lines(&jobs),
        SweepEmit::Slurm => sweep::slurm_script(&jobs, &args.runs),
    };
    crate::io::write_atomic(&args.output, text.as_bytes())?;
    Ok(Outcome::summary(format!(
        "{} jobs ({} configs x {} seeds) -> {}",
        jobs.len(),
        args.config.len(),
        seeds.len(),
        output_name(&args.output)
    )))
}
