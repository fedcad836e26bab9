//! `make reproduce` (scripts/reproduce.sh) on a small budget, as a user runs it: the report's
//! per-config table lands between the results file's markers, a run stopped mid-way is resumed,
//! a finished one is not trained again, and the same seeds give the same tables byte for byte.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The results file the script fills: text outside the markers stays as it is.
const RESULTS: &str =
    "# Results\n\nBefore.\n\n<!-- reproduce:room -->\nstale rows\n<!-- /reproduce:room -->\n\nAfter.\n";

struct Experiment {
    dir: tempfile::TempDir,
    amdp: PathBuf,
}

impl Experiment {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let amdp = dir.path().join("amdp.json");
        common::room_amdp().write(&amdp).unwrap();
        std::fs::write(dir.path().join("results.md"), RESULTS).unwrap();
        Experiment { dir, amdp }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// scripts/reproduce.sh over the room's room-fixed and room-dqn at seed 0, 30k steps each.
    fn reproduce(&self) -> Output {
        let out = Command::new("scripts/reproduce.sh")
            .env("HSG", env!("CARGO_BIN_EXE_hsg"))
            .env("EXPERIMENTS", "room")
            .env("ROOM_CONFIGS", "room-fixed room-dqn")
            .env("SEEDS", "0")
            .env("STEPS", "30000")
            .env("SETS", format!("amdp={} checkpoint_every=1000", self.amdp.display()))
            .env("EVAL_EPISODES", "2")
            .env("RUNS", self.path("runs"))
            .env("REPORT", self.path("report"))
            .env("RESULTS", self.path("results.md"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        out
    }

    fn table(&self) -> (String, String) {
        let read = |p: &Path| std::fs::read_to_string(p).unwrap();
        (read(&self.path("report/room/table.md")), read(&self.path("results.md")))
    }
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn reproduce_fills_the_results_tables_resumes_a_stopped_run_and_gives_the_same_bytes() {
    let exp = Experiment::new();
    let first = exp.reproduce();
    let said = stderr(&first);
    assert!(said.contains("room: 2 runs to go (0 done), about"), "the estimate comes first: {said}");
    assert_eq!(said.matches("training ").count(), 2, "{said}");
    let (table, results) = exp.table();
    let rows = &table[table.find("| config |").expect("a per-config table")..];
    assert!(rows.contains("| room-fixed | 1 |") && rows.contains("| room-dqn | 1 |"), "{table}");
    assert!(results.contains(&format!("<!-- reproduce:room -->\n\n{rows}\n<!-- /reproduce:room -->")), "{results}");
    assert!(results.starts_with("# Results\n\nBefore.\n\n") && results.ends_with("\n\nAfter.\n"), "{results}");
    assert!(!results.contains("stale rows"));

    // Again over the same runs: nothing trained, an eval.json removed is only evaluated again.
    std::fs::remove_file(exp.path("runs/room/room-dqn-seed0/eval.json")).unwrap();
    let again = stderr(&exp.reproduce());
    assert!(!again.contains("training ") && again.contains("1 runs to go (1 done)"), "{again}");
    assert_eq!(exp.table(), (table.clone(), results.clone()));

    // From nothing, with room-fixed killed at its first checkpoint and resumed by the script:
    // the same tables, byte for byte.
    std::fs::remove_dir_all(exp.path("runs")).unwrap();
    std::fs::remove_dir_all(exp.path("report")).unwrap();
    std::fs::write(exp.path("results.md"), RESULTS).unwrap();
    let run = exp.path("runs/room/room-fixed-seed0");
    let mut stopped = Command::new(env!("CARGO_BIN_EXE_hsg"))
        .args(["train", "--config", "configs/room-fixed.toml", "-q", "--set", "seed=0", "--set", "steps=30000"])
        .args(["--set", &format!("amdp={}", exp.amdp.display()), "--set", "checkpoint_every=1000"])
        .args(["--set", &format!("run_dir={}", run.display())])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !run.join("checkpoint/state.json").exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    stopped.kill().unwrap();
    stopped.wait().unwrap();
    assert!(!run.join("options/steps.json").exists(), "killed before it finished");
    let resumed = stderr(&exp.reproduce());
    assert!(resumed.contains(&format!("resuming {}", run.display())), "{resumed}");
    assert_eq!(resumed.matches("training ").count(), 1, "{resumed}");
    assert_eq!(exp.table(), (table, results));
}
