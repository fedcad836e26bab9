//! The `hsg` binary: parse the command line, call the library, map errors to exit codes
//! (2 for bad input or usage, 1 for failures at run time).

mod cli;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{CommandFactory, Parser, ValueEnum};
use hsg::demo::{self, waypoints, Demonstration};
use hsg::env::{self, antmaze, room, Env};
use hsg::features::{identify_factors, Factor, FactorParams, FactorSet, FeatureSet};
use hsg::progress::Progress;
use hsg::tsc::{self, TscParams};
use hsg::Error;

use cli::{
    BuildArgs, Cli, Command, DemoEnv, DemosArgs, EvalArgs, ExtractArgs, FactorArgs, RenderArgs, ReplayArgs,
    SegmentArgs, SimEnv, TrainArgs,
};

/// mimalloc, for Rust and (cargo feature `override`) for libtorch's malloc calls too. Why: a
/// training run keeps millions of observation vectors alive in the replay buffers and frees
/// them oldest first; with glibc's malloc that churn fragmented the heap libtorch allocates its
/// tensors from, and malloc's bin searches took a fifth of a run (perf). Same results, byte for
/// byte; 100k hierarchical room steps (configs/room.toml) 13.0 s -> 7.6 s.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let reporter = StageReporter { show: !cli.quiet && std::io::stderr().is_terminal() };
    let result = match cli.command {
        Command::Extract(args) => extract(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Segment(args) => segment(args, cli.quiet, &reporter).map(|()| ExitCode::SUCCESS),
        Command::Build(args) => build(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Train(args) => train(args, cli.quiet),
        Command::Eval(args) => eval(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Demos(args) => demos(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Replay(args) => replay(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Render(args) => render(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Report(args) => report(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Sweep(args) => sweep(args, cli.quiet).map(|()| ExitCode::SUCCESS),
        Command::Completions(args) => completions(args.shell).map(|()| ExitCode::SUCCESS),
        Command::Man => man().map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        // A reader that closed the pipe (`hsg segment ... | head`) wants no more: end quietly.
        Err(Error::Write { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hsg: error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}

/// Prints each stage on a terminal's stderr.
struct StageReporter {
    show: bool,
}

impl Progress for StageReporter {
    fn stage(&self, name: &str) {
        if self.show {
            eprintln!("  {name}");
        }
    }
}

/// Loads the demos, selects features and settles the factors, as `extract` and `segment` share.
fn load(paths: &[PathBuf], args: &FactorArgs) -> Result<(Vec<Demonstration>, FeatureSet, Vec<Factor>), Error> {
    let demos = demo::read_all(paths)?;
    if let Some(path) = &args.factors {
        let set = FactorSet::read(path)?;
        if let Some(first) = demos.first() {
            let available: Vec<String> = first.observation_columns().into_iter().map(str::to_owned).collect();
            set.check_features(path, &available)?;
        }
        let features = FeatureSet::select(&demos, Some(&set.features()))?;
        return Ok((demos, features, set.factors));
    }
    let features = FeatureSet::select(&demos, args.features.as_deref())?;
    let params = FactorParams { window: args.cooccur_window, threshold: args.cooccur_threshold };
    let factors = identify_factors(&features, &params)?;
    Ok((demos, features, factors))
}

fn extract(args: ExtractArgs, quiet: bool) -> Result<(), Error> {
    let (demos, features, factors) = load(&args.demos, &args.factors)?;
    for (demo, traj) in demos.iter().zip(&features.demos) {
        let path = args.output.join(features_file_name(&traj.source));
        let t_col = demo.column_index("t");
        let width = features.names.len();
        let mut header = vec!["t"];
        header.extend(features.names.iter().map(String::as_str));
        let rows = (0..traj.len).map(|t| {
            let mut row = vec![t_col.map_or(t as f64, |c| demo.row(t)[c])];
            row.extend(&traj.values[t * width..(t + 1) * width]);
            row
        });
        demo::write_csv(&path, &header, rows)?;
    }
    let factors_path = args.output.join("factors.json");
    FactorSet::new(factors.clone()).write(&factors_path)?;
    if !quiet {
        let groups: Vec<String> = factors.iter().map(|f| format!("({})", f.features.join(", "))).collect();
        eprintln!(
            "{} demonstrations -> {}; factors {} -> {}",
            demos.len(),
            args.output.display(),
            groups.join(" "),
            factors_path.display()
        );
    }
    Ok(())
}

/// `demos/a.csv` -> `a.csv`; episode 3 of it -> `a_ep3.csv`.
fn features_file_name(source: &demo::DemoSource) -> String {
    let stem = source.file.file_stem().map_or("demo".into(), |s| s.to_string_lossy().into_owned());
    match source.episode {
        Some(e) => format!("{stem}_ep{e}.csv"),
        None => format!("{stem}.csv"),
    }
}

fn segment(args: SegmentArgs, quiet: bool, progress: &dyn Progress) -> Result<(), Error> {
    let params = TscParams {
        window: args.window,
        rho: args.rho,
        copies: args.copies,
        seed: args.seed,
        regime_components: args.regime_components,
        state_components: args.state_components,
        time_components: args.time_components,
        reg_covar: args.reg_covar,
        cross_factor: !args.no_cross_factor,
        goals: !args.no_goals,
        tol: args.tol,
        max_iter: args.max_iter,
        ..TscParams::default()
    };
    params.check()?;
    let (_, features, factors) = load(&args.demos, &args.factors)?;
    let subgoals = tsc::segment(&features, &factors, &params, progress)?;
    subgoals.write(&args.output)?;
    if args.json && !hsg::io::is_stdio(&args.output) {
        print!("{}", subgoals.to_json());
    } else if !quiet {
        let per_factor: Vec<String> =
            subgoals.factors.iter().map(|f| format!("{} {}", f.subgoals.len(), f.name)).collect();
        eprintln!(
            "{} demonstrations, {} factors: {} subgoals ({}) -> {}",
            subgoals.demos.len(),
            subgoals.factors.len(),
            subgoals.subgoals().count(),
            per_factor.join(", "),
            output_name(&args.output)
        );
    }
    Ok(())
}

fn demos(args: DemosArgs, quiet: bool) -> Result<(), Error> {
    if args.every.is_some() && !matches!(args.env, DemoEnv::Antmaze) {
        return Err(Error::Usage("--every applies to --env antmaze only".into()));
    }
    if args.rom.is_some() && !matches!(args.env, DemoEnv::AleMontezumaRevenge) {
        return Err(Error::Usage("--rom applies to --env ale:montezuma_revenge only".into()));
    }
    if (args.noise.is_some() || args.speed.is_some()) && !matches!(args.env, DemoEnv::Waypoints) {
        return Err(Error::Usage("--noise and --speed apply to --env waypoints only".into()));
    }
    let written = match args.env {
        DemoEnv::Antmaze => {
            let demos = antmaze::expert::demonstrations(args.n, args.seed, args.every.unwrap_or(5))?;
            for demo in &demos {
                demo.write(&args.output.join(&demo.source.file), None)?;
            }
            demos.len()
        }
        DemoEnv::AleMontezumaRevenge => {
            let demos = env::ale::demonstrations(args.n, args.seed, args.rom.as_deref())?;
            for demo in &demos {
                demo.write(&args.output.join(&demo.source.file), None)?;
            }
            demos.len()
        }
        DemoEnv::Room => {
            let demos = room::expert::demonstrations(args.n, args.seed)?;
            for demo in &demos {
                demo.write(&args.output.join(&demo.source.file), None)?;
            }
            demos.len()
        }
        DemoEnv::Waypoints => {
            let defaults = waypoints::WaypointParams::default();
            let noise = args.noise.unwrap_or(defaults.noise);
            if !(noise.is_finite() && noise >= 0.0) {
                return Err(Error::Parameter { name: "--noise".into(), message: format!("must be >= 0, got {noise}") });
            }
            let speed = match args.speed.as_deref() {
                None => defaults.speed,
                Some(&[lo, hi]) if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi => (lo, hi),
                Some(other) => {
                    return Err(Error::Parameter {
                        name: "--speed".into(),
                        message: format!("expected MIN,MAX with 0 < MIN <= MAX, got {other:?}"),
                    })
                }
            };
            let params = waypoints::WaypointParams { n: args.n, seed: args.seed, noise, speed, ..defaults };
            let generated = waypoints::generate(&params);
            let mut truth = Vec::new();
            for (demo, t) in &generated {
                demo.write(&args.output.join(&demo.source.file), None)?;
                truth.push(serde_json::json!({ "file": demo.source.file, "truth": t }));
            }
            hsg::io::write_json(
                &args.output.join("truth.json"),
                &serde_json::json!({ "params": params, "demos": truth }),
            )?;
            generated.len()
        }
    };
    if !quiet {
        eprintln!("{written} demonstrations -> {}", args.output.display());
    }
    Ok(())
}

fn build(args: BuildArgs, quiet: bool) -> Result<(), Error> {
    let subgoals = tsc::SubgoalsFile::read(&args.subgoals)?;
    let mut sim = simulator(args.env, args.rom.as_deref())?;
    let name = args.env.to_possible_value().map_or_else(|| "room".to_owned(), |v| v.get_name().to_owned());
    let params = hsg::amdp::BuildParams::for_env(&name);
    let params = hsg::amdp::BuildParams {
        threshold: args.threshold.unwrap_or(params.threshold),
        distance_scale: args.distance_scale.unwrap_or(params.distance_scale),
        bonus: args.bonus.unwrap_or(params.bonus),
        goal_snap: !args.no_goal_snap,
        ground_snap: !args.no_ground_snap,
    };
    let amdp = hsg::amdp::build(&subgoals, &args.subgoals, sim.as_mut(), &name, &params)?;
    amdp.write(&args.output)?;
    if !quiet {
        eprintln!(
            "{} factors, {} abstract states, {} options, {} demo option sequences -> {}",
            amdp.factors.len(),
            amdp.n_states(),
            amdp.options.len(),
            amdp.demo_options.len(),
            output_name(&args.output)
        );
    }
    Ok(())
}

/// Trains (or resumes); a run stopped by Ctrl-C exits 130, as an interrupted command does.
fn train(args: TrainArgs, quiet: bool) -> Result<ExitCode, Error> {
    use std::cell::RefCell;
    use std::collections::VecDeque;
    use std::time::Instant;
    /// A progress bar on a terminal; otherwise a line every tenth of the budget.
    struct Report {
        bar: Option<indicatif::ProgressBar>,
        quiet: bool,
        total: u64,
        started: Instant,
        recent: RefCell<VecDeque<f64>>,
        next_line: RefCell<u64>,
        interrupted: std::sync::Arc<std::sync::atomic::AtomicBool>,
        /// The step this process started from (not 0 after --resume), for steps per second.
        first_step: std::cell::Cell<Option<u64>>,
    }
    impl hsg::train::TrainProgress for Report {
        fn stop_requested(&self) -> bool {
            self.interrupted.load(std::sync::atomic::Ordering::Relaxed)
        }
        fn episode(&self, r: &hsg::train::EpisodeRecord) {
            let mut recent = self.recent.borrow_mut();
            recent.push_back(r.ret);
            if recent.len() > 20 {
                recent.pop_front();
            }
            let mean = recent.iter().sum::<f64>() / recent.len() as f64;
            let first = self.first_step.get().unwrap_or(r.step - r.length);
            self.first_step.set(Some(first));
            let rate = (r.step - first) as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
            let line = format!("episode {}  recent return {mean:.1}  {rate:.0} steps/s", r.episode);
            if let Some(bar) = &self.bar {
                bar.set_position(r.step);
                bar.set_message(line);
            } else if !self.quiet && r.step >= *self.next_line.borrow() {
                eprintln!("step {}/{}  {line}", r.step, self.total);
                *self.next_line.borrow_mut() += self.total / 10;
            }
        }
    }
    let config = match (&args.config, &args.resume) {
        (Some(path), _) => hsg::train::TrainConfig::read_with_overrides(path, &args.set)?,
        (None, Some(run)) => hsg::train::TrainConfig::read(&run.join("config.toml"))?,
        (None, None) => return Err(Error::Usage("hsg train needs --config FILE or --resume RUN".into())),
    };
    let interrupted = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = interrupted.clone();
    // Ctrl-C ends the current episode, writes a checkpoint and exits; a second one kills.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, std::sync::atomic::Ordering::Relaxed) {
            std::process::exit(130);
        }
    });
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(config.steps);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {msg}").expect("a valid template"),
        );
        bar
    });
    let report = Report {
        bar,
        quiet,
        total: config.steps,
        started: Instant::now(),
        recent: Default::default(),
        next_line: RefCell::new(0),
        interrupted,
        first_step: Default::default(),
    };
    let outcome = match &args.resume {
        Some(run) => hsg::train::resume(run, &report)?,
        None => hsg::train::train(&config, args.force, &report)?,
    };
    if let Some(bar) = &report.bar {
        bar.finish_and_clear();
    }
    let records = outcome.records;
    if outcome.stopped {
        eprintln!(
            "hsg: stopped at step {}; continue with: hsg train --resume {}",
            records.last().map_or(0, |r| r.step),
            args.resume.as_ref().unwrap_or(&config.run_dir).display()
        );
        return Ok(ExitCode::from(130));
    }
    if !quiet {
        let last: Vec<_> = records.iter().rev().take(20).collect();
        let mean = last.iter().map(|r| r.ret).sum::<f64>() / last.len().max(1) as f64;
        let seconds = report.started.elapsed().as_secs_f64();
        let steps = records.last().map_or(0, |r| r.step) - report.first_step.get().unwrap_or(0);
        eprintln!(
            "{} episodes, mean return of the last {}: {mean:.1}; {steps} steps in {seconds:.1} s ({:.0} steps/s) -> {}",
            records.len(),
            last.len(),
            steps as f64 / seconds.max(1e-9),
            args.resume.as_ref().unwrap_or(&config.run_dir).display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn eval(args: EvalArgs, quiet: bool) -> Result<(), Error> {
    let exploration = if args.as_trained {
        hsg::train::Exploration::AsTrained
    } else {
        hsg::train::Exploration::Epsilon(args.epsilon)
    };
    let networks = if args.best { hsg::train::Networks::Best } else { hsg::train::Networks::Final };
    let evaluation = hsg::train::evaluate_into(
        &args.run,
        args.episodes as usize,
        args.seed,
        exploration,
        args.meta_epsilon,
        networks,
        args.trajectories.as_deref(),
    )?;
    let path = args.output.clone().unwrap_or_else(|| args.run.join("eval.json"));
    hsg::io::write_json(&path, &evaluation)?;
    if args.json && !hsg::io::is_stdio(&path) {
        print!("{}", hsg::io::to_json(&evaluation));
    } else if !quiet {
        eprintln!(
            "{} episodes: mean return {:.1} +- {:.1}, success {:.0}% -> {}",
            evaluation.episodes,
            evaluation.mean_return,
            evaluation.stderr_return,
            100.0 * evaluation.success_rate,
            output_name(&path)
        );
    }
    Ok(())
}

/// `hsg report`: the runs' table, as markdown and CSV.
fn report(args: cli::ReportArgs, quiet: bool) -> Result<(), Error> {
    use hsg::report::table;
    let runs = args.runs.iter().map(|r| table::read_run(r)).collect::<Result<Vec<_>, _>>()?;
    hsg::io::write_atomic(&args.output.join("table.md"), table::markdown(&runs).as_bytes())?;
    hsg::io::write_atomic(&args.output.join("table.csv"), table::csv(&runs).as_bytes())?;
    let groups: Vec<(String, Vec<PathBuf>)> = table::by_config(&runs)
        .into_iter()
        .map(|(config, group)| (config, group.iter().map(|r| r.run.clone()).collect()))
        .collect();
    let curves = hsg::report::curves::curves(&groups)?;
    let demos = runs.iter().find_map(|r| hsg::report::curves::demos_return(&r.run));
    hsg::report::curves::draw(&curves, demos, &args.output)?;
    let option_figures = hsg::report::curves::draw_option_success(&groups, &args.output)?;
    // The map of the first run that has an abstract MDP: a flat baseline listed first has none.
    let mut map = false;
    for run in &runs {
        if hsg::report::map::draw_subgoal_map(&run.run, &args.output)? {
            map = true;
            break;
        }
    }
    if !quiet {
        let mut written = String::from("table.md, table.csv, curves.png/svg");
        if option_figures > 0 {
            written += &format!(", options-CONFIG.png/svg for {option_figures} configs");
        }
        if map {
            written += ", subgoals.png";
        }
        eprintln!("{} runs, {} configs -> {} ({written})", runs.len(), groups.len(), args.output.display());
    }
    Ok(())
}

/// `hsg sweep`: the jobs' commands, as lines or an sbatch script.
fn sweep(args: cli::SweepArgs, quiet: bool) -> Result<(), Error> {
    use hsg::train::sweep;
    let seeds = sweep::parse_seeds(&args.seeds)?;
    let hsg = match args.hsg {
        Some(path) => path,
        None => std::env::current_exe().map(|p| p.display().to_string()).unwrap_or_else(|_| "hsg".to_owned()),
    };
    let jobs = sweep::jobs(&hsg, &args.config, &seeds, &args.set, &args.runs)?;
    let text = match args.emit {
        cli::SweepEmit::Lines => sweep::job_lines(&jobs),
        cli::SweepEmit::Slurm => sweep::slurm_script(&jobs, &args.runs),
    };
    hsg::io::write_atomic(&args.output, text.as_bytes())?;
    if !quiet {
        eprintln!(
            "{} jobs ({} configs x {} seeds) -> {}",
            jobs.len(),
            args.config.len(),
            seeds.len(),
            output_name(&args.output)
        );
    }
    Ok(())
}

/// The completion script for `shell`, generated from the clap definitions, on stdout.
fn completions(shell: clap_complete::Shell) -> Result<(), Error> {
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut Cli::command(), "hsg", &mut script);
    hsg::io::write_atomic(Path::new("-"), &script)
}

/// The man page, generated from the clap definitions, on stdout.
fn man() -> Result<(), Error> {
    let mut page = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut page)
        .map_err(|source| Error::Write { path: "<stdout>".into(), source })?;
    hsg::io::write_atomic(Path::new("-"), &page)
}

/// How a summary names an output: `-` is stdout.
fn output_name(path: &Path) -> String {
    if hsg::io::is_stdio(path) {
        "stdout".to_owned()
    } else {
        path.display().to_string()
    }
}

fn simulator(env: SimEnv, rom: Option<&Path>) -> Result<Box<dyn Env>, Error> {
    match env {
        SimEnv::Room => Ok(Box::new(room::Room::new(room::RoomConfig::default()))),
        SimEnv::Antmaze => Ok(Box::new(antmaze::AntMaze::new(antmaze::AntMazeConfig::default()))),
        #[cfg(feature = "ale")]
        SimEnv::AleMontezumaRevenge => {
            let rom = env::ale::find_rom(rom)?;
            Ok(Box::new(env::ale::Ale::open(&rom, env::ale::AleConfig::default())?))
        }
        #[cfg(not(feature = "ale"))]
        SimEnv::AleMontezumaRevenge => {
            let _ = rom;
            Err(env::ale::not_built())
        }
    }
}

/// The actions of the first demonstration in `path`, for a simulator with actions `space`.
fn recorded_actions(path: &Path, space: &env::ActionSpace) -> Result<Vec<env::Action>, Error> {
    let demos = demo::read_demonstrations(path)?;
    let first = demos.first().ok_or_else(|| Error::Usage(format!("{}: no demonstration", path.display())))?;
    env::recorded_actions(first, space)
}

fn replay(args: ReplayArgs, quiet: bool) -> Result<(), Error> {
    let mut sim = simulator(args.env, args.rom.as_deref())?;
    let actions = recorded_actions(&args.actions, &sim.action_space())?;
    let source = demo::DemoSource { file: hsg::io::input_name(&args.actions).to_path_buf(), episode: None };
    let (trajectory, left) = env::replay(sim.as_mut(), &actions, args.seed, source)?;
    trajectory.write(&args.output, None)?;
    if !quiet {
        let reward = trajectory
            .column_index("reward")
            .map_or(0.0, |c| (0..trajectory.len()).map(|t| trajectory.row(t)[c]).sum());
        eprintln!("{} steps, return {reward} -> {}", trajectory.len(), output_name(&args.output));
        if left > 0 {
            eprintln!("hsg: note: the episode ended with {left} recorded actions left unplayed");
        }
    }
    Ok(())
}

fn render(args: RenderArgs, quiet: bool) -> Result<(), Error> {
    if args.scale == 0 || args.scale > 16 || args.every == 0 {
        return Err(Error::Parameter {
            name: "--scale/--every".into(),
            message: "--scale must be 1..=16 and --every at least 1".into(),
        });
    }
    if let Some(actions) = &args.actions {
        let written = if let SimEnv::Antmaze = args.env {
            // The robot itself, not the maze: a 3-D view of 80 x 60 pixels per unit of --scale.
            let mut sim = antmaze::AntMaze::new(antmaze::AntMazeConfig::default());
            let (w, h) = (80 * args.scale, 60 * args.scale);
            write_frames(&mut sim, &args, actions, |sim| antmaze::render::robot_view(sim, w, h))?
        } else {
            let mut sim = simulator(args.env, args.rom.as_deref())?;
            write_frames(sim.as_mut(), &args, actions, |sim| {
                hsg::report::Canvas::from_frame(&sim.render(), args.scale)
            })?
        };
        if !quiet {
            eprintln!("{written} frames -> {}", args.output.display());
        }
        return Ok(());
    }
    let mut paths = Vec::new();
    for path in &args.demos {
        for d in demo::read_demonstrations(path)? {
            let set = FeatureSet::select(std::slice::from_ref(&d), Some(&["x".into(), "y".into()]))?;
            paths.push(set.demos[0].values.chunks_exact(2).map(|p| (p[0], p[1])).collect());
        }
    }
    let mut subgoals = Vec::new();
    if let Some(path) = &args.subgoals {
        let file = tsc::SubgoalsFile::read(path)?;
        for factor in file.factors.iter().filter(|f| f.features == ["x", "y"]) {
            subgoals.extend(factor.subgoals.iter().map(|s| (s.center[0], s.center[1])));
        }
    }
    match args.env {
        SimEnv::Antmaze => antmaze::render::maze_plot(&paths, &subgoals, 4.0 * args.scale as f64),
        _ => room::render::trajectories(&paths, &subgoals, args.scale),
    }
    .save_png(&args.output)?;
    if !quiet {
        eprintln!("{} trajectories, {} subgoals -> {}", paths.len(), subgoals.len(), args.output.display());
    }
    Ok(())
}

/// `hsg render --actions FILE`: plays the recorded actions after `reset(--seed)` and writes
/// every `--every`-th frame as `draw` draws it; returns the frames written.
fn write_frames<E: Env + ?Sized>(
    sim: &mut E,
    args: &RenderArgs,
    actions: &Path,
    draw: impl Fn(&E) -> hsg::report::Canvas,
) -> Result<usize, Error> {
    let actions = recorded_actions(actions, &sim.action_space())?;
    sim.reset(args.seed);
    let mut written = 0;
    for (t, a) in actions.iter().enumerate() {
        if t % args.every == 0 {
            draw(sim).save_png(&args.output.join(format!("frame_{t:05}.png")))?;
            written += 1;
        }
        if sim.step(a).map_err(|e| Error::Usage(e.to_string()))?.done() {
            break;
        }
    }
    Ok(written)
}
