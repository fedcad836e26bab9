//! Shared by the integration tests: the abstract MDP of the shipped room demos.

use std::path::Path;

use hsg::amdp::{build, AbstractMdp, BuildParams};
use hsg::demo::read_all;
use hsg::env::room::{Room, RoomConfig};
use hsg::features::{identify_factors, FactorParams, FeatureSet};
use hsg::progress::Silent;
use hsg::tsc::{segment, TscParams};

/// segment (defaults) then build over the default room, from demos/room.
pub fn room_amdp() -> AbstractMdp {
    let mut files: Vec<_> = std::fs::read_dir("demos/room").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = read_all(&files).unwrap();
    let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    let subgoals = segment(&set, &factors, &TscParams::default(), &Silent).unwrap();
    let mut room = Room::new(RoomConfig::default());
    build(&subgoals, Path::new("subgoals.json"), &mut room, "room", &BuildParams::for_env("room")).unwrap()
}
