//! Measures the ant: standing still, and the gait's speed and turning for a grid of settings.
//! `cargo run --release --example ant_probe`
use hsg::env::antmaze::expert::Gait;
use hsg::env::antmaze::{AntMaze, AntMazeConfig};
use hsg::env::{Action, Env};

fn main() {
    let iters0: usize = std::env::var("ITERS").map_or(1, |v| v.parse().unwrap());
    let mut env = AntMaze::new(AntMazeConfig {
        terminate_when_unhealthy: false,
        solver_iterations: iters0,
        ..AntMazeConfig::default()
    });
    env.reset(0);
    let t0 = std::time::Instant::now();
    let (mut zmin, mut zmax) = (9.0f64, 0.0f64);
    let p0 = env.position();
    for i in 0..1000 {
        env.step(&Action::Continuous(vec![0.0; 8])).unwrap();
        if i > 50 {
            zmin = zmin.min(env.observation()[2]);
            zmax = zmax.max(env.observation()[2]);
        }
    }
    let p1 = env.position();
    let _ = p1;
    let iters: usize = std::env::var("ITERS").map_or(1, |v| v.parse().unwrap());
    let mut probe = AntMaze::new(AntMazeConfig { solver_iterations: iters, ..AntMazeConfig::default() });
    probe.reset(0);
    for _ in 0..100 {
        probe.step(&Action::Continuous(vec![0.0; 8])).unwrap();
    }
    let q0 = probe.position();
    for _ in 0..900 {
        probe.step(&Action::Continuous(vec![0.0; 8])).unwrap();
    }
    let q1 = probe.position();
    println!("after settling (steps 100..1000) moved {:.4} m", (q1.0 - q0.0).hypot(q1.1 - q0.1));
    println!(
        "stand: z {zmin:.3}..{zmax:.3}, moved {:.4} m, {:.3} ms/step, obs {:?}",
        (p1.0 - p0.0).hypot(p1.1 - p0.1),
        t0.elapsed().as_secs_f64(),
        &env.observation()[7..15]
    );
    let args: Vec<String> = std::env::args().collect();
    let turn: f64 = args.get(1).map_or(0.0, |s| s.parse().unwrap());
    let lags: Vec<f64> = match args.get(2) {
        Some(l) => l.split(',').map(|v| v.parse().unwrap()).collect(),
        None => vec![-2.4, -1.57, -0.8, 0.0, 0.8, 1.57, std::f64::consts::PI],
    };
    let forward: f64 = args.get(3).map_or(0.5, |s| s.parse().unwrap());
    for f in [1.0, 2.0, 3.0] {
        for &lag in &lags {
            env.reset(0);
            let g = Gait { frequency: f, phase_lag: lag, ..Gait::default() };
            let (x0, y0, yaw0) = (env.position().0, env.position().1, env.yaw());
            let mut tilt: f64 = 0.0;
            let mut fell = false;
            let mut turned = 0.0;
            let mut last = yaw0;
            for k in 0..200 {
                let a = g.action(k as f64 * 0.05, forward, turn);
                env.step(&Action::Continuous(a.to_vec())).unwrap();
                let o = env.observation();
                tilt = tilt.max((1.0 - 2.0 * (o[4] * o[4] + o[5] * o[5])).acos().to_degrees());
                fell |= !env.healthy();
                let d = env.yaw() - last;
                turned += (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                last = env.yaw();
            }
            let (x1, y1) = env.position();
            let (dx, dy) = (x1 - x0, y1 - y0);
            // body frame at the start
            let fwd = dx * yaw0.cos() + dy * yaw0.sin();
            let side = -dx * yaw0.sin() + dy * yaw0.cos();
            println!(
                "f {f} lag {lag:5.2}: forward {:.3} m/s side {:.3} yaw {:.1} deg/s tilt {tilt:.1} fell {fell}",
                fwd / 10.0,
                side / 10.0,
                f64::to_degrees(turned) / 10.0
            );
        }
    }
}
