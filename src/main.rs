//! The `hsg` binary: parse the command line, call the library, map errors to exit codes
//! (2 for bad input or usage, 1 for failures at run time).

mod cli;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;
use hsg::demo::{self, waypoints, Demonstration};
use hsg::features::{identify_factors, Factor, FactorParams, FactorSet, FeatureSet};
use hsg::progress::Progress;
use hsg::tsc::{self, TscParams};
use hsg::Error;

use cli::{Cli, Command, DemoEnv, DemosArgs, ExtractArgs, FactorArgs, SegmentArgs};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let reporter = StageReporter {
        show: !cli.quiet && std::io::stderr().is_terminal(),
    };
    let result = match cli.command {
        Command::Extract(args) => extract(args, cli.quiet),
        Command::Segment(args) => segment(args, cli.quiet, &reporter),
        Command::Demos(args) => demos(args, cli.quiet),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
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
fn load(
    paths: &[PathBuf],
    args: &FactorArgs,
) -> Result<(Vec<Demonstration>, FeatureSet, Vec<Factor>), Error> {
    let demos = demo::read_all(paths)?;
    if let Some(path) = &args.factors {
        let set = FactorSet::read(path)?;
        if let Some(first) = demos.first() {
            let available: Vec<String> = first
                .observation_columns()
                .into_iter()
                .map(str::to_owned)
                .collect();
            set.check_features(path, &available)?;
        }
        let features = FeatureSet::select(&demos, Some(&set.features()))?;
        return Ok((demos, features, set.factors));
    }
    let features = FeatureSet::select(&demos, args.features.as_deref())?;
    let params = FactorParams {
        window: args.cooccur_window,
        threshold: args.cooccur_threshold,
    };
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
        let groups: Vec<String> = factors
            .iter()
            .map(|f| format!("({})", f.features.join(", ")))
            .collect();
        println!(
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
    let stem = source
        .file
        .file_stem()
        .map_or("demo".into(), |s| s.to_string_lossy().into_owned());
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
        tol: args.tol,
        max_iter: args.max_iter,
        ..TscParams::default()
    };
    params.check()?;
    let (_, features, factors) = load(&args.demos, &args.factors)?;
    let subgoals = tsc::segment(&features, &factors, &params, progress)?;
    subgoals.write(&args.output)?;
    if args.json {
        print!("{}", subgoals.to_json());
    } else if !quiet {
        let per_factor: Vec<String> = subgoals
            .factors
            .iter()
            .map(|f| format!("{} {}", f.subgoals.len(), f.name))
            .collect();
        println!(
            "{} demonstrations, {} factors: {} subgoals ({}) -> {}",
            subgoals.demos.len(),
            subgoals.factors.len(),
            subgoals.subgoals().count(),
            per_factor.join(", "),
            args.output.display()
        );
    }
    Ok(())
}

fn demos(args: DemosArgs, quiet: bool) -> Result<(), Error> {
    match args.env {
        DemoEnv::Waypoints => {
            if !(args.noise.is_finite() && args.noise >= 0.0) {
                return Err(Error::Parameter {
                    name: "--noise".into(),
                    message: format!("must be >= 0, got {}", args.noise),
                });
            }
            let &[lo, hi] = args.speed.as_slice() else {
                return Err(Error::Parameter {
                    name: "--speed".into(),
                    message: "expected two numbers, MIN,MAX".into(),
                });
            };
            if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
                return Err(Error::Parameter {
                    name: "--speed".into(),
                    message: format!("expected 0 < MIN <= MAX, got {lo},{hi}"),
                });
            }
            let params = waypoints::WaypointParams {
                n: args.n,
                seed: args.seed,
                noise: args.noise,
                speed: (lo, hi),
                ..Default::default()
            };
            let generated = waypoints::generate(&params);
            let mut truth = Vec::new();
            for (demo, t) in &generated {
                let name = demo.source.file.clone();
                demo.write(&args.output.join(&name), None)?;
                truth.push(serde_json::json!({ "file": name, "truth": t }));
            }
            let json = serde_json::to_string_pretty(
                &serde_json::json!({ "params": params, "demos": truth }),
            )
            .expect("truth serialises");
            hsg::io::write_atomic(
                &args.output.join("truth.json"),
                format!("{json}\n").as_bytes(),
            )?;
            if !quiet {
                println!(
                    "{} waypoint demonstrations -> {}",
                    generated.len(),
                    display(&args.output)
                );
            }
        }
    }
    Ok(())
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
