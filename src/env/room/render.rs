//! Pictures of the room in ALE frame coordinates (160 x 210, y down): a frame of the current
//! state, and the room with demonstration trajectories and subgoals drawn on it (the seed
//! paper's Figure 1).

use super::geometry::*;
use super::{Mode, RoomState};
use crate::env::Frame;
use crate::report::{Canvas, Rgb, PALETTE};

/// Frame width of the real game.
pub const WIDTH: usize = 160;
/// Frame height of the real game.
pub const HEIGHT: usize = 210;

const FLOOR: Rgb = [181, 83, 40];
const CONVEYOR: Rgb = [120, 120, 120];
const LADDER: Rgb = [162, 98, 33];
const ROPE: Rgb = [200, 180, 130];
const DOOR: Rgb = [232, 204, 99];
const KEY_COLOUR: Rgb = [255, 215, 0];
const SKULL: Rgb = [236, 236, 236];
const AGENT: Rgb = [210, 50, 50];

/// Frame x of RAM x.
pub fn frame_x(x: f64) -> f64 {
    x + 3.0
}

/// Frame y of RAM height y.
pub fn frame_y(y: f64) -> f64 {
    328.0 - y
}

/// Draws the room's fixed parts and its objects in `state`, at `scale` pixels per frame pixel.
fn draw_room(c: &mut Canvas, state: &RoomState, scale: f64) {
    let r = |c: &mut Canvas, x0: f64, y0: f64, x1: f64, y1: f64, col: Rgb| {
        c.rect(x0 * scale, y0 * scale, (x1 + 1.0) * scale - 1.0, (y1 + 1.0) * scale - 1.0, col)
    };
    r(c, 0.0, 47.0, 159.0, 49.0, FLOOR); // ceiling
    for p in &PLATFORMS {
        let colour = if p.drift != 0.0 { CONVEYOR } else { FLOOR };
        r(c, frame_x(p.x0) - 3.0, frame_y(p.y), frame_x(p.x1) + 3.0, frame_y(p.y) + 2.0, colour);
    }
    for l in &LADDERS {
        for rung in (frame_y(l.top) as i64 + 3..frame_y(l.bottom) as i64).step_by(4) {
            r(c, frame_x(l.x) - 6.0, rung as f64, frame_x(l.x) + 6.0, rung as f64, LADDER);
        }
        r(c, frame_x(l.x) - 6.0, frame_y(l.top) + 3.0, frame_x(l.x) - 5.0, frame_y(l.bottom) - 1.0, LADDER);
        r(c, frame_x(l.x) + 5.0, frame_y(l.top) + 3.0, frame_x(l.x) + 6.0, frame_y(l.bottom) - 1.0, LADDER);
    }
    r(c, frame_x(ROPE_X), frame_y(ROPE_TOP + AGENT_HEIGHT), frame_x(ROPE_X), frame_y(ROPE_BOTTOM), ROPE);
    for (d, door) in DOORS.iter().enumerate() {
        if !state.doors_open[d] {
            r(c, frame_x(door.x0), frame_y(door.y1), frame_x(door.x1), frame_y(door.y0), DOOR);
        }
    }
    if !state.key_taken {
        r(c, frame_x(KEY.x0), frame_y(KEY.y1), frame_x(KEY.x1), frame_y(KEY.y0), KEY_COLOUR);
    }
    let skull = state.skull_x;
    r(c, frame_x(skull - 4.0), frame_y(BOTTOM_FLOOR + 11.0), frame_x(skull + 4.0), frame_y(BOTTOM_FLOOR) - 1.0, SKULL);
}

/// The current state as the real game's 160 x 210 frame would show it (schematically).
pub fn frame(state: &RoomState) -> Frame {
    let mut c = Canvas::new(WIDTH, HEIGHT, [0, 0, 0]);
    draw_room(&mut c, state, 1.0);
    let colour = if matches!(state.mode, Mode::Dying(_)) { [90, 90, 90] } else { AGENT };
    c.rect(
        frame_x(state.x - AGENT_HALF_WIDTH),
        frame_y(state.y + AGENT_HEIGHT),
        frame_x(state.x + AGENT_HALF_WIDTH),
        frame_y(state.y) - 1.0,
        colour,
    );
    c.into_frame()
}

/// Where the agent at feet position `(x, y)` (RAM coordinates) is drawn at `scale`: its centre
/// (feet + half its height), so that paths follow the sprite.
pub fn point((x, y): (f64, f64), scale: usize) -> (f64, f64) {
    let s = scale as f64;
    ((frame_x(x) + 0.5) * s, (frame_y(y + AGENT_HEIGHT / 2.0) + 0.5) * s)
}

/// The room at its start, `scale` times the frame size, with each trajectory (RAM (x, y) of the
/// feet, one point per step) as a line and each subgoal (RAM (x, y)) as a red dot.
pub fn trajectories(paths: &[Vec<(f64, f64)>], subgoals: &[(f64, f64)], scale: usize) -> Canvas {
    let s = scale as f64;
    let mut c = Canvas::new(WIDTH * scale, HEIGHT * scale, [0, 0, 0]);
    draw_room(&mut c, &super::RoomState::initial(), s);
    let point = |p| point(p, scale);
    for (i, path) in paths.iter().enumerate() {
        for pair in path.windows(2) {
            c.line(point(pair[0]), point(pair[1]), s * 0.5, PALETTE[i % PALETTE.len()]);
        }
    }
    for &g in subgoals {
        let (x, y) = point(g);
        c.disc(x, y, 3.2 * s, [255, 255, 255]);
        c.disc(x, y, 2.5 * s, [230, 20, 20]);
    }
    c
}
