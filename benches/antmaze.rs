//! Antmaze speed: control steps per second (5 physics steps of 0.01 s each) on one core, with
//! random actions (episodes reset when they end; the ant falls and flails) and along the
//! expert's route (a walking gait, the case training sees most). Run with
//! `cargo bench --bench antmaze`; scripts/bench_ant_mujoco.py measures MuJoCo's Ant-v5 the same
//! way for comparison.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hsg::env::antmaze::expert::{run, Plan};
use hsg::env::antmaze::{AntMaze, AntMazeConfig};
use hsg::env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn bench_antmaze(c: &mut Criterion) {
    const STEPS: usize = 2_000;
    let actions: Vec<Action> = {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        (0..STEPS).map(|_| Action::Continuous((0..8).map(|_| rng.gen_range(-1.0..=1.0)).collect())).collect()
    };
    let expert: Vec<Action> = {
        let mut env = AntMaze::new(AntMazeConfig::default());
        run(&mut env, &Plan::for_seed(0)).steps.into_iter().map(|(_, a, _)| Action::Continuous(a.to_vec())).collect()
    };
    let mut group = c.benchmark_group("antmaze");
    group.sample_size(10);
    group.throughput(Throughput::Elements(STEPS as u64));
    group.bench_function("random_control_steps", |b| {
        let mut env = AntMaze::new(AntMazeConfig::default());
        let mut episode = 0;
        b.iter(|| {
            let mut total = 0.0;
            for a in &actions {
                let s = env.step(a).unwrap();
                total += s.reward;
                if s.done() {
                    episode += 1;
                    env.reset(episode);
                }
            }
            total
        })
    });
    group.throughput(Throughput::Elements(expert.len() as u64));
    group.bench_function("expert_control_steps", |b| {
        let mut env = AntMaze::new(AntMazeConfig::default());
        b.iter(|| {
            env.reset(Plan::for_seed(0).seed);
            let mut total = 0.0;
            for a in &expert {
                total += env.step(a).unwrap().reward;
            }
            total
        })
    });
    group.finish();
}

criterion_group!(benches, bench_antmaze);
criterion_main!(benches);
