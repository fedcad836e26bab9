//! `hsg report`'s subgoal map: the abstract MDP's position subgoals (the options' targets on the
//! factor of `x` and `y`) drawn over the simulator the runs trained in, with the demonstrations'
//! paths, from the files the first run's config.toml names (`amdp`, `demos`).

use std::path::{Path, PathBuf};

use crate::amdp::AbstractMdp;
use crate::env::Simulator;
use crate::error::Result;

/// Draws `dir/subgoals.png` for `run` when its config names an amdp.json of `room`, the real game
/// (drawn over the room, whose coordinates it shares) or `antmaze`; returns whether it drew one (a
/// flat run has no amdp.json).
pub fn draw_subgoal_map(run: &Path, dir: &Path) -> Result<bool> {
    let Some(config) =
        std::fs::read_to_string(run.join("config.toml")).ok().and_then(|t| t.parse::<toml::Table>().ok())
    else {
        return Ok(false);
    };
    let path = |key: &str| config.get(key).and_then(|v| v.as_str()).map(PathBuf::from);
    let Some(amdp_path) = path("amdp").filter(|p| p.is_file()) else { return Ok(false) };
    let amdp = AbstractMdp::read(&amdp_path)?;
    let Some(position) = amdp.factors.iter().position(|f| f.features == ["x", "y"]) else { return Ok(false) };
    let subgoals: Vec<(f64, f64)> =
        amdp.options.iter().filter(|o| o.factor == position).map(|o| (o.target[0], o.target[1])).collect();
    let mut paths = Vec::new();
    if let Some(folder) = path("demos") {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map(|d| {
                d.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "csv"))
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
        for demo in crate::demo::read_all(&files)? {
            if let (Some(x), Some(y)) = (demo.column_index("x"), demo.column_index("y")) {
                paths.push((0..demo.len()).map(|t| (demo.row(t)[x], demo.row(t)[y])).collect());
            }
        }
    }
    let canvas = match amdp.binding.env {
        Simulator::Room | Simulator::Ale => crate::env::room::render::trajectories(&paths, &subgoals, 2),
        Simulator::AntMaze => crate::env::antmaze::render::maze_plot(&paths, &subgoals, 8.0),
    };
    canvas.save_png(&dir.join("subgoals.png"))?;
    Ok(true)
}
