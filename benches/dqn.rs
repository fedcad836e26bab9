//! The option learner's speed: DQN training steps per second on one thread, on the stand-in environment scripts/bench_dqn_torch.py gives its Python + PyTorch
//! twin (random observations, no reward, an episode every 1,000 steps), so the two figures
//! compare the learners alone. Run with `cargo bench --bench dqn` (plain-Rust networks; add
//! `--features torch` and HSG_BACKEND=torch for the libtorch backend).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hsg::agent::dqn::{Dqn, DqnParams};
use hsg::agent::replay::Experience;
use hsg::env::room::{Room, RoomConfig};
use hsg::env::Env;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The allocator the `hsg` binary uses (see src/main.rs), so that this measures what it runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn bench_dqn(c: &mut Criterion) {
    const STEPS: u64 = 20_000;
    #[cfg(feature = "torch")]
    tch::set_num_threads(1);
    let backend = match std::env::var("HSG_BACKEND").as_deref() {
        Ok("torch") => hsg::agent::backend::Backend::Torch,
        _ => hsg::agent::backend::Backend::Rust,
    };
    let space = Room::new(RoomConfig::default()).observation_space();
    let mut group = c.benchmark_group("dqn");
    group.sample_size(10);
    group.throughput(Throughput::Elements(STEPS));
    group.bench_function("training_steps", |b| {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut dqn = Dqn::new(DqnParams { backend, ..DqnParams::default() }, &space, 18, &mut rng);
        let random = |rng: &mut ChaCha8Rng| -> Vec<f64> {
            space.low.iter().zip(&space.high).map(|(l, h)| rng.gen_range(*l..=*h)).collect()
        };
        let mut obs = random(&mut rng);
        b.iter(|| {
            for t in 0..STEPS {
                let action = dqn.act(&obs, &mut rng);
                let next = random(&mut rng);
                let done = (t + 1) % 1000 == 0;
                dqn.observe(
                    Experience { observation: obs.clone(), action, reward: 0.0, next_observation: next.clone(), done },
                    &mut rng,
                );
                obs = next;
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench_dqn);
criterion_main!(benches);
