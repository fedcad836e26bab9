//! PPO options in the ant maze through `hsg train`: the shipped configs/ant.toml runs (a short
//! smoke run) and its files say how to use them, runs are the same bytes for the same seed
//! and `num_envs` (1 and 4), and a stopped and resumed run equals an uninterrupted one.

use std::path::{Path, PathBuf};

mod common;

use common::StopAfter;
use hsg::train::tensorboard::{read_events, EVENT_FILE};
use hsg::train::{resume, train, TrainConfig, TrainProgress};

struct Quiet;
impl TrainProgress for Quiet {}

/// configs/NAME.toml with the test's amdp, run_dir and `overrides`.
fn config(dir: &Path, name: &str, run: &str, overrides: &[&str]) -> TrainConfig {
    let amdp = dir.join("amdp.json");
    if !amdp.exists() {
        common::antmaze_amdp().write(&amdp).unwrap();
    }
    let mut set = vec![
        format!("amdp={:?}", amdp.display().to_string()),
        format!("run_dir={:?}", dir.join(run).display().to_string()),
    ];
    set.extend(overrides.iter().map(|s| s.to_string()));
    TrainConfig::read_with_overrides(Path::new(&format!("configs/{name}.toml")), &set).unwrap()
}

/// Every file of a finished run but its config, by name, with its bytes.
fn run_files(run: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![run.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() == EVENT_FILE {
                // TensorBoard's events hold wall times; their steps and values are compared
                // (losses aside: a restored learner reports none until it learns again).
                let mut events = read_events(&p).unwrap();
                events.iter_mut().for_each(|e| e.values.retain(|(tag, _)| !tag.ends_with("/loss")));
                out.push((p.strip_prefix(run).unwrap().to_path_buf(), format!("{events:?}").into_bytes()));
            } else if p.file_name().unwrap() != "config.toml" {
                out.push((p.strip_prefix(run).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Small rollouts, so that a few thousand steps see several PPO updates per option.
const SMALL: [&str; 4] = ["ppo.rollout_steps=256", "ppo.minibatches=4", "checkpoint_every=0", "ppo.bc_epochs=20"];

#[test]
fn the_shipped_ant_config_trains_ppo_options_and_eval_reads_them_back() {
    let dir = tempfile::tempdir().unwrap();
    let c = config(dir.path(), "ant", "run", &["steps=20000"]);
    assert_eq!((c.num_envs, c.ppo.rollout_steps, c.meta_params.epsilon), (1, 2048, 0.1), "the shipped settings");
    let records = train(&c, false, &Quiet).unwrap().records;
    let steps: u64 = records.iter().map(|r| r.length).sum();
    assert!((20_000..20_002).contains(&steps), "the budget, give or take a simulator's step: {steps}");
    let run = dir.path().join("run");
    let calls = std::fs::read_to_string(run.join("options.csv")).unwrap();
    assert!(calls
        .lines()
        .skip(1)
        .all(|l| ["reached", "timed_out", "fell", "episode_over", "budget"].iter().any(|e| l.contains(e))));
    // The weights say how to use them outside hsg.
    let file = hsg::agent::tensors::TensorFile::read(&run.join("options/x+y_0.safetensors")).unwrap();
    // The simulator's 33 features, then the subgoal in the torso's frame (ppo.egocentric_target).
    assert_eq!(file.metadata["inputs"].split(',').count(), 35);
    assert_eq!(file.metadata["action_range"], "-1,1");
    assert_eq!(file.arrays["policy.out.weight"].shape, vec![8, 64]);
    let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(resolved.contains("[ppo]") && !resolved.contains("[dqn]") && !resolved.contains("[room]"), "{resolved}");
    let paths = dir.path().join("paths");
    let (explore, networks) = (hsg::train::Exploration::Epsilon(0.0), hsg::train::Networks::Final);
    let e = hsg::train::evaluate_into(&run, 2, 0, explore, 0.0, networks, Some(&paths)).unwrap();
    assert_eq!(e.episodes, 2);
    // The paths are demo CSVs, a row per step: the observation before it, the 8 actions, the
    // reward, and the option that acted (one of the 3).
    let demos = hsg::demo::read_all(&[paths.join("episode_000.csv"), paths.join("episode_001.csv")]).unwrap();
    let lengths: f64 = demos.iter().map(|d| d.len() as f64).sum();
    assert_eq!(lengths / 2.0, e.mean_length);
    assert_eq!(demos[0].observation_columns().len(), 33 + 1);
    let option = demos[0].column_index("option").unwrap();
    assert!((0..demos[0].len()).all(|t| (0.0..3.0).contains(&demos[0].row(t)[option])));
    assert!(demos[0].column_index("action_7").is_some());
    // eval.json's option ends agree with the paths: an episode that stopped before the maze's
    // 3,000 steps without its reward fell, and ended one call with `fell`.
    let reward = demos[0].column_index("reward").unwrap();
    let fell_episodes =
        demos.iter().filter(|d| d.len() < 3000 && (0..d.len()).all(|t| d.row(t)[reward] <= 0.0)).count();
    let fell: usize = e.option_ends.values().map(|ends| ends["fell"]).sum();
    assert_eq!(fell, fell_episodes, "{:?}", e.option_ends);
    assert!(e.option_ends.values().all(|ends| ends["lost_life"] == 0), "the ant has no lives");
}

#[test]
fn the_same_seed_and_num_envs_give_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for envs in [1, 4] {
        let n = format!("num_envs={envs}");
        let mut set: Vec<&str> = SMALL.to_vec();
        set.extend(["steps=4000", n.as_str()]);
        let a = config(dir.path(), "ant-fixed", &format!("a{envs}"), &set);
        let b = config(dir.path(), "ant-fixed", &format!("b{envs}"), &set);
        train(&a, false, &Quiet).unwrap();
        train(&b, false, &Quiet).unwrap();
        let (fa, fb) = (run_files(&a.run_dir), run_files(&b.run_dir));
        assert!(fa.iter().any(|(p, _)| p.ends_with("x+y_0.safetensors")) && fa.len() == fb.len());
        for ((pa, xa), (pb, xb)) in fa.iter().zip(&fb) {
            assert_eq!(pa, pb);
            assert!(xa == xb, "num_envs {envs}: {} differs", pa.display());
        }
    }
    // Four simulators run four episodes at once: another run than one simulator's.
    let one = std::fs::read(dir.path().join("a1/metrics.csv")).unwrap();
    let four = std::fs::read(dir.path().join("a4/metrics.csv")).unwrap();
    assert_ne!(one, four);
}

#[test]
fn a_stopped_and_resumed_ppo_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    // A checkpoint after every round that ends an episode, so that the stop falls on one in
    // both runs; two simulators, so that the stop waits for the other's episode.
    let set = [
        "ppo.rollout_steps=256",
        "ppo.minibatches=4",
        "checkpoint_every=1",
        "steps=3000",
        "num_envs=2",
        "ppo.bc_epochs=20",
    ];
    // Baselines' initial noise: the ant falls within tens of steps, so 3,000 steps hold many episodes.
    let set = [&set[..], &["ppo.initial_log_std=0"]].concat();
    let straight = config(dir.path(), "ant", "straight", &set);
    train(&straight, false, &Quiet).unwrap();
    let stopped = config(dir.path(), "ant", "stopped", &set);
    let report = train(&stopped, false, &StopAfter::new(40)).unwrap();
    assert!(report.stopped && report.records.len() >= 40);
    let learners = dir.path().join("stopped/checkpoint/learners");
    assert!(learners.join("x+y_0.safetensors").exists());
    resume(&dir.path().join("stopped"), &Quiet).unwrap();
    let (a, b) = (run_files(&straight.run_dir), run_files(&stopped.run_dir));
    assert_eq!(a.iter().map(|f| &f.0).collect::<Vec<_>>(), b.iter().map(|f| &f.0).collect::<Vec<_>>());
    for ((path, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{} differs after the resume", path.display());
    }
}

#[test]
fn egocentric_targets_are_two_more_inputs_that_eval_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut set: Vec<&str> = SMALL.to_vec();
    set.extend(["steps=3000", "ppo.egocentric_target=true"]);
    let c = config(dir.path(), "ant-fixed-paper", "run", &set);
    train(&c, false, &Quiet).unwrap();
    let file = hsg::agent::tensors::TensorFile::read(&c.run_dir.join("options/x+y_1.safetensors")).unwrap();
    let inputs: Vec<&str> = file.metadata["inputs"].split(',').collect();
    assert_eq!((inputs.len(), &inputs[33..]), (35, &["target_ahead", "target_left"][..]));
    assert_eq!(file.arrays["policy.l0.weight"].shape, vec![64, 35]);
    let (explore, networks) = (hsg::train::Exploration::Epsilon(0.0), hsg::train::Networks::Final);
    assert_eq!(hsg::train::evaluate_into(&c.run_dir, 1, 0, explore, 0.0, networks, None).unwrap().episodes, 1);
}

/// The tilt's cost (`tilt_penalty`) reaches the options' learners: with exploration noise that
/// tips the ant over within a rollout (std 1, baselines' initial), a run with the cost learns
/// other weights than the same run without it.
#[test]
fn the_tilt_penalty_changes_what_the_options_learn() {
    let dir = tempfile::tempdir().unwrap();
    let weights = |run: &str, penalty: &str| {
        let mut set: Vec<&str> = SMALL.to_vec();
        set.extend(["steps=1500", "ppo.initial_log_std=0", penalty]);
        let c = config(dir.path(), "ant-fixed", run, &set);
        train(&c, false, &Quiet).unwrap();
        std::fs::read(c.run_dir.join("options/x+y_0.safetensors")).unwrap()
    };
    let (without, again) = (weights("a", "tilt_penalty=0"), weights("b", "tilt_penalty=0"));
    assert!(without == again, "the same run twice");
    assert!(weights("c", "tilt_penalty=5") != without, "the cost changed nothing the learner saw");
}

/// `hsg eval --as-trained` samples a PPO option's Gaussian as training did; `--epsilon` is
/// DQN's and leaves PPO on its mean action. Regression: PPO ignored `--as-trained` and played
/// the mean action either way.
#[test]
fn as_trained_eval_samples_the_ppo_policy_and_epsilon_leaves_its_mean() {
    use hsg::train::{evaluate_into, Exploration, Networks};
    let dir = tempfile::tempdir().unwrap();
    let mut set: Vec<&str> = SMALL.to_vec();
    // Baselines' initial noise (std 1): sampled actions are far from the mean and tip the ant
    // over within tens of steps, so the episodes are short.
    set.extend(["steps=2000", "ppo.initial_log_std=0"]);
    let c = config(dir.path(), "ant-fixed", "run", &set);
    train(&c, false, &Quiet).unwrap();
    let paths = |exploration: Exploration, name: &str| {
        let out = dir.path().join(name);
        evaluate_into(&c.run_dir, 2, 7, exploration, 0.0, Networks::Final, Some(&out)).unwrap();
        (std::fs::read(out.join("episode_000.csv")).unwrap(), std::fs::read(out.join("episode_001.csv")).unwrap())
    };
    let mean = paths(Exploration::Epsilon(0.0), "mean");
    assert!(paths(Exploration::Epsilon(0.5), "epsilon") == mean, "epsilon changed a PPO option's actions");
    let sampled = paths(Exploration::AsTrained, "sampled");
    assert!(sampled.0 != mean.0 && sampled.1 != mean.1, "--as-trained played the mean action");
    assert!(paths(Exploration::AsTrained, "again") == sampled, "the same eval seed, other samples");
}
