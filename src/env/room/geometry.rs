//! The layout of Montezuma's Revenge's first room, in the real game's RAM coordinates.
//!
//! x is `ram[42]` (the agent's horizontal position, 0 at the left wall), y is `ram[43]` (the height
//! of the agent's feet, growing upwards). Measured against the ALE frame (160 x 210, y down;
//! ../shared/notes/montezuma-room.md): RAM y = 328 - frame y of the floor under the agent (top
//! floor 93 -> 235, conveyor 136 -> 192, bottom floor 180 -> 148), RAM x = frame x - 3 (start
//! platform edges 68/91 -> 63/89 where walking off is fatal; rope 112 -> 109).
//!
//! The agent is a box `AGENT_HALF_WIDTH` to each side of x and `AGENT_HEIGHT` above y.

/// Something the agent can stand on: `x0..=x1` at height `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Platform {
    /// Name, for messages and pictures.
    pub name: &'static str,
    /// Left end.
    pub x0: f64,
    /// Right end.
    pub x1: f64,
    /// Height of its surface.
    pub y: f64,
    /// Horizontal drift of an agent standing on it, per step (the conveyor's belt).
    pub drift: f64,
    /// Which of its ends (left, right) do not hold: an agent on that end stands there for the
    /// step that brought it, then falls (measured: the start platform's 63 and 89, the conveyor's
    /// 56; the conveyor's 100 and the top right floor's 100 hold; the others are not measured).
    pub falling_ends: (bool, bool),
}

impl Platform {
    /// How far the belt carries a standing agent in frame `frame` (1 to 4) of a step: a pixel in
    /// the second and fourth (measured: walks off the conveyor's ends, frame by frame).
    pub fn belt_in_frame(&self, frame: usize) -> f64 {
        if frame.is_multiple_of(2) {
            self.drift / 2.0
        } else {
            0.0
        }
    }

    /// True when the agent at `x` is held up: anywhere on it, and at its ends unless they fall
    /// ([`Platform::falling_ends`]). Measured in the real game: an agent that walks onto the start
    /// platform's 63 or 89 stands there for the step, then falls at the next whatever it
    /// presses; one landing at 63 falls on through it.
    pub fn holds(&self, x: f64) -> bool {
        (self.x0..=self.x1).contains(&x)
            && !(x == self.x0 && self.falling_ends.0)
            && !(x == self.x1 && self.falling_ends.1)
    }
}

/// A ladder at `x` from `bottom` to `top`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ladder {
    /// Name.
    pub name: &'static str,
    /// Horizontal position.
    pub x: f64,
    /// Height of its lower end (a platform).
    pub bottom: f64,
    /// Height of its upper end (a platform).
    pub top: f64,
}

/// A closed region `x0..=x1, y0..=y1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Left.
    pub x0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y0: f64,
    /// Top.
    pub y1: f64,
}

impl Region {
    /// True when the region overlaps the agent standing with its feet at (x, y).
    pub fn touches_agent(&self, x: f64, y: f64) -> bool {
        x + AGENT_HALF_WIDTH >= self.x0
            && x - AGENT_HALF_WIDTH <= self.x1
            && y + AGENT_HEIGHT >= self.y0
            && y <= self.y1
    }
}

/// The room's walls: x runs from 0 to this.
pub const ROOM_WIDTH: f64 = 152.0;
/// The x the agent's feet at height `y` can reach, walking or in the air: the bottom floor's
/// walls stand at 20 and 133 (the ladders' feet), the middle floor's at 9 and 145, up to the top
/// floor's height (measured in the real game: walks and jumps into each; the top floor's walls
/// are not measured and stay the room's 0 and 152).
pub fn walls_at(y: f64) -> (f64, f64) {
    if y < MIDDLE_FLOOR {
        (20.0, 133.0)
    } else if y < TOP_FLOOR {
        (9.0, 145.0)
    } else {
        (0.0, ROOM_WIDTH)
    }
}

/// Half the agent's width.
pub const AGENT_HALF_WIDTH: f64 = 4.0;
/// The agent's height (the sprite is about 21 pixels tall).
pub const AGENT_HEIGHT: f64 = 20.0;

/// Height of the top floor (start platform).
pub const TOP_FLOOR: f64 = 235.0;
/// Height of the conveyor and the two ledges.
pub const MIDDLE_FLOOR: f64 = 192.0;
/// Height of the bottom floor.
pub const BOTTOM_FLOOR: f64 = 148.0;

/// Where an episode starts (and the agent respawns).
pub const START: (f64, f64) = (77.0, TOP_FLOOR);

/// Every platform. The top floor is three pieces with gaps the agent jumps (or dies in).
pub const PLATFORMS: [Platform; 7] = [
    Platform { name: "top left floor", x0: 0.0, x1: 52.0, y: TOP_FLOOR, drift: 0.0, falling_ends: (false, false) },
    Platform { name: "start platform", x0: 63.0, x1: 89.0, y: TOP_FLOOR, drift: 0.0, falling_ends: (true, true) },
    Platform { name: "top right floor", x0: 100.0, x1: 152.0, y: TOP_FLOOR, drift: 0.0, falling_ends: (false, false) },
    Platform { name: "left ledge", x0: 0.0, x1: 32.0, y: MIDDLE_FLOOR, drift: 0.0, falling_ends: (false, false) },
    Platform { name: "conveyor", x0: 56.0, x1: 100.0, y: MIDDLE_FLOOR, drift: -2.0, falling_ends: (true, false) },
    Platform { name: "right ledge", x0: 120.0, x1: 145.0, y: MIDDLE_FLOOR, drift: 0.0, falling_ends: (false, false) },
    Platform { name: "bottom floor", x0: 0.0, x1: 152.0, y: BOTTOM_FLOOR, drift: 0.0, falling_ends: (false, false) },
];

/// The three ladders.
pub const LADDERS: [Ladder; 3] = [
    Ladder { name: "middle ladder", x: 77.0, bottom: MIDDLE_FLOOR, top: TOP_FLOOR },
    Ladder { name: "left ladder", x: 21.0, bottom: BOTTOM_FLOOR, top: MIDDLE_FLOOR },
    Ladder { name: "right ladder", x: 133.0, bottom: BOTTOM_FLOOR, top: MIDDLE_FLOOR },
];

/// How far left and right of a ladder's x the agent can be to take it (it snaps onto the ladder).
/// Measured in the real game at the middle ladder (77): DOWN at the top takes it from 73 and
/// 81, not from 71 or 83; UP on the conveyor from 74 to 82 (and from 84, the belt carrying the
/// agent to 82 in the step's last frame), not from 72 or 86.
pub const LADDER_REACH: (f64, f64) = (4.0, 5.0);
/// How near a ladder's x a point counts as on it (a climbing agent stands at its x): the
/// tolerance of [`jump_floor_under`] and of the expert's walks to a ladder.
pub const LADDER_SNAP: f64 = 3.0;

/// The rope: x and the range of the agent's feet while hanging on it.
pub const ROPE_X: f64 = 109.0;
/// Lowest feet height on the rope.
pub const ROPE_BOTTOM: f64 = 173.0;
/// Highest feet height on the rope.
pub const ROPE_TOP: f64 = 208.0;
/// Where a jumping agent's x catches the rope, frame by frame (one frame later, at that frame's
/// height): within 3 of it coming from the left, 4 from the right (measured in the real game:
/// take-offs from the conveyor and the right ledge, tests/ale_fidelity.rs).
pub const ROPE_REACH: (f64, f64) = (ROPE_X - 3.0, ROPE_X + 4.0);
/// The same once the jump's arc is over and the agent falls: one further either way (measured).
pub const ROPE_REACH_FALLING: (f64, f64) = (ROPE_X - 4.0, ROPE_X + 5.0);
/// The heights at which a catch holds (measured: 209 the highest; below about 178 the agent
/// falls past the rope).
pub const ROPE_CATCH_HEIGHTS: (f64, f64) = (178.0, 209.0);

/// The key, hanging above the left ledge: reached by jumping from the ledge (+100).
pub const KEY: Region = Region { x0: 10.0, x1: 16.0, y0: 215.0, y1: 229.0 };

/// The two doors on the top floor, each opened by touching it with the key (+300).
pub const DOORS: [Region; 2] = [
    Region { x0: 17.0, x1: 20.0, y0: TOP_FLOOR, y1: TOP_FLOOR + 36.0 },
    Region { x0: 133.0, x1: 136.0, y0: TOP_FLOOR, y1: TOP_FLOOR + 36.0 },
];

/// The skull rolls on the bottom floor between these x (agent coordinates; `ram[47]` 22 to 72 in
/// the real game), 1 per step.
pub const SKULL_RANGE: (f64, f64) = (57.0, 107.0);
/// Where the skull starts (agent coordinates; `ram[47]` reads 58 at reset); it first rolls left.
pub const SKULL_START: f64 = 93.0;
/// The skull's RAM x (`ram[47]`) is its agent-coordinate x minus this (the real game: an agent at
/// x 85 died touching a skull whose `ram[47]` read 48).
pub const SKULL_RAM_OFFSET: f64 = 35.0;
/// The skull kills when |agent x - skull x| is below this and the agent's feet are below
/// `BOTTOM_FLOOR + SKULL_HEIGHT`.
pub const SKULL_HALF_WIDTH: f64 = 5.0;
/// Height of the skull.
pub const SKULL_HEIGHT: f64 = 8.0;

/// The platform the agent stands on at (x, y), if any.
pub fn platform_at(x: f64, y: f64) -> Option<&'static Platform> {
    PLATFORMS.iter().find(|p| p.y == y && x >= p.x0 && x <= p.x1)
}

/// The height of the floor a jump through (x, y), a point in the air, starts from: the highest
/// platform under it, when (x, y) lies no higher above it than a jump's arc rises (17) and is
/// not where the agent can be off the floor without jumping (a ladder, the rope). `None` for a
/// point on a platform, a ladder or the rope, or over a gap too high to jump to.
pub fn jump_floor_under(x: f64, y: f64) -> Option<f64> {
    let rise: f64 = super::JUMP_DY
        .iter()
        .scan(0.0, |h, dy| {
            *h += dy;
            Some(*h)
        })
        .fold(0.0, f64::max);
    let on_ladder = LADDERS.iter().any(|l| (x - l.x).abs() <= LADDER_SNAP && (l.bottom..=l.top).contains(&y));
    let on_rope = (ROPE_REACH.0..=ROPE_REACH.1).contains(&x) && (ROPE_BOTTOM..=ROPE_TOP).contains(&y);
    if platform_at(x, y).is_some() || on_ladder || on_rope {
        return None;
    }
    let floor =
        PLATFORMS.iter().filter(|p| x >= p.x0 && x <= p.x1 && p.y < y).map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
    (floor.is_finite() && y - floor <= rise).then_some(floor)
}

/// The ladder the agent at (x, y) can climb in direction `up`, if any ([`LADDER_REACH`]).
pub fn ladder_at(x: f64, y: f64, up: bool) -> Option<&'static Ladder> {
    LADDERS.iter().find(|l| {
        (l.x - LADDER_REACH.0..=l.x + LADDER_REACH.1).contains(&x)
            && if up { y >= l.bottom && y < l.top } else { y > l.bottom && y <= l.top }
    })
}
