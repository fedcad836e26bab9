//! The 18 Atari actions (ALE's order) and the usual 8-action subset.

/// ALE's 18 action names, index = action number in the real game.
pub const ATARI_ACTIONS: [&str; 18] = [
    "NOOP",
    "FIRE",
    "UP",
    "RIGHT",
    "LEFT",
    "DOWN",
    "UPRIGHT",
    "UPLEFT",
    "DOWNRIGHT",
    "DOWNLEFT",
    "UPFIRE",
    "RIGHTFIRE",
    "LEFTFIRE",
    "DOWNFIRE",
    "UPRIGHTFIRE",
    "UPLEFTFIRE",
    "DOWNRIGHTFIRE",
    "DOWNLEFTFIRE",
];

/// Atari action numbers, by name.
pub const NOOP: usize = 0;
/// Jump.
pub const FIRE: usize = 1;
/// Climb up.
pub const UP: usize = 2;
/// Walk right.
pub const RIGHT: usize = 3;
/// Walk left.
pub const LEFT: usize = 4;
/// Climb down.
pub const DOWN: usize = 5;
/// Up and right: standing it walks right, on a ladder or the rope it holds still.
pub const UPRIGHT: usize = 6;
/// Up and left: as [`UPRIGHT`], leftwards.
pub const UPLEFT: usize = 7;
/// Down and right: as [`UPRIGHT`] (standing at a ladder's top it walks, it does not climb).
pub const DOWNRIGHT: usize = 8;
/// Down and left: as [`DOWNRIGHT`], leftwards.
pub const DOWNLEFT: usize = 9;
/// Jump straight up; on a ladder or the rope it climbs up.
pub const UPFIRE: usize = 10;
/// Jump to the right.
pub const RIGHTFIRE: usize = 11;
/// Jump to the left.
pub const LEFTFIRE: usize = 12;
/// Not a jump: DOWN with the jump latch set.
pub const DOWNFIRE: usize = 13;
/// Jump to the right, as [`RIGHTFIRE`].
pub const UPRIGHTFIRE: usize = 14;
/// Jump to the left, as [`LEFTFIRE`].
pub const UPLEFTFIRE: usize = 15;
/// Jump to the right, as [`RIGHTFIRE`].
pub const DOWNRIGHTFIRE: usize = 16;
/// Jump to the left, as [`LEFTFIRE`].
pub const DOWNLEFTFIRE: usize = 17;

/// The 8-action subset (index into [`ATARI_ACTIONS`]): NOOP, FIRE, UP, RIGHT, LEFT, DOWN,
/// RIGHTFIRE, LEFTFIRE: enough for the human route (directional jumps included).
pub const MINIMAL_ACTIONS: [usize; 8] = [0, 1, 2, 3, 4, 5, 11, 12];

/// Which action set the room exposes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSet {
    /// All 18 Atari actions.
    #[default]
    Full,
    /// [`MINIMAL_ACTIONS`].
    Minimal,
}

impl ActionSet {
    /// The names of the actions, in index order.
    pub fn names(self) -> Vec<&'static str> {
        match self {
            ActionSet::Full => ATARI_ACTIONS.to_vec(),
            ActionSet::Minimal => MINIMAL_ACTIONS.iter().map(|&a| ATARI_ACTIONS[a]).collect(),
        }
    }

    /// The Atari action number of action `index` of this set.
    pub fn atari(self, index: usize) -> Option<usize> {
        match self {
            ActionSet::Full => (index < 18).then_some(index),
            ActionSet::Minimal => MINIMAL_ACTIONS.get(index).copied(),
        }
    }

    /// The index in this set of Atari action number `atari` (the numbers demonstrations record);
    /// `None` when the set lacks it.
    pub fn index_of(self, atari: usize) -> Option<usize> {
        (0..self.names().len()).find(|&i| self.atari(i) == Some(atari))
    }
}

/// What an Atari action asks for: horizontal direction (-1, 0, 1), vertical (-1 down, 0, 1 up)
/// and whether the button (jump) is pressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Controls {
    /// -1 left, 1 right.
    pub horizontal: i8,
    /// -1 down, 1 up.
    pub vertical: i8,
    /// Jump.
    pub fire: bool,
}

impl Controls {
    /// No direction, FIRE as given: what a flight started by a take-off or a fall holds.
    pub const fn fire_only(fire: bool) -> Controls {
        Controls { horizontal: 0, vertical: 0, fire }
    }
}

/// Decodes Atari action number `a` (< 18).
pub fn controls(a: usize) -> Controls {
    let name = ATARI_ACTIONS[a];
    Controls {
        horizontal: if name.contains("RIGHT") {
            1
        } else if name.contains("LEFT") {
            -1
        } else {
            0
        },
        vertical: if name.contains("UP") {
            1
        } else if name.contains("DOWN") {
            -1
        } else {
            0
        },
        fire: name.contains("FIRE"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_compound_actions() {
        assert_eq!(controls(0), Controls { horizontal: 0, vertical: 0, fire: false });
        assert_eq!(controls(11), Controls { horizontal: 1, vertical: 0, fire: true });
        assert_eq!(controls(17), Controls { horizontal: -1, vertical: -1, fire: true });
        assert_eq!(controls(6), Controls { horizontal: 1, vertical: 1, fire: false });
        assert_eq!(ActionSet::Minimal.index_of(11), Some(6));
        assert_eq!(ActionSet::Minimal.index_of(6), None);
        assert_eq!(ActionSet::Full.index_of(17), Some(17));
        assert_eq!(ActionSet::Full.index_of(18), None);
        assert_eq!(
            ActionSet::Minimal.names(),
            ["NOOP", "FIRE", "UP", "RIGHT", "LEFT", "DOWN", "RIGHTFIRE", "LEFTFIRE"]
        );
    }
}
