//! The binary end to end: the transcripts in cli-tests/ (bad input, exit codes, messages) and
//! the happy path of extract -> segment on the shipped demos.

use std::path::Path;

use assert_cmd::Command;

mod common;

#[test]
fn cli_transcripts() {
    let cases = trycmd::TestCases::new();
    cases.register_bin("hsg", std::path::PathBuf::from(env!("CARGO_BIN_EXE_hsg"))).case("cli-tests/bad-input.md");
    if cfg!(not(feature = "torch")) {
        cases.case("cli-tests/no-torch.md");
    }
    if cfg!(not(feature = "ale")) {
        cases.case("cli-tests/no-ale.md");
    }
}

/// Ctrl-C stops a training run at the end of its episode with a checkpoint, and the exit code
/// says it was interrupted (130, as shells and scripts expect; it was 0).
#[test]
fn an_interrupted_run_exits_130_with_a_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("long.toml");
    let run = dir.path().join("run");
    std::fs::write(
        &config,
        format!("env = \"room\"\nmeta = \"flat\"\nsteps = 100_000_000\nseed = 0\nrun_dir = {run:?}\n[dqn]\nlearning_starts = 500\n"),
    )
    .unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_hsg"))
        .args(["train", "-q", "--config"])
        .arg(&config)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until it is training (its config.toml is written before the first episode).
    let started = std::time::Instant::now();
    while !run.join("config.toml").exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("hsg train --resume"));
    assert!(run.join("checkpoint/state.json").exists());
}

fn hsg() -> Command {
    Command::cargo_bin("hsg").unwrap()
}

/// The CSV files of a shipped demo folder, sorted.
fn csv_files(dir: &str) -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".csv"))
        .collect();
    files.sort();
    files
}

fn shipped_demos() -> Vec<String> {
    csv_files("demos/waypoints")
}

/// `hsg extract` of the shipped waypoint demos (x, y, has_key) into `dir/features`.
fn extract_shipped_demos(dir: &Path) -> std::path::PathBuf {
    let features = dir.join("features");
    hsg()
        .arg("extract")
        .args(shipped_demos())
        .args(["--features", "x,y,has_key", "-o"])
        .arg(&features)
        .assert()
        .success();
    features
}

#[test]
fn extract_then_segment_the_shipped_demos() {
    let dir = tempfile::tempdir().unwrap();
    let features = extract_shipped_demos(dir.path());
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
    let mut feature_files: Vec<_> = (0..10).map(|i| features.join(format!("demo_{i:02}.csv"))).collect();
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
    let subgoals: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read("demos/waypoints/truth.json").unwrap()).unwrap();
    let waypoints = truth["params"]["waypoints"].as_array().unwrap();
    let position = subgoals["factors"][0]["subgoals"].as_array().unwrap();
    assert_eq!(position.len(), waypoints.len() - 1);
    for (s, w) in position.iter().zip(&waypoints[1..]) {
        let (cx, cy) = (s["center"][0].as_f64().unwrap(), s["center"][1].as_f64().unwrap());
        let (wx, wy) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
        assert!((cx - wx).hypot(cy - wy) < 3.0, "subgoal {s} vs waypoint {w}");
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
    hsg().arg("segment").arg(&combined).args(["--features", "x,y,has_key", "-o"]).arg(&out).assert().success();
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(s["demos"].as_array().unwrap().len(), 10);
    assert_eq!(s["demos"][3]["episode"], 3);
    assert_eq!(s["factors"][0]["subgoals"].as_array().unwrap().len(), 4);
    let features = dir.path().join("features");
    hsg().arg("extract").arg(&combined).args(["--features", "x,y,has_key", "-o"]).arg(&features).assert().success();
    assert!(Path::new(&features.join("all_ep9.csv")).exists());
}

#[test]
fn help_explains_each_stage() {
    let out = hsg().arg("--help").assert().success().get_output().stdout.clone();
    let text = String::from_utf8(out).unwrap();
    for stage in ["extract", "segment", "demos"] {
        assert!(text.contains(stage), "{text}");
    }
    let seg =
        String::from_utf8(hsg().args(["segment", "--help"]).assert().success().get_output().stdout.clone()).unwrap();
    assert!(seg.contains("--rho") && seg.contains("cross-factor"), "{seg}");
}

fn room_demos() -> Vec<String> {
    csv_files("demos/room")
}

#[test]
fn replaying_a_shipped_room_demo_reproduces_it_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for demo in room_demos().iter().take(3) {
        let out = dir.path().join("replayed.csv");
        hsg().args(["replay", "--env", "room", "--actions", demo, "-o"]).arg(&out).assert().success();
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(demo).unwrap(), "{demo}");
    }
}

#[test]
fn the_room_expert_writes_the_shipped_demos() {
    let dir = tempfile::tempdir().unwrap();
    hsg().args(["demos", "--env", "room", "--n", "10", "--seed", "1", "-q", "-o"]).arg(dir.path()).assert().success();
    for demo in room_demos() {
        let name = Path::new(&demo).file_name().unwrap();
        assert_eq!(std::fs::read(dir.path().join(name)).unwrap(), std::fs::read(&demo).unwrap(), "{demo}");
    }
}

#[test]
fn segment_finds_the_room_route_subgoals_and_render_draws_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("subgoals.json");
    hsg().arg("segment").args(room_demos()).args(["--features", "x,y,has_key", "-o"]).arg(&out).assert().success();
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(s["factors"][1]["features"], serde_json::json!(["has_key"]));
    assert_eq!(s["factors"][1]["subgoals"][0]["center"], serde_json::json!([1.0]));
    let centres: Vec<(f64, f64)> = s["factors"][0]["subgoals"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| (g["center"][0].as_f64().unwrap(), g["center"][1].as_f64().unwrap()))
        .collect();
    // The route's turning points: the key jump above the left ledge, the rope (or the jump from
    // it to the right ledge, x 121), the skull jump over the bottom floor (the skull rolls 57-107;
    // a jump rises 17), and the ladders' ends.
    let any = |what: &str, hit: &dyn Fn(f64, f64) -> bool| {
        assert!(centres.iter().any(|&(x, y)| hit(x, y)), "no subgoal at the {what}: {centres:?}")
    };
    any("key", &|x, y| (x - 13.0).abs() < 8.0 && (188.0..=215.0).contains(&y));
    any("rope", &|x, y| (100.0..=121.0).contains(&x) && (170.0..=225.0).contains(&y));
    any("skull jump", &|x, y| (50.0..=110.0).contains(&x) && (148.0..=165.0).contains(&y));
    let ladder_ends = [(77.0, 235.0), (77.0, 192.0), (21.0, 192.0), (21.0, 148.0), (133.0, 192.0), (133.0, 148.0)];
    let found =
        ladder_ends.iter().filter(|&&(x, y)| centres.iter().any(|&(cx, cy)| (cx - x).hypot(cy - y) < 8.0)).count();
    assert!(found >= 4, "{found} of 6 ladder ends: {centres:?}");
    let png = dir.path().join("room.png");
    hsg()
        .arg("render")
        .args(["--env", "room"])
        .args(room_demos())
        .arg("--subgoals")
        .arg(&out)
        .arg("-o")
        .arg(&png)
        .assert()
        .success();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (640, 840));
    // A subgoal is drawn as a red disc: the pixel at the key subgoal's centre is red.
    let &(kx, ky) = centres.iter().find(|&&(x, y)| (x - 13.0).abs() < 8.0 && (188.0..=215.0).contains(&y)).unwrap();
    let (x, y) = ((kx + 3.0 + 0.5) * 4.0, (328.0 - (ky + 10.0) + 0.5) * 4.0);
    let reddish = (-12..=12).flat_map(|dx| (-12..=12).map(move |dy| (dx, dy))).any(|(dx, dy)| {
        let i = 3 * (((y as i64 + dy) as usize) * 640 + (x as i64 + dx) as usize);
        buf[i] > 200 && buf[i + 1] < 60
    });
    assert!(reddish);
}

#[test]
fn the_antmaze_expert_writes_the_shipped_demos() {
    let dir = tempfile::tempdir().unwrap();
    hsg().args(["demos", "--env", "antmaze", "--n", "2", "--seed", "1", "-q", "-o"]).arg(dir.path()).assert().success();
    for name in ["demo_00.csv", "demo_01.csv"] {
        let shipped = Path::new("demos/antmaze").join(name);
        assert_eq!(std::fs::read(dir.path().join(name)).unwrap(), std::fs::read(&shipped).unwrap(), "{name}");
    }
}

#[test]
fn an_antmaze_demo_of_every_step_replays_to_the_goal_and_renders_frames() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("demos");
    hsg().args(["demos", "--env", "antmaze", "--n", "1", "--every", "1", "-q", "-o"]).arg(&demos).assert().success();
    let demo = demos.join("demo_00.csv");
    let replayed = dir.path().join("replayed.csv");
    let out =
        hsg().args(["replay", "--env", "antmaze", "--actions"]).arg(&demo).arg("-o").arg(&replayed).assert().success();
    let said = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert!(said.contains("return 1"), "{said}");
    let frames = dir.path().join("frames");
    hsg()
        .args(["render", "--env", "antmaze", "--every", "400", "--actions"])
        .arg(&demo)
        .arg("-o")
        .arg(&frames)
        .assert()
        .success();
    let n = std::fs::read_dir(&frames).unwrap().count();
    assert!((2..=4).contains(&n), "{n} frames of a ~1,000-step episode every 400 steps");
    let png = dir.path().join("maze.png");
    hsg().args(["render", "--env", "antmaze"]).arg(&demo).arg("-o").arg(&png).assert().success();
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

/// The design card's pipeline as written: `hsg segment demos/room/*.csv --features x,y,has_key |
/// hsg build - --env room > amdp.json` gives the bytes of the two-file route, and segment's
/// stdout is the bytes of its `-o FILE`, with nothing else on stdout (it parses as JSON).
#[test]
fn stages_chain_through_pipes_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let subgoals = dir.path().join("subgoals.json");
    let amdp = dir.path().join("amdp.json");
    let features = ["--features", "x,y,has_key"];
    hsg().arg("segment").args(room_demos()).args(features).arg("-o").arg(&subgoals).assert().success();
    hsg().arg("build").arg(&subgoals).args(["--env", "room", "-o"]).arg(&amdp).assert().success();
    let piped = hsg().arg("segment").args(room_demos()).args(features).output().unwrap();
    assert!(piped.status.success());
    assert_eq!(piped.stdout, std::fs::read(&subgoals).unwrap(), "segment's stdout is its -o file");
    serde_json::from_slice::<serde_json::Value>(&piped.stdout).expect("stdout holds only the JSON");
    assert!(String::from_utf8_lossy(&piped.stderr).contains("subgoals"), "the summary goes to stderr");
    let dash = hsg().arg("segment").args(room_demos()).args(features).args(["-o", "-"]).output().unwrap();
    assert_eq!(dash.stdout, piped.stdout, "-o - is stdout too");
    let built = hsg().args(["build", "-", "--env", "room"]).write_stdin(piped.stdout.clone()).output().unwrap();
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    assert_eq!(built.stdout, std::fs::read(&amdp).unwrap(), "the pipe gives the two-file route's amdp.json");
    serde_json::from_slice::<serde_json::Value>(&built.stdout).expect("build's stdout holds only the JSON");
    // Quiet means quiet: nothing on stderr either.
    let quiet = hsg().arg("segment").args(room_demos()).args(features).arg("-q").output().unwrap();
    assert!(quiet.stderr.is_empty() && quiet.stdout == piped.stdout);
}

#[test]
fn factors_and_actions_read_stdin_for_a_dash() {
    let dir = tempfile::tempdir().unwrap();
    let features = extract_shipped_demos(dir.path());
    let factors = std::fs::read(features.join("factors.json")).unwrap();
    let from_file = hsg()
        .arg("segment")
        .args(shipped_demos())
        .arg("--factors")
        .arg(features.join("factors.json"))
        .output()
        .unwrap();
    let from_stdin =
        hsg().arg("segment").args(shipped_demos()).args(["--factors", "-"]).write_stdin(factors).output().unwrap();
    assert!(from_stdin.status.success(), "{}", String::from_utf8_lossy(&from_stdin.stderr));
    assert_eq!(from_stdin.stdout, from_file.stdout);
    // replay --actions -: the same trajectory as from the file.
    let demo = &room_demos()[0];
    let from_file = hsg().args(["replay", "--env", "room", "--actions", demo]).output().unwrap();
    let from_stdin = hsg()
        .args(["replay", "--env", "room", "--actions", "-"])
        .write_stdin(std::fs::read(demo).unwrap())
        .output()
        .unwrap();
    assert!(from_stdin.status.success(), "{}", String::from_utf8_lossy(&from_stdin.stderr));
    assert_eq!(from_stdin.stdout, from_file.stdout);
    assert_eq!(from_file.stdout, std::fs::read(demo).unwrap(), "the replay reproduces the demo");
    // A bad stdin names <stdin>.
    let bad = hsg().args(["build", "-", "--env", "room"]).write_stdin("{\"version\": 1").output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("<stdin>:line 1"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

/// `hsg segment ... | head -c 10`: a reader that closes the pipe ends the command quietly, with
/// no panic and no "broken pipe" message. (The read end is closed before segment writes, so the
/// write does fail: a pipe's buffer would otherwise take all of a small output.)
#[test]
fn a_closed_pipe_ends_quietly() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hsg"))
        .arg("segment")
        .args(room_demos())
        .args(["--features", "x,y,has_key"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "status {:?}: {stderr}", out.status);
    assert!(!stderr.contains("error") && !stderr.contains("panicked"), "{stderr}");
}

#[test]
fn completions_and_the_man_page_come_from_the_clap_definitions() {
    for shell in ["bash", "zsh", "fish"] {
        let out = hsg().args(["completions", shell]).output().unwrap();
        assert!(out.status.success());
        let script = String::from_utf8(out.stdout).unwrap();
        assert!(script.contains("segment") && script.contains("factors"), "{shell}");
    }
    let man = hsg().arg("man").output().unwrap();
    let page = String::from_utf8(man.stdout).unwrap();
    assert!(page.starts_with(".ie") || page.contains(".TH hsg"), "{}", &page[..200.min(page.len())]);
    assert!(page.contains("segment"));
}

/// `hsg sweep`: 2 configs x 3 seeds as command lines and as a SLURM array, against the expected
/// text; a job's command trains what it says (its run_dir and seed).
#[test]
fn sweep_writes_one_train_command_per_config_and_seed() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a", "b"] {
        std::fs::write(
            dir.path().join(format!("{name}.toml")),
            "env = \"room\"\nmeta = \"flat\"\nsteps = 1_000\nseed = 0\nrun_dir = \"elsewhere\"\n[dqn]\nlearning_starts = 100\n",
        )
        .unwrap();
    }
    let sweep = |extra: &[&str]| {
        let out = hsg()
            .current_dir(dir.path())
            .args(["sweep", "--config", "a.toml", "b.toml", "--seeds", "0-2", "--hsg", "hsg", "--set", "dqn.gamma=0.9"])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let mut want = String::new();
    for config in ["a", "b"] {
        for seed in 0..3 {
            want.push_str(&format!(
                "hsg train --config {config}.toml --set seed={seed} --set run_dir=runs/{config}-seed{seed} --set dqn.gamma=0.9 -q\n"
            ));
        }
    }
    assert_eq!(sweep(&[]), want);
    let slurm = sweep(&["--emit", "slurm"]);
    let mut want_slurm = String::from(
        "#!/bin/bash\n# hsg sweep --emit slurm: one hsg train per config and seed. Submit with: sbatch THIS_FILE\n\
         #SBATCH --job-name=hsg-sweep\n#SBATCH --array=0-5\n#SBATCH --cpus-per-task=1\n#SBATCH --output=runs/slurm-%A_%a.out\n\
         set -euo pipefail\njobs=(\n",
    );
    for line in want.lines() {
        want_slurm.push_str(&format!("  '{line}'\n"));
    }
    want_slurm.push_str(")\neval \"${jobs[$SLURM_ARRAY_TASK_ID]}\"\n");
    assert_eq!(slurm, want_slurm);
    // The first job, run as written (with this hsg), trains seed 0 into runs/a-seed0 with gamma 0.9
    // (config.toml records the run folder absolute).
    let first: Vec<String> = want.lines().next().unwrap().split(' ').skip(1).map(str::to_owned).collect();
    hsg().current_dir(dir.path()).args(&first).assert().success();
    let resolved = std::fs::read_to_string(dir.path().join("runs/a-seed0/config.toml")).unwrap();
    assert!(
        resolved.contains("seed = 0")
            && resolved.contains("gamma = 0.9")
            && resolved
                .contains(&format!("run_dir = {:?}", std::fs::canonicalize(dir.path()).unwrap().join("runs/a-seed0"))),
        "{resolved}"
    );
}

/// `hsg report` on a fixture of two tiny runs of one config: the table's numbers, worked out by
/// hand from the files.
#[test]
fn report_tables_two_runs_with_the_numbers_of_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let header = "step,episode,return,length,success,options_run,subgoals_reached\n";
    let runs = [
        ("room-seed0", "100,0,0,100,0,2,1\n250,1,400,150,1,9,8\n300,2,400,50,1,9,8\n320,3,100,20,0,3,2\n", 400.0),
        ("room-seed1", "90,0,0,90,0,1,0\n200,1,0,110,0,2,1\n", 100.0),
    ];
    for (name, rows, eval) in runs {
        let run = dir.path().join(name);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join("metrics.csv"), format!("{header}{rows}")).unwrap();
        let success = if eval >= 300.0 { 1.0 } else { 0.0 };
        std::fs::write(
            run.join("eval.json"),
            format!("{{\"mean_return\": {eval}, \"success_rate\": {success}, \"episodes\": 100}}"),
        )
        .unwrap();
    }
    // The second run's agent at its best evaluation while training, evaluated (hsg eval --best-eval).
    std::fs::create_dir_all(dir.path().join("room-seed1/best-eval")).unwrap();
    std::fs::write(dir.path().join("room-seed1/best-eval/eval.json"), "{\"mean_return\": 385, \"episodes\": 100}")
        .unwrap();
    std::fs::write(
        dir.path().join("room-seed0/options.csv"),
        "step,episode,option,end,length,acting_only\n60,0,x+y/0,reached,60,0\n100,0,x+y/1,timed_out,40,0\n250,1,x+y/1,reached,9,0\n",
    )
    .unwrap();
    // The first run evaluated itself while training (eval_every): solved first at its third
    // evaluation (99 of 100), after one at 98.
    std::fs::write(
        dir.path().join("room-seed0/evals.csv"),
        "step,episodes,mean_return,stderr_return,success_rate,mean_length\n105,100,0,0,0,900\n\
         210,100,392,4,0.98,300\n300,100,396,4,0.99,280\n320,100,400,0,1,270\n",
    )
    .unwrap();
    // The first run's config names its abstract MDP and demos: the subgoal map is drawn from them.
    let amdp = dir.path().join("amdp.json");
    common::room_amdp().write(&amdp).unwrap();
    let demos = Path::new(env!("CARGO_MANIFEST_DIR")).join("demos/room");
    std::fs::write(dir.path().join("room-seed0/config.toml"), format!("amdp = {amdp:?}\ndemos = {demos:?}\n")).unwrap();
    hsg().current_dir(dir.path()).args(["report", "room-seed0", "room-seed1", "-o", "out"]).assert().success();
    let map = png::Decoder::new(std::io::Cursor::new(std::fs::read(dir.path().join("out/subgoals.png")).unwrap()));
    let map = map.read_info().unwrap().info().clone();
    assert_eq!((map.width, map.height), (320, 420), "the room at scale 2");
    // Each option's success over time, for the config whose runs have options.csv.
    let options = std::fs::read_to_string(dir.path().join("out/options-room.svg")).unwrap();
    assert!(options.contains("\nx+y/0\n") && options.contains("\nx+y/1\n"), "the legend names both options");
    assert!(dir.path().join("out/options-room.png").exists());
    let md = std::fs::read_to_string(dir.path().join("out/table.md")).unwrap();
    assert!(md.contains("| room-seed0 | 320 | 4 | 250 | 0.500 | 400.0 | 1.00 | 300 | - |"), "{md}");
    assert!(md.contains("| room-seed1 | 200 | 2 | never | 0.000 | 100.0 | 0.00 | - | 385.0 |"), "{md}");
    // The evaluations' curve, for the config with evals.csv.
    let evals = std::fs::read_to_string(dir.path().join("out/eval-curves.svg")).unwrap();
    assert!(evals.contains("\nroom\n") && evals.contains("eval mean return"), "{}", &evals[..300]);
    // Mean 250, sample sd of (400, 100) = 212.1, min 100, max 400, one run with a success, and
    // half the eval episodes a success, one run solved.
    assert!(md.contains("| room | 2 | 250.0 | 212.1 | 100.0 | 400.0 | 1 | 0.50 | 1 | - |"), "{md}");
    // The curves: a PNG of the drawn size and an SVG naming each config in its legend.
    let png = png::Decoder::new(std::io::Cursor::new(std::fs::read(dir.path().join("out/curves.png")).unwrap()));
    let info = png.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (960, 600));
    let svg = std::fs::read_to_string(dir.path().join("out/curves.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("\nroom\n") && svg.contains("environment steps"),
        "{}",
        &svg[..300]
    );
    let csv = std::fs::read_to_string(dir.path().join("out/table.csv")).unwrap();
    assert_eq!(
        csv,
        "run,config,seed,steps,episodes,first_success,success_rate,eval_return,eval_success,first_solved_eval,best_eval_return\n\
         room-seed0,room,0,320,4,250,0.5,400,1,300,\nroom-seed1,room,1,200,2,,0,100,0,,385\n"
    );
}

/// Regression: `hsg report` drew its subgoal map from the first run only, so a flat baseline
/// listed first meant no map, while the summary still named subgoals.png (session 16's ant
/// report). The map now comes from the first run with an abstract MDP, and the summary names only
/// what was written.
#[test]
fn report_draws_the_map_of_the_first_run_with_an_abstract_mdp_and_says_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["room-dqn-seed0", "room-seed0"] {
        let run = dir.path().join(name);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(
            run.join("metrics.csv"),
            "step,episode,return,length,success,options_run,subgoals_reached\n90,0,0,90,0,0,0\n",
        )
        .unwrap();
        std::fs::write(run.join("eval.json"), "{\"mean_return\": 0, \"success_rate\": 0, \"episodes\": 1}").unwrap();
    }
    let amdp = dir.path().join("amdp.json");
    common::room_amdp().write(&amdp).unwrap();
    std::fs::write(dir.path().join("room-dqn-seed0/config.toml"), "meta = \"flat\"\n").unwrap();
    std::fs::write(dir.path().join("room-seed0/config.toml"), format!("amdp = {amdp:?}\n")).unwrap();
    // Flat alone: no map, and the summary does not claim one.
    let flat = hsg().current_dir(dir.path()).args(["report", "room-dqn-seed0", "-o", "flat"]).assert().success();
    let said = String::from_utf8(flat.get_output().stderr.clone()).unwrap();
    assert!(!dir.path().join("flat/subgoals.png").exists());
    assert!(said.contains("curves.png/svg") && !said.contains("subgoals.png") && !said.contains("options-"), "{said}");
    assert!(!said.contains("eval-curves") && !dir.path().join("flat/eval-curves.png").exists(), "no evals.csv: {said}");
    // The flat run first, the hierarchical one second: the map is the second's.
    let both =
        hsg().current_dir(dir.path()).args(["report", "room-dqn-seed0", "room-seed0", "-o", "both"]).assert().success();
    let said = String::from_utf8(both.get_output().stderr.clone()).unwrap();
    assert!(dir.path().join("both/subgoals.png").exists(), "{said}");
    assert!(said.contains("subgoals.png"), "{said}");
}

/// `[init] from` a run whose options differ: exit 2 and one line naming the config, the key
/// and the difference.
#[test]
fn training_from_a_run_with_other_options_exits_2_naming_the_difference() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = dir.path().join("amdp.json");
    common::room_amdp().write(&amdp).unwrap();
    let set = |k: &str, v: &Path| format!("{k}={:?}", v.display().to_string());
    let source = dir.path().join("source");
    hsg()
        .args(["train", "--config", "configs/room-fixed.toml", "-q", "--set", "steps=500"])
        .args(["--set", &set("amdp", &amdp), "--set", &set("run_dir", &source)])
        .assert()
        .success();
    let mut other: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&amdp).unwrap()).unwrap();
    other["options"][2]["target"][0] = serde_json::json!(70.0);
    let moved = dir.path().join("other.json");
    std::fs::write(&moved, other.to_string()).unwrap();
    let out = hsg()
        .args(["train", "--config", "configs/room.toml", "-q", "--set", "steps=500"])
        .args(["--set", &set("amdp", &moved), "--set", &set("run_dir", &dir.path().join("new"))])
        .args(["--set", &set("init.from", &source)])
        .assert()
        .code(2);
    let stderr = String::from_utf8(out.get_output().stderr.clone()).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("init.from: ") && stderr.contains("option x+y/2 targets"), "{stderr}");
}
