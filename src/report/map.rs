//! `hsg report`'s maps: the abstract MDP's position subgoals (the options' targets on the factor
//! of `x` and `y`) drawn over the simulator the runs trained in, with the demonstrations' paths,
//! from the files the first run's config.toml names (`amdp`, `demos`); and per evaluated run its
//! greedy route (eval.json's `route`) as arrows from subgoal to subgoal.

use std::path::{Path, PathBuf};

use super::Canvas;
use crate::amdp::AbstractMdp;
use crate::env::{antmaze, room, Simulator};
use crate::error::Result;

/// A simulator's map of positions (x, y) at a scale, the one place that tells the simulators'
/// maps apart: the room's (which the real game shares) at pixels per frame pixel, the maze's at
/// pixels per metre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Map {
    /// The room, this many pixels per frame pixel.
    Room(usize),
    /// The maze, this many pixels per metre.
    Maze(f64),
}

impl Map {
    /// `env`'s map at `room_scale` or `maze_scale`; `None` for a simulator without positions to
    /// draw (the chain).
    pub fn of(env: Simulator, room_scale: usize, maze_scale: f64) -> Option<Map> {
        match env {
            Simulator::Room | Simulator::Ale => Some(Map::Room(room_scale)),
            Simulator::AntMaze => Some(Map::Maze(maze_scale)),
            Simulator::Chain => None,
        }
    }

    /// The map with `paths` drawn as lines and `subgoals` as dots.
    pub fn draw(self, paths: &[Vec<(f64, f64)>], subgoals: &[(f64, f64)]) -> Canvas {
        match self {
            Map::Room(scale) => room::render::trajectories(paths, subgoals, scale),
            Map::Maze(scale) => antmaze::render::maze_plot(paths, subgoals, scale),
        }
    }

    /// Where position `p` is drawn.
    pub fn pixel(self, p: (f64, f64)) -> (f64, f64) {
        match self {
            Map::Room(scale) => room::render::point(p, scale),
            Map::Maze(scale) => antmaze::render::point(p, scale),
        }
    }
}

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
    let Some(map) = Map::of(amdp.binding.env, 2, 8.0) else { return Ok(false) };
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
    map.draw(&paths, &subgoals).save_png(&dir.join("subgoals.png"))?;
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
    let Some(map) = Map::of(amdp.binding.env, 3, 12.0) else { return Ok(false) };
    let target = |id: &str| amdp.option(id).filter(|o| o.factor == position).map(|o| (o.target[0], o.target[1]));
    let subgoals: Vec<(f64, f64)> = amdp.options.iter().filter_map(|o| target(&o.id)).collect();
    let mut canvas = map.draw(&[], &subgoals);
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
            Some(to) => canvas.arrow(map.pixel(from), map.pixel(to), width, colour),
            None => {
                let (x, y) = map.pixel(from);
                canvas.disc(x, y, 4.0 + width, colour);
                canvas.disc(x, y, 4.0, [0, 0, 0]);
            }
        }
    }
    let name = run.file_name().map_or("run".into(), |n| n.to_string_lossy().into_owned());
    canvas.save_png(&dir.join(format!("route-{name}.png")))?;
    Ok(true)
}
