//! The U-shaped maze: rllab's 5 x 5 U-maze layout with D4RL's cell size of 4 m, turned so that
//! the start is bottom right and the goal bottom left, as in the seed paper's Figure 3.
//!
//! ```text
//!   row 0   # # # # #        y
//!   row 1   # . . . #        ^
//!   row 2   # . # . #        |
//!   row 3   # G # S #        +--> x
//!   row 4   # # # # #
//! ```
//!
//! Cell (row, col) has its centre at x = 4 (col - 3), y = 4 (3 - row): the start S is (0, 0) and
//! the goal G is (-8, 0). The route runs 8 m up, 8 m left and 8 m down (24 m, two turns); at the
//! expert's 0.4-0.6 m/s that is 1,000-1,500 control steps.

use rapier3d::prelude::*;

use super::ant::WORLD_GROUP;

/// Side of a cell in metres.
pub const CELL: f64 = 4.0;
/// Wall height in metres: HIRO's maze's 4 m, so that no hop clears a wall (with no ceiling on
/// the healthy height the ant hopped over 1 m walls; random actions toss its torso to 2.2 m).
pub const WALL_HEIGHT: f64 = 4.0;
/// The layout, row 0 at the top; `#` is a wall.
pub const LAYOUT: [&str; 5] = ["#####", "#...#", "#.#.#", "#G#S#", "#####"];
/// Where the torso starts.
pub const START: (f64, f64) = (0.0, 0.0);
/// The goal point: reward 1 within [`GOAL_RADIUS`] of it.
pub const GOAL: (f64, f64) = (-8.0, 0.0);
/// Reach radius of the goal (the seed paper's 0.5).
pub const GOAL_RADIUS: f64 = 0.5;
/// The route's corners, cell centres from the start to the goal.
pub const ROUTE: [(f64, f64); 4] = [(0.0, 0.0), (0.0, 8.0), (-8.0, 8.0), (-8.0, 0.0)];

/// Centre of cell (`row`, `col`).
pub fn cell_centre(row: usize, col: usize) -> (f64, f64) {
    (CELL * (col as f64 - 3.0), CELL * (3.0 - row as f64))
}

/// The walls as axis-aligned boxes (x0, y0, x1, y1); runs of wall cells in a row are one box.
pub fn wall_boxes() -> Vec<[f64; 4]> {
    let mut boxes = Vec::new();
    for (row, line) in LAYOUT.iter().enumerate() {
        let cells: Vec<bool> = line.chars().map(|c| c == '#').collect();
        let mut col = 0;
        while col < cells.len() {
            if !cells[col] {
                col += 1;
                continue;
            }
            let first = col;
            while col < cells.len() && cells[col] {
                col += 1;
            }
            let (x0, y) = cell_centre(row, first);
            let (x1, _) = cell_centre(row, col - 1);
            boxes.push([x0 - CELL / 2.0, y - CELL / 2.0, x1 + CELL / 2.0, y + CELL / 2.0]);
        }
    }
    boxes
}

/// The maze's bounding box (x0, y0, x1, y1), walls included.
pub fn bounds() -> [f64; 4] {
    let (x0, y1) = cell_centre(0, 0);
    let (x1, y0) = cell_centre(LAYOUT.len() - 1, LAYOUT[0].len() - 1);
    [x0 - CELL / 2.0, y0 - CELL / 2.0, x1 + CELL / 2.0, y1 + CELL / 2.0]
}

/// True when (x, y) lies inside a wall box.
pub fn in_wall(x: f64, y: f64) -> bool {
    wall_boxes().iter().any(|b| b[0] <= x && x <= b[2] && b[1] <= y && y <= b[3])
}

/// Adds the ground (friction 1) and the walls to `world` as fixed colliders.
pub fn add_maze(world: &mut PhysicsWorld) {
    let groups = InteractionGroups::new(WORLD_GROUP, Group::ALL, InteractionTestMode::And);
    let [x0, y0, x1, y1] = bounds();
    let ground = ColliderBuilder::cuboid(((x1 - x0) / 2.0) as f32, ((y1 - y0) / 2.0) as f32, 0.5)
        .translation(Vector::new(((x0 + x1) / 2.0) as f32, ((y0 + y1) / 2.0) as f32, -0.5))
        .friction(1.0)
        .collision_groups(groups);
    world.insert_collider(ground, None);
    for [x0, y0, x1, y1] in wall_boxes() {
        let wall =
            ColliderBuilder::cuboid(((x1 - x0) / 2.0) as f32, ((y1 - y0) / 2.0) as f32, (WALL_HEIGHT / 2.0) as f32)
                .translation(Vector::new(
                    ((x0 + x1) / 2.0) as f32,
                    ((y0 + y1) / 2.0) as f32,
                    (WALL_HEIGHT / 2.0) as f32,
                ))
                .friction(1.0)
                .collision_groups(groups);
        world.insert_collider(wall, None);
    }
}
