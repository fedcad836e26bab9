//! `hsg report`'s maps: the abstract MDP's position subgoals (the options' targets on the factor
//! of `x` and `y`) drawn over the simulator the runs trained in, with the demonstrations' paths,
//! from the files the first run's config.toml names (`amdp`, `demos`); and per evaluated run its
//! greedy route (eval.json's `route`) as arrows from subgoal to subgoal.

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
        Simulator::Chain => return Ok(false), // no x, y factor: returned above
    };
    canvas.save_png(&dir.join("subgoals.png"))?;
    Ok(true)
}

/// Draws `dir/route-NAME.png` for `run` (named NAME) when its eval.json holds a greedy route over
/// an amdp.json with a position factor: an arrow from each state's position subgoal to the
/// option's, as wide as the option's eval calls from there are many, green where they all
/// reached and red where none did (grey: no call); an option of another factor (the key) is a
/// ring at the state's position. Returns whether it drew one.
pub fn draw_route_map(run: &Path, dir: &Path) -> Result<bool> {
    let Some(config) =
        std::fs::read_to_string(run.join("config.toml")).ok().and_then(|t| t.parse::<toml::Table>().ok())
    else {
        return Ok(false);
    };
    let Some(amdp_path) = config.get("amdp").and_then(|v| v.as_str()).map(PathBuf::from).filter(|p| p.is_file()) else {
        return Ok(false);
    };
    let eval_path = run.join("eval.json");
    if !eval_path.is_file() {
        return Ok(false);
    }
    let eval: serde_json::Value = crate::io::read_json(&eval_path)?;
    let Some(route) = eval.get("route").and_then(|r| r.as_array()).filter(|r| !r.is_empty()) else { return Ok(false) };
    let amdp = AbstractMdp::read(&amdp_path)?;
    let Some(position) = amdp.factors.iter().position(|f| f.features == ["x", "y"]) else { return Ok(false) };
    let target = |id: &str| amdp.option(id).filter(|o| o.factor == position).map(|o| (o.target[0], o.target[1]));
    let subgoals: Vec<(f64, f64)> = amdp.options.iter().filter_map(|o| target(&o.id)).collect();
    let (room_scale, maze_scale) = (3, 12.0);
    let mut canvas = match amdp.binding.env {
        Simulator::Room | Simulator::Ale => crate::env::room::render::trajectories(&[], &subgoals, room_scale),
        Simulator::AntMaze => crate::env::antmaze::render::maze_plot(&[], &subgoals, maze_scale),
        Simulator::Chain => return Ok(false), // no x, y factor: returned above
    };
    let pixel = |p| match amdp.binding.env {
        Simulator::Room | Simulator::Ale | Simulator::Chain => crate::env::room::render::point(p, room_scale),
        Simulator::AntMaze => crate::env::antmaze::render::point(p, maze_scale),
    };
    let calls = |step: &serde_json::Value| -> (f64, f64) {
        let ends = step.get("eval").and_then(|e| e.as_object());
        let count = |key: Option<&str>| {
            ends.map_or(0.0, |e| {
                e.iter().filter(|(k, _)| key.is_none_or(|key| k.as_str() == key)).filter_map(|(_, v)| v.as_f64()).sum()
            })
        };
        (count(None), count(Some("reached")))
    };
    let most = route.iter().map(|s| calls(s).0).fold(1.0, f64::max);
    for step in route {
        let (Some(state), Some(option)) =
            (step.get("state").and_then(|s| s.as_str()), step.get("option").and_then(|o| o.as_str()))
        else {
            continue;
        };
        // The position the state names (its position factor's subgoal), if it names one.
        let Some(from) = state.split(' ').nth(position).and_then(target) else { continue };
        let (total, reached) = calls(step);
        let colour = if total == 0.0 {
            [150, 150, 150]
        } else {
            let r = reached / total;
            [(230.0 * (1.0 - r)) as u8 + 20, (200.0 * r) as u8 + 20, 40]
        };
        let width = 2.0 + 6.0 * total / most;
        match target(option) {
            Some(to) => canvas.arrow(pixel(from), pixel(to), width, colour),
            None => {
                let (x, y) = pixel(from);
                canvas.disc(x, y, 4.0 + width, colour);
                canvas.disc(x, y, 4.0, [0, 0, 0]);
            }
        }
    }
    let name = run.file_name().map_or("run".into(), |n| n.to_string_lossy().into_owned());
    canvas.save_png(&dir.join(format!("route-{name}.png")))?;
    Ok(true)
}
