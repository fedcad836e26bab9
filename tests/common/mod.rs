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

/// segment (defaults) on the demos of `folder`, over `features`.
#[allow(dead_code)]
pub fn subgoals_of(folder: &str, features: &[&str]) -> hsg::tsc::SubgoalsFile {
    let mut files: Vec<_> = std::fs::read_dir(folder).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = read_all(&files).unwrap();
    let features: Vec<String> = features.iter().map(|f| f.to_string()).collect();
    let set = FeatureSet::select(&demos, Some(&features)).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    segment(&set, &factors, &TscParams::default(), &Silent).unwrap()
}

/// Replays each demo of `folder` in `env` (reset with seed 0) and checks that the option of its
/// last subgoal, in the abstract MDP `hsg build` makes of `subgoals`, is reached on the step that
/// opens the door and not before, while TSC's centre (`goal_snap: false`) was reached earlier.
#[allow(dead_code)]
pub fn last_options_reached_when_the_door_opens(
    env: &mut dyn hsg::env::Env,
    simulator: Simulator,
    folder: &str,
    subgoals: &hsg::tsc::SubgoalsFile,
) {
    use hsg::env::Action;
    let params = BuildParams::for_env(simulator);
    let snapped = build(subgoals, Path::new("s.json"), env, simulator, &params).unwrap();
    let unsnapped =
        build(subgoals, Path::new("s.json"), env, simulator, &BuildParams { goal_snap: false, ..params }).unwrap();
    let mut files: Vec<_> = std::fs::read_dir(folder).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = read_all(&files).unwrap();
    assert_eq!(demos.len(), snapped.demo_options.len());
    for (demo, seq) in demos.iter().zip(&snapped.demo_options) {
        let last = snapped.option(seq.last().unwrap()).unwrap();
        let tsc_centre = unsnapped.option(&last.id).unwrap();
        env.reset(0);
        let (mut door_step, mut reached_at, mut centre_at) = (None, None, None);
        for (t, action) in hsg::env::discrete_actions(demo).unwrap().into_iter().enumerate() {
            let step = env.step(&Action::Discrete(action)).unwrap();
            let observation = env.observation().to_vec();
            if reached_at.is_none() && last.reached(&snapped, &observation) {
                reached_at = Some(t);
            }
            if centre_at.is_none() && tsc_centre.reached(&unsnapped, &observation) {
                centre_at = Some(t);
            }
            if step.reward >= hsg::env::room::DOOR_REWARD {
                door_step = Some(t);
                break;
            }
        }
        let file = demo.source.file.display();
        assert!(door_step.is_some(), "{file}: the replay opens a door");
        assert_eq!(reached_at, door_step, "{file}: {} is reached when the door opens, not before", last.id);
        assert!(centre_at.unwrap() < door_step.unwrap(), "{file}: TSC's centre is reached before the door");
    }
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
