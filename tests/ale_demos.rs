//! The real game's demonstrations (cargo feature `ale`, ROM from `make rom`; `make test-ale`):
//! the room's expert, closed loop on the game's RAM, plays every shipped demo again to the same
//! bytes, each takes the key and opens a door without losing a life, and `hsg replay` in the game
//! reproduces one exactly, and the options `hsg build` makes of them for the doors end at the
//! doors. Each test is skipped, saying so, when no ROM is found.
#![cfg(feature = "ale")]

use std::path::Path;
use std::process::Command;

use hsg::env::ale::demonstrations;

mod common;

#[test]
fn the_shipped_game_demos_are_what_the_expert_plays() {
    if !common::rom_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let demos = demonstrations(10, 1, None).unwrap();
    assert_eq!(demos.len(), std::fs::read_dir("demos/ale-room").unwrap().count());
    for demo in &demos {
        let (reward, lives) = (demo.column_index("reward").unwrap(), demo.column_index("lives").unwrap());
        let rewards: Vec<f64> = (0..demo.len()).map(|t| demo.row(t)[reward]).filter(|&r| r != 0.0).collect();
        assert_eq!(rewards, [100.0, 300.0], "{}", demo.source);
        assert!((0..demo.len()).all(|t| demo.row(t)[lives] == 5.0), "{} lost a life", demo.source);
        let written = dir.path().join(&demo.source.file);
        demo.write(&written, None).unwrap();
        let shipped = Path::new("demos/ale-room").join(&demo.source.file);
        assert!(std::fs::read(&written).unwrap() == std::fs::read(&shipped).unwrap(), "{} differs", shipped.display());
    }
}

#[test]
fn a_game_demo_replays_to_the_same_bytes() {
    if !common::rom_or_skip() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (shipped, replayed) = (Path::new("demos/ale-room/demo_00.csv"), dir.path().join("replayed.csv"));
    let out = Command::new(env!("CARGO_BIN_EXE_hsg"))
        .args(["replay", "--env", "ale:montezuma_revenge", "--actions"])
        .arg(shipped)
        .arg("-o")
        .arg(&replayed)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::read(&replayed).unwrap() == std::fs::read(shipped).unwrap(), "the replay differs");
}

/// The room's regression (tests/amdp.rs) in the game: its demos too end the step before a door
/// opens (x 128 walking right, the room's 125), and the doors' options must end at the doors.
#[test]
fn the_game_demos_last_options_are_reached_when_the_door_opens_and_not_before() {
    if !common::rom_or_skip() {
        return;
    }
    let mut game = hsg::env::ale::open_games(&hsg::env::ale::AleConfig::default(), None, 1).unwrap().remove(0);
    let subgoals = common::subgoals_of("demos/ale-room", &["x", "y", "has_key"]);
    common::last_options_reached_when_the_door_opens(&mut game, hsg::env::Simulator::Ale, "demos/ale-room", &subgoals);
}

/// `[ale] task`, as the room's: replaying the shipped game demos, the door the task does not
/// count pays nothing and ends nothing (the game goes on), the one it counts pays 300 and ends
/// the episode, and `key_only` ends at the key.
#[test]
fn a_task_in_the_game_changes_only_what_pays_and_what_ends_the_episode() {
    use hsg::env::ale::AleConfig;
    use hsg::env::room::RoomTask;
    use hsg::env::{recorded_actions, Env};
    if !common::rom_or_skip() {
        return;
    }
    let mut sides = std::collections::BTreeSet::new();
    let mut files: Vec<_> = std::fs::read_dir("demos/ale-room").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for file in &files {
        let path = file.display();
        let demo = &hsg::demo::read_demonstrations(file).unwrap()[0];
        let x = demo.column_index("x").unwrap();
        let left = demo.row(demo.len() - 1)[x] < 76.0;
        sides.insert(left);
        let play = |task: RoomTask| {
            let config = AleConfig { task, ..AleConfig::default() };
            let mut game = hsg::env::ale::open_games(&config, None, 1).unwrap().remove(0);
            game.reset(0);
            let actions = recorded_actions(demo, &game.action_space()).unwrap();
            let (mut total, mut end) = (0.0, None);
            for (t, a) in actions.iter().enumerate() {
                let s = game.step(a).unwrap();
                total += s.reward;
                if s.done() {
                    end = Some((t, game.is_success(&s)));
                    break;
                }
            }
            (total, end)
        };
        let (paid, end) = play(RoomTask::EitherDoor);
        let (t_door, success) = end.expect("the demo opens a door");
        assert!(paid == 400.0 && success, "{path}");
        let (same, other) =
            if left { (RoomTask::LeftDoor, RoomTask::RightDoor) } else { (RoomTask::RightDoor, RoomTask::LeftDoor) };
        assert_eq!(play(same), (400.0, Some((t_door, true))), "{path}");
        assert_eq!(play(other), (100.0, None), "{path}: the other door pays nothing and the game goes on");
        let (key, key_end) = play(RoomTask::KeyOnly);
        assert!(key == 100.0 && key_end.is_some_and(|(t, s)| s && t < t_door), "{path}");
    }
    assert_eq!(sides.len(), 2, "game demos through both doors");
}
