//! `hsg replay` and `hsg render`: recorded actions played in a simulator, as a trajectory CSV or
//! as pictures.

use std::path::Path;

use super::{output_name, Outcome};
use crate::cli::{RenderArgs, ReplayArgs};
use crate::demo;
use crate::env::{self, antmaze, Env, Simulator};
use crate::error::{Error, Result};
use crate::features::FeatureSet;
use crate::report::map::Map;
use crate::tsc;

/// The actions of the first demonstration in `path`, for a simulator with actions `space`.
fn recorded_actions(path: &Path, space: &env::ActionSpace) -> Result<Vec<env::Action>> {
    let demos = demo::read_demonstrations(path)?;
    let first = demos.first().ok_or_else(|| Error::Usage(format!("{}: no demonstration", path.display())))?;
    env::recorded_actions(first, space)
}

/// `hsg replay`: the trajectory of recorded actions, as a demonstration CSV.
pub fn replay(args: ReplayArgs) -> Result<Outcome> {
    let mut sim = args.env.open_default(args.rom.as_deref())?;
    let actions = recorded_actions(&args.actions, &sim.action_space())?;
    let source = demo::DemoSource { file: crate::io::input_name(&args.actions).to_path_buf(), episode: None };
    let (trajectory, left) = env::replay(sim.as_mut(), &actions, args.seed, source)?;
    trajectory.write(&args.output, None)?;
    let reward =
        trajectory.column_index("reward").map_or(0.0, |c| (0..trajectory.len()).map(|t| trajectory.row(t)[c]).sum());
    let mut summary = format!("{} steps, return {reward} -> {}", trajectory.len(), output_name(&args.output));
    if left > 0 {
        summary += &format!("\nhsg: note: the episode ended with {left} recorded actions left unplayed");
    }
    Ok(Outcome::summary(summary))
}

/// `hsg render`: frames of recorded actions, or the demos' paths over the simulator's map.
pub fn render(args: RenderArgs) -> Result<Outcome> {
    if args.scale == 0 || args.scale > 16 || args.every == 0 {
        return Err(Error::Parameter {
            name: "--scale/--every".into(),
            message: "--scale must be 1..=16 and --every at least 1".into(),
        });
    }
    if let Some(actions) = &args.actions {
        let written = if args.env == Simulator::AntMaze {
            // The robot itself, not the maze: a 3-D view of 80 x 60 pixels per unit of --scale.
            let mut sim = antmaze::AntMaze::new(antmaze::AntMazeConfig::default());
            let (w, h) = (80 * args.scale, 60 * args.scale);
            write_frames(&mut sim, &args, actions, |sim| antmaze::render::robot_view(sim, w, h))?
        } else {
            let mut sim = args.env.open_default(args.rom.as_deref())?;
            write_frames(sim.as_mut(), &args, actions, |sim| {
                crate::report::Canvas::from_frame(&sim.render(), args.scale)
            })?
        };
        return Ok(Outcome::summary(format!("{written} frames -> {}", args.output.display())));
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
    let map = Map::of(args.env, args.scale, 4.0 * args.scale as f64).ok_or_else(|| {
        Error::Usage("the chain has no map to draw paths on (--actions FILE draws its frames)".into())
    })?;
    map.draw(&paths, &subgoals).save_png(&args.output)?;
    Ok(Outcome::summary(format!(
        "{} trajectories, {} subgoals -> {}",
        paths.len(),
        subgoals.len(),
        args.output.display()
    )))
}

/// `hsg render --actions FILE`: plays the recorded actions after `reset(--seed)` and writes
/// every `--every`-th frame as `draw` draws it; returns the frames written.
fn write_frames<E: Env + ?Sized>(
    sim: &mut E,
    args: &RenderArgs,
    actions: &Path,
    draw: impl Fn(&E) -> crate::report::Canvas,
) -> Result<usize> {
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
