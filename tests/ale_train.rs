//! Training in the real game (cargo feature `ale`, ROM from `make rom`; `make test-ale`): the
//! built-in room's abstract MDP binds to the game by feature name, a short run of
//! configs/ale-room-sim-amdp.toml trains and writes its files, and a stopped and resumed run
//! equals an uninterrupted one.
#![cfg(feature = "ale")]

use std::path::Path;

mod common;

use common::StopAfter;
use hsg::env::ale::{open_games, AleConfig};
use hsg::train::{resume, train, TrainConfig, TrainProgress};

struct Quiet;
impl TrainProgress for Quiet {}

/// configs/ale-room-sim-amdp.toml on the room's amdp (written into `dir`), with `overrides`.
fn config(dir: &Path, run: &str, overrides: &[&str]) -> TrainConfig {
    let amdp = dir.join("amdp.json");
    if !amdp.exists() {
        common::room_amdp().write(&amdp).unwrap();
    }
    let mut set = vec![
        format!("amdp={:?}", amdp.display().to_string()),
        format!("run_dir={:?}", dir.join(run).display().to_string()),
    ];
    set.extend(overrides.iter().map(|s| s.to_string()));
    TrainConfig::read_with_overrides(Path::new("configs/ale-room-sim-amdp.toml"), &set).unwrap()
}

#[test]
fn the_room_amdp_binds_to_the_real_game_by_feature_name() {
    if !common::rom_or_skip() {
        return;
    }
    let game = open_games(&AleConfig::default(), None, 1).unwrap().remove(0);
    let mut amdp = common::room_amdp();
    assert_eq!(amdp.binding.env, hsg::env::Simulator::Room);
    amdp.bind(Path::new("amdp.json"), &game, hsg::env::Simulator::Ale).unwrap();
    assert_eq!(amdp.binding.env, hsg::env::Simulator::Ale);
    let names = hsg::env::ale::FEATURES;
    for (f, factor) in amdp.factors.iter().enumerate() {
        for (j, feature) in factor.features.iter().enumerate() {
            assert_eq!(names[amdp.binding.observation_index[f][j]], feature);
        }
    }
}

#[test]
fn a_short_real_game_run_trains_and_a_stopped_run_resumes_to_the_same_bytes() {
    if !common::rom_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let set = ["steps=3000", "checkpoint_every=1", "dqn.learning_starts=200"];
    let straight = config(dir.path(), "straight", &set);
    let records = train(&straight, false, &Quiet).unwrap().records;
    assert!(records.len() >= 2, "{} episodes", records.len());
    let resolved = std::fs::read_to_string(straight.run_dir.join("config.toml")).unwrap();
    assert!(resolved.contains("[ale]") && !resolved.contains("[room]"), "{resolved}");
    assert!(straight.run_dir.join("options/x+y_0.safetensors").exists());
    let stopped = config(dir.path(), "stopped", &set);
    let report = train(&stopped, false, &StopAfter::new(1)).unwrap();
    assert!(report.stopped);
    resume(&stopped.run_dir, &Quiet).unwrap();
    // (The fixed meta-controller of ale-room-sim-amdp keeps no meta.json: it learns nothing.)
    assert!(!straight.run_dir.join("meta.json").exists());
    for file in ["metrics.csv", "options.csv", "options/x+y_0.safetensors"] {
        let (a, b) =
            (std::fs::read(straight.run_dir.join(file)).unwrap(), std::fs::read(stopped.run_dir.join(file)).unwrap());
        assert!(a == b, "{file} differs after the resume");
    }
}

/// Sim to real: a run trained in the built-in room, its options blind to the features the game
/// lacks, plays the game zero shot (`hsg eval RUN --env ale:montezuma_revenge`), every option
/// called; the game's simulator, not the room's, is what eval stepped.
#[test]
fn options_trained_in_the_room_play_the_real_game() {
    if !common::rom_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let amdp = dir.path().join("amdp.json");
    common::room_amdp().write(&amdp).unwrap();
    let set = [
        format!("amdp={:?}", amdp.display().to_string()),
        format!("run_dir={:?}", dir.path().join("room").display().to_string()),
        "steps=3000".to_owned(),
        "dqn.learning_starts=500".to_owned(),
        r#"dqn.ignore_features=["left_door_open", "right_door_open"]"#.to_owned(),
    ];
    let config = TrainConfig::read_with_overrides(Path::new("configs/room-fixed.toml"), &set).unwrap();
    train(&config, false, &Quiet).unwrap();
    let play = |env| {
        hsg::train::EvalRequest {
            run_dir: &config.run_dir,
            episodes: 2,
            seed: 3,
            exploration: hsg::train::Exploration::Epsilon(0.05),
            meta_epsilon: 0.0,
            networks: hsg::train::Networks::Final,
            trajectories: None,
            env,
        }
        .evaluate()
        .unwrap()
    };
    let (room, game) = (play(None), play(Some(hsg::env::Simulator::Ale)));
    assert_eq!(game.episodes, 2);
    assert!(game.option_ends.values().any(|ends| ends.values().sum::<usize>() > 0), "the options acted in the game");
    // The two simulators differ (the game's skull, its timing), so do the episodes.
    assert_ne!((room.mean_length, &room.option_ends), (game.mean_length, &game.option_ends));
}
