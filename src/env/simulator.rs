//! The simulators by name, and the one place they are made: the same [`Simulator`] is the
//! CLI's `--env`, a train config's `env` and an amdp.json's `binding.env`.

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ale::AleConfig;
use super::antmaze::{AntMaze, AntMazeConfig};
use super::chain::Chain;
use super::room::{Room, RoomConfig};
use super::Env;
use crate::error::Result;

/// A simulator hsg can train and evaluate in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, Serialize, Deserialize)]
pub enum Simulator {
    /// Montezuma's Revenge's first room, built in (18 Atari actions); DQN options.
    #[serde(rename = "room")]
    #[value(name = "room")]
    Room,
    /// MuJoCo's ant in a U-shaped maze, on rapier3d (8 continuous actions); PPO options.
    #[serde(rename = "antmaze")]
    #[value(name = "antmaze")]
    AntMaze,
    /// The real game through the Arcade Learning Environment (hsg built with `--features ale`);
    /// DQN options, as the room's.
    #[serde(rename = "ale:montezuma_revenge")]
    #[value(name = "ale:montezuma_revenge")]
    Ale,
    /// h-DQN's six-state stochastic decision process (2 actions), the smallest task its
    /// baseline is checked on; DQN options.
    #[serde(rename = "chain")]
    #[value(name = "chain")]
    Chain,
}

/// Each simulator's settings (a train config's `[room]`, `[antmaze]` and `[ale]`); only the
/// chosen simulator's are used.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimulatorSettings {
    /// The built-in room's.
    pub room: RoomConfig,
    /// The maze's.
    pub antmaze: AntMazeConfig,
    /// The real game's.
    pub ale: AleConfig,
}

impl Simulator {
    /// Every simulator.
    pub const ALL: [Simulator; 4] = [Simulator::Room, Simulator::AntMaze, Simulator::Ale, Simulator::Chain];

    /// Its name, as `--env`, `env` and amdp.json write it.
    pub fn name(self) -> &'static str {
        match self {
            Simulator::Room => super::room::NAME,
            Simulator::AntMaze => "antmaze",
            Simulator::Ale => super::ale::NAME,
            Simulator::Chain => super::chain::NAME,
        }
    }

    /// The simulator named `name`.
    pub fn named(name: &str) -> Option<Self> {
        Simulator::ALL.into_iter().find(|s| s.name() == name)
    }

    /// True for the simulators whose flat learner is paid its reward's sign, as baselines' Atari
    /// wrappers pay it (ClipRewardEnv): the room and the game. The maze's reward is 0 or 1, and
    /// the chain's 1 and 1/100 would clip alike.
    pub fn clips_rewards(self) -> bool {
        matches!(self, Simulator::Room | Simulator::Ale)
    }

    /// True for the simulators whose options are DQN learners (discrete actions).
    pub fn has_dqn_options(self) -> bool {
        matches!(self, Simulator::Room | Simulator::Ale | Simulator::Chain)
    }

    /// `n` (at least one) fresh simulators with `settings`; the real game's ROM from `rom` or
    /// where `ale::find_rom` looks. All are made up front, so that a missing ROM is an error
    /// before anything runs.
    pub fn open(self, settings: &SimulatorSettings, rom: Option<&Path>, n: usize) -> Result<Vec<Box<dyn Env + Send>>> {
        let n = n.max(1);
        match self {
            Simulator::Room => Ok((0..n).map(|_| Box::new(Room::new(settings.room.clone())) as _).collect()),
            Simulator::AntMaze => Ok((0..n).map(|_| Box::new(AntMaze::new(settings.antmaze.clone())) as _).collect()),
            Simulator::Chain => Ok((0..n).map(|_| Box::new(Chain::new()) as _).collect()),
            #[cfg(feature = "ale")]
            Simulator::Ale => {
                Ok(super::ale::open_games(&settings.ale, rom, n)?.into_iter().map(|g| Box::new(g) as _).collect())
            }
            #[cfg(not(feature = "ale"))]
            Simulator::Ale => {
                let _ = rom;
                Err(super::ale::not_built())
            }
        }
    }

    /// One fresh simulator with default settings.
    pub fn open_default(self, rom: Option<&Path>) -> Result<Box<dyn Env + Send>> {
        let mut one = self.open(&SimulatorSettings::default(), rom, 1)?;
        Ok(one.remove(0))
    }
}

impl fmt::Display for Simulator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
