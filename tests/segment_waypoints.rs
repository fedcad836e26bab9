//! TSC on generated switched-linear demonstrations with known switch times and waypoints.

use hsg::demo::waypoints::{generate, Flip, Truth, WaypointParams};
use hsg::features::{identify_factors, FactorParams, FeatureSet};
use hsg::progress::Silent;
use hsg::tsc::{segment, SubgoalsFile, TscParams};

fn run(gen: &WaypointParams, params: &TscParams) -> (SubgoalsFile, Vec<Truth>) {
    let generated = generate(gen);
    let demos: Vec<_> = generated.iter().map(|(d, _)| d.clone()).collect();
    let truth = generated.into_iter().map(|(_, t)| t).collect();
    let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    assert_eq!(factors.len(), 2, "factors: {factors:?}");
    (segment(&set, &factors, params, &Silent).unwrap(), truth)
}

/// F1 of the position factor's transition times against the true switch times (tolerance 4).
fn switch_f1(out: &SubgoalsFile, truth: &[Truth]) -> f64 {
    let (mut tp, mut found, mut real) = (0usize, 0usize, 0usize);
    for (demo, t) in out.demos.iter().zip(truth) {
        let mut times: Vec<usize> = demo.transitions.iter().filter(|x| x.factor == "x+y").map(|x| x.t).collect();
        times.dedup();
        found += times.len();
        real += t.switch_times.len();
        let mut unused = t.switch_times.clone();
        for &s in &times {
            if let Some(i) = unused.iter().position(|&u| u.abs_diff(s) <= 4) {
                unused.remove(i);
                tp += 1;
            }
        }
    }
    let (p, r) = (tp as f64 / found.max(1) as f64, tp as f64 / real as f64);
    if p + r == 0.0 {
        0.0
    } else {
        2.0 * p * r / (p + r)
    }
}

fn check(gen: &WaypointParams, params: &TscParams) {
    let (out, truth) = run(gen, params);
    let f1 = switch_f1(&out, &truth);
    let label = format!("seed {} noise {} n {} speed {:?}", gen.seed, gen.noise, gen.n, gen.speed);
    assert!(f1 >= 0.9, "{label}: switch-time F1 {f1:.3}");
    let position = &out.factors[0];
    assert_eq!(position.subgoals.len(), gen.waypoints.len() - 1, "{label}: {:#?}", position.subgoals);
    for (k, w) in gen.waypoints.iter().enumerate().skip(1) {
        let near = position.subgoals.iter().filter(|s| (s.center[0] - w[0]).hypot(s.center[1] - w[1]) < 3.0).count();
        assert_eq!(near, 1, "{label}: waypoint {k} {w:?} has {near} subgoals near it");
    }
    for s in out.subgoals() {
        assert!(s.support >= params.rho, "{label}: {} has support {}", s.id, s.support);
    }
    assert_eq!(out.factors[1].subgoals.len(), 1, "{label}: key subgoals {:?}", out.factors[1].subgoals);
    assert_eq!(out.factors[1].subgoals[0].center, vec![1.0]);
}

#[test]
fn finds_switch_times_and_waypoints_across_seeds_noise_and_demo_counts() {
    // 24 generated sets: 5 to 20 demos; fast (~160 steps) and slow (~300 steps) demos; position
    // noise from 2.5% to 20% of the slowest step; plus two at 25% noise with enough demos.
    // (A sweep of 100 such sets passes; past 25% noise with fewer than 10 demos, the final
    // 10-step rest merges with the last leg and its subgoal is lost.)
    let relative_noise = [0.025, 0.05, 0.1, 0.15, 0.2];
    let demos = [5, 8, 10, 15, 20];
    let speeds = [(1.6, 2.4), (0.9, 1.1), (1.0, 1.5)];
    let mut cases: Vec<WaypointParams> = (0..22usize)
        .map(|s| {
            let speed = speeds[s % 3];
            let noise = relative_noise[s % 5] * speed.0;
            WaypointParams { n: demos[(s / 2) % 5], seed: s as u64, noise, speed, ..WaypointParams::default() }
        })
        .collect();
    cases.push(WaypointParams { n: 15, seed: 22, noise: 0.5, ..WaypointParams::default() });
    cases.push(WaypointParams { n: 20, seed: 23, noise: 0.5, ..WaypointParams::default() });
    for gen in cases {
        check(&gen, &TscParams::default());
    }
}

#[test]
fn copies_and_window_three_still_find_them() {
    let gen = WaypointParams { n: 10, seed: 11, noise: 0.2, ..WaypointParams::default() };
    check(&gen, &TscParams { copies: 10, ..TscParams::default() });
    check(&gen, &TscParams { window: 3, ..TscParams::default() });
}

#[test]
fn cross_factor_step_puts_a_position_subgoal_where_the_flag_flips() {
    // The flag flips halfway along leg 1, where the motion itself does not change.
    let gen = WaypointParams { n: 10, seed: 21, noise: 0.1, flip: Flip::AlongLeg(1, 0.5), ..WaypointParams::default() };
    let (with, truth) = run(&gen, &TscParams::default());
    let (without, _) = run(&gen, &TscParams { cross_factor: false, ..TscParams::default() });
    let flip =
        truth.iter().fold([0.0, 0.0], |a, t| [a[0] + t.flip_position[0] / 10.0, a[1] + t.flip_position[1] / 10.0]);
    let near_flip = |out: &SubgoalsFile| {
        out.factors[0].subgoals.iter().filter(|s| (s.center[0] - flip[0]).hypot(s.center[1] - flip[1]) < 3.0).count()
    };
    assert_eq!(near_flip(&with), 1, "with the cross-factor step: {:#?}", with.factors[0].subgoals);
    assert_eq!(near_flip(&without), 0, "without it: {:#?}", without.factors[0].subgoals);
    // And the key factor does not gain a spurious "still 0" subgoal from the position switches.
    assert_eq!(with.factors[1].subgoals.len(), 1);
}

#[test]
fn same_input_and_seed_give_the_same_bytes() {
    let gen = WaypointParams { n: 8, seed: 31, noise: 0.2, ..WaypointParams::default() };
    let a = run(&gen, &TscParams { seed: 5, ..TscParams::default() }).0.to_json();
    let b = run(&gen, &TscParams { seed: 5, ..TscParams::default() }).0.to_json();
    assert_eq!(a, b);
}

#[test]
fn rare_detours_are_pruned_by_rho() {
    // Half of the demos take a detour waypoint; with rho 0.8 its corner is no subgoal.
    let mut demos = Vec::new();
    for (i, detour) in [false, true].into_iter().enumerate() {
        let mut gen = WaypointParams { n: 5, seed: 40 + i as u64, ..WaypointParams::default() };
        if detour {
            gen.waypoints.insert(1, [40.0, -30.0]);
        }
        demos.extend(generate(&gen).into_iter().map(|(d, _)| d));
    }
    let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    let out = segment(&set, &factors, &TscParams::default(), &Silent).unwrap();
    let near_detour = out.factors[0].subgoals.iter().any(|s| (s.center[0] - 40.0).hypot(s.center[1] + 30.0) < 5.0);
    assert!(!near_detour, "{:#?}", out.factors[0].subgoals);
    let low = TscParams { rho: 0.4, ..TscParams::default() };
    let out = segment(&set, &factors, &low, &Silent).unwrap();
    assert!(out.factors[0].subgoals.iter().any(|s| (s.center[0] - 40.0).hypot(s.center[1] + 30.0) < 5.0));
}

/// Each subgoal's `center` is the mean of the transition states listed for it in
/// `demos[].transitions`, and its `radius` their RMS distance from it (README's definition).
/// Regression: both came from every member of the subgoal's state cluster, so on some sets the
/// centre lay several units from all ten transitions listed for it and an option aimed there.
fn assert_centred_on_listed_transitions(out: &SubgoalsFile, demos: &[hsg::demo::Demonstration], label: &str) {
    for factor in &out.factors {
        let columns: Vec<Vec<usize>> =
            demos.iter().map(|d| factor.features.iter().map(|f| d.column_index(f).unwrap()).collect()).collect();
        for s in &factor.subgoals {
            let states: Vec<Vec<f64>> = out
                .demos
                .iter()
                .enumerate()
                .flat_map(|(d, demo)| {
                    let columns = &columns[d];
                    demo.transitions
                        .iter()
                        .filter(|x| x.subgoal == s.id)
                        .map(|x| columns.iter().map(|&c| demos[d].row(x.t)[c]).collect::<Vec<f64>>())
                        .collect::<Vec<_>>()
                })
                .collect();
            assert!(!states.is_empty(), "{label}: {} lists no transition", s.id);
            let p = factor.features.len();
            let mean: Vec<f64> =
                (0..p).map(|j| states.iter().map(|x| x[j]).sum::<f64>() / states.len() as f64).collect();
            let rms = (states.iter().map(|x| (0..p).map(|j| (x[j] - mean[j]).powi(2)).sum::<f64>()).sum::<f64>()
                / states.len() as f64)
                .sqrt();
            for j in 0..p {
                assert!(
                    (s.center[j] - mean[j]).abs() < 1e-9,
                    "{label}: {} centre {:?}, its transitions' mean {mean:?}",
                    s.id,
                    s.center
                );
            }
            assert!((s.radius - rms).abs() < 1e-9, "{label}: {} radius {}, its transitions' RMS {rms}", s.id, s.radius);
        }
    }
}

#[test]
fn every_subgoal_is_centred_on_its_listed_transition_states() {
    for seed in 0..12u64 {
        let gen = WaypointParams { n: 10, seed, noise: 0.1 + 0.05 * (seed % 4) as f64, ..WaypointParams::default() };
        let demos: Vec<_> = generate(&gen).into_iter().map(|(d, _)| d).collect();
        let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
        let factors = identify_factors(&set, &FactorParams::default()).unwrap();
        let out = segment(&set, &factors, &TscParams::default(), &Silent).unwrap();
        assert_centred_on_listed_transitions(&out, &demos, &format!("waypoints seed {seed}"));
    }
    let mut files: Vec<_> = std::fs::read_dir("demos/room").unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let demos = hsg::demo::read_all(&files).unwrap();
    let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
    let factors = identify_factors(&set, &FactorParams::default()).unwrap();
    let out = segment(&set, &factors, &TscParams::default(), &Silent).unwrap();
    assert_centred_on_listed_transitions(&out, &demos, "demos/room");
}
