//! `hsg demos`, `hsg extract`, `hsg segment` and `hsg build`: from demonstrations to an
//! abstract MDP, one stage a command.

use std::path::PathBuf;

use super::{output_name, Outcome};
use crate::cli::{BuildArgs, DemoEnv, DemosArgs, ExtractArgs, FactorArgs, SegmentArgs};
use crate::demo::{self, waypoints, Demonstration};
use crate::env::{ale, antmaze, chain, room, Simulator};
use crate::error::{Error, Result};
use crate::features::{identify_factors, select_features, Factor, FactorParams, FactorSet, FeatureSet, SelectParams};
use crate::progress::Progress;
use crate::tsc::{self, TscParams};

/// `hsg demos`: a simulator's expert's demonstrations, or the waypoint generator's.
pub fn demos(args: DemosArgs) -> Result<Outcome> {
    if args.every.is_some() && args.env != DemoEnv::Expert(Simulator::AntMaze) {
        return Err(Error::Usage("--every applies to --env antmaze only".into()));
    }
    if args.rom.is_some() && args.env != DemoEnv::Expert(Simulator::Ale) {
        return Err(Error::Usage("--rom applies to --env ale:montezuma_revenge only".into()));
    }
    if (args.noise.is_some() || args.speed.is_some()) && args.env != DemoEnv::Waypoints {
        return Err(Error::Usage("--noise and --speed apply to --env waypoints only".into()));
    }
    let demos = match args.env {
        DemoEnv::Expert(Simulator::AntMaze) => {
            antmaze::expert::demonstrations(args.n, args.seed, args.every.unwrap_or(5))?
        }
        DemoEnv::Expert(Simulator::Ale) => ale::demonstrations(args.n, args.seed, args.rom.as_deref())?,
        DemoEnv::Expert(Simulator::Room) => room::expert::demonstrations(args.n, args.seed)?,
        DemoEnv::Expert(Simulator::Chain) => chain::demonstrations(args.n, args.seed)?,
        DemoEnv::Waypoints => waypoint_demos(&args)?,
    };
    for demo in &demos {
        demo.write(&args.output.join(&demo.source.file), None)?;
    }
    Ok(Outcome::summary(format!("{} demonstrations -> {}", demos.len(), args.output.display())))
}

/// The waypoint generator's demonstrations; their ground truth goes to `truth.json`.
fn waypoint_demos(args: &DemosArgs) -> Result<Vec<Demonstration>> {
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
    let (demos, truth): (Vec<_>, Vec<_>) = waypoints::generate(&params).into_iter().unzip();
    let truth: Vec<_> =
        demos.iter().zip(&truth).map(|(d, t)| serde_json::json!({ "file": d.source.file, "truth": t })).collect();
    crate::io::write_json(&args.output.join("truth.json"), &serde_json::json!({ "params": params, "demos": truth }))?;
    Ok(demos)
}

/// What `extract` and `segment` start from.
struct Loaded {
    demos: Vec<Demonstration>,
    features: FeatureSet,
    factors: Vec<Factor>,
    /// What was chosen when the user named no features, a line each.
    chosen: Vec<String>,
}

/// Loads the demos, selects features and settles the factors, as `extract` and `segment` share.
fn load(paths: &[PathBuf], args: &FactorArgs) -> Result<Loaded> {
    settle(demo::read_all(paths)?, args)
}

/// Selects the features of `demos` and settles their factors as `args` say.
fn settle(demos: Vec<Demonstration>, args: &FactorArgs) -> Result<Loaded> {
    if let Some(path) = &args.factors {
        let set = FactorSet::read(path)?;
        if let Some(first) = demos.first() {
            let available: Vec<String> = first.observation_columns().into_iter().map(str::to_owned).collect();
            set.check_features(path, &available)?;
        }
        let features = FeatureSet::select(&demos, Some(&set.features()))?;
        return Ok(Loaded { demos, features, factors: set.factors, chosen: Vec::new() });
    }
    let (features, chosen) = match args.features.as_deref() {
        Some(names) => (FeatureSet::select(&demos, Some(names))?, Vec::new()),
        None => {
            let all = FeatureSet::select(&demos, None)?;
            let rewards: Option<Vec<Vec<f64>>> = demos
                .iter()
                .map(|d| d.column_index("reward").map(|c| (0..d.len()).map(|t| d.row(t)[c]).collect()))
                .collect();
            let selection = select_features(&all, rewards.as_deref(), &SelectParams::default())?;
            (FeatureSet::select(&demos, Some(&selection.kept))?, selection.lines())
        }
    };
    let params = FactorParams { window: args.cooccur_window, threshold: args.cooccur_threshold };
    let factors = identify_factors(&features, &params)?;
    Ok(Loaded { demos, features, factors, chosen })
}

/// `hsg extract`: each demo's selected features as a CSV, and factors.json.
pub fn extract(args: ExtractArgs) -> Result<Outcome> {
    let Loaded { demos, features, factors, chosen } = load(&args.demos, &args.factors)?;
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
    let groups: Vec<String> = factors.iter().map(|f| format!("({})", f.features.join(", "))).collect();
    Ok(Outcome::summary(with_choice(
        chosen,
        format!(
            "{} demonstrations -> {}; factors {} -> {}",
            demos.len(),
            args.output.display(),
            groups.join(" "),
            factors_path.display()
        ),
    )))
}

/// The feature choice's lines, then `summary`.
fn with_choice(chosen: Vec<String>, summary: String) -> String {
    chosen.into_iter().chain([summary]).collect::<Vec<_>>().join("\n")
}

/// `demos/a.csv` -> `a.csv`; episode 3 of it -> `a_ep3.csv`.
fn features_file_name(source: &demo::DemoSource) -> String {
    let stem = source.file.file_stem().map_or("demo".into(), |s| s.to_string_lossy().into_owned());
    match source.episode {
        Some(e) => format!("{stem}_ep{e}.csv"),
        None => format!("{stem}.csv"),
    }
}

/// `hsg segment`: TSC per factor, subgoals.json.
pub fn segment(args: SegmentArgs, progress: &dyn Progress) -> Result<Outcome> {
    // The parameters are checked before any file is read.
    tsc_params(&args).check()?;
    let (subgoals, chosen) = segment_demonstrations(demo::read_all(&args.demos)?, &args, progress)?;
    subgoals.write(&args.output)?;
    if args.json && !crate::io::is_stdio(&args.output) {
        return Ok(Outcome { stdout: Some(subgoals.to_json()), ..Outcome::default() });
    }
    let per_factor: Vec<String> = subgoals.factors.iter().map(|f| format!("{} {}", f.subgoals.len(), f.name)).collect();
    Ok(Outcome::summary(with_choice(
        chosen,
        format!(
            "{} demonstrations, {} factors: {} subgoals ({}) -> {}",
            subgoals.demos.len(),
            subgoals.factors.len(),
            subgoals.subgoals().count(),
            per_factor.join(", "),
            output_name(&args.output)
        ),
    )))
}

/// TSC's parameters as `hsg segment`'s flags set them.
fn tsc_params(args: &SegmentArgs) -> TscParams {
    TscParams {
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
    }
}

/// What `hsg segment` computes of demonstrations read already (`args.demos` is not read):
/// the subgoals, and the feature choice's lines when `args` names no features. Python's
/// `hsg.segment` calls this on arrays, so both give the same numbers.
pub fn segment_demonstrations(
    demos: Vec<Demonstration>,
    args: &SegmentArgs,
    progress: &dyn Progress,
) -> Result<(tsc::SubgoalsFile, Vec<String>)> {
    let params = tsc_params(args);
    params.check()?;
    let Loaded { features, factors, chosen, .. } = settle(demos, &args.factors)?;
    Ok((tsc::segment(&features, &factors, &params, progress)?, chosen))
}

/// `hsg build`: the abstract MDP of a subgoals.json over a simulator, amdp.json.
pub fn build(args: BuildArgs) -> Result<Outcome> {
    let subgoals = tsc::SubgoalsFile::read(&args.subgoals)?;
    let mut sim = args.env.open_default(args.rom.as_deref())?;
    let params = crate::amdp::BuildParams::for_env(args.env);
    let params = crate::amdp::BuildParams {
        threshold: args.threshold.unwrap_or(params.threshold),
        distance_scale: args.distance_scale.unwrap_or(params.distance_scale),
        bonus: args.bonus.unwrap_or(params.bonus),
        goal_snap: !args.no_goal_snap,
        ground_snap: !args.no_ground_snap,
    };
    let amdp = crate::amdp::build(&subgoals, &args.subgoals, sim.as_mut(), args.env, &params)?;
    amdp.write(&args.output)?;
    let notes = crate::amdp::idle_factors(&subgoals)
        .into_iter()
        .map(|(name, times)| {
            format!(
                "note: factor {name} multiplies the {} abstract states by {times}, and the demos' choices never depend on it: \
                 segment without it (--features, --factors) for a smaller table",
                amdp.n_states()
            )
        })
        .collect();
    Ok(Outcome {
        notes,
        ..Outcome::summary(format!(
            "{} factors, {} abstract states, {} options, {} demo option sequences -> {}",
            amdp.factors.len(),
            amdp.n_states(),
            amdp.options.len(),
            amdp.demo_options.len(),
            output_name(&args.output)
        ))
    })
}
