//! Runs the antmaze expert on many seeds: success, steps, where failures stopped.
//! `cargo run --release --example ant_expert_probe -- FIRST N [trace]`
use hsg::env::antmaze::expert::{run, Plan};
use hsg::env::antmaze::{AntMaze, AntMazeConfig};
use hsg::env::Env;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let first: u64 = args.get(1).map_or(0, |s| s.parse().unwrap());
    let n: u64 = args.get(2).map_or(20, |s| s.parse().unwrap());
    let trace = args.get(3).is_some();
    let mut env = AntMaze::new(AntMazeConfig::default());
    let (mut ok, mut lengths) = (0, Vec::new());
    for seed in first..first + n {
        let plan = Plan::for_seed(seed);
        let r = run(&mut env, &plan);
        if trace {
            println!("{plan:?}");
            for (t, (o, a, _)) in r.steps.iter().enumerate().step_by(50) {
                println!(
                    "{t}: x {:.2} y {:.2} z {:.2} q {:.2} {:.2} {:.2} {:.2} a0 {:.2}",
                    o[0], o[1], o[2], o[3], o[4], o[5], o[6], a[0]
                );
            }
        }
        if r.reached_goal {
            ok += 1;
            lengths.push(r.steps.len());
        } else {
            let (x, y) = env.position();
            println!(
                "seed {seed}: missed, at ({x:.2}, {y:.2}) after {} steps, z {:.2}",
                r.steps.len(),
                env.observation()[2]
            );
        }
    }
    lengths.sort();
    println!(
        "{ok}/{n} reached the goal; steps min {:?} median {:?} max {:?}",
        lengths.first(),
        lengths.get(lengths.len() / 2),
        lengths.last()
    );
}
