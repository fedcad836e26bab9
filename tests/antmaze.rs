//! The antmaze simulator: physics sanity (standing, joint limits, walls), the expert, random
//! and zero actions, determinism, and TSC on the shipped demonstrations.

use hsg::demo::read_all;
use hsg::env::antmaze::expert::{run, Follower, Gait, Plan};
use hsg::env::antmaze::maze::{self, GOAL};
use hsg::env::antmaze::{ant, AntMaze, AntMazeConfig, FEATURES};
use hsg::env::{Action, Env};
use hsg::features::{identify_factors, FactorParams, FeatureSet};
use hsg::progress::Silent;
use hsg::tsc::{segment, TscParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn maze() -> AntMaze {
    AntMaze::new(AntMazeConfig::default())
}

fn zeros() -> Action {
    Action::Continuous(vec![0.0; 8])
}

fn random_action(rng: &mut ChaCha8Rng) -> Action {
    Action::Continuous((0..8).map(|_| rng.gen_range(-1.0..=1.0)).collect())
}

/// Largest excess of a joint angle over its limit (radians), over the observation.
fn limit_excess(o: &[f64]) -> f64 {
    (0..8)
        .map(|j| {
            let angle = o[7 + j];
            let (mid, half) = if j % 2 == 0 { (0.0, ant::HIP_RANGE) } else { (ant::ANKLE_MID, ant::ANKLE_RANGE) };
            ((angle - f64::from(mid)).abs() - f64::from(half)).max(0.0)
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_observation_has_the_documented_features_and_starts_standing_at_the_start() {
    let env = maze();
    assert_eq!(env.feature_names().len(), 33);
    assert_eq!(&FEATURES[..3], &["x", "y", "z"]);
    let o = env.observation();
    assert!((o[0] - maze::START.0).abs() < 0.11 && (o[1] - maze::START.1).abs() < 0.11, "{o:?}");
    assert!(env.healthy());
    // All four feet on the ground from the first observation.
    assert_eq!(&o[29..33], &[1.0, 1.0, 1.0, 1.0]);
    assert!(env.observation_space().contains(o));
}

#[test]
fn zero_actions_stand_still_for_a_thousand_steps() {
    let mut env = maze();
    env.reset(3);
    let start = env.position();
    for _ in 0..1000 {
        let s = env.step(&zeros()).unwrap();
        assert!(!s.done());
        assert!(env.healthy(), "torso height {}", env.observation()[2]);
    }
    let end = env.position();
    let moved = (end.0 - start.0).hypot(end.1 - start.1);
    assert!(moved < 0.5, "moved {moved} m");
    assert!(moved < 0.01, "stands still (moved {moved} m)");
    assert!(limit_excess(env.observation()) < 0.02);
}

#[test]
fn random_actions_never_reach_the_goal_and_joints_stay_within_their_limits() {
    let mut env = AntMaze::new(AntMazeConfig { terminate_when_unhealthy: false, ..AntMazeConfig::default() });
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for episode in 0..5 {
        env.reset(episode);
        let mut worst: f64 = 0.0;
        for _ in 0..1000 {
            let s = env.step(&random_action(&mut rng)).unwrap();
            assert_eq!(s.reward, 0.0);
            worst = worst.max(limit_excess(env.observation()));
        }
        assert!(env.distance_to_goal() > 5.0, "random walk got {} m from the goal", env.distance_to_goal());
        // The solver enforces limits softly: a few degrees at most under random flailing.
        assert!(worst < 0.1, "a joint went {worst} rad past its limit");
    }
}

#[test]
fn the_expert_reaches_the_goal_in_at_least_18_of_20_seeds() {
    let mut env = maze();
    let mut reached = 0;
    let mut worst_limit: f64 = 0.0;
    for seed in 0..20 {
        let played = run(&mut env, &Plan::for_seed(seed));
        reached += usize::from(played.reached_goal);
        if played.reached_goal {
            assert!(env.distance_to_goal() < maze::GOAL_RADIUS);
            assert!(played.steps.len() > 600, "{} steps: the route should take about a thousand", played.steps.len());
        }
        for (o, _, _) in &played.steps {
            worst_limit = worst_limit.max(limit_excess(o));
        }
    }
    assert!(reached >= 18, "the expert reached the goal in {reached} of 20 seeds");
    assert!(worst_limit < 0.05, "a joint went {worst_limit} rad past its limit");
}

#[test]
fn a_wall_stops_the_ant() {
    // Walk east from the start, into the wall at x = 2 (the start cell spans x -2..2).
    let mut env = maze();
    env.reset(0);
    let gait = Gait::default();
    let follower = Follower::default();
    let target = (10.0, 0.0);
    let mut spinning = 0.0;
    let mut furthest = f64::NEG_INFINITY;
    for k in 0..800 {
        let (forward, turn) = follower.command(env.position(), env.yaw(), target, &mut spinning);
        let a = gait.action(k as f64 * 0.05, forward, turn);
        env.step(&Action::Continuous(a.to_vec())).unwrap();
        furthest = furthest.max(env.position().0);
    }
    // It got to the wall (legs reach about 1 m from the torso centre) but not through it.
    assert!(furthest > 0.8, "the ant never reached the wall (x {furthest})");
    assert!(furthest < 2.0 - f64::from(ant::TORSO_RADIUS), "the torso went into the wall (x {furthest})");
    assert!(!maze::in_wall(env.position().0, env.position().1));
}

#[test]
fn same_seed_and_actions_give_the_same_trajectory_bit_for_bit() {
    let play = |seed: u64| {
        let mut env = maze();
        env.reset(seed);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut trace = Vec::new();
        for _ in 0..300 {
            env.step(&random_action(&mut rng)).unwrap();
            trace.extend(env.observation().iter().map(|v| v.to_bits()));
        }
        trace
    };
    assert_eq!(play(5), play(5));
    assert_ne!(play(5), play(6), "the reset seed changes the start");
}

#[test]
fn invalid_actions_are_refused() {
    let mut env = maze();
    assert!(env.step(&Action::Continuous(vec![0.0; 7])).is_err());
    assert!(env.step(&Action::Continuous(vec![1.5; 8])).is_err());
    assert!(env.step(&Action::Continuous(vec![f64::NAN; 8])).is_err());
    assert!(env.step(&Action::Discrete(0)).is_err());
}

/// Regression (session 7): with gym's healthy range [0.2, 1.0] every option call that "fell"
/// was a hop to 1.00-1.07 m from which the ant lands on its feet. A hop is not a fall; lying on
/// the ground or tilting past 90 degrees is.
#[test]
fn a_hop_is_not_a_fall_and_a_flip_is() {
    let mut env = AntMaze::new(AntMazeConfig::default());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut hops_survived, mut falls) = (0, 0);
    for episode in 0..10 {
        env.reset(episode);
        for _ in 0..1000 {
            let s = env.step(&random_action(&mut rng)).unwrap();
            let (z, tilt) = (env.observation()[2], env.tilt_degrees());
            if s.terminated {
                assert!(z < 0.26 || tilt > 90.0, "ended standing: z {z}, tilt {tilt}");
                falls += 1;
                break;
            }
            assert!(z >= 0.26 && tilt <= 90.0, "still running at z {z}, tilt {tilt}");
            if z > 1.0 {
                hops_survived += 1;
            }
        }
    }
    assert!(hops_survived > 0, "random actions never lifted the torso above 1 m");
    assert!(falls > 0, "random actions never flipped the ant");
}

#[test]
fn leaving_the_healthy_height_range_ends_the_episode() {
    let mut env = AntMaze::new(AntMazeConfig { healthy_z: (0.2, 0.5), ..AntMazeConfig::default() });
    env.reset(0);
    // It stands at 0.51 m, above this range's top.
    let s = env.step(&zeros()).unwrap();
    assert!(s.terminated && s.reward == 0.0);
}

#[test]
fn segment_finds_the_two_turns_and_the_goal_in_the_shipped_demos() {
    let mut files: Vec<_> = std::fs::read_dir("demos/antmaze").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), 15);
    let demos = read_all(&files).unwrap();
    let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into()])).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    let subgoals = segment(&set, &factors, &TscParams::default(), &Silent).unwrap();
    let centres: Vec<(f64, f64)> = subgoals.factors[0].subgoals.iter().map(|s| (s.center[0], s.center[1])).collect();
    let near = |p: (f64, f64), r: f64| centres.iter().any(|c| (c.0 - p.0).hypot(c.1 - p.1) < r);
    let (first_turn, second_turn) = (maze::ROUTE[1], maze::ROUTE[2]);
    assert!(near(first_turn, 1.5), "no subgoal at the first turn {first_turn:?}: {centres:?}");
    assert!(near(second_turn, 1.5), "no subgoal at the second turn {second_turn:?}: {centres:?}");
    assert!(near(GOAL, 1.0), "no subgoal at the goal: {centres:?}");
    // The paper: two subgoals besides the goal.
    assert_eq!(centres.len(), 3, "{centres:?}");
}
