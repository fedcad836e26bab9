//! Feature selection without `--features` (issue 32): on demos whose relevant features are
//! known, the chosen features are those, and TSC finds the same subgoals as when they are named;
//! a generated set with a distractor that moves on its own and a flag that only marks failure.

use std::path::PathBuf;

use assert_cmd::Command;
use hsg::demo::waypoints::{generate, WaypointParams};
use hsg::demo::{read_all, DemoSource, Demonstration};
use hsg::features::{identify_factors, select_features, Dropped, FactorParams, FeatureSet, SelectParams};
use hsg::progress::Silent;
use hsg::tsc::{segment, TscParams};

fn shipped(folder: &str) -> Vec<Demonstration> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    files.sort();
    read_all(&files).unwrap()
}

fn rewards(demos: &[Demonstration]) -> Option<Vec<Vec<f64>>> {
    demos.iter().map(|d| d.column_index("reward").map(|c| (0..d.len()).map(|t| d.row(t)[c]).collect())).collect()
}

/// The features chosen from `demos`, checked to give TSC's subgoals of `expected` named.
fn chosen(demos: &[Demonstration], expected: &[&str]) -> hsg::features::Selection {
    let all = FeatureSet::select(demos, None).unwrap();
    let selection = select_features(&all, rewards(demos).as_deref(), &SelectParams::default()).unwrap();
    assert_eq!(selection.kept, expected, "{:#?}", selection.lines());
    let subgoals = |names: &[String]| {
        let set = FeatureSet::select(demos, Some(names)).unwrap();
        let factors = identify_factors(&set, &FactorParams::default()).unwrap();
        segment(&set, &factors, &TscParams::default(), &Silent).unwrap().to_json()
    };
    let named: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    assert!(subgoals(&selection.kept) == subgoals(&named), "the same subgoals as with --features");
    selection
}

fn reason<'a>(selection: &'a hsg::features::Selection, name: &str) -> &'a Dropped {
    &selection.dropped.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("{name} is kept")).1
}

#[test]
fn the_room_demos_give_position_and_key_and_drop_the_skull_and_the_postures() {
    let selection = chosen(&shipped("demos/room"), &["x", "y", "has_key"]);
    assert!(matches!(reason(&selection, "skull_x"), Dropped::OwnCourse { .. }));
    assert!(matches!(reason(&selection, "skull_dir"), Dropped::OwnCourse { .. }));
    assert_eq!(reason(&selection, "lives"), &Dropped::Constant);
    assert!(matches!(reason(&selection, "facing"), Dropped::Unpaid { paid: 0, .. }));
    assert!(matches!(reason(&selection, "on_ladder"), Dropped::BackAndForth { .. }));
}

#[test]
fn the_real_games_demos_give_position_and_key() {
    let selection = chosen(&shipped("demos/ale-room"), &["x", "y", "has_key"]);
    assert!(matches!(reason(&selection, "skull_x"), Dropped::OwnCourse { .. }));
    assert_eq!(reason(&selection, "room"), &Dropped::Constant);
}

#[test]
fn the_maze_demos_give_the_position_alone() {
    let selection = chosen(&shipped("demos/antmaze"), &["x", "y"]);
    for joint in ["hip_1", "ankle_4", "vx", "foot_2_contact", "z"] {
        assert!(matches!(reason(&selection, joint), Dropped::BackAndForth { .. }), "{joint}");
    }
    // The heading is fixed by where in the corridors the robot is.
    assert!(matches!(reason(&selection, "qw"), Dropped::Determined { by, .. } if by == &["x", "y"]));
}

#[test]
fn the_waypoint_demos_give_their_known_factors() {
    chosen(&shipped("demos/waypoints"), &["x", "y", "has_key"]);
}

/// Generated waypoint demos with two added columns and a reward: `drone`, which patrols on its
/// own (the same course in every demo), and `lives`, which drops in some demos at a random step
/// and pays nothing. The key pays 100 when taken.
#[test]
fn a_distractor_that_moves_on_its_own_and_a_failure_flag_are_dropped() {
    let generated = generate(&WaypointParams { seed: 5, ..WaypointParams::default() });
    let demos: Vec<Demonstration> = generated
        .iter()
        .enumerate()
        .map(|(i, (demo, _))| {
            let key = demo.column_index("has_key").unwrap();
            let mut columns: Vec<String> = demo.columns().to_vec();
            columns.extend(["drone".into(), "lives".into(), "reward".into()]);
            let death = (i % 3 == 0).then_some(20 + 7 * i);
            let mut values = Vec::new();
            for t in 0..demo.len() {
                let row = demo.row(t);
                values.extend_from_slice(row);
                let drone = 40.0 - (40.0 - (t % 80) as f64).abs(); // a triangle wave, 0..40
                let lives = if death.is_some_and(|d| t > d) { 2.0 } else { 3.0 };
                let paid = t + 1 < demo.len() && demo.row(t + 1)[key] > row[key];
                values.extend([drone, lives, if paid { 100.0 } else { 0.0 }]);
            }
            Demonstration::new(DemoSource { file: format!("gen_{i}.csv").into(), episode: None }, columns, values)
        })
        .collect();
    let selection = chosen(&demos, &["x", "y", "has_key"]);
    assert!(matches!(reason(&selection, "drone"), Dropped::OwnCourse { share } if *share == 1.0));
    assert!(matches!(reason(&selection, "lives"), Dropped::Unpaid { paid: 0, changes: 4 }));
}

/// The design card's command: the choice is on stderr, a line each, and the subgoals are those
/// of `--features x,y,has_key` byte for byte.
#[test]
fn segment_without_features_says_what_it_chose_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = {
        let mut f: Vec<PathBuf> = std::fs::read_dir("demos/room").unwrap().map(|e| e.unwrap().path()).collect();
        f.sort();
        f
    };
    assert!(files.iter().all(|f| f.extension().is_some_and(|e| e == "csv")));
    let (auto, named) = (dir.path().join("auto.json"), dir.path().join("named.json"));
    let out = Command::cargo_bin("hsg").unwrap().arg("segment").args(&files).arg("-o").arg(&auto).assert().success();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(stderr.starts_with("features chosen: x, y, has_key\n"), "{stderr}");
    assert!(
        stderr.contains("  dropped skull_x: moves on its own: every demo has the same value at 100% of its changes\n")
    );
    assert!(stderr.contains("  dropped lives: constant in every demo\n"));
    assert_eq!(stderr.lines().filter(|l| l.starts_with("  dropped ")).count(), 10, "{stderr}");
    Command::cargo_bin("hsg")
        .unwrap()
        .arg("segment")
        .args(&files)
        .args(["--features", "x,y,has_key", "-q", "-o"])
        .arg(&named)
        .assert()
        .success();
    assert!(std::fs::read(&auto).unwrap() == std::fs::read(&named).unwrap());
}

/// Build says which factors the demos' choices never depend on: every column of the room named
/// by hand gives factors for the lives, the death flag and the doors (constant in the demos, each
/// doubling the 9,504 abstract states); the chosen features give none.
#[test]
fn build_names_the_factors_that_buy_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = std::fs::read_dir("demos/room").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let every_column = shipped("demos/room")[0].observation_columns().join(",");
    for (features, idle) in
        [(Some(every_column.as_str()), vec!["lives", "dying", "left_door_open", "right_door_open"]), (None, vec![])]
    {
        let subgoals = dir.path().join("subgoals.json");
        let mut segment = Command::cargo_bin("hsg").unwrap();
        segment.arg("segment").args(&files).arg("-q").arg("-o").arg(&subgoals);
        if let Some(features) = features {
            segment.args(["--features", features]);
        }
        segment.assert().success();
        let out = Command::cargo_bin("hsg")
            .unwrap()
            .arg("build")
            .arg(&subgoals)
            .args(["--env", "room", "-o"])
            .arg(dir.path().join("amdp.json"))
            .assert()
            .success();
        let stderr = String::from_utf8_lossy(&out.get_output().stderr).to_string();
        let named: Vec<&str> = stderr
            .lines()
            .filter_map(|l| l.strip_prefix("note: factor "))
            .map(|l| l.split(' ').next().unwrap())
            .collect();
        assert_eq!(named, idle, "{stderr}");
    }
}
