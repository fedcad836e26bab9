//! Shared by the integration tests: the abstract MDPs of the shipped room and maze demos, and a
//! progress that stops a training run.

use std::cell::Cell;
use std::path::Path;

use hsg::amdp::{build, AbstractMdp, BuildParams};
use hsg::demo::read_all;
use hsg::env::antmaze::{AntMaze, AntMazeConfig};
use hsg::env::room::{Room, RoomConfig};
use hsg::env::Simulator;
use hsg::features::{identify_factors, FactorParams, FeatureSet};
use hsg::progress::Silent;
use hsg::train::{EpisodeRecord, TrainProgress};
use hsg::tsc::{segment, TscParams};

/// segment (defaults) then build over the default room, from demos/room.
#[allow(dead_code)]
pub fn room_amdp() -> AbstractMdp {
    let subgoals = room_subgoals();
    let mut room = Room::new(RoomConfig::default());
    build(&subgoals, Path::new("subgoals.json"), &mut room, Simulator::Room, &BuildParams::for_env(Simulator::Room))
        .unwrap()
}

/// segment (defaults) then build over the default maze, from demos/antmaze (`make run-antmaze`).
#[allow(dead_code)]
pub fn antmaze_amdp() -> AbstractMdp {
    let subgoals = subgoals_of("demos/antmaze", &["x", "y"]);
    let mut maze = AntMaze::new(AntMazeConfig::default());
    build(
        &subgoals,
        Path::new("subgoals.json"),
        &mut maze,
        Simulator::AntMaze,
        &BuildParams::for_env(Simulator::AntMaze),
    )
    .unwrap()
}

/// segment (defaults) on demos/room's x, y and has_key: what `make room-amdp` builds from.
#[allow(dead_code)]
pub fn room_subgoals() -> hsg::tsc::SubgoalsFile {
    subgoals_of("demos/room", &["x", "y", "has_key"])
}

fn subgoals_of(folder: &str, features: &[&str]) -> hsg::tsc::SubgoalsFile {
    let mut files: Vec<_> = std::fs::read_dir(folder).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = read_all(&files).unwrap();
    let features: Vec<String> = features.iter().map(|f| f.to_string()).collect();
    let set = FeatureSet::select(&demos, Some(&features)).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    segment(&set, &factors, &TscParams::default(), &Silent).unwrap()
}

/// Asks a training run to stop at the first check after `after` episodes.
#[allow(dead_code)]
pub struct StopAfter {
    after: usize,
    seen: Cell<usize>,
}

#[allow(dead_code)]
impl StopAfter {
    /// Stops after `after` episodes.
    pub fn new(after: usize) -> Self {
        StopAfter { after, seen: Cell::new(0) }
    }
}

impl TrainProgress for StopAfter {
    fn episode(&self, _: &EpisodeRecord) {
        self.seen.set(self.seen.get() + 1);
    }
    fn stop_requested(&self) -> bool {
        self.seen.get() >= self.after
    }
}

/// False, after saying so, when no Montezuma's Revenge ROM is found: the real game's tests skip.
#[allow(dead_code)]
pub fn rom_or_skip() -> bool {
    if hsg::env::ale::find_rom(None).is_err() {
        eprintln!("skipped: no Montezuma's Revenge ROM (make rom)");
        return false;
    }
    true
}
