//! The abstract MDP: building it from the shipped room demos, its state and option semantics
//! with exact values, and validation of amdp.json.

mod common;

use common::room_amdp;
use hsg::amdp::{AbstractMdp, AbstractState};

#[test]
fn the_room_demos_give_one_option_per_subgoal_and_the_demos_option_sequences() {
    let amdp = room_amdp();
    assert_eq!(amdp.binding.env, hsg::env::Simulator::Room);
    assert_eq!(amdp.binding.observation_index, vec![vec![0, 1], vec![2]]);
    let n_subgoals: usize = amdp.factors.iter().map(|f| f.subgoals.len()).sum();
    assert_eq!(amdp.options.len(), n_subgoals);
    assert_eq!(amdp.n_states(), amdp.factors.iter().map(|f| f.subgoals.len() + 1).product::<usize>());
    // The key flag's option: reached at 1, not at the start's 0.
    let key = amdp.option("has_key/0").unwrap();
    assert_eq!(key.threshold, 0.5);
    assert_eq!(amdp.start.0[1], None);
    // Every demo takes the key, and does so after reaching the position subgoal by the key.
    for seq in &amdp.demo_options {
        let k = seq.iter().position(|id| id == "has_key/0").expect("every demo takes the key");
        let before = amdp.option(&seq[k - 1]).unwrap();
        assert!(before.target[0] < 30.0 && before.target[1] > 185.0, "{seq:?}");
    }
    // The start platform's subgoal (top of the middle ladder) holds at the start.
    let start_option = amdp.options.iter().find(|o| o.factor == 0 && Some(o.subgoal) == amdp.start.0[0]);
    assert!(start_option.is_some_and(|o| (o.target[0] - 77.0).abs() < 6.0 && (o.target[1] - 235.0).abs() < 6.0));
}

#[test]
fn each_door_the_demos_open_is_a_goal_subgoal_and_every_demo_ends_at_one() {
    // Regression: without the demos' final states as subgoals no option led to a door, and the
    // agent could only open one by chance after its last option.
    let amdp = room_amdp();
    let doors = hsg::env::room::door_regions();
    let mut goal_ids = Vec::new();
    for (door, side) in doors.iter().zip(["left", "right"]) {
        let goal = amdp
            .options
            .iter()
            .find(|o| o.factor == 0 && o.target == door.center)
            .unwrap_or_else(|| panic!("no subgoal at the {side} door: {:?}", amdp.options));
        assert_eq!(goal.threshold, door.radius);
        goal_ids.push(goal.id.clone());
    }
    for seq in &amdp.demo_options {
        assert!(goal_ids.contains(seq.last().unwrap()), "{seq:?} does not end at a door");
    }
}

/// Regression: the room demos' last row is the step before the door opens (x 125 walking right,
/// the door touched from 129), so TSC's last subgoals lay 5 units short of the doors and their
/// options ended there, with the key, the door unopened: the Q-learning meta-controller's last
/// step was whichever option walked into the door by accident (shipped demos, seed 1: x+y/3, dying
/// in 299 of its 383 eval calls). Build makes each door's option target the door itself: replaying
/// each demo, its last option is reached on the step that opens the door and not before; TSC's
/// centre (`goal_snap: false`) was reached steps earlier.
#[test]
fn the_room_demos_last_options_are_reached_when_the_door_opens_and_not_before() {
    use hsg::env::room::{Room, RoomConfig};
    let mut room = Room::new(RoomConfig::default());
    common::last_options_reached_when_the_door_opens(
        &mut room,
        hsg::env::Simulator::Room,
        "demos/room",
        &common::room_subgoals(),
    );
}

/// A hand-made abstract MDP: position subgoals at (0, 0) and (10, 0), a flag subgoal at 1.
fn small() -> AbstractMdp {
    serde_json::from_str(
        r#"{"version": 1,
            "binding": {"env": "room", "observation_index": [[0, 1], [2]]},
            "factors": [{"name": "p", "features": ["x", "y"], "subgoals": ["p/0", "p/1"]},
                        {"name": "k", "features": ["has_key"], "subgoals": ["k/0"]}],
            "start": [null, null],
            "options": [
              {"id": "p/0", "factor": 0, "subgoal": 0, "target": [0.0, 0.0], "threshold": 2.0, "reward": {"scale": 0.5, "bonus": 10.0}},
              {"id": "p/1", "factor": 0, "subgoal": 1, "target": [10.0, 0.0], "threshold": 2.0, "reward": {"scale": 0.5, "bonus": 10.0}},
              {"id": "k/0", "factor": 1, "subgoal": 0, "target": [1.0], "threshold": 0.5, "reward": {"scale": 0.5, "bonus": 10.0}}],
            "demo_options": [["p/0", "k/0", "p/1"]]}"#,
    )
    .unwrap()
}

#[test]
fn states_initiation_and_intrinsic_reward_have_exact_values() {
    let amdp = small();
    amdp.validate().unwrap();
    assert_eq!(amdp.n_states(), 6);
    let start = amdp.start.clone();
    // Near p/1 (distance 1.5 < 2) with the flag still 0.
    let s = amdp.next_state(&start, &[8.5, 0.0, 0.0]);
    assert_eq!(s, AbstractState(vec![Some(1), None]));
    // Far from every subgoal: the state keeps what it had.
    assert_eq!(amdp.next_state(&s, &[5.0, 5.0, 0.0]), s);
    // The flag set: the key factor holds k/0.
    assert_eq!(amdp.next_state(&s, &[5.0, 5.0, 1.0]), AbstractState(vec![Some(1), Some(0)]));
    // Initiation: every state where the option's subgoal does not hold.
    let (p1, k0) = (amdp.option("p/1").unwrap(), amdp.option("k/0").unwrap());
    assert!(!amdp.can_start(&s, p1));
    assert!(amdp.can_start(&s, k0));
    assert!(amdp.can_start(&start, p1));
    // Intrinsic reward: 0.5 per unit gained, +10 on arrival.
    assert_eq!(p1.intrinsic_reward(&amdp, &[4.0, 0.0, 0.0], &[6.0, 0.0, 0.0]), 1.0);
    assert_eq!(p1.intrinsic_reward(&amdp, &[6.0, 0.0, 0.0], &[4.0, 0.0, 0.0]), -1.0);
    assert_eq!(p1.intrinsic_reward(&amdp, &[7.0, 0.0, 0.0], &[9.0, 0.0, 0.0]), 11.0);
    assert_eq!(k0.intrinsic_reward(&amdp, &[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0]), 10.5);
    // The return bound: the bonus plus 0.5 per unit still to go (p/1's target is at x = 10).
    assert_eq!(p1.return_bound(&amdp, &[4.0, 0.0, 0.0]), 13.0);
    assert_eq!(p1.return_bound(&amdp, &[10.0, 0.0, 0.0]), 10.0);
    // No path collects more: straight there from x = 4, 5 steps of 1 unit (reached at 9), discounted.
    let gamma: f64 = 0.99;
    let straight: f64 = (0..5)
        .map(|t| {
            let x = 4.0 + t as f64;
            gamma.powi(t) * p1.intrinsic_reward(&amdp, &[x, 0.0, 0.0], &[x + 1.0, 0.0, 0.0])
        })
        .sum();
    assert!(straight <= 13.0 && straight > 12.0, "{straight}");
}

#[test]
fn an_amdp_json_that_does_not_fit_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let write = |amdp: &serde_json::Value| {
        let p = dir.path().join("amdp.json");
        std::fs::write(&p, amdp.to_string()).unwrap();
        AbstractMdp::read(&p).unwrap_err().to_string()
    };
    let good = serde_json::to_value(small()).unwrap();
    let mut v = good.clone();
    v["demo_options"][0][1] = "k/9".into();
    assert!(write(&v).ends_with("amdp.json:demo_options[0][1]: no option \"k/9\""));
    let mut v = good.clone();
    v["options"][1]["threshold"] = (-1.0).into();
    assert!(write(&v).contains("options[1].threshold: must be > 0"));
    let mut v = good.clone();
    v["version"] = 7.into();
    assert!(write(&v).contains("version: version 7 is not supported"));
    let mut v = good.clone();
    v["start"] = serde_json::json!([5, null]);
    assert!(write(&v).contains("start[0]: factor p has 2 subgoals"));
    let mut v = good;
    v["options"][0]["extra"] = 1.into();
    assert!(write(&v).contains("unknown field `extra`"));
}

#[test]
fn demo_choices_and_the_fixed_controller_follow_the_demonstrations() {
    use hsg::agent::meta::{DemoChoices, DemoSequence};
    let amdp = small();
    let all: Vec<usize> = (0..amdp.options.len()).collect();
    let choices = DemoChoices::from_amdp(&amdp);
    // The demo went p/0, then k/0, then p/1.
    assert_eq!(choices.most_common(&amdp.start, &all), Some(0));
    assert_eq!(choices.most_common(&AbstractState(vec![Some(0), None]), &all), Some(2));
    assert_eq!(choices.most_common(&AbstractState(vec![Some(0), Some(0)]), &all), Some(1));
    assert_eq!(choices.most_common(&AbstractState(vec![Some(1), None]), &all), None, "never seen");
    assert_eq!(choices.most_common(&amdp.start, &[1, 2]), None, "the demo's choice is not allowed");
    let mut fixed = DemoSequence::from_amdp(&amdp);
    assert_eq!(fixed.current(), Some(0));
    fixed.finished(false);
    assert_eq!(fixed.current(), Some(0), "a failed option is tried again");
    fixed.finished(true);
    fixed.finished(true);
    assert_eq!(fixed.current(), Some(1));
    assert!(!fixed.done());
    fixed.finished(true);
    assert_eq!(fixed.current(), None);
    // Done: the sequence's last option (p/1, index 1) is the one that acts on.
    assert!(fixed.done());
    assert_eq!(fixed.finisher(), Some(1));
    fixed.restart();
    assert!(!fixed.done());
    assert_eq!(fixed.current(), Some(0));
    // After a respawn: where the demo was in that abstract state (p/0 reached, key held).
    fixed.resync(&AbstractState(vec![Some(0), Some(0)]));
    assert_eq!(fixed.current(), Some(1));
    fixed.resync(&AbstractState(vec![Some(1), None]));
    assert_eq!(fixed.current(), Some(0), "a state the demo never was in starts over");
}

/// Regression (issue 30): the table took shortcuts the demos never took (from the key straight
/// to the rope), and one lucky call outranked the demos' route. With `demo_initiation` an option
/// starts only where a demo started it, where a demo was; elsewhere every allowed option may.
#[test]
fn demo_initiation_lets_the_table_choose_only_what_the_demos_started_where_they_were() {
    use hsg::agent::meta::{CallOutcome, Choice, Decision, MetaController, MetaParams, Phase, QLearning};
    use rand::SeedableRng;
    let amdp = small();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (start, after_p0, unseen) =
        (amdp.start.clone(), AbstractState(vec![Some(0), None]), AbstractState(vec![Some(1), None]));
    let params = |demo_initiation| MetaParams { epsilon: 0.0, demo_initiation, ..MetaParams::default() };
    // One call of `option` from `state` to `next`, paid `reward` (the episode ends where `next` is `state`).
    let teach = |q: &mut QLearning,
                 rng: &mut rand_chacha::ChaCha8Rng,
                 state: &AbstractState,
                 option: usize,
                 reward: f64,
                 next: &AbstractState| {
        let obs = [0.0; 3];
        q.call_ended(
            &CallOutcome {
                stream: 0,
                amdp: &amdp,
                choice: Choice::call(option),
                start: state,
                start_observation: &obs,
                started_at_subgoal: true,
                reached: true,
                discounted_reward: reward,
                extrinsic_reward: reward,
                duration: 5,
                next_state: next,
                next_observation: &obs,
                terminated: next == state,
                lost_life: false,
                over: next == state,
                learn: true,
            },
            rng,
        )
    };
    let choose = |q: &mut QLearning, rng: &mut rand_chacha::ChaCha8Rng, state: &AbstractState, phase| {
        let allowed = amdp.allowed(state);
        let at =
            Decision { stream: 0, state, observation: &[0.0; 3], allowed: &allowed, previous: None, step: 0, phase };
        (0..50).map(|_| q.choose(&at, rng).unwrap().option).collect::<std::collections::BTreeSet<_>>()
    };
    for (demo_initiation, expected) in [(false, 1), (true, 0)] {
        let mut q = QLearning::for_amdp(params(demo_initiation), &amdp);
        teach(&mut q, &mut rng, &start, 1, 100.0, &start);
        // The paper's sets: p/1's value wins; the demos': the start's only demo option, p/0.
        for phase in [Phase::Train, Phase::Eval { epsilon: 0.0 }] {
            assert_eq!(choose(&mut q, &mut rng, &start, phase), [expected].into(), "demo_initiation {demo_initiation}");
        }
        assert_eq!(q.greedy(&start, &amdp.allowed(&start)).unwrap().0, expected);
        // After p/0 the demo took k/0: the only option then, whatever the values.
        teach(&mut q, &mut rng, &after_p0, 1, 100.0, &after_p0);
        let after = choose(&mut q, &mut rng, &after_p0, Phase::Eval { epsilon: 1.0 });
        assert_eq!(after, if demo_initiation { [2].into() } else { [1, 2].into() });
        // Where no demo was, every option the abstract MDP allows (p/1's subgoal holds there).
        assert_eq!(choose(&mut q, &mut rng, &unseen, Phase::Eval { epsilon: 1.0 }), [0, 2].into());
        // The bootstrap is over the options that may start there too: p/0 to after_p0 is worth
        // what k/0 is (0), not what p/1, which may not start there, earned.
        teach(&mut q, &mut rng, &start, 0, 0.0, &after_p0);
        let (_, value) = q.greedy(&start, &[0]).unwrap();
        assert_eq!(value.unwrap() > 0.0, !demo_initiation, "demo_initiation {demo_initiation}");
    }
}

/// Regression: the room's key subgoal on the position factor is where the key is taken, so the
/// key's own subgoal is reached at the same step; the key option may not start then, and the
/// fixed controller ran the first allowed option instead, over and over (doors in training fell
/// by two thirds). It moves past subgoals the state already holds.
#[test]
fn the_fixed_controller_moves_past_subgoals_already_held() {
    use hsg::agent::meta::DemoSequence;
    let amdp = common::room_amdp();
    // The fixed controller follows the most common of the demos' sequences.
    let count = |s: &Vec<String>| amdp.demo_options.iter().filter(|t| *t == s).count();
    let sequence = amdp.demo_options.iter().max_by_key(|s| count(s)).unwrap();
    let key_at = sequence.iter().position(|id| id == "has_key/0").unwrap();
    let key = amdp.option("has_key/0").unwrap();
    let mut fixed = DemoSequence::from_amdp(&amdp);
    let mut state = amdp.start.clone();
    let mut order = Vec::new();
    fixed.skip_held(&state);
    while let Some(o) = fixed.current() {
        let option = &amdp.options[o];
        order.push(option.id.clone());
        state.0[option.factor] = Some(option.subgoal);
        // The subgoal before the key's takes the key too.
        if order.len() == key_at {
            state.0[key.factor] = Some(key.subgoal);
        }
        fixed.finished(true);
        fixed.skip_held(&state);
        assert!(order.len() <= sequence.len(), "{order:?}");
    }
    assert!(fixed.done());
    let expected: Vec<String> = sequence.iter().filter(|id| *id != "has_key/0").cloned().collect();
    assert_eq!(order, expected, "the key option, held already, is skipped");
}

/// Regression: the maze demos end on entering the goal disc, so TSC's last subgoal centres on
/// the disc's edge, 0.51 m from the goal point (radius 0.5): an option that reached it stopped
/// outside the goal, and no meta-controller could finish the maze. Build makes that option
/// target the goal itself; `goal_snap: false` keeps TSC's centre.
#[test]
fn the_maze_demos_last_subgoal_is_the_goal_itself() {
    use hsg::env::antmaze::{maze, AntMaze, AntMazeConfig};
    let amdp = common::antmaze_amdp();
    let last = amdp.options.last().unwrap();
    assert!(amdp.demo_options.iter().all(|seq| seq.last() == Some(&last.id)), "every demo ends at it");
    assert_eq!(last.target, vec![maze::GOAL.0, maze::GOAL.1]);
    assert_eq!(last.threshold, maze::GOAL_RADIUS);
    // Without the snap: TSC's centre, outside the goal's radius.
    let mut files: Vec<_> = std::fs::read_dir("demos/antmaze").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = hsg::demo::read_all(&files).unwrap();
    let set = hsg::features::FeatureSet::select(&demos, Some(&["x".into(), "y".into()])).unwrap();
    let factors = hsg::features::identify_factors(&set, &Default::default()).unwrap();
    let subgoals = hsg::tsc::segment(&set, &factors, &Default::default(), &hsg::progress::Silent).unwrap();
    let params =
        hsg::amdp::BuildParams { goal_snap: false, ..hsg::amdp::BuildParams::for_env(hsg::env::Simulator::AntMaze) };
    let mut env = AntMaze::new(AntMazeConfig::default());
    let kept =
        hsg::amdp::build(&subgoals, std::path::Path::new("s.json"), &mut env, hsg::env::Simulator::AntMaze, &params)
            .unwrap();
    let centre = &kept.options.last().unwrap().target;
    let off = (centre[0] - maze::GOAL.0).hypot(centre[1] - maze::GOAL.1);
    assert!(off > maze::GOAL_RADIUS && off < 2.0 * maze::GOAL_RADIUS, "TSC's centre is {off} m from the goal");
    // The other options keep TSC's centres.
    assert_eq!(amdp.options[0].target, kept.options[0].target);
}

/// Regression: TSC's centre of transition states taken in jumps can float a few units over a
/// floor. The real game's demos put one at (70.3, 154.5), 6.5 over the bottom floor, which an
/// agent on the floor never comes within the threshold (6) of: the option was reached only by a
/// jump through that point, wherever the skull was, and the fixed meta-controller's seed 3 hopped
/// left past it for the rest of 4 of the 10 eval episodes watched. Build moves such a subgoal onto the floor
/// under it (the room shares the game's layout); one over a gap too high to jump to stays.
#[test]
fn a_subgoal_just_over_a_floor_is_moved_onto_it_and_one_over_a_gap_stays() {
    use hsg::amdp::{build, BuildParams};
    use hsg::env::room::geometry::{jump_floor_under, BOTTOM_FLOOR, MIDDLE_FLOOR};
    use hsg::env::room::{Room, RoomConfig};
    assert_eq!(jump_floor_under(70.3, 154.5), Some(BOTTOM_FLOOR), "the game's, over the bottom floor");
    assert_eq!(jump_floor_under(13.0, 201.0), Some(MIDDLE_FLOOR), "the room's key jump, over the left ledge");
    assert_eq!(jump_floor_under(70.0, BOTTOM_FLOOR + 17.0), Some(BOTTOM_FLOOR), "a jump's highest point");
    assert_eq!(jump_floor_under(70.0, BOTTOM_FLOOR + 18.0), None, "higher than a jump rises");
    assert_eq!(jump_floor_under(118.0, 208.0), None, "the jump from the right ledge to the rope, over the gap");
    assert_eq!(jump_floor_under(77.0, 210.0), None, "on the middle ladder");
    assert_eq!(jump_floor_under(109.0, 190.0), None, "on the rope");
    assert_eq!(jump_floor_under(70.0, BOTTOM_FLOOR), None, "on the floor");

    // The room's demos' subgoals, with the bottom floor's middle one where the game's TSC put it.
    let mut subgoals = common::room_subgoals();
    let middle = subgoals.factors[0]
        .subgoals
        .iter_mut()
        .find(|s| (BOTTOM_FLOOR..BOTTOM_FLOOR + 17.0).contains(&s.center[1]) && (60.0..90.0).contains(&s.center[0]))
        .expect("the room's bottom-floor subgoal by the skull");
    middle.center = vec![70.3, 154.5];
    let middle = middle.id.clone();
    let amdp = |ground_snap| {
        let params = BuildParams { ground_snap, ..BuildParams::for_env(hsg::env::Simulator::Room) };
        let mut room = Room::new(RoomConfig::default());
        build(&subgoals, std::path::Path::new("s.json"), &mut room, hsg::env::Simulator::Room, &params).unwrap()
    };
    let (snapped, kept) = (amdp(true), amdp(false));
    let target = |amdp: &AbstractMdp, id: &str| amdp.option(id).unwrap().target.clone();
    assert_eq!(target(&snapped, &middle), vec![70.3, BOTTOM_FLOOR]);
    assert_eq!(target(&kept, &middle), vec![70.3, 154.5]);
    // The rope's subgoal, over the gap between the conveyor and the right ledge, is TSC's centre
    // either way.
    let over_gap = |o: &&hsg::amdp::SubgoalOption| {
        o.factor == 0 && o.target[1] > MIDDLE_FLOOR && (99.0..121.0).contains(&o.target[0])
    };
    let rope = kept.options.iter().find(over_gap).expect("the rope's subgoal");
    assert_eq!(target(&snapped, &rope.id), rope.target);
    // Every other target is on a platform, a ladder or the rope, or TSC's centre.
    for o in snapped.options.iter().filter(|o| o.factor == 0) {
        assert_eq!(jump_floor_under(o.target[0], o.target[1]), None, "{} at {:?}", o.id, o.target);
    }
}

/// Regression: the demos of `hsg demos --env room --seed 0` return to the start platform at
/// (80.2, 235), their transition states 3.9 units around it (radius), the start 3.2 away. Build
/// shrank that subgoal's threshold to half the distance to the start (1.6; seed 2's demos: 0.8),
/// so its option timed out on the ladder trying to stop on a point, and a respawn at the start
/// was outside it: the door's option after it was called only when that one reached (840 times
/// in 2M steps, 1% reached; the shipped demos, whose subgoal is the start itself: 5,172, 58%),
/// and the fixed controller reached the door in 0 of 5 seeds. A start within the subgoal's own
/// spread is in it; a flag's subgoal (radius 0, one unit from its start) still shrinks.
#[test]
fn a_subgoal_whose_transition_states_spread_past_the_start_holds_at_the_start() {
    use hsg::env::room::{Room, RoomConfig};
    let shifted = |radius: f64| {
        let mut subgoals = common::room_subgoals();
        let platform = subgoals.factors[0]
            .subgoals
            .iter_mut()
            .find(|s| s.center == vec![77.0, 235.0])
            .expect("the shipped demos' start platform subgoal");
        platform.center = vec![80.2, 235.0];
        platform.radius = radius;
        let id = platform.id.clone();
        let mut room = Room::new(RoomConfig::default());
        let params = hsg::amdp::BuildParams::for_env(hsg::env::Simulator::Room);
        let amdp =
            hsg::amdp::build(&subgoals, std::path::Path::new("s.json"), &mut room, hsg::env::Simulator::Room, &params)
                .unwrap();
        let option = amdp.option(&id).unwrap().clone();
        (option, amdp.start.0[0])
    };
    let (spread, start) = shifted(3.92);
    assert_eq!(spread.threshold, 6.0);
    assert_eq!(start, Some(spread.subgoal), "the start is in the platform's subgoal");
    let (point, start) = shifted(0.0);
    assert!((point.threshold - 1.6).abs() < 1e-9, "{}", point.threshold);
    assert_eq!(start, None);
}
