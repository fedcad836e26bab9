//! `segment` time on 10, 100 and 1000 waypoint demonstrations of about 300 steps (the files of
//! scripts/bench_segment.py, generated in memory). Run with `cargo bench --bench segment`.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hsg::demo::waypoints::{generate, WaypointParams};
use hsg::features::{identify_factors, FactorParams, FeatureSet};
use hsg::progress::Silent;
use hsg::tsc::{segment, TscParams};

fn bench_segment(c: &mut Criterion) {
    let mut group = c.benchmark_group("segment");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    for n in [10usize, 100, 1000] {
        let gen = WaypointParams { n, seed: 7, speed: (0.9, 1.1), ..WaypointParams::default() };
        let demos: Vec<_> = generate(&gen).into_iter().map(|(d, _)| d).collect();
        let set = FeatureSet::select(&demos, Some(&["x".into(), "y".into(), "has_key".into()])).unwrap();
        let factors = identify_factors(&set, &FactorParams::default()).unwrap();
        let steps: usize = set.demos.iter().map(|d| d.len).sum();
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_with_input(BenchmarkId::new("demos", n), &set, |b, set| {
            b.iter(|| segment(set, &factors, &TscParams::default(), &Silent).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench_segment);
criterion_main!(benches);
