//! `room`: the first room of Montezuma's Revenge as a deterministic platformer, in the real
//! game's RAM coordinates (see [`geometry`]).
//!
//! Rules, per agent step (one step is 4 frames of the real game, ALE's usual action repeat),
//! each measured against the real game by replaying the same actions (tests/ale_fidelity.rs):
//! - **Walking** moves 4 per step, frame by frame; the conveyor carries a standing agent 2 per
//!   step to the left (a pixel in the step's second and fourth frames). A frame that starts off
//!   the platform falls, 2 a frame, then 8 a step; an agent whose step only ends off it, or on
//!   an end that falls ([`Platform::falling_ends`]), stands there and falls at the next step
//!   whatever it presses. Off the top floor with the jump latch set the fall keeps the jump's
//!   sideways 2 a step. Walls ([`walls_at`]) stop walks and flights.
//! - **Jumping** (pressing FIRE, or RIGHTFIRE/LEFTFIRE for a directional jump; the action is
//!   the same without FIRE while the jump latch is set, see [`RoomState::jump_latch`]): the feet
//!   move +9, +7, +1, -4, -10 over the arc, 3, 4, 4, 4, 4 sideways; after the arc the agent falls
//!   freely, 9 then 8 per step (1 then 2 sideways). Flights go frame by frame (4 a step): the
//!   frame the feet reach a platform moves no further, and the step's later frames walk.
//! - **Falls kill**: landing after a free fall of more than [`FATAL_FALL`] (20). A jump on flat
//!   ground falls 3 after its arc; walking off the start platform falls 43 (fatal, as in the
//!   real game); so do the conveyor's left end (44) and letting go of the rope's end (25).
//! - **Ladders**: UP or DOWN within [`LADDER_REACH`] of a ladder's x snaps onto it, frame by
//!   frame (the belt can carry the agent into reach mid-step, and UP or DOWN held through a
//!   landing's step mounts in its later frames); climbing moves 4 per step after a first step of
//!   12 (down) or 9 (up); FIRE just under the top jumps off, LEFT or RIGHT near it steps off.
//! - **Rope**: caught frame by frame, as the real game does: one frame after a jumping or falling
//!   agent comes within reach of it ([`ROPE_REACH`]), held at that frame's height if that is in
//!   [`ROPE_CATCH_HEIGHTS`]; UP/DOWN move 4 along it; RIGHTFIRE/LEFTFIRE jump off; DOWN at its
//!   lower end lets go.
//! - **Skull**: rolls 1 per step between its range's ends on the bottom floor, standing still for
//!   the step it turns; it freezes while the agent dies and starts over at the respawn; touching
//!   it kills.
//! - **Key** (+100): touched by jumping from the left ledge. **Doors** (+300): walls on the top
//!   floor; touching one with the key opens it (and uses the key up).
//! - **Lives**: 5 spare lives. Death freezes the agent for 13 steps, then it respawns at the
//!   start with one life fewer, the respawn's step moving it two frames' worth (as the game);
//!   dying with no spare life ends the episode (`terminated`).
//! - **Task** (`task`): what is paid for and ends the episode, the dynamics the same in all:
//!   `either_door` (the paper's: the key 100, either door 300), `left_door` or `right_door` (the
//!   other door still opens and uses the key up, but pays nothing and ends nothing), `key_only`
//!   (the key 100, and the episode ends there).
//! - The episode also ends when a door opens (`end_on_door`, default on, as in the seed paper),
//!   at the first lost life with `end_on_life_loss` (the usual DQN training wrapper), and is
//!   `truncated` after `max_steps` steps.

pub mod actions;
pub mod expert;
pub mod geometry;
pub mod render;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use self::actions::{controls, ActionSet, Controls};
use self::geometry::*;
use super::{Action, ActionSpace, Env, Frame, GoalRegion, InvalidAction, ObservationSpace, Step};

/// The room's name in `--env` and in train configs.
pub const NAME: &str = "room";

/// Walking speed, per step.
pub const WALK: f64 = 4.0;
/// Climbing speed on ladders.
pub const CLIMB: f64 = 4.0;
/// The first step onto a ladder going down moves this far (measured in the real game).
pub const MOUNT_DOWN: f64 = 12.0;
/// The first step onto a ladder going up moves this far.
pub const MOUNT_UP: f64 = 9.0;
/// How far the feet drop in each frame of the step the agent walks off a platform in (then 8 a
/// step).
pub const WALK_OFF_DROP_PER_FRAME: f64 = 2.0;
/// How far below a ladder's top LEFT or RIGHT steps off it onto the floor, and LEFTFIRE or
/// RIGHTFIRE jumps off it.
pub const LADDER_TOP_EXIT: f64 = 4.0;
/// How close above a floor a free fall's frame may end and land on it.
pub const FALL_LANDING_REACH: f64 = 2.0;
/// A climb down that ends this close to the bottom steps off the ladder.
pub const LADDER_END_SNAP: f64 = 3.0;
/// Climbing speed on the rope.
pub const ROPE_CLIMB: f64 = 4.0;
/// Height change of the feet per frame (4 frames a step) in a jump's arc, as the real game
/// moves them; after it the agent falls freely ([`FALL_FRAME_DY`]).
pub const JUMP_FRAME_DY: [[f64; 4]; 5] = [
    [0.0, 3.0, 3.0, 3.0],
    [2.0, 2.0, 2.0, 1.0],
    [1.0, 0.0, 0.0, 0.0],
    [0.0, -1.0, -1.0, -2.0],
    [-2.0, -2.0, -3.0, -3.0],
];
/// Sideways motion per frame of a directional jump's arc: 1, none in the take-off frame.
pub const JUMP_FRAME_VX: [[f64; 4]; 5] = [[0.0, 1.0, 1.0, 1.0], [1.0; 4], [1.0; 4], [1.0; 4], [1.0; 4]];
/// Height change per frame of a free fall: its first step, then every later one (measured).
pub const FALL_FRAME_DY: [[f64; 4]; 2] = [[-3.0, -2.0, -2.0, -2.0], [-2.0; 4]];
/// Sideways motion per frame of a directional jump once falling freely.
pub const FALL_FRAME_VX: [[f64; 4]; 2] = [[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 1.0]];
/// Height change per step of a jump's arc: +9, +7, +1, -4, -10.
pub const JUMP_DY: [f64; 5] = per_step(JUMP_FRAME_DY);
/// Sideways speed per step of a directional jump's arc: 3, then 4.
pub const JUMP_VX: [f64; 5] = per_step(JUMP_FRAME_VX);
/// Height change per step of a free fall: -9 on the first step after a jump's arc, then -8.
pub const FALL_DY: [f64; 2] = per_step(FALL_FRAME_DY);
/// Sideways speed of a directional jump once falling freely (1 on the first step, then 2).
pub const FALL_VX: [f64; 2] = per_step(FALL_FRAME_VX);

/// Each step's sum of its frames.
const fn per_step<const N: usize>(frames: [[f64; 4]; N]) -> [f64; N] {
    let mut steps = [0.0; N];
    let mut i = 0;
    while i < N {
        steps[i] = frames[i][0] + frames[i][1] + frames[i][2] + frames[i][3];
        i += 1;
    }
    steps
}

/// Frames in a step (ALE's action repeat).
pub const FRAMES_PER_STEP: usize = 4;
/// Frames of a jump's arc; a flight's later frames fall freely.
const ARC_FRAMES: usize = JUMP_DY.len() * FRAMES_PER_STEP;
/// The frame of a flight a fall without a jump (off an edge, off the rope) starts at: 8 a step.
const FALL_FRAME: usize = ARC_FRAMES + FRAMES_PER_STEP;

/// Frame `f` of a flight (frames since the take-off): (height change, sideways motion).
fn flight_frame(f: usize) -> (f64, f64) {
    let k = f % FRAMES_PER_STEP;
    if f < ARC_FRAMES {
        let step = f / FRAMES_PER_STEP;
        (JUMP_FRAME_DY[step][k], JUMP_FRAME_VX[step][k])
    } else {
        let fall = ((f - ARC_FRAMES) / FRAMES_PER_STEP).min(1);
        (FALL_FRAME_DY[fall][k], FALL_FRAME_VX[fall][k])
    }
}

/// The deepest free fall (from where the arc ended, or the edge walked off) the agent survives.
pub const FATAL_FALL: f64 = 20.0;
/// Frames of the respawn's step that the action moves (the respawn takes the others).
pub const RESPAWN_ACTIVE_FRAMES: usize = 2;
/// Steps of the death animation before the respawn.
pub const DEATH_STEPS: u32 = 13;
/// Steps after jumping off the rope during which it cannot be caught again.
pub const ROPE_COOLDOWN: u32 = 6;
/// Rewards.
pub const KEY_REWARD: f64 = 100.0;
/// Reward for opening a door.
pub const DOOR_REWARD: f64 = 300.0;

/// Names of the observation features, in order.
pub const FEATURES: [&str; 13] = [
    "x",               // ram[42]: horizontal position
    "y",               // ram[43]: height of the feet (up is positive)
    "has_key",         // 1 while the key is carried (ram[65] key bit)
    "lives",           // spare lives, ram[58]
    "skull_x",         // the skull's ram[47]: its x minus SKULL_RAM_OFFSET
    "on_ladder",       // 1 while climbing
    "on_rope",         // 1 while hanging on the rope
    "airborne",        // 1 while jumping or falling
    "dying",           // 1 during the death animation (ram[55] non-zero)
    "facing",          // 1 right, -1 left
    "left_door_open",  // 1 once the left door is open
    "right_door_open", // 1 once the right door is open
    "skull_dir",       // the way the skull rolls: 1 right, -1 left, 0 once it is gone (the game: ale.rs)
];

/// Settings of the room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoomConfig {
    /// End the episode when a door opens.
    pub end_on_door: bool,
    /// Truncate after this many steps.
    pub max_steps: usize,
    /// Which actions the agent chooses from.
    pub actions: ActionSet,
    /// Up to this many NOOP steps (drawn from the reset seed) before the agent acts.
    pub noop_max: usize,
    /// End the episode at the first lost life (the usual DQN training wrapper; off by default).
    pub end_on_life_loss: bool,
    /// What is paid for and ends the episode.
    pub task: RoomTask,
}

/// What the room pays for and when its episode ends (`[room] task`); the dynamics are the same
/// for every task (a door opens with the key whether it pays or not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomTask {
    /// The paper's: the key pays 100, either door 300 (and ends the episode with `end_on_door`).
    #[default]
    EitherDoor,
    /// Only the left door (x 17-20) pays 300 and ends the episode.
    LeftDoor,
    /// Only the right door (x 133-136) pays 300 and ends the episode.
    RightDoor,
    /// The key pays 100 and ends the episode; the doors pay nothing.
    KeyOnly,
}

impl RoomTask {
    /// Whether opening door `d` (0 left, 1 right) pays and ends the episode.
    pub fn door_counts(self, d: usize) -> bool {
        match self {
            RoomTask::EitherDoor => true,
            RoomTask::LeftDoor => d == 0,
            RoomTask::RightDoor => d == 1,
            RoomTask::KeyOnly => false,
        }
    }

    /// The doors this task counts, as goal regions ([`door_regions`]); the room's and the game's.
    pub fn goal_regions(self) -> Vec<GoalRegion> {
        door_regions().into_iter().enumerate().filter(|(d, _)| self.door_counts(*d)).map(|(_, r)| r).collect()
    }

    /// Whether a step paid `reward` for solving the task (a counted door 300, or the key 100 for
    /// `key_only`); the room's and the game's success.
    pub fn solved_by(self, reward: f64) -> bool {
        match self {
            RoomTask::KeyOnly => reward >= KEY_REWARD,
            _ => reward >= DOOR_REWARD,
        }
    }
}

/// The door (0 left, 1 right) nearest to `x`: the one an agent opening a door at `x` opened.
pub fn door_at(x: f64) -> usize {
    let centre = |d: &geometry::Region| 0.5 * (d.x0 + d.x1);
    usize::from((x - centre(&DOORS[1])).abs() < (x - centre(&DOORS[0])).abs())
}

impl Default for RoomConfig {
    fn default() -> Self {
        RoomConfig {
            end_on_door: true,
            max_steps: 5_000,
            actions: ActionSet::Full,
            noop_max: 0,
            end_on_life_loss: false,
            task: RoomTask::EitherDoor,
        }
    }
}

impl RoomConfig {
    /// Checks the settings before a room is made: `Err((key, what is wrong))`.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        crate::agent::params::first_failure(&[("max_steps", self.max_steps > 0, "must be at least 1")])
    }
}

/// What the agent is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// On a platform.
    Standing,
    /// On the ladder with this index in [`LADDERS`].
    Climbing(usize),
    /// Hanging on the rope.
    Rope,
    /// In the air, this many frames into the flight (4 a step; a jump that starts in the
    /// respawn's step is 2 frames in after it): in a jump's arc for [`JUMP_DY`]'s length in
    /// steps, from there on falling freely.
    Airborne(usize),
    /// In the death animation, this many steps from the respawn.
    Dying(u32),
}

/// The full state of the room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomState {
    /// Agent x.
    pub x: f64,
    /// Agent feet height.
    pub y: f64,
    /// What the agent is doing.
    pub mode: Mode,
    /// Direction of the current flight: -1 left, 0 straight, 1 right.
    pub flight_dir: f64,
    /// Height where the current free fall began.
    pub fall_start: f64,
    /// 1 right, -1 left.
    pub facing: f64,
    /// Steps until the rope can be caught again.
    pub rope_cooldown: u32,
    /// The game's jump latch (`ram[56]`): set at a take-off, cleared only where the agent stands
    /// or hangs on the rope with FIRE released (measured: frozen through a death and its
    /// respawn), and FIRE does not jump while it is set. So FIRE held on from a jump, or pressed
    /// at the respawn after dying in a jump's fall, does not jump; after walking off an edge it does.
    #[serde(alias = "fire_held")]
    pub jump_latch: bool,
    /// Skull x (agent coordinates).
    pub skull_x: f64,
    /// Skull direction, 1 right, -1 left.
    pub skull_dir: f64,
    /// The skull has killed the agent: the game takes an enemy that kills out of the room for
    /// the rest of the episode (its `ram[47]` back at the start and still; measured in ALE).
    #[serde(default)]
    pub skull_gone: bool,
    /// Carrying the key.
    pub has_key: bool,
    /// The key is gone from the room.
    pub key_taken: bool,
    /// Doors opened (left, right).
    pub doors_open: [bool; 2],
    /// Spare lives.
    pub lives: u32,
    /// Steps taken this episode.
    pub steps: usize,
    /// The episode is over.
    pub done: bool,
}

impl RoomState {
    /// The state at the start of an episode.
    pub fn initial() -> Self {
        RoomState {
            x: START.0,
            y: START.1,
            mode: Mode::Standing,
            flight_dir: 0.0,
            fall_start: START.1,
            facing: 1.0,
            rope_cooldown: 0,
            jump_latch: false,
            skull_x: SKULL_START,
            skull_dir: -1.0,
            skull_gone: false,
            has_key: false,
            key_taken: false,
            doors_open: [false, false],
            lives: 5,
            steps: 0,
            done: false,
        }
    }

    /// The state a respawn starts from: everything but the inventory, the doors, the lives,
    /// the step count and the jump latch starts over, the skull too (as in the real game) unless it
    /// is gone.
    fn respawned(&self) -> Self {
        let mut s = RoomState {
            has_key: self.has_key,
            key_taken: self.key_taken,
            doors_open: self.doors_open,
            lives: self.lives,
            steps: self.steps,
            jump_latch: self.jump_latch,
            skull_gone: self.skull_gone,
            ..RoomState::initial()
        };
        if s.skull_gone && self.skull_x != SKULL_START {
            // The game's skull_dir: the sign of ram[47]'s last change, the jump back.
            s.skull_dir = (SKULL_START - self.skull_x).signum();
        }
        s
    }
}

/// The room simulator.
#[derive(Debug, Clone)]
pub struct Room {
    config: RoomConfig,
    state: RoomState,
    observation: [f64; FEATURES.len()],
}

impl Room {
    /// A room with `config`, reset with seed 0.
    pub fn new(config: RoomConfig) -> Self {
        let mut room = Room { config, state: RoomState::initial(), observation: [0.0; FEATURES.len()] };
        room.reset(0);
        room
    }

    /// A room in `state` (tests start it where the real game stands, to compare the two from
    /// the same point).
    pub fn with_state(config: RoomConfig, state: RoomState) -> Self {
        let mut room = Room { config, state, observation: [0.0; FEATURES.len()] };
        room.observe();
        room
    }

    /// The full state (for experts, tests and pictures).
    pub fn state(&self) -> &RoomState {
        &self.state
    }

    /// The settings.
    pub fn config(&self) -> &RoomConfig {
        &self.config
    }

    /// Advances one step with Atari action number `a` (< 18), whatever the action set.
    pub fn step_atari(&mut self, a: usize) -> Step {
        let s = &mut self.state;
        if s.done {
            return Step { reward: 0.0, terminated: true, truncated: false };
        }
        s.steps += 1;
        let mut step = Step { reward: 0.0, terminated: false, truncated: false };
        // The skull rolls unless the agent is dying; at either end it turns, standing still
        // for that step (as the real game's ram[47] does).
        if !matches!(s.mode, Mode::Dying(_)) && !s.skull_gone {
            let end = if s.skull_dir > 0.0 { SKULL_RANGE.1 } else { SKULL_RANGE.0 };
            if s.skull_x == end {
                s.skull_dir = -s.skull_dir;
            } else {
                s.skull_x += s.skull_dir;
            }
        }
        let buttons = controls(a);
        // In the air the game's agent keeps facing the way it jumped.
        if buttons.horizontal != 0 && !matches!(s.mode, Mode::Airborne(_)) {
            s.facing = f64::from(buttons.horizontal);
        }
        // With the jump latch set FIRE neither jumps nor lets go of the rope (RIGHTFIRE held
        // after a landing walks right), so a second jump needs FIRE released on the ground.
        let c = Controls { fire: buttons.fire && !s.jump_latch, ..buttons };
        let mut died = false;
        // An agent at an end that falls leaves the ground with the step's first frame, so
        // FIRE released in that step does not clear the latch (measured: FIRE held at the
        // respawn after such a fall does not jump).
        let mut on_ground = matches!(s.mode, Mode::Rope) || s.mode == Mode::Standing && !Self::falls_at_once(s);
        match s.mode {
            Mode::Dying(left) => {
                if left <= 1 {
                    *s = s.respawned();
                    on_ground = true;
                    // The respawn takes the step's first two frames; the action moves the last
                    // two (measured: RIGHT 2, DOWN onto the ladder 10, FIRE a jump 2 frames on,
                    // FIRE held through the death animation too, unless the death was a jump's).
                    Self::stand(s, c, RESPAWN_ACTIVE_FRAMES);
                } else {
                    s.mode = Mode::Dying(left - 1);
                }
            }
            Mode::Standing => Self::stand(s, c, FRAMES_PER_STEP),
            Mode::Climbing(l) => Self::climb(s, c, &LADDERS[l]),
            Mode::Rope => Self::hang(s, c),
            Mode::Airborne(frame) => died = Self::fly(s, frame, FRAMES_PER_STEP, buttons),
        }
        if on_ground && !buttons.fire {
            s.jump_latch = false;
        }
        s.rope_cooldown = s.rope_cooldown.saturating_sub(1);
        if !matches!(s.mode, Mode::Dying(_)) {
            step.reward += Self::doors(s, &self.config, &mut step);
            if !s.key_taken && KEY.touches_agent(s.x, s.y) {
                s.key_taken = true;
                s.has_key = true;
                step.reward += KEY_REWARD;
                step.terminated |= self.config.task == RoomTask::KeyOnly;
            }
            let on_floor_level = s.y >= BOTTOM_FLOOR && s.y < BOTTOM_FLOOR + SKULL_HEIGHT;
            // A fall that kills, or will at its landing, is not the skull's (measured: the game's
            // agent falling off the conveyor passes the skull 1 away at 152 and dies of the fall
            // at 148 beside it, the skull still there).
            let falling_to_death =
                matches!(s.mode, Mode::Airborne(f) if f >= ARC_FRAMES) && s.fall_start - s.y > FATAL_FALL;
            if on_floor_level
                && !died
                && !falling_to_death
                && !s.skull_gone
                && (s.x - s.skull_x).abs() < SKULL_HALF_WIDTH
            {
                died = true;
                s.skull_gone = true;
            }
        }
        if died {
            if s.lives == 0 || self.config.end_on_life_loss {
                step.terminated = true;
            } else {
                s.lives -= 1;
                s.mode = Mode::Dying(DEATH_STEPS);
            }
        }
        if !step.terminated && s.steps >= self.config.max_steps {
            step.truncated = true;
        }
        s.done = step.done();
        self.observe();
        step
    }

    /// Standing, for `frames` of the step's frames (all but in the respawn's step).
    fn stand(s: &mut RoomState, c: Controls, frames: usize) {
        let platform = platform_at(s.x, s.y);
        if Self::falls_at_once(s) {
            // At an end that falls, or past an end in the step before: the fall starts with the
            // step, whatever is pressed.
            Self::start_falling(s);
            Self::fly(s, FALL_FRAME, frames, Controls::fire_only(c.fire));
            return;
        }
        // DOWNFIRE does not jump: it is DOWN, and sets the jump latch (measured: at the middle
        // ladder's top it takes the ladder, on the conveyor and the bottom floor it stands).
        let c = if c.fire && c.vertical < 0 && c.horizontal == 0 {
            s.jump_latch = true;
            Controls { fire: false, ..c }
        } else {
            c
        };
        let drift = platform.map_or(0.0, |p| p.drift);
        if c.fire {
            // Leaving the belt mid-step (measured); the belt can carry the agent off its end
            // before the jump.
            let x = s.x + drift / 2.0;
            if platform_at(x, s.y).is_none() {
                return Self::walk_off(s, x, FRAMES_PER_STEP / 2);
            }
            s.x = x;
            Self::take_off(s, f64::from(c.horizontal));
            Self::fly(s, 0, frames, Controls::fire_only(true));
            return;
        }
        // UP or DOWN takes a ladder alone: with a direction the agent walks (measured: DOWNRIGHT
        // at the middle ladder's top walks right, UPRIGHT on the conveyor and the bottom floor
        // walks past the ladders).
        if c.vertical != 0 && c.horizontal == 0 {
            // Frame by frame: the belt (or a walk) can carry the agent into a ladder's reach
            // mid-step (measured: UP on the conveyor at 84 takes the middle ladder in the last frame).
            // A frame takes the ladder where it starts or ends in reach (measured: UP at 73 takes
            // it in the first frame, before the belt carries the agent out of reach).
            let per_frame = (f64::from(c.horizontal) * WALK + drift) / FRAMES_PER_STEP as f64;
            for frame in 0..frames {
                let reach = |k: usize| ladder_at(s.x + per_frame * k as f64, s.y, c.vertical > 0);
                if let Some(l) = reach(frame).or_else(|| reach(frame + 1)) {
                    return Self::mount(s, l, c.vertical, frames - frame);
                }
            }
        }
        let Some(p) = platform else { return Self::start_falling(s) };
        Self::walk(s, p, c.horizontal, FRAMES_PER_STEP - frames + 1..=FRAMES_PER_STEP);
    }

    /// The step's `frames` (numbered 1 to 4) on platform `p`, walking `horizontal`: the walk
    /// moves 1 a frame, the belt 1 in the step's second and fourth frames. A frame that starts
    /// where the platform does not hold the agent falls, 2 a frame with x where it left the
    /// floor; one that only ends there leaves the agent standing past the edge for the step
    /// (measured: LEFT on the conveyor from 61 stands at 55, then falls; from 58 it falls at 55,
    /// 4 in the step; RIGHT from 99 at 101, 2).
    fn walk(s: &mut RoomState, p: &Platform, horizontal: i8, frames: std::ops::RangeInclusive<usize>) {
        let walk = f64::from(horizontal) * WALK / FRAMES_PER_STEP as f64;
        let mut x = s.x;
        for frame in frames {
            if !p.holds(x) {
                return Self::walk_off(s, x, FRAMES_PER_STEP - frame + 1);
            }
            let (left, right) = walls_at(s.y);
            x = (x + walk + p.belt_in_frame(frame)).clamp(left, right);
        }
        s.x = x;
    }

    /// The agent leaves a platform at `x` without jumping, `frames` frames before the step's
    /// end: its feet drop 2 a frame in them (the game's free fall), then 8 a step.
    fn walk_off(s: &mut RoomState, x: f64, frames: usize) {
        s.x = x;
        Self::start_falling(s);
        s.y -= WALK_OFF_DROP_PER_FRAME * frames as f64;
    }

    /// True when the standing agent is where no platform holds it: at an end that falls, or
    /// past an end after the step before ([`Room::stand`]).
    fn falls_at_once(s: &RoomState) -> bool {
        platform_at(s.x, s.y).is_none_or(|p| !p.holds(s.x))
    }

    /// The jump latch at a landing or a rope catch with `frames_after` frames of the step left:
    /// one of them with FIRE released clears it (on the step's last frame it stays set).
    fn touch_down(s: &mut RoomState, fire: bool, frames_after: usize) {
        s.jump_latch &= fire || frames_after == 0;
    }

    fn take_off(s: &mut RoomState, dir: f64) {
        s.jump_latch = true;
        s.flight_dir = dir;
        s.mode = Mode::Airborne(0);
    }

    /// A fall with no jump before it (off an edge, off the rope): straight down, 8 per step.
    /// Off the top floor with the jump latch set (FIRE held on from the jump's landing) the
    /// game's fall keeps the jump's sideways 2 a step (measured: off the start platform's ends
    /// after such landings; off the conveyor's left end it falls straight).
    fn start_falling(s: &mut RoomState) {
        if !(s.jump_latch && s.y == TOP_FLOOR) {
            s.flight_dir = 0.0;
        }
        s.fall_start = s.y;
        s.mode = Mode::Airborne(FALL_FRAME);
    }

    fn climb(s: &mut RoomState, c: Controls, l: &Ladder) {
        let under_top = l.top - s.y;
        // Near the top FIRE with a direction (diagonals too) steps off and jumps; FIRE alone or
        // with UP or DOWN does not (measured: RIGHTFIRE and DOWNRIGHTFIRE at the middle ladder's
        // 231 and 233 are at 79, 241 a step later, LEFTFIRE at 233 at 75, 241; FIRE at 233 stays,
        // DOWNFIRE climbs down).
        if c.fire && c.horizontal != 0 && under_top <= LADDER_TOP_EXIT {
            (s.y, s.mode) = (l.top, Mode::Standing);
            return Self::stand(s, c, FRAMES_PER_STEP);
        }
        if c.horizontal != 0 {
            if !c.fire && under_top <= LADDER_TOP_EXIT {
                // Near the top a direction (UP or DOWN with it too) steps off onto the floor in
                // the step's first frame and walks the other three (measured: RIGHT, UPRIGHT and
                // DOWNRIGHT at the middle ladder's 231 and 233 end at 80, LEFT at 74; at 229 the
                // agent stays on the ladder).
                (s.y, s.mode) = (l.top, Mode::Standing);
                if let Some(p) = platform_at(s.x, s.y) {
                    Self::walk(s, p, c.horizontal, 2..=FRAMES_PER_STEP);
                }
            }
            // Elsewhere a direction holds the agent still, UP or DOWN with it too (measured:
            // every diagonal, with FIRE or not, at the middle ladder's 199 and 215).
            return;
        }
        Self::move_on_ladder(s, f64::from(c.vertical) * CLIMB, l);
    }

    /// Onto ladder `l`, climbing `vertical` for the step's last `frames`: the mount's frames past
    /// the first move 1 each (a whole step: 12 down, 9 up).
    fn mount(s: &mut RoomState, l: &Ladder, vertical: i8, frames: usize) {
        s.x = l.x;
        s.mode = Mode::Climbing(LADDERS.iter().position(|m| m == l).unwrap_or(0));
        let mount = if vertical > 0 { MOUNT_UP } else { MOUNT_DOWN } - (FRAMES_PER_STEP - frames) as f64;
        Self::move_on_ladder(s, f64::from(vertical) * mount, l);
    }

    fn move_on_ladder(s: &mut RoomState, dy: f64, l: &Ladder) {
        let from = s.y;
        s.y = (s.y + dy).clamp(l.bottom, l.top);
        // Measured: going down, a climb that ends within 3 of the bottom steps off; going up,
        // only reaching the top does.
        let done = if dy > 0.0 { s.y >= l.top } else { dy < 0.0 && s.y - l.bottom <= LADDER_END_SNAP };
        if done {
            // The frame a climb down comes within reach of the bottom steps off; the belt
            // carries the agent on in the step's later frames, a pixel in its first and third.
            let per_frame = dy / FRAMES_PER_STEP as f64;
            let off_frame = (1..=FRAMES_PER_STEP)
                .find(|&k| dy < 0.0 && from + per_frame * k as f64 - l.bottom <= LADDER_END_SNAP)
                .unwrap_or(FRAMES_PER_STEP);
            let belt_frames = (off_frame + 1..=FRAMES_PER_STEP).filter(|f| f % 2 == 1).count();
            s.y = if dy > 0.0 { l.top } else { l.bottom };
            s.mode = Mode::Standing;
            // Stepping onto the belt: half a step of its drift, and a pixel more for each belt
            // frame left (measured: from 195 and 198 the agent is 1 left of the ladder, from 197 2).
            let drift = platform_at(s.x, s.y).map_or(0.0, |p| p.drift);
            s.x += drift / 2.0 * (1 + belt_frames) as f64;
        }
    }

    fn hang(s: &mut RoomState, c: Controls) {
        if c.fire && c.horizontal != 0 {
            s.rope_cooldown = ROPE_COOLDOWN;
            Self::take_off(s, f64::from(c.horizontal));
            Self::fly(s, 0, FRAMES_PER_STEP, Controls::fire_only(true));
        } else if c.horizontal != 0 {
            // Without FIRE a direction holds the agent still, UP or DOWN with it too (measured:
            // UPRIGHT and DOWNLEFT at the rope's 192).
        } else if c.vertical < 0 && s.y <= ROPE_BOTTOM {
            s.rope_cooldown = ROPE_COOLDOWN;
            Self::start_falling(s);
            Self::fly(s, FALL_FRAME, FRAMES_PER_STEP, Controls::fire_only(false));
        } else if c.vertical < 0 && s.y - ROPE_CLIMB < ROPE_BOTTOM {
            // A climb down past the rope's end lets go there, the step's climb its first drop
            // (measured: DOWN at 175 falls to 171, then 8 a step).
            s.rope_cooldown = ROPE_COOLDOWN;
            s.y -= ROPE_CLIMB;
            Self::start_falling(s);
        } else {
            // A catch can hold the agent above the top a climb reaches; climbing up stays there.
            s.y = (s.y + f64::from(c.vertical) * ROPE_CLIMB).clamp(ROPE_BOTTOM, ROPE_TOP.max(s.y));
        }
    }

    /// `frames` frames of a flight from its frame `first`; true when the landing killed.
    ///
    /// The rope is caught as the game does, frame by frame: a frame that starts within reach
    /// ([`ROPE_REACH`], or [`ROPE_REACH_FALLING`] after the arc) holds the agent at the height
    /// that frame ends at (testing only at step ends held the agent up to 11 too low). The frame
    /// the feet reach a platform moves no further; the step's later frames are the game's
    /// standing ones: `held`'s direction (FIRE or not) 1 per frame, and the belt's
    /// whole step (measured: a landing from 195 on the conveyor with RIGHT ends 1 right, with
    /// LEFT 5 left, with neither 2 left). A landing counts where the platform holds the agent
    /// (the game's agent lands on the conveyor at 100, not at 102 nor at 56). The jump latch at
    /// a landing or catch: `touch_down`.
    fn fly(s: &mut RoomState, first: usize, frames: usize, held: Controls) -> bool {
        let within = |x: f64, frame: usize| {
            let (lo, hi) = if frame < ARC_FRAMES { ROPE_REACH } else { ROPE_REACH_FALLING };
            (lo..=hi).contains(&x)
        };
        let (mut x, mut y) = (s.x, s.y);
        for f in first..first + frames {
            if f == ARC_FRAMES {
                s.fall_start = y; // the arc is over: free fall from here
            }
            let reaching = s.rope_cooldown == 0 && f > 0 && within(x, f - 1);
            let (dy, vx) = flight_frame(f);
            let new_y = y + dy;
            let frames_after = first + frames - f - 1;
            if reaching && (ROPE_CATCH_HEIGHTS.0..=ROPE_CATCH_HEIGHTS.1).contains(&new_y) {
                (s.x, s.y, s.mode) = (ROPE_X, new_y, Mode::Rope);
                // Caught in a fall the latch stays for the step, FIRE released or not (measured:
                // LEFTFIRE at the next step neither jumps nor lets go).
                if f < ARC_FRAMES {
                    Self::touch_down(s, held.fire, frames_after);
                }
                return false;
            }
            // In a free fall feet that end a frame within 2 of a floor land on it (measured:
            // a fall 8 a step from 190 lands at 148 from 158, not at 150).
            let reach = if f >= FALL_FRAME { FALL_LANDING_REACH } else { 0.0 };
            let landing = PLATFORMS
                .iter()
                .filter(|p| dy < 0.0 && p.y < y && p.y >= new_y - reach && p.holds(x))
                .max_by(|a, b| a.y.total_cmp(&b.y));
            if let Some(p) = landing {
                let fatal = f >= ARC_FRAMES && s.fall_start - p.y > FATAL_FALL;
                let later_frames = if fatal { 0 } else { frames_after };
                (s.x, s.y, s.mode) = (x, p.y, Mode::Standing);
                Self::touch_down(s, held.fire, later_frames);
                // The step's later frames are standing ones. UP or DOWN held takes a ladder in
                // the first of them that ends in its reach, the belt moving the agent a pixel in
                // the step's second and fourth frames (measured: UP landing on the conveyor at 75
                // is on the middle ladder at 200 by the step's end; at 73, carried to 72, it is not).
                let first_later = FRAMES_PER_STEP - later_frames + 1;
                let walk = f64::from(held.horizontal) * WALK / FRAMES_PER_STEP as f64;
                if held.vertical != 0 && held.horizontal == 0 {
                    let mut frame_x = x;
                    for frame in first_later..=FRAMES_PER_STEP {
                        frame_x += p.belt_in_frame(frame);
                        if let Some(l) = ladder_at(frame_x, p.y, held.vertical > 0) {
                            Self::mount(s, l, held.vertical, FRAMES_PER_STEP - frame + 1);
                            return fatal;
                        }
                    }
                }
                // Otherwise the direction walks its frames and the belt carries its whole step,
                // whichever frame the landing took (measured: a landing from 199 on the
                // conveyor in the step's third frame ends 2 left); a landing that kills does
                // neither (off the start platform's 89 the game's agent dies on the conveyor at
                // 89). Past the platform's end the agent drops off it (measured: a landing at
                // the conveyor's 100 with RIGHT held is at 101, 2 lower, and falls).
                let belt = if fatal { 0.0 } else { p.drift };
                let (left, right) = walls_at(p.y);
                s.x = (x + walk * later_frames as f64 + belt).clamp(left, right);
                if s.x < p.x0 || s.x > p.x1 {
                    Self::walk_off(s, s.x, 1);
                }
                return fatal;
            }
            let (left, right) = walls_at(new_y);
            (x, y) = ((x + s.flight_dir * vx).clamp(left, right), new_y);
        }
        (s.x, s.y, s.mode) = (x, y, Mode::Airborne(first + frames));
        false
    }

    /// Closed doors are walls; touching one with the key opens it. Returns the reward.
    fn doors(s: &mut RoomState, config: &RoomConfig, step: &mut Step) -> f64 {
        let mut reward = 0.0;
        for (d, door) in DOORS.iter().enumerate() {
            if s.doors_open[d] || !door.touches_agent(s.x, s.y) {
                continue;
            }
            if s.has_key {
                s.has_key = false;
                s.doors_open[d] = true;
                if config.task.door_counts(d) {
                    reward += DOOR_REWARD;
                    step.terminated |= config.end_on_door;
                }
            } else {
                // Push the agent back out on the side it came from.
                let centre = 0.5 * (door.x0 + door.x1);
                s.x = if s.x < centre { door.x0 - AGENT_HALF_WIDTH - 0.5 } else { door.x1 + AGENT_HALF_WIDTH + 0.5 };
            }
        }
        reward
    }

    fn observe(&mut self) {
        let s = &self.state;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        self.observation = [
            s.x,
            s.y,
            flag(s.has_key),
            f64::from(s.lives),
            s.skull_x - SKULL_RAM_OFFSET,
            flag(matches!(s.mode, Mode::Climbing(_))),
            flag(s.mode == Mode::Rope),
            flag(matches!(s.mode, Mode::Airborne(_))),
            flag(matches!(s.mode, Mode::Dying(_))),
            s.facing,
            flag(s.doors_open[0]),
            flag(s.doors_open[1]),
            // Without it the skull's x alone is half its state: an option timing a jump over the
            // skull cannot tell an approaching skull from a receding one (policy reuse seed 2 lost
            // all five lives on it, each life the same way). A gone skull's is 0: with the sign of
            // its last move it read as a live skull at its start rolling at the middle ladder,
            // and the game's door options waited there for it.
            if s.skull_gone { 0.0 } else { s.skull_dir },
        ];
    }
}

/// [`Env::jump_floor`] in the room's layout, which the real game shares: a subgoal of the
/// position (features `x`, `y`) in the air over a floor it could be jumped to from
/// ([`geometry::jump_floor_under`]) is (x, that floor's height).
pub fn jump_floor(features: &[String], point: &[f64]) -> Option<Vec<f64>> {
    match (features, point) {
        ([fx, fy], &[x, y]) if fx == "x" && fy == "y" => geometry::jump_floor_under(x, y).map(|floor| vec![x, floor]),
        _ => None,
    }
}

/// [`Env::goal_regions`] in the room's layout, which the real game shares: for each door, the
/// positions (features `x`, `y`) from which the agent standing on the top floor touches it, and
/// with the key opens it. The ball's centre is the door's middle; its radius half the door's
/// width, the agent's half width and the half unit a closed door pushes an agent without the key
/// back by, so that the push-back position lies on its edge, outside (reach is strict). An option
/// that targets the region is not reached until the door is touched: the demos' last row is the
/// step before the door opens (the room: x 125 walking right, the door touched from 129; the game:
/// 128), and an option that stopped there left the last step to whatever the meta-controller
/// chose next.
pub fn door_regions() -> Vec<GoalRegion> {
    DOORS
        .iter()
        .map(|door| GoalRegion {
            features: &["x", "y"],
            center: vec![0.5 * (door.x0 + door.x1), TOP_FLOOR],
            radius: 0.5 * (door.x1 - door.x0) + AGENT_HALF_WIDTH + 0.5,
        })
        .collect()
}

/// The room's features and their bounds (the same for every [`RoomConfig`]; the real game scales
/// the features it shares with the room by these too).
pub fn observation_space() -> ObservationSpace {
    let skull = (SKULL_RANGE.0 - SKULL_RAM_OFFSET, SKULL_RANGE.1 - SKULL_RAM_OFFSET);
    // x, y, has_key, lives, skull_x, five flags, facing, two doors, the skull's direction.
    let low = [0.0, 0.0, 0.0, 0.0, skull.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -1.0];
    let high = [ROOM_WIDTH, TOP_FLOOR + 30.0, 1.0, 5.0, skull.1, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    ObservationSpace { names: &FEATURES, low: low.to_vec(), high: high.to_vec() }
}

impl Env for Room {
    fn feature_names(&self) -> &'static [&'static str] {
        &FEATURES
    }

    fn observation_space(&self) -> ObservationSpace {
        observation_space()
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(self.config.actions.names())
    }

    fn reset(&mut self, seed: u64) {
        self.state = RoomState::initial();
        self.observe();
        if self.config.noop_max > 0 {
            let noops = ChaCha8Rng::seed_from_u64(seed).gen_range(0..=self.config.noop_max);
            for _ in 0..noops {
                self.step_atari(0);
            }
            self.state.steps = 0;
        }
    }

    fn step(&mut self, action: &Action) -> Result<Step, InvalidAction> {
        let invalid = || InvalidAction { action: action.clone(), space: self.action_space() };
        let Action::Discrete(a) = action else {
            return Err(invalid());
        };
        let atari = self.config.actions.atari(*a).ok_or_else(invalid)?;
        Ok(self.step_atari(atari))
    }

    fn observation(&self) -> &[f64] {
        &self.observation
    }

    fn render(&self) -> Frame {
        render::frame(&self.state)
    }

    fn jump_floor(&self, features: &[String], point: &[f64]) -> Option<Vec<f64>> {
        jump_floor(features, point)
    }

    fn goal_regions(&self) -> Vec<GoalRegion> {
        self.config.task.goal_regions()
    }

    fn is_success(&self, step: &Step) -> bool {
        self.config.task.solved_by(step.reward)
    }
}
