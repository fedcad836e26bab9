//! Hierarchical training on the room (cargo feature `torch`; `make test-torch`): a short run
//! reaches a return a random policy never reaches, and bad configs name the file and key.
#![cfg(feature = "torch")]

use std::path::Path;

mod common;

use hsg::train::{train, TrainConfig, TrainProgress};

struct Quiet;
impl TrainProgress for Quiet {}

fn room_amdp(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("amdp.json");
    common::room_amdp().write(&path).unwrap();
    path
}

#[test]
fn options_following_the_demos_collect_the_key_within_sixty_thousand_steps() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = room_amdp(dir.path());
    let text = format!(
        "env = \"room\"\namdp = {amdp:?}\nmeta = \"fixed\"\nsteps = 60_000\nseed = 1\nrun_dir = {:?}\noption_timeout = 300\n\
         [dqn]\nlearning_starts = 500\ntarget_update = 1000\nepsilon_steps = 5000\nbuffer_size = 50000\n",
        dir.path().join("run")
    );
    let config_path = dir.path().join("c.toml");
    std::fs::write(&config_path, &text).unwrap();
    let config = TrainConfig::read(&config_path).unwrap();
    let records = train(&config, &text, &Quiet).unwrap();
    let best = records.iter().map(|r| r.ret).fold(0.0, f64::max);
    // A random policy scores 0 in 100 episodes of 1000 steps (tests/room.rs); the key is +100.
    assert!(best >= 100.0, "best return {best} over {} episodes", records.len());
    assert!(dir.path().join("run/metrics.csv").exists());
    assert!(dir.path().join("run/options/has_key_0.safetensors").exists());
    // eval reads the run back: the saved networks, the config and the abstract MDP.
    let e = hsg::train::evaluate(&dir.path().join("run"), 5, 7, 0.01).unwrap();
    assert_eq!(e.episodes, 5);
    assert!((0.0..=1.0).contains(&e.success_rate) && e.mean_length > 0.0);
    assert!(e.subgoal_reached.values().all(|&f| (0.0..=1.0).contains(&f)));
    assert!(!e.subgoal_reached.is_empty(), "greedy options reach some subgoal");
}

#[test]
fn a_config_with_an_unknown_key_or_a_wrong_type_names_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let write = |text: &str| {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, text).unwrap();
        TrainConfig::read(&p).unwrap_err().to_string()
    };
    let base = "env = \"room\"\nmeta = \"flat\"\nsteps = 10\nseed = 0\nrun_dir = \"r\"\n";
    let e = write(&format!("{base}learning_rat = 0.1\n"));
    assert!(e.contains("bad.toml:line 6") && e.contains("unknown field `learning_rat`"), "{e}");
    let e = write(&base.replace("steps = 10", "steps = \"ten\""));
    assert!(e.contains("bad.toml:line 3") && e.contains("invalid type"), "{e}");
    let e = write(&base.replace("meta = \"flat\"", "meta = \"q_learning\""));
    assert!(e.contains("bad.toml:amdp"), "{e}");
}
