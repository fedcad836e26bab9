//! The binary end to end: the transcripts in cli-tests/ (bad input, exit codes, messages) and
//! the happy path of extract -> segment on the shipped demos.

use std::path::Path;

use assert_cmd::Command;

#[test]
fn cli_transcripts() {
    trycmd::TestCases::new()
        .register_bin("hsg", std::path::PathBuf::from(env!("CARGO_BIN_EXE_hsg")))
        .case("cli-tests/*.md");
}

fn hsg() -> Command {
    Command::cargo_bin("hsg").unwrap()
}

fn shipped_demos() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir("demos/waypoints")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".csv"))
        .collect();
    files.sort();
    files
}

#[test]
fn extract_then_segment_the_shipped_demos() {
    let dir = tempfile::tempdir().unwrap();
    let features = dir.path().join("features");
    hsg()
        .arg("extract")
        .args(shipped_demos())
        .args(["--features", "x,y,has_key", "-o"])
        .arg(&features)
        .assert()
        .success();
    // Factor identification groups (x, y) and (has_key).
    let factors: serde_json::Value =
        serde_json::from_slice(&std::fs::read(features.join("factors.json")).unwrap()).unwrap();
    assert_eq!(
        factors,
        serde_json::json!({"version": 1, "factors": [
            {"name": "x+y", "features": ["x", "y"]},
            {"name": "has_key", "features": ["has_key"]}
        ]})
    );
    let first = std::fs::read_to_string(features.join("demo_00.csv")).unwrap();
    assert!(first.starts_with("t,x,y,has_key\n0,"), "{}", &first[..40]);

    let out = dir.path().join("subgoals.json");
    let mut feature_files: Vec<_> = (0..10)
        .map(|i| features.join(format!("demo_{i:02}.csv")))
        .collect();
    feature_files.sort();
    hsg()
        .arg("segment")
        .args(&feature_files)
        .arg("--factors")
        .arg(features.join("factors.json"))
        .arg("-o")
        .arg(&out)
        .assert()
        .success();
    let subgoals: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read("demos/waypoints/truth.json").unwrap()).unwrap();
    let waypoints = truth["params"]["waypoints"].as_array().unwrap();
    let position = subgoals["factors"][0]["subgoals"].as_array().unwrap();
    assert_eq!(position.len(), waypoints.len() - 1);
    for (s, w) in position.iter().zip(&waypoints[1..]) {
        let (cx, cy) = (
            s["center"][0].as_f64().unwrap(),
            s["center"][1].as_f64().unwrap(),
        );
        let (wx, wy) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
        assert!(
            (cx - wx).hypot(cy - wy) < 3.0,
            "subgoal {s} vs waypoint {w}"
        );
    }
    assert_eq!(subgoals["factors"][1]["subgoals"][0]["id"], "has_key/0");
    assert_eq!(subgoals["demos"].as_array().unwrap().len(), 10);
}

#[test]
fn segment_is_byte_for_byte_reproducible_and_reads_raw_demos() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        hsg()
            .arg("segment")
            .args(shipped_demos())
            .args(["--seed", "3", "-q", "-o"])
            .arg(&out)
            .assert()
            .success()
            .stdout("");
        std::fs::read(out).unwrap()
    };
    let (a, b) = (run("a.json"), run("b.json"));
    assert_eq!(a, b);
    // With no --features, every observation column is used and the factors are identified.
    let s: serde_json::Value = serde_json::from_slice(&a).unwrap();
    assert_eq!(s["factors"][0]["features"], serde_json::json!(["x", "y"]));
}

#[test]
fn an_episode_column_splits_one_file_into_demos() {
    let dir = tempfile::tempdir().unwrap();
    let combined = dir.path().join("all.csv");
    let mut text = String::from("episode,t,x,y,has_key\n");
    for (i, f) in shipped_demos().iter().enumerate() {
        for line in std::fs::read_to_string(f).unwrap().lines().skip(1) {
            text.push_str(&format!("{i},{line}\n"));
        }
    }
    std::fs::write(&combined, text).unwrap();
    let out = dir.path().join("s.json");
    hsg()
        .arg("segment")
        .arg(&combined)
        .args(["--features", "x,y,has_key", "-o"])
        .arg(&out)
        .assert()
        .success();
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(s["demos"].as_array().unwrap().len(), 10);
    assert_eq!(s["demos"][3]["episode"], 3);
    assert_eq!(s["factors"][0]["subgoals"].as_array().unwrap().len(), 4);
    let features = dir.path().join("features");
    hsg()
        .arg("extract")
        .arg(&combined)
        .args(["--features", "x,y,has_key", "-o"])
        .arg(&features)
        .assert()
        .success();
    assert!(Path::new(&features.join("all_ep9.csv")).exists());
}

#[test]
fn help_explains_each_stage() {
    let out = hsg()
        .arg("--help")
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    for stage in ["extract", "segment", "demos"] {
        assert!(text.contains(stage), "{text}");
    }
    let seg = String::from_utf8(
        hsg()
            .args(["segment", "--help"])
            .assert()
            .success()
            .get_output()
            .stdout
            .clone(),
    )
    .unwrap();
    assert!(
        seg.contains("--rho") && seg.contains("cross-factor"),
        "{seg}"
    );
}
