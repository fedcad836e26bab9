//! Hierarchical training on the room: a short run
//! reaches a return a random policy never reaches, a stopped and resumed run matches an
//! uninterrupted one exactly, and bad configs name the file and key.

use std::path::Path;

mod common;

use hsg::train::tensorboard::{read_events, EventWriter, EVENT_FILE};
use hsg::train::{checkpoint_dir, resume, train, EpisodeRecord, Simulator, TrainConfig, TrainProgress};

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
    let records = train(&config, false, &Quiet).unwrap().records;
    let best = records.iter().map(|r| r.ret).fold(0.0, f64::max);
    // A random policy scores 0 in 100 episodes of 1000 steps (tests/room.rs); the key is +100.
    assert!(best >= 100.0, "best return {best} over {} episodes", records.len());
    assert!(dir.path().join("run/metrics.csv").exists());
    assert!(dir.path().join("run/options/has_key_0.safetensors").exists());
    // options.csv: one row per option call, agreeing with the episodes' counts.
    let calls = std::fs::read_to_string(dir.path().join("run/options.csv")).unwrap();
    let rows: Vec<Vec<&str>> = calls.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, records.iter().map(|r| r.options_run).sum::<u64>());
    let reached = rows.iter().filter(|r| r[3] == "reached").count() as u64;
    assert_eq!(reached, records.iter().map(|r| r.subgoals_reached).sum::<u64>());
    let ids: Vec<String> = common::room_amdp().options.iter().map(|o| o.id.clone()).collect();
    assert!(rows.iter().all(|r| ids.iter().any(|id| id == r[2])), "rows name the amdp's options");
    assert!(rows.iter().any(|r| r[3] == "reached"), "options' successes are listed");
    assert!(rows.iter().all(|r| ["reached", "timed_out", "lost_life", "episode_over", "budget"].contains(&r[3])));
    // eval reads the run back: the saved networks, the config and the abstract MDP.
    let (final_networks, best) = (hsg::train::Networks::Final, hsg::train::Networks::Best);
    let e = hsg::train::evaluate(&dir.path().join("run"), 5, 7, hsg::train::Exploration::Epsilon(0.01), final_networks)
        .unwrap();
    assert_eq!(e.episodes, 5);
    assert!((0.0..=1.0).contains(&e.success_rate) && e.mean_length > 0.0);
    assert!(e.subgoal_reached.values().all(|&f| (0.0..=1.0).contains(&f)));
    assert!(!e.subgoal_reached.is_empty(), "greedy options reach some subgoal");
    // How eval's option calls ended: every option with every kind of end, every episode at
    // least one call, some call reaching its subgoal, and no fall or budget in the room.
    let mut listed: Vec<&String> = e.option_ends.keys().collect();
    let mut expected: Vec<&String> = ids.iter().collect();
    listed.sort();
    expected.sort();
    assert_eq!(listed, expected);
    assert!(e.option_ends.values().all(|ends| ends.len() == 6), "{:?}", e.option_ends);
    let calls: usize = e.option_ends.values().flat_map(|ends| ends.values()).sum();
    assert!(calls >= e.episodes, "{calls} calls in {} episodes", e.episodes);
    assert!(e.option_ends.values().any(|ends| ends["reached"] > 0), "{:?}", e.option_ends);
    assert!(e.option_ends.values().all(|ends| ends["budget"] == 0 && ends["fell"] == 0), "{:?}", e.option_ends);
    let e = hsg::train::evaluate(&dir.path().join("run"), 3, 7, hsg::train::Exploration::AsTrained, best).unwrap();
    assert_eq!(e.episodes, 3);
    // The often-called options have a best network kept aside (options with under 100 calls
    // have none and play their final one).
    let kept = std::fs::read_dir(dir.path().join("run/options/best")).unwrap().count();
    assert!((1..=11).contains(&kept), "{kept}");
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
    let e = write(&format!("{base}[dqn]\ndemo_fraction = 1.5\n"));
    assert!(e.contains("bad.toml:dqn.demo_fraction"), "{e}");
    let e = write(&format!("{base}[dqn]\nn_step = 0\n"));
    assert!(e.contains("bad.toml:dqn.n_step") && e.contains("at least 1"), "{e}");
    let e = write(&format!("{base}[dqn]\ndemo_margin_weight = -1.0\n"));
    assert!(e.contains("bad.toml:dqn.demo_margin_weight"), "{e}");
    // Regression: a zero train_freq or target_update panicked mid-run (remainder by zero).
    for (table, key, value) in [
        ("dqn", "train_freq", "0"),
        ("dqn", "target_update", "0"),
        ("dqn", "batch_size", "0"),
        ("dqn", "hidden", "[]"),
        ("dqn", "learning_rate", "0.0"),
        ("dqn", "gamma", "1.5"),
        ("meta_params", "epsilon", "-0.1"),
        ("policy_reuse", "start", "2.0"),
    ] {
        let e = write(&format!("{base}[{table}]\n{key} = {value}\n"));
        assert!(e.contains(&format!("bad.toml:{table}.{key}")), "{e}");
    }
    let e = write(&format!("demos = \"no/such/folder\"\n{base}"));
    assert!(e.contains("bad.toml:demos") && e.contains("no/such/folder"), "{e}");
    let e = write(&format!("{base}[dqn]\nignore_features = [\"lives\", \"livez\"]\n"));
    assert!(e.contains("bad.toml:dqn.ignore_features") && e.contains("\"livez\""), "{e}");
}

/// Every shipped config reads and passes its checks, so that a typo in one fails here and not in a
/// user's run; the real game's, in a build without feature `ale`, as far as naming `make build-ale`.
/// The amdp.json a config names is a build output (make room-amdp): where it is not built, a room
/// amdp.json stands in for it, as the check asks only that the file exists.
#[test]
fn every_shipped_config_reads() {
    let dir = tempfile::tempdir().unwrap();
    let stand_in = room_amdp(dir.path());
    let mut paths: Vec<_> = std::fs::read_dir("configs").unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    assert!(paths.len() >= 20, "{} configs", paths.len());
    for path in paths {
        let table = TrainConfig::layered(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let env = table.get("env").and_then(|v| v.as_str()).unwrap_or_default();
        let needs_ale = Simulator::named(env) == Some(Simulator::Ale);
        let amdp_built = table.get("amdp").and_then(|v| v.as_str()).is_none_or(|a| Path::new(a).is_file());
        let overrides = if amdp_built { vec![] } else { vec![format!("amdp={:?}", stand_in.display().to_string())] };
        match TrainConfig::read_with_overrides(&path, &overrides) {
            Ok(config) => assert_eq!(config.simulator() == Simulator::Ale, needs_ale, "{}", path.display()),
            Err(e) if needs_ale && !cfg!(feature = "ale") => {
                assert!(e.to_string().contains("make build-ale"), "{}: {e}", path.display())
            }
            Err(e) => panic!("{}: {e}", path.display()),
        }
    }
}

/// Asks the run to stop once it has taken `at` steps.
struct StopAt {
    at: u64,
    seen: std::cell::Cell<u64>,
}
impl TrainProgress for StopAt {
    fn episode(&self, r: &EpisodeRecord) {
        self.seen.set(r.step);
    }
    fn stop_requested(&self) -> bool {
        self.seen.get() >= self.at
    }
}

fn tensors(path: &Path) -> hsg::agent::tensors::TensorFile {
    hsg::agent::tensors::TensorFile::read(path).unwrap()
}

#[test]
fn a_stopped_and_resumed_run_gives_the_same_metrics_and_weights_as_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = room_amdp(dir.path());
    for (meta, weights) in [("policy_reuse", "x+y_0"), ("flat", "flat"), ("hdqn", "meta")] {
        let config_for = |name: &str| {
            // h-DQN learns without demos; its pretraining ends before the stop.
            let extra = match meta {
                "hdqn" => "[hdqn]\npretrain_steps = 6000\n[hdqn.meta]\nbuffer_size = 500\n",
                _ => "demos = \"demos/room\"\n[policy_reuse]\ndecay_steps = 40000\n",
            };
            let text = format!(
                "env = \"room\"\namdp = {amdp:?}\nmeta = \"{meta}\"\nsteps = 24_000\nseed = 3\nrun_dir = {:?}\n\
                 option_timeout = 100\ncheckpoint_every = 0\neval_every = 5000\neval_episodes = 2\n{extra}\
                 [dqn]\nlearning_starts = 500\ntarget_update = 1000\nepsilon_steps = 4000\nbuffer_size = 3000\n\
                 demo_fraction = 0.25\nbound_targets = true\ndemo_margin_weight = 1.0\nn_step = 5\n",
                dir.path().join(name)
            );
            let path = dir.path().join(format!("{name}.toml"));
            std::fs::write(&path, text).unwrap();
            TrainConfig::read(&path).unwrap()
        };
        let whole = config_for(&format!("{meta}-whole"));
        let straight = train(&whole, false, &Quiet).unwrap();
        assert!(!straight.stopped);
        let parts = config_for(&format!("{meta}-parts"));
        let first = train(&parts, false, &StopAt { at: 9_000, seen: Default::default() }).unwrap();
        assert!(first.stopped && first.records.len() < straight.records.len());
        assert!(checkpoint_dir(&parts.run_dir).join("state.json").exists());
        // As if killed after the checkpoint: a later event, then a record cut short.
        let stopped_at = first.records.last().unwrap().step;
        let mut w = EventWriter::resume(&parts.run_dir, u64::MAX).unwrap();
        w.scalars(stopped_at + 7, &[("episode/return".into(), -1.0)]).unwrap();
        w.flush().unwrap();
        drop(w);
        let event_file = parts.run_dir.join(EVENT_FILE);
        let mut bytes = std::fs::read(&event_file).unwrap();
        bytes.extend_from_slice(&[9, 0, 0, 0, 0, 0]);
        std::fs::write(&event_file, bytes).unwrap();
        // The replay buffer (3,000) has wrapped by then, and Adam has taken steps.
        let rest = resume(&parts.run_dir, &Quiet).unwrap();
        assert!(!rest.stopped);
        assert_eq!(rest.records, straight.records, "{meta}: the resumed run's episodes differ");
        let read = |run: &Path| std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        assert_eq!(read(&parts.run_dir), read(&whole.run_dir));
        // The evaluations while training: the same, none twice.
        let evals = |run: &Path| std::fs::read_to_string(run.join("evals.csv")).unwrap();
        assert_eq!(evals(&parts.run_dir), evals(&whole.run_dir), "{meta}: the evaluations differ");
        let marks = whole.budget().div_ceil(5000) as usize; // past each 5,000 and the end
        assert_eq!(evals(&whole.run_dir).lines().count(), 1 + marks, "{meta}: one evaluation per mark");
        // TensorBoard's curves: the resumed run's file holds the uninterrupted run's events, none
        // twice (losses aside: a restored learner has none until it learns again).
        let events = |run: &Path| {
            let mut events = read_events(&run.join(EVENT_FILE)).unwrap();
            events.iter_mut().for_each(|e| e.values.retain(|(tag, _)| !tag.ends_with("/loss")));
            events
        };
        let (resumed_events, straight_events) = (events(&parts.run_dir), events(&whole.run_dir));
        assert_eq!(resumed_events, straight_events, "{meta}: the resumed run's TensorBoard events differ");
        let returns: Vec<(i64, f32)> = straight_events
            .iter()
            .filter_map(|e| e.values.iter().find(|(t, _)| t == "episode/return").map(|v| (e.step, v.1)))
            .collect();
        let expected: Vec<(i64, f32)> = straight.records.iter().map(|r| (r.step as i64, r.ret as f32)).collect();
        assert_eq!(returns, expected, "{meta}: one episode/return per metrics.csv row");
        let tag = match meta {
            "flat" => "flat/epsilon",
            "hdqn" => "option/x+y_0/reach_rate",
            _ => "option/x+y_0/epsilon",
        };
        assert!(straight_events.iter().any(|e| e.values.iter().any(|(t, _)| t == tag)), "{meta}: no {tag}");
        if meta == "hdqn" {
            let w = |run: &Path| tensors(&run.join("options/x+y_0.safetensors"));
            assert_eq!(w(&parts.run_dir), w(&whole.run_dir), "h-DQN's shared controller differs");
        }
        if meta != "flat" {
            let calls = |run: &Path| std::fs::read_to_string(run.join("options.csv")).unwrap();
            assert_eq!(calls(&parts.run_dir), calls(&whole.run_dir));
            // The best networks kept aside: the same options, the same weights.
            let best = |run: &Path| {
                let mut files: Vec<_> = std::fs::read_dir(run.join("options/best"))
                    .map(|d| d.map(|e| e.unwrap().path()).collect())
                    .unwrap_or_default();
                files.sort();
                files.iter().map(|f| (f.file_name().unwrap().to_owned(), tensors(f))).collect::<Vec<_>>()
            };
            let (resumed, straight_best) = (best(&parts.run_dir), best(&whole.run_dir));
            let called_enough = meta != "hdqn"; // h-DQN's calls spread over every subgoal
            assert!(!straight_best.is_empty() || !called_enough, "some option was called 100 times (so this can fail)");
            assert_eq!(resumed, straight_best, "{meta}: the best networks differ");
        }
        let w = |run: &Path| tensors(&run.join("options").join(format!("{weights}.safetensors")));
        assert_eq!(w(&parts.run_dir), w(&whole.run_dir), "{meta}: the networks differ");
        // The snapshot of the best evaluation: the same moment, the same bytes.
        let snapshot = |run: &Path| {
            let dir = hsg::train::best_eval_dir(run);
            let options = tensors(&dir.join("options").join(format!("{weights}.safetensors")));
            let meta = std::fs::read(dir.join("meta.json")).ok();
            (std::fs::read_to_string(dir.join("evaluation.json")).unwrap(), options, meta)
        };
        assert!(snapshot(&whole.run_dir) == snapshot(&parts.run_dir), "{meta}: the best-eval snapshots differ");
        assert!(!parts.run_dir.join("best-eval.tmp").exists());
        assert!(!checkpoint_dir(&parts.run_dir).exists(), "a finished run keeps no checkpoint");
        let e = resume(&parts.run_dir, &Quiet).unwrap_err().to_string();
        assert!(e.contains("the run has finished"), "{e}");
    }
}

#[test]
fn a_lost_life_is_seen_waited_out_and_the_abstract_state_follows_the_respawn() {
    use hsg::env::room::actions::RIGHT;
    use hsg::env::room::{Room, RoomConfig};
    use hsg::env::{Action, Env};
    use hsg::train::life::LifeWatch;
    let amdp = common::room_amdp();
    let mut room = Room::new(RoomConfig::default());
    room.reset(0);
    let life = LifeWatch::new(&room, room.observation());
    // Down the middle ladder counts as reaching its bottom's subgoal; then walk right off the
    // start platform instead (fatal): start over.
    let mut state = amdp.next_state(&amdp.start, room.observation());
    let start_state = state.clone();
    let mut died = false;
    for _ in 0..40 {
        let before = room.observation().to_vec();
        room.step(&Action::Discrete(RIGHT)).unwrap();
        state = amdp.next_state(&state, room.observation());
        if life.lost(&before, room.observation()) {
            died = true;
            break;
        }
    }
    assert!(died, "walking right off the start platform is fatal");
    let (waited, over) = life.wait_out(&mut room, |_, _, _| {}).unwrap();
    assert!(over.is_none() && (10..=14).contains(&waited), "the death animation took {waited} steps");
    assert_eq!(room.state().lives, 4);
    let respawned = life.respawned(&amdp, &state, room.observation());
    assert_eq!(respawned, start_state, "back at the start, with no key");
}

#[test]
fn runs_in_parallel_threads_start_from_the_same_weights_as_alone() {
    // Regression: libtorch's RNG is global, so a run initialising its networks while another
    // thread created its own got different weights (the resume test failed now and then).
    let dir = tempfile::tempdir().unwrap();
    let config_for = |name: &str| {
        let text = format!(
            "env = \"room\"\nmeta = \"flat\"\nsteps = 4_000\nseed = 5\nrun_dir = {:?}\n\
             [dqn]\nlearning_starts = 500\nbuffer_size = 2000\n",
            dir.path().join(name)
        );
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        TrainConfig::read(&path).unwrap()
    };
    let alone = train(&config_for("alone"), false, &Quiet).unwrap().records;
    let configs: Vec<TrainConfig> = (0..4).map(|i| config_for(&format!("thread{i}"))).collect();
    let parallel: Vec<Vec<EpisodeRecord>> = std::thread::scope(|s| {
        let handles: Vec<_> =
            configs.iter().map(|c| s.spawn(move || train(c, false, &Quiet).unwrap().records)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for records in parallel {
        assert_eq!(records, alone);
    }
}

/// Regression (session 21): with the doors' options targeting the doors, the demos' last step
/// (the door opening, no row after it in the CSV) is the only one that reaches them, and the
/// door options had no demo segment until that step was taken into the goal region.
#[test]
fn the_demonstrations_become_experiences_of_the_options_they_reach() {
    let amdp = common::room_amdp();
    let files = hsg::train::demos::demo_files(Path::new("c.toml"), Path::new("demos/room")).unwrap();
    let demos = hsg::demo::read_all(&files).unwrap();
    let room = hsg::env::room::Room::new(hsg::env::room::RoomConfig::default());
    let per_option = hsg::train::demos::option_experiences(&demos, &amdp, &room, Default::default()).unwrap();
    // Every option of the demos' sequences gets segments that end on its subgoal, with the bonus.
    for (o, option) in amdp.options.iter().enumerate() {
        let used = amdp.demo_options.iter().flatten().filter(|id| **id == option.id).count();
        let ends: Vec<_> = per_option[o].iter().filter(|e| e.done).collect();
        // Not one per pass in the sequences: TSC gives a pass to the nearest subgoal, while a
        // segment ends each time the threshold is crossed (the skull jump's arc passes x+y/2 5
        // times in 20 within it; the key jump leaves and re-enters x+y/4).
        assert!(used == 0 || !ends.is_empty(), "{}: no segment ends on it", option.id);
        for e in ends {
            assert!(option.reached(&amdp, &e.next_observation) && !option.reached(&amdp, &e.observation));
            assert!(e.reward >= option.reward.bonus - option.reward.scale * 10.0, "{}: {}", option.id, e.reward);
        }
        // Each step's reward is the option's own intrinsic reward.
        for e in &per_option[o] {
            assert_eq!(e.reward, option.intrinsic_reward(&amdp, &e.observation, &e.next_observation));
        }
    }
    // A folder without demonstrations names the config's key.
    let empty = tempfile::tempdir().unwrap();
    let e = hsg::train::demos::demo_files(Path::new("c.toml"), empty.path()).unwrap_err().to_string();
    assert!(e.contains("c.toml:demos") && e.contains("no .csv files"), "{e}");
}

/// A short flat run's config in `dir`, training into `dir/NAME`.
fn flat_config(dir: &Path, name: &str, extra: &str) -> TrainConfig {
    let text = format!(
        "env = \"room\"\nmeta = \"flat\"\nsteps = 3_000\nseed = 2\nrun_dir = {:?}\ncheckpoint_every = 0\n{extra}\
         [dqn]\nlearning_starts = 500\nbuffer_size = 2000\n",
        dir.join(name)
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    TrainConfig::read(&path).unwrap()
}

#[test]
fn a_run_dir_holding_a_run_is_refused_unless_forced() {
    // Regression: training into an old run's folder kept its options/best/*, which eval --best
    // then loaded as the new run's.
    let dir = tempfile::tempdir().unwrap();
    let config = flat_config(dir.path(), "run", "");
    train(&config, false, &Quiet).unwrap();
    let stale = config.run_dir.join("options/best/stale.safetensors");
    std::fs::create_dir_all(stale.parent().unwrap()).unwrap();
    std::fs::write(&stale, b"old").unwrap();
    let e = train(&config, false, &Quiet).unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("already holds a run") && e.to_string().contains("--force"),
        "{e}"
    );
    // A job's own files (a log beside the run) are no run: left alone, also by --force.
    std::fs::write(config.run_dir.join("log.txt"), b"job log").unwrap();
    train(&config, true, &Quiet).unwrap();
    assert!(!stale.exists(), "--force removed the old run's files");
    assert!(config.run_dir.join("metrics.csv").exists() && config.run_dir.join("log.txt").exists());
    // A folder with no run in it is fine.
    let fresh = flat_config(dir.path(), "fresh", "");
    std::fs::create_dir_all(&fresh.run_dir).unwrap();
    std::fs::write(fresh.run_dir.join("log.txt"), b"").unwrap();
    train(&fresh, false, &Quiet).unwrap();
}

#[test]
fn resume_reads_and_writes_the_run_it_is_given_and_refuses_an_edited_config() {
    let dir = tempfile::tempdir().unwrap();
    let config = flat_config(dir.path(), "run", "");
    let first = train(&config, false, &StopAt { at: 1_000, seen: Default::default() }).unwrap();
    assert!(first.stopped);
    // Moved after it stopped: --resume MOVED continues there, not in the config's run_dir.
    let moved = dir.path().join("moved");
    std::fs::rename(&config.run_dir, &moved).unwrap();
    let edited = |from: &str, to: &str| {
        let text = std::fs::read_to_string(moved.join("config.toml")).unwrap();
        assert!(text.contains(from), "{text}");
        std::fs::write(moved.join("config.toml"), text.replace(from, to)).unwrap();
    };
    // Regression: an edited hidden or ignore_features panicked inside the network code.
    edited("hidden = [64, 64]", "hidden = [32]");
    let e = resume(&moved, &Quiet).unwrap_err().to_string();
    assert!(e.contains("config.toml:dqn.hidden") && e.contains("changed since the checkpoint"), "{e}");
    edited("hidden = [32]", "hidden = [64, 64]");
    edited("ignore_features = []", "ignore_features = [\"lives\"]");
    let e = resume(&moved, &Quiet).unwrap_err().to_string();
    assert!(e.contains("config.toml:dqn.ignore_features"), "{e}");
    edited("ignore_features = [\"lives\"]", "ignore_features = []");
    let rest = resume(&moved, &Quiet).unwrap();
    assert!(!rest.stopped);
    assert!(moved.join("metrics.csv").exists() && moved.join("options/flat.safetensors").exists());
    assert!(!config.run_dir.exists(), "nothing written to the config's old run_dir");
    // The whole run equals an uninterrupted one.
    let whole = flat_config(dir.path(), "whole", "");
    let straight = train(&whole, false, &Quiet).unwrap();
    assert_eq!(rest.records, straight.records);
}

#[test]
fn demonstrations_with_actions_outside_the_action_set_name_file_and_line() {
    // Regression: with the margin loss on, an action past the network's outputs panicked.
    let dir = tempfile::tempdir().unwrap();
    let amdp = room_amdp(dir.path());
    let config = |actions: &str| {
        let text = format!(
            "env = \"room\"\namdp = {amdp:?}\nmeta = \"fixed\"\nsteps = 2_000\nseed = 0\nrun_dir = {:?}\n\
             demos = \"demos/room\"\n[room]\nactions = \"{actions}\"\n[dqn]\ndemo_fraction = 0.25\ndemo_margin_weight = 1.0\n",
            dir.path().join(actions)
        );
        let path = dir.path().join(format!("{actions}.toml"));
        std::fs::write(&path, text).unwrap();
        TrainConfig::read(&path).unwrap()
    };
    // The shipped demos record Atari numbers, all of them in the minimal set too (RIGHTFIRE is
    // 11 there, index 6 of "minimal": it used to index past the 8-action network's outputs).
    for actions in ["full", "minimal"] {
        let run = train(&config(actions), false, &Quiet);
        assert!(run.is_ok(), "{actions}: {:?}", run.err());
    }
    let demos = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("demos/room/demo_00.csv").unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "action").unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut cells: Vec<String> = lines[5].split(',').map(str::to_owned).collect();
    cells[col] = "6".into(); // UPRIGHT: not in the minimal set
    lines[5] = cells.join(",");
    std::fs::write(demos.path().join("demo_00.csv"), lines.join("\n") + "\n").unwrap();
    let mut minimal = config("minimal");
    minimal.run_dir = dir.path().join("minimal-bad");
    minimal.demos = Some(demos.path().to_path_buf());
    let e = train(&minimal, false, &Quiet).unwrap_err().to_string();
    assert!(
        e.contains("demo_00.csv:line 6, column \"action\"") && e.contains("UPRIGHT") && e.contains("minimal"),
        "{e}"
    );
}

#[test]
fn eval_does_not_need_the_demos_folder_training_read() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("demos");
    std::fs::create_dir_all(&demos).unwrap();
    std::fs::copy("demos/room/demo_00.csv", demos.join("demo_00.csv")).unwrap();
    let config = flat_config(dir.path(), "run", &format!("demos = {demos:?}\n"));
    train(&config, false, &Quiet).unwrap();
    std::fs::remove_dir_all(&demos).unwrap();
    let e = hsg::train::evaluate(
        &config.run_dir,
        2,
        0,
        hsg::train::Exploration::Epsilon(0.05),
        hsg::train::Networks::Final,
    );
    assert!(e.is_ok(), "{:?}", e.err());
}

/// The libtorch backend trains through the same loop (its passes are checked against the
/// plain ones in src/agent/torch_mlp.rs) and writes weights the plain backend loads.
#[cfg(feature = "torch")]
#[test]
fn the_torch_backend_trains_and_its_weights_load_in_plain_rust() {
    let dir = tempfile::tempdir().unwrap();
    let torch = flat_config(dir.path(), "torch", "").clone();
    let mut torch = torch;
    torch.dqn.backend = hsg::agent::backend::Backend::Torch;
    train(&torch, false, &Quiet).unwrap();
    let e =
        hsg::train::evaluate(&torch.run_dir, 2, 0, hsg::train::Exploration::Epsilon(0.05), hsg::train::Networks::Final);
    assert!(e.is_ok(), "{:?}", e.err());
}

/// Flat DQfD: every demo step becomes an experience of the flat learner, with the reward clipped
/// to its sign; a demo's last step (the door, +300 -> 1) is terminal.
#[test]
fn the_demonstrations_become_experiences_of_the_flat_learner() {
    let files = hsg::train::demos::demo_files(Path::new("c.toml"), Path::new("demos/room")).unwrap();
    let demos = hsg::demo::read_all(&files).unwrap();
    let room = hsg::env::room::Room::new(hsg::env::room::RoomConfig::default());
    let experiences =
        hsg::train::demos::flat_experiences(&demos, &room, hsg::env::Simulator::Room, Default::default()).unwrap();
    assert_eq!(experiences.len(), demos.iter().map(|d| d.len()).sum::<usize>());
    assert!(experiences.iter().all(|e| [-1.0, 0.0, 1.0].contains(&e.reward)));
    let ends: Vec<&hsg::agent::replay::Experience> = experiences.iter().filter(|e| e.done).collect();
    assert_eq!(ends.len(), demos.len(), "one terminal step per demo: its last (no lives lost)");
    assert!(ends.iter().all(|e| e.reward == 1.0), "each demo ends at a door");
    // Keys and doors: two rewarded steps per demo.
    assert_eq!(experiences.iter().filter(|e| e.reward > 0.0).count(), 2 * demos.len());
    // Consecutive steps chain: each next observation is the following step's observation.
    assert_eq!(experiences[0].next_observation, experiences[1].observation);
}

#[test]
fn rewards_are_clipped_to_their_sign_and_zero_stays_zero() {
    // Regression: f64::signum(0.0) is 1.0, and the flat DQN was paid +1 on every step.
    assert_eq!(hsg::train::clip_reward(0.0), 0.0);
    assert_eq!(hsg::train::clip_reward(300.0), 1.0);
    assert_eq!(hsg::train::clip_reward(-10.0), -1.0);
}

/// The room's DQN options on three simulators in lock step: the same seed and `num_envs` give
/// the same run, and the learners take the steps of every simulator.
#[test]
fn dqn_options_on_three_simulators_give_the_same_run_twice() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = room_amdp(dir.path());
    let run = |name: &str| {
        let text = format!(
            "env = \"room\"\namdp = {amdp:?}\nmeta = \"q_learning\"\nsteps = 6_000\nseed = 4\nrun_dir = {:?}\n\
             option_timeout = 200\ncheckpoint_every = 2_000\nnum_envs = 3\n[dqn]\nlearning_starts = 300\n",
            dir.path().join(name)
        );
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let records = train(&TrainConfig::read(&path).unwrap(), false, &Quiet).unwrap().records;
        let read = |f: &str| std::fs::read(dir.path().join(name).join(f)).unwrap();
        (records, read("metrics.csv"), read("options.csv"), read("options/x+y_0.safetensors"))
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a, b);
    let steps: u64 = a.0.iter().map(|r| r.length).sum();
    assert!((6_000..6_003).contains(&steps), "all simulators' steps count toward the budget: {steps}");
    let steps_json = std::fs::read_to_string(dir.path().join("a/options/steps.json")).unwrap();
    assert!(steps_json.contains("x+y_0"), "{steps_json}");
}

/// A 6,000-step room run with meta-controller `meta` and episodes of `max_steps`, in dir/run;
/// `meta_params` is the body of its `[meta_params]` table.
fn short_room_run(dir: &Path, meta: &str, max_steps: usize, meta_params: &str) -> std::path::PathBuf {
    let amdp = room_amdp(dir);
    let text = format!(
        "env = \"room\"\namdp = {amdp:?}\nmeta = {meta:?}\nsteps = 6_000\nseed = 4\nrun_dir = {:?}\n\
         option_timeout = 200\ncheckpoint_every = 0\n[dqn]\nlearning_starts = 300\n[room]\nmax_steps = {max_steps}\n\
         [meta_params]\n{meta_params}\n",
        dir.join("run")
    );
    let path = dir.join(format!("{meta}.toml"));
    std::fs::write(&path, text).unwrap();
    train(&TrainConfig::read(&path).unwrap(), false, &Quiet).unwrap();
    dir.join("run")
}

/// `eval_every`: evaluations while training read the networks and change nothing the run
/// learns (the same files as a run without them, with one simulator); the last is what
/// `hsg eval` reports of the finished run on the same episodes (the validation seed, epsilon
/// and episodes), and the best one's snapshot (best-eval/, `hsg eval --best-eval`) plays
/// those episodes as that evaluation did.
#[test]
fn evaluations_while_training_change_no_byte_of_the_run_and_the_best_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let amdp = room_amdp(dir.path());
    for meta in ["q_learning", "fixed"] {
        let run = |name: &str, extra: &str| {
            let text = format!(
                "env = \"room\"\namdp = {amdp:?}\nmeta = {meta:?}\nsteps = 12_000\nseed = 5\nrun_dir = {:?}\n\
                 option_timeout = 200\ncheckpoint_every = 0\ndemos = \"demos/room\"\n{extra}\
                 [dqn]\nlearning_starts = 300\n[meta_params]\ninitial_value = 400\n",
                dir.path().join(name)
            );
            let path = dir.path().join(format!("{name}.toml"));
            std::fs::write(&path, text).unwrap();
            train(&TrainConfig::read(&path).unwrap(), false, &Quiet).unwrap();
            dir.path().join(name)
        };
        let (plain, evaluated) = (
            run(&format!("{meta}-plain"), ""),
            run(&format!("{meta}-evals"), "eval_every = 5000\neval_episodes = 3\n"),
        );
        for file in
            ["metrics.csv", "options.csv", "meta.json", "options/x+y_0.safetensors", "options/has_key_0.safetensors"]
        {
            let read = |run: &Path| std::fs::read(run.join(file)).ok();
            assert_eq!(read(&plain), read(&evaluated), "{meta}: {file} differs");
        }
        assert!(!plain.join("evals.csv").exists());
        let evals = hsg::train::read_evals(&evaluated.join("evals.csv")).unwrap();
        let steps: Vec<u64> = evals.iter().map(|e| e.step).collect();
        assert_eq!(steps.len(), 3, "{meta}: past 5,000, past 10,000 and the end: {steps:?}");
        // The last at the run's end: the budget, or past it by the death animation of a life lost
        // just before it (the animation's steps count, and are not cut short).
        let end = 12_000..=12_000 + u64::from(hsg::env::room::DEATH_STEPS);
        assert!(steps[0] >= 5000 && steps[0] < 10_000 && steps[1] >= 10_000 && end.contains(&steps[2]), "{steps:?}");
        assert!(evals.iter().all(|e| e.episodes == 3 && e.mean_length > 0.0));
        let play = |networks| {
            let exploration = hsg::train::Exploration::Epsilon(hsg::train::EVAL_EPSILON);
            hsg::train::evaluate(&evaluated, 3, hsg::train::VALIDATION_SEED, exploration, networks).unwrap()
        };
        let summary = |e: &hsg::train::Evaluation| (e.mean_return, e.success_rate, e.mean_length);
        let last = evals.last().unwrap();
        let e = play(hsg::train::Networks::Final);
        assert_eq!((last.mean_return, last.success_rate, last.mean_length), summary(&e), "{meta}: the last evaluation");
        // The snapshot: the latest of the highest mean returns, and those networks and that table.
        let top = evals.iter().map(|e| e.mean_return).fold(f64::MIN, f64::max);
        let chosen = evals.iter().rev().find(|e| e.mean_return == top).unwrap();
        let kept: hsg::train::EvalPoint =
            serde_json::from_str(&std::fs::read_to_string(evaluated.join("best-eval/evaluation.json")).unwrap())
                .unwrap();
        assert_eq!((kept.step, kept.mean_return), (chosen.step, chosen.mean_return), "{meta}: not the best evaluation");
        let snapshot = play(hsg::train::Networks::BestEval);
        assert_eq!(
            (chosen.mean_return, chosen.success_rate, chosen.mean_length),
            summary(&snapshot),
            "{meta}: the snapshot plays otherwise than its evaluation did"
        );
        // The snapshot's learners have no step counts of their own to explore by.
        let e = hsg::train::evaluate(
            &evaluated,
            1,
            hsg::train::EVAL_SEED,
            hsg::train::Exploration::AsTrained,
            hsg::train::Networks::BestEval,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--as-trained") && e.contains("best-eval"), "{e}");
        // Without evaluations there is no snapshot, and eval says so.
        let e = hsg::train::evaluate(
            &plain,
            1,
            hsg::train::EVAL_SEED,
            hsg::train::Exploration::Epsilon(0.05),
            hsg::train::Networks::BestEval,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("best-eval") && e.contains("eval_every"), "{e}");
    }
    // Asked for with no episodes: refused, naming the key.
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        format!(
            "env = \"room\"\namdp = {amdp:?}\nmeta = \"fixed\"\nsteps = 1000\nseed = 0\nrun_dir = \"r\"\n\
             eval_every = 1000\neval_episodes = 0\n"
        ),
    )
    .unwrap();
    let e = TrainConfig::read(&path).unwrap_err().to_string();
    assert!(e.contains("eval_episodes") && e.contains("bad.toml"), "{e}");
}

/// `meta_params.learn_only_at_subgoals`: the Q-table learns from the calls that start at the
/// episode's start or where the previous call reached its subgoal, and from every call without
/// it (meta.json counts the calls each value learned from; options.csv lists the calls).
#[test]
fn learn_only_at_subgoals_teaches_the_table_from_calls_that_start_at_a_subgoal() {
    let calls_taught = |only_at_subgoals: bool| {
        let dir = tempfile::tempdir().unwrap();
        let run =
            short_room_run(dir.path(), "q_learning", 1000, &format!("learn_only_at_subgoals = {only_at_subgoals}"));
        let table: Vec<hsg::agent::meta::QEntry> = hsg::io::read_json(&run.join("meta.json")).unwrap();
        let taught: u64 = table.iter().flat_map(|e| &e.updates).sum();
        let calls = hsg::train::read_option_calls(&run.join("options.csv")).unwrap();
        // A call starts at a subgoal when it is its episode's first or follows one that reached.
        let first = u64::from(!calls.is_empty());
        let after_reached = calls
            .windows(2)
            .filter(|w| w[0].episode != w[1].episode || w[0].end == hsg::train::OptionEnd::Reached)
            .count() as u64;
        (taught, calls.len() as u64, first + after_reached)
    };
    let (taught, all, at_subgoal) = calls_taught(false);
    assert_eq!(taught, all, "the paper's setting learns from every call");
    let (taught, all, at_subgoal_too) = calls_taught(true);
    assert_eq!(taught, at_subgoal_too);
    assert!(at_subgoal_too < all, "some calls start after a timeout or a lost life: {at_subgoal_too} of {all}");
    assert!(at_subgoal > 0 && at_subgoal_too > 0);
}

/// `hsg eval --meta-epsilon`: 0 is the greedy meta-controller eval has always played (the same
/// evaluation to the byte), and exploring picks other options from the same Q-table.
#[test]
fn eval_explores_a_learned_meta_controller_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let run = short_room_run(dir.path(), "q_learning", 1000, "");
    let (explore, networks) = (hsg::train::Exploration::Epsilon(0.05), hsg::train::Networks::Final);
    let eval = |meta_epsilon: f64| {
        let e = hsg::train::evaluate_into(&run, 5, 7, explore, meta_epsilon, networks, None).unwrap();
        hsg::io::to_json(&e)
    };
    let greedy = hsg::io::to_json(&hsg::train::evaluate(&run, 5, 7, explore, networks).unwrap());
    assert_eq!(eval(0.0), greedy);
    assert_ne!(eval(1.0), greedy, "uniformly random options play as the greedy ones do");
}

/// `hsg eval --trajectories`: each episode's file is what `hsg replay` writes for its actions
/// (the same bytes, with eval's seed plus the episode number), plus the option that acted.
#[test]
fn eval_trajectories_replay_to_the_same_bytes_and_name_the_acting_option() {
    let dir = tempfile::tempdir().unwrap();
    let (run, traces) = (short_room_run(dir.path(), "fixed", 400, ""), dir.path().join("traces"));
    let explore = hsg::train::Exploration::Epsilon(0.05);
    hsg::train::evaluate_into(&run, 2, 7, explore, 0.0, hsg::train::Networks::Final, Some(&traces)).unwrap();
    let options = common::room_amdp().options.len() as f64;
    for episode in 0..2u64 {
        let file = traces.join(format!("episode_{episode:03}.csv"));
        let demo = hsg::demo::read_demonstrations(&file).unwrap().remove(0);
        let option = demo.column_index("option").expect("an option column");
        assert_eq!(option, demo.columns().len() - 1);
        assert!((0..demo.len()).all(|t| (0.0..options).contains(&demo.row(t)[option])));
        let actions: Vec<hsg::env::Action> =
            hsg::env::discrete_actions(&demo).unwrap().into_iter().map(hsg::env::Action::Discrete).collect();
        let mut room = hsg::env::room::Room::new(hsg::env::room::RoomConfig { max_steps: 400, ..Default::default() });
        let source = hsg::demo::DemoSource { file: "replayed".into(), episode: None };
        let (replayed, unplayed) = hsg::env::replay(&mut room, &actions, 7 + episode, source).unwrap();
        assert_eq!(unplayed, 0);
        let written = dir.path().join("replayed.csv");
        replayed.write(&written, None).unwrap();
        let without_option: String = std::fs::read_to_string(&file)
            .unwrap()
            .lines()
            .map(|l| format!("{}\n", &l[..l.rfind(',').unwrap()]))
            .collect();
        assert_eq!(std::fs::read_to_string(&written).unwrap(), without_option, "episode {episode}");
    }
}

/// Layered configs: a config names a `base` (relative to its own folder) and sets only what
/// differs; the run records the merge; errors name the file that sets the bad key, at its line.
#[test]
fn a_config_on_a_base_sets_only_what_differs_and_errors_name_the_file_that_sets_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("variants");
    std::fs::create_dir_all(&sub).unwrap();
    let write = |path: &Path, text: &str| std::fs::write(path, text).unwrap();
    write(
        &dir.path().join("base.toml"),
        "env = \"room\"\nmeta = \"flat\"\nsteps = 10\nseed = 0\nrun_dir = \"r\"\n[dqn]\nlearning_rate = 5e-4\ngamma = 0.9\n",
    );
    write(&sub.join("mid.toml"), "base = \"../base.toml\"\nseed = 3\n[dqn]\ngamma = 0.95\n");
    write(&sub.join("top.toml"), "base = \"mid.toml\"\nsteps = 20\n");
    let config = TrainConfig::read(&sub.join("top.toml")).unwrap();
    assert_eq!((config.steps, config.seed), (20, 3), "each key from the nearest file");
    assert_eq!((config.dqn.learning_rate, config.dqn.gamma), (5e-4, 0.95), "tables merge key by key");
    // The same config written in one file reads the same.
    write(
        &dir.path().join("flat.toml"),
        "env = \"room\"\nmeta = \"flat\"\nsteps = 20\nseed = 3\nrun_dir = \"r\"\n[dqn]\nlearning_rate = 5e-4\ngamma = 0.95\n",
    );
    assert_eq!(TrainConfig::read(&dir.path().join("flat.toml")).unwrap(), config);
    let error = |text: &str| {
        write(&sub.join("bad.toml"), text);
        TrainConfig::read(&sub.join("bad.toml")).unwrap_err().to_string()
    };
    // A bad key in the file itself: its line; a bad value the base sets: the base's line.
    let e = error("base = \"mid.toml\"\n[dqn]\nlearning_rat = 1.0\n");
    assert!(e.contains("bad.toml:line 3, key learning_rat") && e.contains("unknown field"), "{e}");
    write(
        &dir.path().join("base.toml"),
        "env = \"room\"\nmeta = \"flat\"\nsteps = \"ten\"\nseed = 0\nrun_dir = \"r\"\n",
    );
    let e = error("base = \"mid.toml\"\n");
    assert!(e.contains("base.toml:line 3, key steps") && e.contains("invalid type"), "{e}");
    // A value check names the key in the config read (the merge's).
    write(&dir.path().join("base.toml"), "env = \"room\"\nmeta = \"flat\"\nsteps = 10\nseed = 0\nrun_dir = \"r\"\n");
    let e = error("base = \"mid.toml\"\n[dqn]\nn_step = 0\n");
    assert!(e.contains("bad.toml:dqn.n_step"), "{e}");
    // A missing base, a cycle, a base that is not a path.
    assert!(error("base = \"nope.toml\"\n").contains("bad.toml:base: no file"));
    assert!(error("base = \"bad.toml\"\n").contains("is a base of itself"));
    write(&sub.join("loop.toml"), "base = \"bad.toml\"\n");
    assert!(error("base = \"loop.toml\"\n").contains("is a base of itself"));
    assert!(error("base = 3\n").contains("bad.toml:base: expected a path"));
    // An unknown simulator names the key and the choices.
    let e = error("base = \"mid.toml\"\nenv = \"rooom\"\n");
    assert!(e.contains("bad.toml:env: unknown simulator \"rooom\"") && e.contains("\"antmaze\""), "{e}");
}

/// The greedy route eval reports (issue 30): from the start, the table's greedy option in each
/// abstract state and its value, then the state its subgoal leads to; with how that option's
/// calls from that state ended in training (options.csv's state column) and in eval.
#[test]
fn eval_reports_the_greedy_route_and_how_each_of_its_calls_ended_from_its_state() {
    let dir = tempfile::tempdir().unwrap();
    let run = short_room_run(dir.path(), "q_learning", 1000, "");
    let amdp = hsg::amdp::AbstractMdp::read(&dir.path().join("amdp.json")).unwrap();
    let explore = hsg::train::Exploration::Epsilon(0.05);
    let eval = hsg::train::evaluate(&run, 5, 7, explore, hsg::train::Networks::Final).unwrap();
    let route = &eval.route;
    assert!(!route.is_empty());
    assert_eq!(route[0].state, amdp.state_name(&amdp.start));
    let table: Vec<hsg::agent::meta::QEntry> = hsg::io::read_json(&run.join("meta.json")).unwrap();
    let calls = hsg::train::read_option_calls(&run.join("options.csv")).unwrap();
    let mut state = amdp.start.clone();
    for step in route {
        assert_eq!(step.state, amdp.state_name(&state));
        let allowed = amdp.allowed(&state);
        let o = amdp.options.iter().position(|o| o.id == step.option).unwrap();
        assert!(allowed.contains(&o), "{} may not start in {}", step.option, step.state);
        let values =
            table.iter().find(|e| e.state == state).map(|e| e.values.clone()).unwrap_or(vec![0.0; amdp.options.len()]);
        let best = allowed.iter().map(|&a| values[a]).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(step.value, Some(best), "the greedy value in {}", step.state);
        let from_here: Vec<_> = calls.iter().filter(|c| c.state == step.state && c.option == step.option).collect();
        assert_eq!(step.training.values().sum::<usize>(), from_here.len());
        let reached = from_here.iter().filter(|c| c.end == hsg::train::OptionEnd::Reached).count();
        assert_eq!(step.training["reached"], reached);
        state.0[amdp.options[o].factor] = Some(amdp.options[o].subgoal);
    }
    let eval_calls: usize = route.iter().map(|s| s.eval.values().sum::<usize>()).sum();
    let all_eval_calls: usize = eval.option_ends.values().flat_map(|e| e.values()).sum();
    assert!(eval_calls > 0 && eval_calls <= all_eval_calls, "{eval_calls} of {all_eval_calls}");
    assert!(hsg::train::route_text(route).contains(&format!("-> {}", route[0].option)));
    // hsg report draws it over the room, once eval.json holds it.
    let report = dir.path().join("report");
    assert!(!hsg::report::map::draw_route_map(&run, &report).unwrap(), "no eval.json yet");
    hsg::io::write_json(&run.join("eval.json"), &eval).unwrap();
    assert!(hsg::report::map::draw_route_map(&run, &report).unwrap());
    assert!(report.join("route-run.png").is_file());
}

/// Regression: the flat agent's eval trace named option 0 (its one call) where the docs say -1.
#[test]
fn a_flat_runs_eval_trajectories_name_no_option() {
    let dir = tempfile::tempdir().unwrap();
    let config = flat_config(dir.path(), "flat", "");
    train(&config, false, &Quiet).unwrap();
    let traces = dir.path().join("traces");
    let explore = hsg::train::Exploration::Epsilon(0.05);
    hsg::train::evaluate_into(&config.run_dir, 1, 7, explore, 0.0, hsg::train::Networks::Final, Some(&traces)).unwrap();
    let demo = hsg::demo::read_demonstrations(&traces.join("episode_000.csv")).unwrap().remove(0);
    let option = demo.column_index("option").expect("an option column");
    assert!(!demo.is_empty() && (0..demo.len()).all(|t| demo.row(t)[option] == -1.0));
}

/// A room run of `steps` in dir/name on the shipped abstract MDP (`amdp` overrides it), its
/// config's extra lines `extra` (top-level keys first, then tables).
fn init_run(dir: &Path, name: &str, meta: &str, steps: u64, extra: &str) -> Result<std::path::PathBuf, hsg::Error> {
    let amdp = room_amdp(dir);
    let text = format!(
        "env = \"room\"\namdp = {amdp:?}\nmeta = {meta:?}\nsteps = {steps}\nseed = 5\nrun_dir = {:?}\n\
         option_timeout = 200\ncheckpoint_every = 0\n{extra}\n[dqn]\nlearning_starts = 300\nepsilon_steps = 3000\n",
        dir.join(name)
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    train(&TrainConfig::read(&path)?, false, &Quiet)?;
    Ok(dir.join(name))
}

fn weights_files(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(run.join("options"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn a_run_started_from_a_finished_one_plays_its_networks_and_frozen_options_never_learn() {
    let dir = tempfile::tempdir().unwrap();
    let source = init_run(dir.path(), "source", "fixed", 6_000, "").unwrap();
    let from = format!("[init]\nfrom = {source:?}");
    let eval = |run: &Path| {
        hsg::train::evaluate(run, 5, 9, hsg::train::Exploration::Epsilon(0.05), hsg::train::Networks::Final).unwrap()
    };
    // Frozen: the options act for 6,000 steps and their files are the source's, byte for byte;
    // the Q-table learned (a meta.json with values).
    let frozen = init_run(dir.path(), "frozen", "q_learning", 6_000, &format!("{from}\noptions = \"frozen\"")).unwrap();
    assert_eq!(weights_files(&frozen), weights_files(&source), "frozen options changed");
    let table = std::fs::read_to_string(frozen.join("meta.json")).unwrap();
    assert!(table.contains("\"updates\"") && table.len() > 100, "the meta-controller learned: {table}");
    // Fine-tuned: they learn on (so the comparison above can fail).
    let tuned = init_run(dir.path(), "tuned", "q_learning", 6_000, &from).unwrap();
    assert_ne!(weights_files(&tuned), weights_files(&source), "fine-tuned options learn");
    // A loaded option explores from epsilon_end (0.1), not from 1 as the source's rarely called
    // options still did at 5,000 steps.
    let epsilons = |run: &Path| -> Vec<f32> {
        let events = read_events(&run.join(EVENT_FILE)).unwrap();
        let first = events.iter().find(|e| e.values.iter().any(|(t, _)| t.ends_with("/epsilon"))).unwrap();
        first.values.iter().filter(|(t, _)| t.ends_with("/epsilon")).map(|v| v.1).collect()
    };
    assert!(epsilons(&tuned).iter().all(|&e| (e - 0.1).abs() < 1e-6), "{:?}", epsilons(&tuned));
    assert!(epsilons(&source).iter().any(|&e| e > 0.5), "{:?}", epsilons(&source));
    // A frozen fixed run plays the source's networks: the same eval, call for call.
    let replayed = init_run(dir.path(), "replayed", "fixed", 1_000, &format!("{from}\noptions = \"frozen\"")).unwrap();
    let (a, b) = (eval(&source), eval(&replayed));
    assert!(a.option_ends.values().map(|ends| ends.values().sum::<usize>()).sum::<usize>() > 10, "calls to compare");
    assert_eq!((a.mean_return, a.mean_length, &a.option_ends), (b.mean_return, b.mean_length, &b.option_ends));
}

#[test]
fn a_run_whose_options_differ_is_refused_naming_the_difference() {
    let dir = tempfile::tempdir().unwrap();
    let source = init_run(dir.path(), "source", "fixed", 1_000, "").unwrap();
    // Another abstract MDP: the shipped one with one option's target moved.
    let mut amdp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(room_amdp(dir.path())).unwrap()).unwrap();
    amdp["options"][2]["target"][0] = serde_json::json!(70.0);
    let moved = dir.path().join("moved.json");
    std::fs::write(&moved, amdp.to_string()).unwrap();
    let text = format!(
        "env = \"room\"\namdp = {moved:?}\nmeta = \"fixed\"\nsteps = 1000\nseed = 5\nrun_dir = {:?}\n[init]\nfrom = {source:?}\n",
        dir.path().join("other")
    );
    std::fs::write(dir.path().join("other.toml"), text).unwrap();
    let e = train(&TrainConfig::read(&dir.path().join("other.toml")).unwrap(), false, &Quiet).unwrap_err();
    let message = e.to_string();
    assert!(e.is_bad_input() && message.contains("init.from") && message.contains("x+y/2 targets"), "{message}");
    // A flat run cannot start from a hierarchy's options.
    let e = init_run(dir.path(), "flat", "flat", 1_000, &format!("[init]\nfrom = {source:?}")).unwrap_err();
    assert!(e.to_string().contains("flat run's network"), "{e}");
    // Nor from a folder that is not a run.
    let e = init_run(dir.path(), "nowhere", "fixed", 1_000, "[init]\nfrom = \"no-such-run\"").unwrap_err();
    assert!(e.to_string().contains("no-such-run is not a run of hsg train"), "{e}");
    // init's other keys need `from`.
    let e = init_run(dir.path(), "alone", "fixed", 1_000, "[init]\noptions = \"frozen\"").unwrap_err();
    assert!(e.to_string().contains("init.from"), "{e}");
}

/// `hsg eval RUN --env` another simulator: a network that sees a feature the target lacks is
/// refused before anything plays, naming the feature and the training setting that avoids it.
#[test]
fn a_room_run_whose_networks_see_the_door_flags_is_refused_in_the_real_game() {
    let dir = tempfile::tempdir().unwrap();
    let run = init_run(dir.path(), "room", "fixed", 500, "").unwrap();
    let e = hsg::train::EvalRequest { env: Some(Simulator::Ale), ..request(&run) }.evaluate().unwrap_err();
    let message = e.to_string();
    assert!(
        e.is_bad_input() && message.contains("\"left_door_open\"") && message.contains("ignore_features"),
        "{message}"
    );
    let e = hsg::train::EvalRequest { env: Some(Simulator::AntMaze), ..request(&run) }.evaluate().unwrap_err();
    assert!(e.to_string().contains("cannot play antmaze"), "{e}");
}

fn request(run: &Path) -> hsg::train::EvalRequest<'_> {
    hsg::train::EvalRequest {
        run_dir: run,
        episodes: 1,
        seed: 0,
        exploration: hsg::train::Exploration::Epsilon(0.05),
        meta_epsilon: 0.0,
        networks: hsg::train::Networks::Final,
        trajectories: None,
        env: None,
    }
}

/// DQfD as configs/room-dqfd.toml runs it (its losses, pre-training and epsilon 0.01), shortened:
/// 50k pre-training steps instead of 750k, then 20k steps of its own, the room ending at the key.
/// It takes the key (+100) in 4 of seeds 0-4 (0, 1, 3 and 4: 13, 4, 32 and 1 episodes), which a
/// random policy never does in 100 episodes (tests/room.rs) and flat DQN without demos did not in
/// 2M steps (docs/results.md); without the pre-training the same 20k steps take it in none.
/// (Seeds 0 and 1 both took it before session 29's room rules too; the count is over five seeds
/// since a rule change can move one seed either way.)
#[test]
fn dqfd_as_shipped_takes_the_key_after_its_pre_training() {
    let dir = tempfile::tempdir().unwrap();
    let best = |pretrain: u64, seed: u64| {
        let overrides = [
            "steps=20000".to_owned(),
            format!("seed={seed}"),
            format!("run_dir={:?}", dir.path().join(format!("p{pretrain}-s{seed}")).display().to_string()),
            "checkpoint_every=0".to_owned(),
            "eval_every=0".to_owned(),
            "tensorboard=false".to_owned(),
            "room.task=\"key_only\"".to_owned(),
            format!("dqn.demo_pretrain_steps={pretrain}"),
        ];
        let config = TrainConfig::read_with_overrides(Path::new("configs/room-dqfd.toml"), &overrides).unwrap();
        let records = train(&config, false, &Quiet).unwrap().records;
        records.iter().map(|r| r.ret).fold(0.0, f64::max)
    };
    let seeds_with_the_key = |pretrain: u64| (0..5).filter(|&seed| best(pretrain, seed) >= 100.0).count();
    assert!(seeds_with_the_key(50_000) >= 3, "pre-trained: the key in fewer than 3 of 5 seeds");
    assert_eq!(seeds_with_the_key(0), 0, "not pre-trained: the key in some seed");
}
