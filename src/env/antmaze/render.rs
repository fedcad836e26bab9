//! Pictures of the ant maze: the maze from above with demonstration paths and subgoals (the
//! seed paper's Figure 3), and the robot itself in a simple 3-D projection so a person can see
//! it walk.

use rapier3d::prelude::*;

use super::maze::{self, GOAL, GOAL_RADIUS, START};
use super::AntMaze;
use crate::report::{Canvas, Rgb, PALETTE};

const FLOOR: Rgb = [236, 232, 220];
const WALL: Rgb = [90, 90, 100];
const GOAL_COLOUR: Rgb = [40, 170, 70];
const START_COLOUR: Rgb = [60, 110, 220];
const SUBGOAL: Rgb = [230, 20, 20];
const TORSO: Rgb = [200, 120, 50];
const LEG: Rgb = [150, 80, 30];
const SHADOW: Rgb = [190, 186, 176];
const GRID: Rgb = [205, 200, 188];

/// The maze seen from above, `scale` pixels per metre, with each path (torso x, y per step) as a
/// Where the maze's point `(x, y)` (metres) is drawn at `scale` pixels per metre.
pub fn point((x, y): (f64, f64), scale: f64) -> (f64, f64) {
    let [x0, _, _, y1] = maze::bounds();
    ((x - x0) * scale, (y1 - y) * scale)
}

/// line and each subgoal (x, y) as a red dot with a ring of the reach radius.
pub fn maze_plot(paths: &[Vec<(f64, f64)>], subgoals: &[(f64, f64)], scale: f64) -> Canvas {
    let [x0, y0, x1, y1] = maze::bounds();
    let (w, h) = (((x1 - x0) * scale).ceil() as usize, ((y1 - y0) * scale).ceil() as usize);
    let mut c = Canvas::new(w, h, FLOOR);
    let px = |p| point(p, scale);
    for [bx0, by0, bx1, by1] in maze::wall_boxes() {
        let (a, b) = (px((bx0, by1)), px((bx1, by0)));
        c.rect(a.0, a.1, b.0 - 1.0, b.1 - 1.0, WALL);
    }
    let (gx, gy) = px(GOAL);
    c.disc(gx, gy, GOAL_RADIUS * scale, GOAL_COLOUR);
    let (sx, sy) = px(START);
    c.disc(sx, sy, 0.25 * scale, START_COLOUR);
    for (i, path) in paths.iter().enumerate() {
        for pair in path.windows(2) {
            c.line(px(pair[0]), px(pair[1]), (0.04 * scale).max(1.0), PALETTE[i % PALETTE.len()]);
        }
    }
    for &g in subgoals {
        let (x, y) = px(g);
        c.disc(x, y, 0.5 * scale, [255, 255, 255]);
        c.disc(x, y, 0.5 * scale - 2.0, [250, 200, 200]);
        c.disc(x, y, 0.15 * scale, SUBGOAL);
    }
    c
}

/// The robot from behind and above its torso (an oblique projection), `width` x `height`
/// pixels: floor grid, shadow, walls within reach, legs as thick lines, the torso as a disc.
pub fn robot_view(env: &AntMaze, width: usize, height: usize) -> Canvas {
    let world = env.world();
    let ant = env.ant();
    let centre = world.bodies[ant.torso].translation();
    let scale = height as f64 / 2.5; // pixels per metre
                                     // Looking along +y from below-left: x right, z up, y recedes up the picture.
    let project = |p: Vector| {
        let (dx, dy, dz) = ((p.x - centre.x) as f64, (p.y - centre.y) as f64, p.z as f64);
        (width as f64 / 2.0 + scale * (dx - 0.35 * dy), height as f64 * 0.8 - scale * (dz + 0.45 * dy))
    };
    let mut c = Canvas::new(width, height, FLOOR);
    // A 0.5 m floor grid around the torso shows the ground moving under the robot.
    let (gx, gy) = ((centre.x / 0.5).floor() * 0.5, (centre.y / 0.5).floor() * 0.5);
    for k in -6..=6 {
        let o = k as f32 * 0.5;
        let line = |c: &mut Canvas, a: Vector, b: Vector| c.line(project(a), project(b), 1.0, GRID);
        line(&mut c, Vector::new(gx + o, gy - 3.0, 0.0), Vector::new(gx + o, gy + 3.0, 0.0));
        line(&mut c, Vector::new(gx - 3.0, gy + o, 0.0), Vector::new(gx + 3.0, gy + o, 0.0));
    }
    for [x0, y0, x1, y1] in maze::wall_boxes() {
        let near = |v: f64, lo: f64, hi: f64| v.clamp(lo, hi);
        let (cx, cy) = (f64::from(centre.x), f64::from(centre.y));
        if (near(cx, x0, x1) - cx).abs() > 3.0 || (near(cy, y0, y1) - cy).abs() > 3.0 {
            continue;
        }
        // The walls' lowest metre: the 4 m walls drawn whole would fill the view.
        for z in [0.0, 0.5, 1.0f64.min(maze::WALL_HEIGHT)] {
            let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)].map(|(x, y)| {
                project(Vector::new(x.clamp(cx - 3.0, cx + 3.0) as f32, y.clamp(cy - 3.0, cy + 3.0) as f32, z as f32))
            });
            for pair in corners.windows(2) {
                c.line(pair[0], pair[1], 2.0, WALL);
            }
        }
    }
    // Capsules as segments between their end points, in world space.
    let mut segments = Vec::new();
    for (_, collider) in world.colliders.iter() {
        if collider.parent().is_none() {
            continue;
        }
        if let Some(capsule) = collider.shape().as_capsule() {
            let pose = collider.position();
            segments.push((pose * capsule.segment.a, pose * capsule.segment.b));
        }
    }
    let thickness = 2.0 * f64::from(super::ant::LEG_RADIUS) * scale;
    for &(a, b) in &segments {
        c.line(project(Vector::new(a.x, a.y, 0.0)), project(Vector::new(b.x, b.y, 0.0)), thickness, SHADOW);
    }
    let torso_radius = f64::from(super::ant::TORSO_RADIUS) * scale;
    let (tx, ty) = project(Vector::new(centre.x, centre.y, 0.0));
    c.disc(tx, ty, torso_radius, SHADOW);
    // Far parts first: sort by depth (y, then height).
    segments.sort_by(|p, q| (q.0.y + q.1.y).total_cmp(&(p.0.y + p.1.y)));
    for &(a, b) in &segments {
        c.line(project(a), project(b), thickness, LEG);
    }
    let (px, py) = project(centre);
    c.disc(px, py, torso_radius, TORSO);
    c
}
