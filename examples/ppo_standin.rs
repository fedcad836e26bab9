//! hsg's PPO learner alone on a stand-in environment that costs nothing (random 33-feature
//! observations, random rewards, 8 actions, 1,000-step episodes), with the ant's PPO settings:
//! what scripts/bench_ppo_torch.py compares with the same learner in Python + PyTorch.
//!
//!     cargo run --release --example ppo_standin -- 20000
//!
//! Prints one line: `steps S seconds T steps_per_second R`.

use rand::{Rng, SeedableRng};

use hsg::agent::learner::StepEnd;
use hsg::agent::ppo::{Ppo, PpoParams};

fn main() {
    let steps: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut ppo = Ppo::new(PpoParams::default(), 33, 8, &mut rng);
    let observe = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
        (0..33).map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal)).collect()
    };
    let mut observation = observe(&mut rng);
    let start = std::time::Instant::now();
    for t in 0..steps {
        let action = ppo.act(0, &observation, &mut rng);
        std::hint::black_box(&action);
        let next = observe(&mut rng);
        let end = if (t + 1) % 1000 == 0 { StepEnd::Truncated } else { StepEnd::Continues };
        ppo.record(0, rng.gen_range(-1.0..1.0), end, &next, &mut rng);
        observation = next;
    }
    let seconds = start.elapsed().as_secs_f64();
    println!("steps {steps} seconds {seconds:.3} steps_per_second {:.1}", steps as f64 / seconds);
}
