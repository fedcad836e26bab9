//! A scripted expert that plays the human route through the room: down the middle ladder, jump
//! to the rope, jump to the right ledge, down the right ladder, over the skull, up the left
//! ladder, jump for the key, and all the way back up to a door.
//!
//! Each demonstration varies (from its seed): pauses before some legs, where on the rope it
//! climbs to before jumping, how close to the skull it jumps, small back-and-forth detours on the
//! bottom floor, and which door it opens.
//!
//! The expert plays closed loop on an [`AgentView`]: position, posture and the skull, which the
//! built-in room reads off its state and the real game off its RAM (`ale::Ale::agent_view`), so
//! that one route serves both and a timing difference between them is corrected, not replayed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::actions::{DOWN, FIRE, LEFT, LEFTFIRE, NOOP, RIGHT, RIGHTFIRE, UP};
use super::geometry::*;
use super::{Mode, Room, RoomState, ROPE_CLIMB, WALK};
use crate::env::{Action, Env};

/// What the expert reads of the game at each step, in RAM coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentView {
    /// Agent x.
    pub x: f64,
    /// Agent feet height.
    pub y: f64,
    /// What the agent is doing.
    pub posture: Posture,
    /// Skull x in agent coordinates (where it touches the agent).
    pub skull_x: f64,
    /// The way the skull rolls: 1 right, -1 left (0: not yet known).
    pub skull_dir: f64,
}

/// The agent's posture, as far as the expert needs it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Posture {
    /// On a platform, free to walk, climb or jump.
    Standing,
    /// On a ladder.
    Climbing,
    /// Hanging on the rope.
    Rope,
    /// Jumping or falling.
    Airborne,
    /// In the death animation.
    Dying,
}

impl AgentView {
    /// The built-in room's view of its state.
    pub fn of_room(s: &RoomState) -> Self {
        let posture = match s.mode {
            Mode::Standing => Posture::Standing,
            Mode::Climbing(_) => Posture::Climbing,
            Mode::Rope => Posture::Rope,
            Mode::Airborne(_) => Posture::Airborne,
            Mode::Dying(_) => Posture::Dying,
        };
        AgentView { x: s.x, y: s.y, posture, skull_x: s.skull_x, skull_dir: s.skull_dir }
    }
}

/// One leg of the route.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Leg {
    /// Press `action` until the agent stands at height `y`.
    ClimbTo { action: usize, y: f64 },
    /// Walk until x is within `tolerance` of `x` (on the current platform).
    WalkTo { x: f64, tolerance: f64 },
    /// Jump with `action` and wait until the agent stands or hangs again.
    Jump { action: usize },
    /// On the rope, climb to about height `y`.
    RopeTo { y: f64 },
    /// Walk along the bottom floor to `x`, jumping over the skull on the way.
    CrossFloor { x: f64 },
    /// Do nothing for this many steps.
    Pause(usize),
}

/// The expert's plan and progress for one demonstration.
#[derive(Debug, Clone)]
pub struct Expert {
    legs: Vec<Leg>,
    next: usize,
    paused: usize,
    jumped: bool,
    /// Distance ahead of the agent at which it jumps over an approaching skull.
    skull_trigger: f64,
    /// Stop walking a step short of the jump distance and let the skull roll in (the real
    /// game's narrower window, see [`Expert::for_real_game`]).
    wait_for_skull: bool,
}

impl Expert {
    /// The plan for the demonstration with this seed.
    pub fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pause = |rng: &mut ChaCha8Rng| Leg::Pause(if rng.gen_bool(0.5) { rng.gen_range(1..=6) } else { 0 });
        let left_door = rng.gen_bool(0.5);
        // Targets follow from the jump's reach (3 + 4 + 4 + 4 + 4 sideways in the arc, then 1-2
        // per step falling), the rope's catch distance (4) and the belt's drift (-2).
        let mut legs = vec![
            pause(&mut rng),
            Leg::ClimbTo { action: DOWN, y: MIDDLE_FLOOR },
            Leg::WalkTo { x: 89.0 + rng.gen_range(0.0..2.0), tolerance: 1.0 },
            Leg::Jump { action: RIGHTFIRE },
            Leg::RopeTo { y: rng.gen_range(190.0..199.0) },
            pause(&mut rng),
            Leg::Jump { action: RIGHTFIRE },
            Leg::WalkTo { x: LADDERS[2].x, tolerance: 2.0 },
            Leg::ClimbTo { action: DOWN, y: BOTTOM_FLOOR },
            pause(&mut rng),
        ];
        if rng.gen_bool(0.5) {
            // A small detour: a few steps toward the skull and back.
            let x = rng.gen_range(110.0..125.0);
            legs.extend([Leg::WalkTo { x, tolerance: 2.0 }, Leg::WalkTo { x: x + 8.0, tolerance: 2.0 }]);
        }
        legs.extend([
            Leg::CrossFloor { x: LADDERS[1].x },
            Leg::ClimbTo { action: UP, y: MIDDLE_FLOOR },
            Leg::WalkTo { x: rng.gen_range(11.0..15.0), tolerance: 2.0 },
            pause(&mut rng),
            Leg::Jump { action: FIRE },
            Leg::WalkTo { x: LADDERS[1].x, tolerance: 2.0 },
            Leg::ClimbTo { action: DOWN, y: BOTTOM_FLOOR },
            Leg::CrossFloor { x: LADDERS[2].x },
            Leg::ClimbTo { action: UP, y: MIDDLE_FLOOR },
            Leg::WalkTo { x: 124.0 + rng.gen_range(0.0..2.0), tolerance: 1.0 },
            Leg::Jump { action: LEFTFIRE },
            Leg::RopeTo { y: rng.gen_range(190.0..199.0) },
            Leg::Jump { action: LEFTFIRE },
            Leg::WalkTo { x: LADDERS[0].x, tolerance: 2.0 },
            Leg::ClimbTo { action: UP, y: TOP_FLOOR },
            pause(&mut rng),
        ]);
        if left_door {
            legs.extend([
                Leg::WalkTo { x: 66.0 + rng.gen_range(0.0..2.0), tolerance: 1.0 },
                Leg::Jump { action: LEFTFIRE },
                Leg::WalkTo { x: 0.0, tolerance: 0.0 },
            ]);
        } else {
            legs.extend([
                Leg::WalkTo { x: 85.0 + rng.gen_range(0.0..2.0), tolerance: 1.0 },
                Leg::Jump { action: RIGHTFIRE },
                Leg::WalkTo { x: ROOM_WIDTH, tolerance: 0.0 },
            ]);
        }
        let skull_trigger = rng.gen_range(12.0..15.5);
        Expert { legs, next: 0, paused: 0, jumped: false, skull_trigger, wait_for_skull: false }
    }

    /// The same plan for the real game, whose skull is cleared only by a jump from 12 to 15 units
    /// ahead (measured both ways; the room's window is wider): the expert jumps from 12.5 to
    /// 14.5 units (the room's draw mapped onto that range) and waits for the skull to roll in
    /// rather than walking into the window, where one 5-unit step (walk and roll) can overshoot.
    pub fn for_real_game(seed: u64) -> Self {
        let mut expert = Expert::new(seed);
        expert.skull_trigger = 12.5 + (expert.skull_trigger - 12.0) * (2.0 / 3.5);
        expert.wait_for_skull = true;
        expert
    }

    /// True when the plan is used up (the agent should have opened a door by then).
    pub fn finished(&self) -> bool {
        self.next >= self.legs.len()
    }

    /// The Atari action for what the agent sees now.
    pub fn act(&mut self, s: &AgentView) -> usize {
        if s.posture == Posture::Dying {
            return NOOP;
        }
        while let Some(&leg) = self.legs.get(self.next) {
            if let Some(a) = self.leg_action(leg, s) {
                return a;
            }
            self.next += 1;
            self.paused = 0;
            self.jumped = false;
        }
        NOOP
    }

    /// The action for `leg`, or `None` when it is done.
    fn leg_action(&mut self, leg: Leg, s: &AgentView) -> Option<usize> {
        let steady = matches!(s.posture, Posture::Standing | Posture::Rope);
        match leg {
            Leg::Pause(n) => (self.paused < n).then(|| {
                self.paused += 1;
                NOOP
            }),
            Leg::ClimbTo { action, y } => (!(s.posture == Posture::Standing && s.y == y)).then_some(action),
            Leg::WalkTo { x, tolerance } => {
                let drift = platform_at(s.x, s.y).map_or(0.0, |p| p.drift);
                let ahead = x - s.x;
                if s.posture != Posture::Standing {
                    return None;
                }
                if tolerance == 0.0 {
                    // Walk into a wall (a door): keep going until the episode ends.
                    return Some(if ahead > 0.0 { RIGHT } else { LEFT });
                }
                // Half a step of the net motion either way (walking plus the belt) is as close
                // as the agent can get.
                let step = if ahead > 0.0 { WALK + drift } else { WALK - drift };
                if ahead.abs() <= tolerance.max(step.abs() / 2.0) {
                    return None;
                }
                Some(if ahead > 0.0 { RIGHT } else { LEFT })
            }
            Leg::Jump { action } => {
                if !self.jumped {
                    self.jumped = true;
                    return Some(action);
                }
                (!steady).then_some(NOOP)
            }
            Leg::RopeTo { y } => {
                if s.posture != Posture::Rope {
                    return (!steady).then_some(NOOP);
                }
                // Within half a climbing step of the target is as close as it gets.
                let half = ROPE_CLIMB / 2.0 + 0.1;
                if s.y < y - half && s.y < ROPE_TOP {
                    Some(UP)
                } else if s.y > y + half && s.y > ROPE_BOTTOM + ROPE_CLIMB {
                    Some(DOWN)
                } else {
                    None
                }
            }
            Leg::CrossFloor { x } => self.cross_floor(s, x),
        }
    }

    /// Walks along the bottom floor to `x`, waiting for the skull to come toward the agent and
    /// jumping over it at `skull_trigger` distance.
    fn cross_floor(&mut self, s: &AgentView, x: f64) -> Option<usize> {
        if s.posture != Posture::Standing {
            return Some(NOOP); // in the middle of a jump
        }
        let dir = (x - s.x).signum();
        if (x - s.x).abs() <= LADDER_SNAP - 1.0 {
            return None;
        }
        // Distance to the skull along the walking direction (positive: ahead).
        let ahead = (s.skull_x - s.x) * dir;
        let passed = ahead < -SKULL_HALF_WIDTH;
        if passed {
            return Some(if dir > 0.0 { RIGHT } else { LEFT });
        }
        // Room for the skull to keep rolling toward us through the jump.
        let room_to_roll = if s.skull_dir > 0.0 { SKULL_RANGE.1 - s.skull_x } else { s.skull_x - SKULL_RANGE.0 };
        // A skull about to turn at its range's end counts as rolling away: no jump over it then.
        let approaching = s.skull_dir * dir < 0.0 && room_to_roll >= 8.0;
        if approaching && ahead <= self.skull_trigger + 0.5 && ahead >= (self.skull_trigger - 5.0).max(7.5) {
            return Some(if dir > 0.0 { RIGHTFIRE } else { LEFTFIRE });
        }
        // A walking step closes WALK + 1 (the skull rolls 1): one that would land below the
        // jump distance waits instead.
        if self.wait_for_skull
            && approaching
            && ahead > self.skull_trigger + 0.5
            && ahead - (WALK + 1.0) < self.skull_trigger - 0.5
        {
            return Some(NOOP);
        }
        // Close in while the skull rolls away or is far; keep a safe distance otherwise.
        let safe = if approaching { self.skull_trigger + 6.0 } else { 24.0 };
        if ahead > safe + WALK || (approaching && ahead > self.skull_trigger + 0.5) {
            return Some(if dir > 0.0 { RIGHT } else { LEFT });
        }
        if ahead < 14.0 && !approaching {
            // Too close to a skull rolling away: back off.
            return Some(if dir > 0.0 { LEFT } else { RIGHT });
        }
        Some(NOOP)
    }
}

/// Plays the expert demonstration with this seed in a default room and returns its Atari
/// actions (the episode ends when a door opens, or at the step limit if the expert failed).
pub fn actions(seed: u64) -> Vec<usize> {
    let mut room = Room::new(super::RoomConfig::default());
    play(&mut room, &mut Expert::new(seed), room_view)
}

/// The room's view of itself, as the expert reads it.
fn room_view(room: &Room) -> AgentView {
    AgentView::of_room(room.state())
}

/// Plays `expert` closed loop in `env` from where it stands until the episode ends; its Atari
/// actions.
fn play<E: Env>(env: &mut E, expert: &mut Expert, view: impl Fn(&E) -> AgentView) -> Vec<usize> {
    let mut actions = Vec::new();
    loop {
        let a = expert.act(&view(env));
        let step = env.step(&Action::Discrete(a)).expect("the expert plays Atari actions");
        actions.push(a);
        if step.done() {
            return actions;
        }
    }
}

/// `n` expert demonstrations (columns `t`, the room's features, `action`, `reward`), the i-th
/// played with seed `seed * 1000 + i` and named `demo_II.csv`. Fails if an expert run does not
/// collect the key and open a door without losing a life.
pub fn demonstrations(n: usize, seed: u64) -> crate::Result<Vec<crate::demo::Demonstration>> {
    let mut room = Room::new(super::RoomConfig::default());
    play_demonstrations(&mut room, n, seed, Expert::new, room_view)
}

/// `n` demonstrations of `expert(seed * 1000 + i)` played closed loop in `env` (the room or the
/// real game: `view` reads what the expert needs from it), each from a reset with seed 0 and
/// recorded by replaying its actions, named `demo_II.csv`. Fails, naming the seed, if a run does
/// not collect the key and open a door without losing a life.
pub fn play_demonstrations<E: Env>(
    env: &mut E,
    n: usize,
    seed: u64,
    expert: impl Fn(u64) -> Expert,
    view: impl Fn(&E) -> AgentView,
) -> crate::Result<Vec<crate::demo::Demonstration>> {
    use crate::demo::DemoSource;
    let lives = env.feature_names().iter().position(|&f| f == "lives").expect("both Montezuma simulators count lives");
    (0..n)
        .map(|i| {
            let demo_seed = seed.wrapping_mul(1000).wrapping_add(i as u64);
            env.reset(0);
            let actions: Vec<Action> = play(env, &mut expert(demo_seed), &view).into_iter().map(Action::Discrete).collect();
            let source = DemoSource { file: format!("demo_{i:02}.csv").into(), episode: None };
            let (demo, _) = crate::env::replay(env, &actions, 0, source)?;
            let reward = demo.column_index("reward").expect("replay writes a reward column");
            let total: f64 = (0..demo.len()).map(|t| demo.row(t)[reward]).sum();
            let (left, at) = (env.observation()[lives], view(env));
            if total < super::KEY_REWARD + super::DOOR_REWARD || left < 5.0 {
                return Err(crate::Error::Failed(format!(
                    "the expert failed on seed {demo_seed}: return {total}, {left} lives left after {} steps at x {}, y {}",
                    demo.len(),
                    at.x,
                    at.y
                )));
            }
            Ok(demo)
        })
        .collect()
}
