//! Steps until the ant tips over under random actions (20 episodes per noise level, no height
//! ceiling; tipped over = torso below 0.3 m or tilted past 90 degrees), and how high hops lift
//! the torso. scripts/ant_tip_over_mujoco.py measures MuJoCo's ant the same way (docs/results.md,
//! "What counts as a fall"). `cargo run --release --example ant_hops`
use hsg::env::antmaze::{AntMaze, AntMazeConfig};
use hsg::env::{Action, Env};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

fn main() {
    for (name, std) in [("uniform", -1.0f64), ("gauss 1.0", 1.0), ("gauss 0.5", 0.5), ("gauss 0.14", 0.14)] {
        let mut env = AntMaze::new(AntMazeConfig { terminate_when_unhealthy: false, ..AntMazeConfig::default() });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut lens = vec![];
        let mut zmaxes = vec![];
        for ep in 0..20 {
            env.reset(ep);
            let mut n = 0;
            let mut zmax = 0.0f64;
            loop {
                let a: Vec<f64> = (0..8)
                    .map(|_| {
                        if std < 0.0 {
                            rng.gen_range(-1.0..1.0)
                        } else {
                            Normal::new(0.0, std).unwrap().sample(&mut rng).clamp(-1.0, 1.0)
                        }
                    })
                    .collect();
                let s = env.step(&Action::Continuous(a)).unwrap();
                let o = env.observation();
                zmax = zmax.max(o[2]);
                let up = 1.0 - 2.0 * (o[4] * o[4] + o[5] * o[5]);
                n += 1;
                if up < 0.0 || o[2] < 0.3 || s.terminated || s.truncated || n >= 1000 {
                    break;
                }
            }
            lens.push(n);
            zmaxes.push(zmax);
        }
        lens.sort();
        zmaxes.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "{name}: episode lengths median {} min {} max {}; {:?} zmax median {:.2} max {:.2}",
            lens[10], lens[0], lens[19], lens, zmaxes[10], zmaxes[19]
        );
    }
}
