//! Prints what one option's saved network does greedily from the room's start: each step's
//! action, position and flags, and the Q-values of the first steps. How the options' bugs in
//! issue 4 were found (an option stopping one step short of its subgoal; the door option
//! jumping too early).
//!
//!     cargo run --release --example option_trace -- \
//!         runs/room-fixed-seed0/options/x+y_9.safetensors STEPS SEED [--key] [--ignore FEATURE]
//!
//! `--key` shows the network an observation that holds the key (the door options only run with
//! it); `--ignore` must match the run's `ignore_features`.

use hsg::agent::dqn::{Dqn, DqnParams};
use hsg::env::room::{Room, RoomConfig};
use hsg::env::{Action, Env};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: option_trace NETWORK STEPS SEED [--key] [--ignore FEATURE]");
        std::process::exit(2);
    }
    let (path, steps, seed) =
        (&args[1], args[2].parse::<usize>().expect("STEPS"), args[3].parse::<u64>().expect("SEED"));
    let key = args.iter().any(|a| a == "--key");
    let ignore: Vec<String> = args.windows(2).filter(|w| w[0] == "--ignore").map(|w| w[1].clone()).collect();
    let mut env = Room::new(RoomConfig::default());
    let space = env.observation_space();
    let mut init = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut dqn = Dqn::new(DqnParams { ignore_features: ignore, ..DqnParams::default() }, &space, 18, &mut init);
    dqn.load(std::path::Path::new(path)).expect("the network");
    env.reset(seed);
    for t in 0..steps {
        let mut o = env.observation().to_vec();
        if key {
            o[2] = 1.0;
        }
        let a = dqn.greedy(&o);
        if t < 8 {
            let q: Vec<String> = dqn.q_values(&o).iter().map(|v| format!("{v:.1}")).collect();
            println!("    q: {}", q.join(" "));
        }
        let s = env.step(&Action::Discrete(a)).expect("a room action");
        let n = env.observation();
        println!(
            "{t:3} a={a:2} x={:5.1} y={:5.1} skull={:5.1} ladder={} rope={} airborne={} dying={} reward={}",
            n[0], n[1], n[4], n[5], n[6], n[7], n[8], s.reward
        );
        if s.done() {
            break;
        }
    }
}
