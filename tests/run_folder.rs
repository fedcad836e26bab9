//! One process writes a run folder at a time, a run resumes and evaluates from any working
//! folder, and a write the system refuses exits 1 without leaving temporary files (issue 36).
//! Each runs the `hsg` binary, as a sweep or a user would.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn hsg() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hsg"))
}

/// Starts `hsg train` (stderr kept) with `args` in `cwd`.
fn spawn(cwd: &Path, args: &[&str]) -> Child {
    hsg().current_dir(cwd).arg("train").args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// A flat run in the room at `run` with `seed`, slow enough per step (an update every step)
/// that two processes started together overlap; a checkpoint every `checkpoint_every` steps.
fn flat_config(dir: &Path, name: &str, run: &Path, (seed, steps, checkpoint_every): (u64, u64, u64)) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        "env = \"room\"\nmeta = \"flat\"\nsteps = {steps}\nseed = {seed}\nrun_dir = {run:?}\n\
         checkpoint_every = {checkpoint_every}\n[dqn]\nlearning_starts = 200\ntrain_freq = 1\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn wait_for(path: &Path) {
    let started = Instant::now();
    while !path.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Regression: two `hsg train` into one run_dir both exited 0 and left one seed's config.toml
/// beside the other seed's metrics and weights (the check and the write were not atomic).
#[test]
fn two_trainings_into_one_run_folder_one_runs_and_the_other_exits_2_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let configs = [1, 2].map(|seed| flat_config(dir.path(), &format!("seed{seed}"), &run, (seed, 30_000, 0)));
    let children: Vec<Child> =
        configs.iter().map(|c| spawn(dir.path(), &["-q", "--config", c.to_str().unwrap()])).collect();
    let outs: Vec<Output> = children.into_iter().map(|c| c.wait_with_output().unwrap()).collect();
    let codes: Vec<Option<i32>> = outs.iter().map(|o| o.status.code()).collect();
    let winner = match codes.as_slice() {
        [Some(0), Some(2)] => 0,
        [Some(2), Some(0)] => 1,
        other => panic!("exactly one runs: {other:?}; {} / {}", stderr(&outs[0]), stderr(&outs[1])),
    };
    let refused = stderr(&outs[1 - winner]);
    assert!(refused.contains("is writing this run") && refused.contains("pid "), "{refused}");
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains(&format!("seed = {}", winner + 1)), "the run is the winner's: {config}");
    assert!(run.join("metrics.csv").exists());
}

/// A run killed with SIGKILL leaves no lock behind (the OS lock dies with it): it resumes at
/// once; and of two `--resume` of it started together, one runs and the other is refused.
#[test]
fn a_killed_run_resumes_at_once_and_two_resumes_of_it_cannot_share_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let config = flat_config(dir.path(), "long", &run, (0, 50_000_000, 1000));
    let mut first = spawn(dir.path(), &["-q", "--config", config.to_str().unwrap()]);
    wait_for(&run.join("checkpoint/state.json"));
    first.kill().unwrap();
    first.wait().unwrap();
    let run_arg = run.to_str().unwrap();
    let resumes: Vec<Child> = (0..2).map(|_| spawn(dir.path(), &["-q", "--resume", run_arg])).collect();
    // The one refused exits at once; the other trains on (50M steps) until killed.
    let started = Instant::now();
    let mut resumes: Vec<Option<Child>> = resumes.into_iter().map(Some).collect();
    let refused = loop {
        if let Some(i) = (0..2).find(|&i| matches!(resumes[i].as_mut().unwrap().try_wait(), Ok(Some(_)))) {
            break resumes[i].take().unwrap().wait_with_output().unwrap();
        }
        assert!(started.elapsed() < Duration::from_secs(60), "neither resume was refused");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(stderr(&refused).contains("is writing this run"), "{}", stderr(&refused));
    let mut running = resumes.into_iter().flatten().next().unwrap();
    assert!(running.try_wait().unwrap().is_none(), "the resumed run trains on: the killed run left no lock");
    running.kill().unwrap();
    running.wait().unwrap();
}

/// Regression: `--resume` worked only from the folder the run started in (its config's paths
/// were relative to it). A run started in one folder with relative paths resumes and evaluates
/// from another to the same bytes.
#[test]
fn a_run_resumes_and_evaluates_from_another_folder_as_from_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("work");
    std::fs::create_dir_all(work.join("demos")).unwrap();
    common::room_amdp().write(&work.join("amdp.json")).unwrap();
    for entry in std::fs::read_dir("demos/room").unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, work.join("demos").join(path.file_name().unwrap())).unwrap();
    }
    std::fs::write(
        work.join("fixed.toml"),
        "env = \"room\"\namdp = \"amdp.json\"\nmeta = \"fixed\"\nsteps = 60_000\nseed = 2\nrun_dir = \"run\"\n\
         demos = \"demos\"\noption_timeout = 200\ncheckpoint_every = 0\n[room]\nmax_steps = 1000\n[dqn]\nlearning_starts = 300\n",
    )
    .unwrap();
    // Stopped by Ctrl-C after its first episodes, with a checkpoint.
    let child = spawn(&work, &["-q", "--config", "fixed.toml"]);
    wait_for(&work.join("run/config.toml"));
    std::thread::sleep(Duration::from_millis(100));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let (here, elsewhere) = (work.join("run"), dir.path().join("moved-run"));
    copy_dir(&here, &elsewhere);
    let resume = |cwd: &Path, run: &Path| {
        let out = hsg().current_dir(cwd).args(["train", "-q", "--resume"]).arg(run).output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    };
    resume(&work, Path::new("run"));
    resume(Path::new("/"), &elsewhere);
    for file in ["metrics.csv", "options.csv", "options/x+y_0.safetensors"] {
        assert_eq!(std::fs::read(here.join(file)).unwrap(), std::fs::read(elsewhere.join(file)).unwrap(), "{file}");
    }
    let eval = |cwd: &Path, run: &Path| {
        let out = hsg().current_dir(cwd).args(["eval", "--episodes", "3", "-o", "-"]).arg(run).output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        out.stdout
    };
    assert_eq!(eval(&work, Path::new("run")), eval(Path::new("/"), &here));
    // No evaluations while training, so no best-eval snapshot: bad input, said in one line.
    let out = hsg().args(["eval", "--best-eval", "-o", "-"]).arg(&here).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("no best-eval/ snapshot") && stderr(&out).contains("eval_every"), "{}", stderr(&out));
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// Every `*.tmp` file or folder under `dir`.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "tmp") {
            found.push(path.clone());
        }
        if path.is_dir() {
            found.extend(temporaries(&path));
        }
    }
    found
}

/// Regression: a full disk mid-run exited 2 (bad input) and left checkpoint.tmp behind. A file
/// size limit (`ulimit -f`, its signal ignored, so writes past it fail with EFBIG as on a full
/// disk; a read-only folder would not stop root) makes the checkpoint's write fail.
#[test]
fn a_write_that_fails_exits_1_and_leaves_no_temporary_files() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let config = flat_config(dir.path(), "flat", &run, (0, 5_000, 1000));
    let out = Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 64; exec \"$0\" train -q --config \"$1\"")
        .arg(env!("CARGO_BIN_EXE_hsg"))
        .arg(&config)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("cannot write") && stderr(&out).contains("File too large"), "{}", stderr(&out));
    assert_eq!(temporaries(&run), Vec::<PathBuf>::new());
}

/// `hsg eval --best-eval` plays the snapshot of the run's best evaluation while training and
/// writes beside it (RUN/best-eval/eval.json), leaving the final networks' RUN/eval.json as it is.
#[test]
fn the_best_eval_snapshot_is_evaluated_into_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = dir.path().join("amdp.json");
    common::room_amdp().write(&amdp).unwrap();
    let run = dir.path().join("run");
    let set = |k: &str, v: &Path| format!("{k}={:?}", v.display().to_string());
    let out = hsg()
        .args(["train", "--config", "configs/room-fixed.toml", "-q", "--set", "steps=3000"])
        .args(["--set", &set("amdp", &amdp), "--set", &set("run_dir", &run)])
        .args(["--set", "eval_every=1000", "--set", "eval_episodes=2", "--set", "room.max_steps=300"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        run.join("best-eval/options/x+y_0.safetensors").is_file() && run.join("best-eval/evaluation.json").is_file()
    );
    let eval = |extra: &[&str]| {
        let out = hsg().args(["eval", "--episodes", "2", "-q"]).args(extra).arg(&run).output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
    };
    eval(&["--best-eval"]);
    assert!(run.join("best-eval/eval.json").is_file() && !run.join("eval.json").exists());
    let snapshot_eval = std::fs::read(run.join("best-eval/eval.json")).unwrap();
    eval(&[]);
    assert!(run.join("eval.json").is_file());
    assert_eq!(std::fs::read(run.join("best-eval/eval.json")).unwrap(), snapshot_eval);
}
