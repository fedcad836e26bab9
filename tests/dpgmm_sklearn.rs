//! The variational DP-GMM against scikit-learn's BayesianGaussianMixture on the same data and
//! initial labels (fixture written by scripts/dpgmm_fixture.py), and its recovery of the number
//! of well-separated components on synthetic mixtures.

use hsg::tsc::{Convergence, DpGmmParams, Init, Points};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde_json::Value;

fn fixture() -> Value {
    serde_json::from_str(include_str!("fixtures/dpgmm_sklearn.json")).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .flat_map(|x| {
            x.as_array().map_or_else(|| vec![x.as_f64().unwrap()], |r| r.iter().map(|y| y.as_f64().unwrap()).collect())
        })
        .collect()
}

#[test]
fn matches_sklearn_from_the_same_initial_labels() {
    let fx = fixture();
    for case in fx["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let dim = case["data"][0].as_array().unwrap().len();
        let points = Points::new(floats(&case["data"]), dim, None);
        let labels: Vec<usize> =
            case["init_labels"].as_array().unwrap().iter().map(|l| l.as_u64().unwrap() as usize).collect();
        let params = DpGmmParams {
            n_components: case["n_components"].as_u64().unwrap() as usize,
            convergence: Convergence::LowerBoundChange(case["tol"].as_f64().unwrap()),
            max_iter: case["max_iter"].as_u64().unwrap() as usize,
            reg_covar: case["reg_covar"].as_f64().unwrap(),
            init: Init::Labels(labels),
            ..DpGmmParams::default()
        };
        let model = params.fit(&points).unwrap();
        assert_eq!(model.n_iter() as u64, case["n_iter"].as_u64().unwrap(), "{name}: iterations");
        for (ours, theirs) in model.weights().iter().zip(floats(&case["weights"])) {
            assert!((ours - theirs).abs() < 1e-6, "{name}: weight {ours} vs sklearn {theirs}");
        }
        let means = floats(&case["means"]);
        for c in 0..model.n_components() {
            for j in 0..dim {
                let (ours, theirs) = (model.mean(c)[j], means[c * dim + j]);
                assert!(
                    (ours - theirs).abs() < 1e-5 * (1.0 + theirs.abs()),
                    "{name}: mean[{c}][{j}] {ours} vs {theirs}"
                );
            }
        }
        let lb = case["lower_bound"].as_f64().unwrap();
        assert!(
            (model.lower_bound() - lb).abs() < 1e-6 * lb.abs(),
            "{name}: lower bound {} vs sklearn {lb}",
            model.lower_bound()
        );
    }
}

/// Samples `n` points around each centre with standard deviation `sd`.
fn mixture(centres: &[[f64; 2]], n: usize, sd: f64, seed: u64) -> Points {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sd).unwrap();
    let data = centres
        .iter()
        .flat_map(|c| {
            (0..n).flat_map(|_| [c[0] + noise.sample(&mut rng), c[1] + noise.sample(&mut rng)]).collect::<Vec<_>>()
        })
        .collect();
    Points::new(data, 2, None)
}

#[test]
fn recovers_the_number_of_well_separated_components() {
    let layouts: [&[[f64; 2]]; 3] = [
        &[[0.0, 0.0], [20.0, 0.0]],
        &[[0.0, 0.0], [20.0, 0.0], [0.0, 20.0]],
        &[[0.0, 0.0], [20.0, 0.0], [0.0, 20.0], [20.0, 20.0], [10.0, 40.0]],
    ];
    for (i, centres) in layouts.iter().enumerate() {
        for seed in 0..3 {
            let points = mixture(centres, 200, 1.0, 100 * i as u64 + seed);
            let model = DpGmmParams { n_components: 10, seed, ..DpGmmParams::default() }.fit(&points).unwrap();
            let used = model.components_holding(0.95);
            assert_eq!(used.len(), centres.len(), "layout {i} seed {seed}: weights {:?}", model.weights());
            // Each true centre has one fitted mean near it.
            for c in centres.iter() {
                assert!(
                    used.iter().any(|&k| (model.mean(k)[0] - c[0]).hypot(model.mean(k)[1] - c[1]) < 0.5),
                    "no mean near {c:?}"
                );
            }
        }
    }
}

#[test]
fn weights_equal_copies() {
    // A point of weight 3 is three copies of it: same fit either way.
    let base = mixture(&[[0.0, 0.0], [10.0, 0.0]], 50, 1.0, 5);
    let rows: Vec<f64> = (0..base.len()).flat_map(|i| base.row(i).to_vec()).collect();
    let weighted = Points::new(rows.clone(), 2, Some(vec![3.0; base.len()]));
    let copied = Points::new((0..3).flat_map(|_| rows.clone()).collect(), 2, None);
    let labels: Vec<usize> = (0..base.len()).map(|i| usize::from(base.row(i)[0] > 5.0)).collect();
    let fit = |p: &Points, l: Vec<usize>| {
        DpGmmParams { n_components: 3, init: Init::Labels(l), ..DpGmmParams::default() }.fit(p).unwrap()
    };
    let a = fit(&weighted, labels.clone());
    let b = fit(&copied, labels.iter().cycle().take(3 * labels.len()).copied().collect());
    assert_eq!(a.n_iter(), b.n_iter());
    for (x, y) in a.weights().iter().zip(b.weights()) {
        assert!((x - y).abs() < 1e-9);
    }
    assert!((a.lower_bound() - b.lower_bound()).abs() < 1e-6 * b.lower_bound().abs());
}

#[test]
fn same_seed_same_fit_and_parameters_are_checked() {
    let points = mixture(&[[0.0, 0.0], [5.0, 5.0]], 100, 1.0, 9);
    let p = DpGmmParams { seed: 4, ..DpGmmParams::default() };
    let (a, b) = (p.fit(&points).unwrap(), p.fit(&points).unwrap());
    assert_eq!(a.weights(), b.weights());
    assert_eq!(a.lower_bound().to_bits(), b.lower_bound().to_bits());
    assert!(DpGmmParams { n_components: 0, ..DpGmmParams::default() }.fit(&points).is_err());
    assert!(DpGmmParams { reg_covar: -1.0, ..DpGmmParams::default() }.fit(&points).is_err());
    assert!(DpGmmParams { mean_precision_prior: 0.0, ..DpGmmParams::default() }.fit(&points).is_err());
    let nan = Points::new(vec![0.0, f64::NAN], 2, None);
    assert!(DpGmmParams::default().fit(&nan).is_err());
}
