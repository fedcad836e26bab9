//! `ale:montezuma_revenge`: the real game through the Arcade Learning Environment (cargo
//! feature `ale`), with the same [`Env`](crate::env::Env) interface and features read from RAM.
//!
//! One step is 4 emulator frames (action repeat 4, rewards summed); sticky actions are off
//! (`repeat_action_probability` 0) so a replay is deterministic. Features, from RAM: `x` =
//! `ram[42]`, `y` = `ram[43]`, `has_key` = a key bit of the inventory `ram[65]` (bits 1-4), `lives`
//! = `ram[58]`, `skull_x` = `ram[47]`, `skull_y` = `ram[46]`, `on_ladder` / `on_rope` / `airborne`
//! = the agent's posture (`ram[53]`, `ram[56]`; as the built-in room's flags), `dying` = `ram[55]`
//! != 0 and the step after, until the respawn has moved the agent to the start, `room` =
//! `ram[3]`, `facing` = 1 right / -1 left (`ram[52]`'s bits 7 and 6; the last
//! direction while climbing, whose codes carry none), `skull_dir` = the sign of `ram[47]`'s last
//! change (0 until the skull first moves, and once it is gone: the skull bit of `ram[66]`, the
//! room's objects, cleared when it kills; the built-in room's `skull_dir`). Shared features have
//! the room's bounds, so that the options' inputs scale alike in both.
//! The episode ends at game over or, with `end_on_door`, when a door opens (a +300 reward); it
//! is truncated after `max_steps`.

//!
//! Without feature `ale` only the settings ([`AleConfig`]), the feature names and [`find_rom`]
//! are built, so that a train config naming the real game is read and refused with the command
//! that builds it (`make build-ale`).

#[cfg(feature = "ale")]
use std::ffi::CString;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

#[cfg(feature = "ale")]
use super::{Action, ActionSpace, Env, Frame, GoalRegion, InvalidAction, ObservationSpace, Step};
#[cfg(feature = "ale")]
use crate::env::room::actions::ATARI_ACTIONS;
#[cfg(feature = "ale")]
use crate::env::room::expert::{AgentView, Posture};
use crate::error::{Error, Result};

/// The real game's name in `--env` and in train configs.
pub const NAME: &str = "ale:montezuma_revenge";

/// Feature names of the real game, in order.
pub const FEATURES: [&str; 13] = [
    "x",
    "y",
    "has_key",
    "lives",
    "skull_x",
    "skull_y",
    "on_ladder",
    "on_rope",
    "airborne",
    "dying",
    "room",
    "facing",
    "skull_dir",
];

/// Where [`FEATURES`] holds what `observe` carries from one step to the next.
#[cfg(feature = "ale")]
const SKULL_X: usize = 4;
#[cfg(feature = "ale")]
const FACING: usize = 11;
#[cfg(feature = "ale")]
const SKULL_DIR: usize = 12;

/// The skull's x in agent coordinates is `ram[47]` plus this. Measured by jumping over it from
/// both sides (cleared from 10 to 14 units ahead of `ram[47]` + 35 walking left, 14 to 17 walking
/// right: symmetric, 12 to 15 either way, about this offset). The built-in room uses 35
/// (`room::geometry::SKULL_RAM_OFFSET`), so its skull stands 2 units right of the game's.
pub const SKULL_OFFSET: f64 = 33.0;

/// Emulator frames per agent step.
pub const ACTION_REPEAT: usize = 4;

/// Where the ROM is looked for, in order: the given path, `$HSG_ROM`, the ROM inside an
/// installed `ale_py` package, and `~/.cache/hsg/roms/` (where `make rom` puts it).
pub fn find_rom(given: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = given {
        return if p.is_file() { Ok(p.to_path_buf()) } else { Err(Error::unusable(p, "no such ROM file")) };
    }
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(p) = std::env::var_os("HSG_ROM") {
        candidates.push(p.into());
    }
    let python = std::process::Command::new("python3")
        .args(["-c", "import ale_py, os; print(os.path.dirname(ale_py.__file__))"])
        .output();
    if let Ok(out) = python {
        if out.status.success() {
            let dir = String::from_utf8_lossy(&out.stdout).trim().to_owned();
            candidates.push(Path::new(&dir).join("roms").join("montezuma_revenge.bin"));
        }
    }
    if let Some(home) = std::env::var_os("HOME") {
        candidates.push(Path::new(&home).join(".cache/hsg/roms/montezuma_revenge.bin"));
    }
    candidates.into_iter().find(|p| p.is_file()).ok_or_else(|| {
        Error::Usage(
            "no Montezuma's Revenge ROM: pass --rom FILE, set HSG_ROM, install ale-py (pip install ale-py), \
             or run `make rom`"
                .into(),
        )
    })
}

/// `n` real games (at least one) on the ROM [`find_rom`] finds from `rom`, for the simulators
/// of a run ([`super::Simulator::open`]).
#[cfg(feature = "ale")]
pub fn open_games(config: &AleConfig, rom: Option<&Path>, n: usize) -> Result<Vec<Ale>> {
    let rom = find_rom(rom)?;
    (0..n.max(1)).map(|_| Ale::open(&rom, config.clone())).collect()
}

/// `n` expert demonstrations played in the real game (columns `t`, the game's features,
/// `action`, `reward`): the room's expert with the plan of seed `seed * 1000 + i`
/// (`Expert::for_real_game`), closed loop on the game's RAM ([`Ale::agent_view`]), named
/// `demo_II.csv`, on the ROM [`find_rom`] finds from `rom`. Fails if a run does not collect the
/// key and open a door without losing a life.
#[cfg(feature = "ale")]
pub fn demonstrations(n: usize, seed: u64, rom: Option<&Path>) -> Result<Vec<crate::demo::Demonstration>> {
    use crate::env::room::expert::{play_demonstrations, Expert};
    let mut game = Ale::open(&find_rom(rom)?, AleConfig::default())?;
    play_demonstrations(&mut game, n, seed, Expert::for_real_game, Ale::agent_view)
}

/// Without feature `ale`: the error that names the command that builds it.
#[cfg(not(feature = "ale"))]
pub fn demonstrations(_n: usize, _seed: u64, _rom: Option<&Path>) -> Result<Vec<crate::demo::Demonstration>> {
    Err(not_built())
}

/// Why a build without feature `ale` cannot run the real game.
pub fn not_built_reason() -> String {
    format!("{NAME} needs hsg built with the `ale` feature (make build-ale; the ROM: make rom)")
}

/// The error of a build without feature `ale` asked for the real game.
pub fn not_built() -> Error {
    Error::Usage(not_built_reason())
}

/// Settings of the real game (`[ale]` in a train config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AleConfig {
    /// End the episode when a door opens (the paper's reset rule).
    pub end_on_door: bool,
    /// Truncate after this many agent steps.
    pub max_steps: usize,
    /// What is paid for and ends the episode, as the room's `task` (which door opened is told
    /// by the agent's x from RAM on the step the game pays 300: the door nearest to it).
    pub task: crate::env::room::RoomTask,
}

impl Default for AleConfig {
    fn default() -> Self {
        AleConfig { end_on_door: true, max_steps: 5_000, task: crate::env::room::RoomTask::EitherDoor }
    }
}

impl AleConfig {
    /// Checks the settings before the game is started: `Err((key, what is wrong))`.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        crate::agent::params::first_failure(&[("max_steps", self.max_steps > 0, "must be at least 1")])
    }
}

/// The real game.
#[cfg(feature = "ale")]
pub struct Ale {
    ale: *mut ale_sys::ALEInterface,
    rom: CString,
    seed: Option<u64>,
    config: AleConfig,
    steps: usize,
    done: bool,
    observation: [f64; FEATURES.len()],
    posture: Posture,
    /// Whether `ram[56]` still holds a jump from before the last death (see `observe`).
    jump_flag_stale: bool,
    /// Steps since the death animation ended (saturating; `u8::MAX` before any death).
    steps_since_death: u8,
}

// SAFETY: an `Ale` owns its ALE instance exclusively (created in `open`, freed in `drop`, never
// shared), and ALE instances keep no state shared between them, so moving one to another thread
// is sound; `Ale` is not `Sync`, so no two threads use one at once. The training runner steps
// each simulator on a rayon thread.
#[cfg(feature = "ale")]
unsafe impl Send for Ale {}

#[cfg(feature = "ale")]
impl Ale {
    /// Loads the ROM at `rom`.
    pub fn open(rom: &Path, config: AleConfig) -> Result<Self> {
        let c_rom = CString::new(rom.as_os_str().to_string_lossy().into_owned())
            .map_err(|_| Error::unusable(rom, "the path contains a NUL byte"))?;
        // ALE logs "Running ROM file..." to stdout at every ROM load: errors only, so that hsg's
        // stdout (`hsg eval -o -`) stays its own. SAFETY: sets a global level; no preconditions.
        unsafe { ale_sys::setLoggerMode(2) };
        // SAFETY: ALE_new has no preconditions; the pointer is owned by `Ale` and freed in Drop.
        let ale = unsafe { ale_sys::ALE_new() };
        if ale.is_null() {
            return Err(Error::Failed("the Arcade Learning Environment could not be created".into()));
        }
        let mut env = Ale {
            ale,
            rom: c_rom,
            seed: None,
            config,
            steps: 0,
            done: false,
            observation: [0.0; FEATURES.len()],
            posture: Posture::Standing,
            jump_flag_stale: false,
            steps_since_death: u8::MAX,
        };
        env.reset(0);
        if env.ram()[3] != 1 && env.ram()[42] == 0 {
            return Err(Error::unusable(rom, "this ROM does not look like Montezuma's Revenge"));
        }
        Ok(env)
    }

    /// The 128 bytes of the console's RAM.
    pub fn ram(&self) -> [u8; 128] {
        let mut ram = [0u8; 128];
        // SAFETY: the ALE pointer is valid for self's lifetime; the Atari 2600 has 128 bytes of RAM.
        unsafe { ale_sys::getRAM(self.ale, ram.as_mut_ptr()) };
        ram
    }

    /// What the room's expert reads of the game now (`hsg demos --env ale:montezuma_revenge`).
    pub fn agent_view(&self) -> AgentView {
        let o = &self.observation;
        AgentView {
            x: o[0],
            y: o[1],
            posture: self.posture,
            skull_x: o[SKULL_X] + SKULL_OFFSET,
            skull_dir: o[SKULL_DIR],
        }
    }

    /// The game's step as the task pays it (after `observe`): a door the task does not count
    /// pays nothing and ends nothing; `key_only` ends at the key.
    fn task_step(&self, mut step: Step) -> Step {
        use crate::env::room::{door_at, RoomTask, DOOR_REWARD, KEY_REWARD};
        let task = self.config.task;
        if step.reward >= DOOR_REWARD {
            if task.door_counts(door_at(self.observation[0])) {
                step.terminated |= self.config.end_on_door;
            } else {
                step.reward -= DOOR_REWARD;
            }
        }
        if task == RoomTask::KeyOnly && step.reward >= KEY_REWARD {
            step.terminated = true;
        }
        step
    }

    fn observe(&mut self) {
        let r = self.ram();
        // The posture from RAM (read off the demos replayed in the game, with and without random
        // actions): ram[55] counts the death animation down; ram[53] is the sprite: 10 climbing a
        // ladder and 0 holding still on one (nowhere else), 4 or 14 on the rope; ram[56] is 255
        // in a jump until it lands, so also on a ladder reached from one and, after a death in
        // mid-air, through the respawn, where it says nothing until it next drops. A fall off an
        // edge shows only as the feet moving; the respawn moves them too (the second step after
        // the animation), which is no fall. `dying` lasts until that move, as in the room, whose
        // first step out of the animation is at the start: read at the animation's end, the
        // agent was still where it died, so the abstract state after a respawn (train::life)
        // missed the start and the fixed meta-controller went on with the option that died.
        if r[55] != 0 {
            self.jump_flag_stale = r[56] == 255;
            self.steps_since_death = 0;
        } else {
            self.jump_flag_stale &= r[56] == 255;
            self.steps_since_death = self.steps_since_death.saturating_add(1);
        }
        let dying = r[55] != 0 || self.steps_since_death == 1;
        let respawning = self.steps_since_death <= 2;
        let moved = self.steps > 0 && !respawning && f64::from(r[43]) != self.observation[1];
        self.posture = match r[53] {
            _ if dying => Posture::Dying,
            0 | 10 => Posture::Climbing,
            _ if r[56] == 255 && !self.jump_flag_stale => Posture::Airborne,
            4 | 14 => Posture::Rope,
            _ if moved => Posture::Airborne,
            _ => Posture::Standing,
        };
        // The previous observation is the previous step's (0 at a reset). ram[66] holds the
        // room's objects, one bit each (key 1, skull 2, right door 4: measured); a skull that
        // has killed is cleared from it at the death's first step, and its ram[47] stands at 58.
        let skull_present = r[66] & 0b10 != 0;
        let skull_dir = match f64::from(r[47]).partial_cmp(&self.observation[SKULL_X]) {
            _ if self.steps == 0 || !skull_present => 0.0,
            Some(std::cmp::Ordering::Greater) => 1.0,
            Some(std::cmp::Ordering::Less) => -1.0,
            _ => self.observation[SKULL_DIR],
        };
        // ram[52] is the sprite's state: bit 7 facing right, bit 6 left, neither on a ladder or
        // the rope (climbing codes 16-44) or at the start (8), where the room keeps its facing.
        let facing = match r[52] {
            f if f & 0x80 != 0 => 1.0,
            f if f & 0x40 != 0 => -1.0,
            _ if self.steps == 0 => 1.0,
            _ => self.observation[FACING],
        };
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        self.observation = [
            f64::from(r[42]),
            f64::from(r[43]),
            if r[65] & 0b0001_1110 != 0 { 1.0 } else { 0.0 },
            f64::from(r[58]),
            f64::from(r[47]),
            f64::from(r[46]),
            flag(self.posture == Posture::Climbing),
            flag(self.posture == Posture::Rope),
            flag(self.posture == Posture::Airborne),
            flag(dying),
            f64::from(r[3]),
            facing,
            skull_dir,
        ];
    }

    /// Sets ALE's integer setting `random_seed` and float setting `repeat_action_probability`
    /// (an unknown key or a wrong type would throw a C++ exception and abort).
    fn configure(&mut self, seed: i32) {
        let (seed_key, sticky_key) = (c"random_seed", c"repeat_action_probability");
        // SAFETY: valid pointer; both keys exist in ALE 0.6 with these types.
        unsafe {
            ale_sys::setInt(self.ale, seed_key.as_ptr(), seed);
            ale_sys::setFloat(self.ale, sticky_key.as_ptr(), 0.0);
        }
    }
}

#[cfg(feature = "ale")]
impl Drop for Ale {
    fn drop(&mut self) {
        // SAFETY: created by ALE_new and not freed elsewhere.
        unsafe { ale_sys::ALE_del(self.ale) };
    }
}

#[cfg(feature = "ale")]
impl Env for Ale {
    fn feature_names(&self) -> &'static [&'static str] {
        &FEATURES
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(ATARI_ACTIONS.to_vec())
    }

    fn observation_space(&self) -> ObservationSpace {
        // The built-in room's bounds where it has the feature; the rest are RAM bytes.
        let room = crate::env::room::observation_space();
        let (low, high) = FEATURES
            .iter()
            .map(|name| match room.names.iter().position(|n| n == name) {
                Some(i) => (room.low[i], room.high[i]),
                None => (0.0, 255.0),
            })
            .unzip();
        ObservationSpace { names: &FEATURES, low, high }
    }

    fn reset(&mut self, seed: u64) {
        if self.seed != Some(seed) {
            // ALE reads its settings when a ROM is loaded.
            self.configure((seed % i32::MAX as u64) as i32);
            // SAFETY: valid pointer; the ROM path is a NUL-terminated string owned by self.
            unsafe { ale_sys::loadROM(self.ale, self.rom.as_ptr()) };
            self.seed = Some(seed);
        }
        // SAFETY: valid pointer with a ROM loaded.
        unsafe { ale_sys::reset_game(self.ale) };
        self.steps = 0;
        self.done = false;
        self.jump_flag_stale = false;
        self.steps_since_death = u8::MAX;
        self.observe();
    }

    fn step(&mut self, action: &Action) -> std::result::Result<Step, InvalidAction> {
        let invalid = || InvalidAction { action: action.clone(), space: self.action_space() };
        let &Action::Discrete(a) = action else { return Err(invalid()) };
        if a >= ATARI_ACTIONS.len() {
            return Err(invalid());
        }
        if self.done {
            return Ok(Step { reward: 0.0, terminated: true, truncated: false });
        }
        let mut step = Step { reward: 0.0, terminated: false, truncated: false };
        for _ in 0..ACTION_REPEAT {
            // SAFETY: valid pointer with a ROM loaded; `a` is a legal action number.
            step.reward += f64::from(unsafe { ale_sys::act(self.ale, a as i32) });
            // SAFETY: as above.
            if unsafe { ale_sys::game_over(self.ale) } {
                step.terminated = true;
                break;
            }
        }
        self.steps += 1;
        self.observe();
        step = self.task_step(step);
        step.truncated = !step.terminated && self.steps >= self.config.max_steps;
        self.done = step.done();
        Ok(step)
    }

    fn observation(&self) -> &[f64] {
        &self.observation
    }

    fn render(&self) -> Frame {
        let mut rgb = vec![0u8; 160 * 210 * 3];
        // SAFETY: valid pointer; the buffer holds width * height * 3 bytes of the 160 x 210 screen.
        unsafe { ale_sys::getScreenRGB(self.ale, rgb.as_mut_ptr()) };
        Frame { width: 160, height: 210, rgb }
    }

    fn jump_floor(&self, features: &[String], point: &[f64]) -> Option<Vec<f64>> {
        // The game's RAM coordinates are the room's, and so is its layout.
        crate::env::room::jump_floor(features, point)
    }

    fn goal_regions(&self) -> Vec<GoalRegion> {
        // The doors too (the game's agent opens the right one walking from x 128).
        self.config.task.goal_regions()
    }

    fn is_success(&self, step: &Step) -> bool {
        // The game pays as the room does.
        self.config.task.solved_by(step.reward)
    }
}

#[cfg(all(test, feature = "ale"))]
mod tests {
    use super::*;

    #[test]
    fn the_carried_indices_name_their_features() {
        assert_eq!([FEATURES[SKULL_X], FEATURES[FACING], FEATURES[SKULL_DIR]], ["skull_x", "facing", "skull_dir"]);
    }
}
