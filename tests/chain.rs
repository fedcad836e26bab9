//! h-DQN on its paper's first task, the six-state chain (src/env/chain.rs), as a user runs it:
//! configs/chain-hdqn.toml, trained and evaluated through the `hsg` binary. The check that the
//! baseline's implementation learns where its method is known to, so that its 0 in the room is
//! the method's.

use std::path::Path;
use std::process::Command;

use hsg::amdp::{build, BuildParams};
use hsg::env::chain::Chain;
use hsg::env::Simulator;
use hsg::tsc::SubgoalsFile;

fn hsg(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_hsg")).args(args).output().unwrap();
    assert!(out.status.success(), "hsg {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// 50k steps (about 10,000 episodes, the paper trains 12,000) at two seeds: h-DQN's meta-controller
/// sends the agent to the sixth state and then home, and succeeds in more than 1 eval episode of
/// 9 (they do in 1 of 6; the best policy in 1 of 5, random actions in 1 of 121, the untrained
/// agent below in none). Regression: with the chain's end in the first state counted a failure
/// (the critic's -200) the first state's controller pressed RIGHT and the table never chose the
/// sixth state, succeeding by that controller's detours instead.
#[test]
fn hdqn_learns_to_visit_the_sixth_state_and_come_home() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = dir.path().join("amdp.json");
    let subgoals_path = Path::new("demos/chain/subgoals.json");
    let subgoals = SubgoalsFile::read(subgoals_path).unwrap();
    let mut chain = Chain::new();
    build(&subgoals, subgoals_path, &mut chain, Simulator::Chain, &BuildParams::for_env(Simulator::Chain))
        .unwrap()
        .write(&amdp)
        .unwrap();
    let eval = |run: &Path| -> serde_json::Value {
        hsg(&["eval", run.to_str().unwrap(), "--episodes", "1000", "-q"]);
        serde_json::from_str(&std::fs::read_to_string(run.join("eval.json")).unwrap()).unwrap()
    };
    // configs/chain-hdqn.toml over `amdp` into dir/NAME, with `sets` (KEY=VALUE) on top.
    let train = |name: &str, sets: &[String]| {
        let run = dir.path().join(name);
        let mut args: Vec<String> = ["train", "--config", "configs/chain-hdqn.toml", "-q"].map(String::from).to_vec();
        let paths =
            [format!("amdp={:?}", amdp.display().to_string()), format!("run_dir={:?}", run.display().to_string())];
        for s in paths.iter().chain(sets) {
            args.extend(["--set".to_owned(), s.clone()]);
        }
        hsg(&args.iter().map(String::as_str).collect::<Vec<_>>());
        run
    };
    for seed in [0u64, 1] {
        let e = eval(&train(&format!("seed{seed}"), &[format!("seed={seed}")]));
        let success = e["success_rate"].as_f64().unwrap();
        let reached = |option: &str| e["option_ends"][option]["reached"].as_u64().unwrap_or(0);
        assert!(success >= 0.12, "seed {seed}: success {success}");
        // The way h-DQN solves it: the sixth state as a goal, then the first.
        assert!(reached("state/5") >= 120 && reached("state/0") >= 120, "seed {seed}: {}", e["option_ends"]);
    }
    // The same agent untrained (learning starts after 1,000 steps) almost never succeeds.
    let success = eval(&train("untrained", &["steps=500".to_owned()]))["success_rate"].as_f64().unwrap();
    assert!(success < 0.05, "untrained: {success}");
}
