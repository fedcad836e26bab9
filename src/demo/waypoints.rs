//! A seeded generator of switched-linear demonstrations with known ground truth: a point moves
//! at constant speed through a chain of waypoints (one linear regime per leg), and a binary
//! `has_key` feature flips from 0 to 1 at a chosen waypoint, or partway along a leg.
//!
//! Per demonstration the speed is drawn uniformly from `speed`, every waypoint after the start is
//! jittered by up to `jitter` in each coordinate, and every observed position gets Gaussian noise
//! of standard deviation `noise`. Leg k takes round(length / speed) steps, and the point sits
//! exactly on waypoint k at its switch time, so the true switch times are integers.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::{DemoSource, Demonstration};

/// Where the binary factor flips.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Flip {
    /// On arrival at waypoint `k` (1-based: waypoint 0 is the start).
    AtWaypoint(usize),
    /// Partway along leg `k` (from waypoint k to k+1), at `fraction` of its steps.
    AlongLeg(usize, f64),
}

/// Parameters of the generator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointParams {
    /// Number of demonstrations.
    pub n: usize,
    /// Seed.
    pub seed: u64,
    /// The waypoints, start first.
    pub waypoints: Vec<[f64; 2]>,
    /// Range of the speed, in units per step.
    pub speed: (f64, f64),
    /// Largest jitter of each waypoint coordinate.
    pub jitter: f64,
    /// Standard deviation of the position noise.
    pub noise: f64,
    /// Where `has_key` flips.
    pub flip: Flip,
    /// Steps the point rests on the final waypoint.
    pub rest: usize,
}

impl Default for WaypointParams {
    fn default() -> Self {
        WaypointParams {
            n: 10,
            seed: 0,
            waypoints: vec![[0.0, 0.0], [80.0, 0.0], [80.0, 60.0], [20.0, 90.0], [20.0, 150.0]],
            speed: (1.6, 2.4),
            jitter: 2.0,
            noise: 0.1,
            flip: Flip::AtWaypoint(2),
            rest: 10,
        }
    }
}

/// What a generated demonstration really did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Time step of arrival at each waypoint after the start.
    pub switch_times: Vec<usize>,
    /// The jittered waypoints this demo visited, start first.
    pub waypoints: Vec<[f64; 2]>,
    /// Time step of the flip of `has_key`.
    pub flip_time: usize,
    /// Position at the flip.
    pub flip_position: [f64; 2],
}

/// Generates `params.n` demonstrations (columns `t, x, y, has_key`) and their ground truth.
/// Each source is named `demo_NN.csv` (relative; callers put it where they write it).
pub fn generate(params: &WaypointParams) -> Vec<(Demonstration, Truth)> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let noise = Normal::new(0.0, params.noise.max(0.0)).expect("noise is finite");
    (0..params.n)
        .map(|i| {
            let speed = rng.gen_range(params.speed.0..=params.speed.1);
            let waypoints: Vec<[f64; 2]> = params
                .waypoints
                .iter()
                .enumerate()
                .map(|(k, w)| {
                    if k == 0 {
                        *w
                    } else {
                        [
                            w[0] + rng.gen_range(-1.0..=1.0) * params.jitter,
                            w[1] + rng.gen_range(-1.0..=1.0) * params.jitter,
                        ]
                    }
                })
                .collect();
            // The clean path, one point per step, and the arrival step of each waypoint.
            let mut path = vec![waypoints[0]];
            let mut switch_times = Vec::new();
            for leg in waypoints.windows(2) {
                let len = ((leg[1][0] - leg[0][0]).hypot(leg[1][1] - leg[0][1]) / speed).round().max(1.0) as usize;
                for s in 1..=len {
                    let f = s as f64 / len as f64;
                    path.push([leg[0][0] + f * (leg[1][0] - leg[0][0]), leg[0][1] + f * (leg[1][1] - leg[0][1])]);
                }
                switch_times.push(path.len() - 1);
            }
            let last = *path.last().expect("path has a start");
            path.extend(std::iter::repeat_n(last, params.rest));
            let flip_time = match params.flip {
                Flip::AtWaypoint(k) => switch_times[k.clamp(1, switch_times.len()) - 1],
                Flip::AlongLeg(k, f) => {
                    let start = if k == 0 { 0 } else { switch_times[k - 1] };
                    let end = switch_times[k.min(switch_times.len() - 1)];
                    start + ((end - start) as f64 * f).round() as usize
                }
            };
            let mut values = Vec::with_capacity(path.len() * 4);
            for (t, p) in path.iter().enumerate() {
                values.extend([t as f64, p[0] + noise.sample(&mut rng), p[1] + noise.sample(&mut rng)]);
                values.push(if t >= flip_time { 1.0 } else { 0.0 });
            }
            let demo = Demonstration::new(
                DemoSource { file: format!("demo_{i:02}.csv").into(), episode: None },
                ["t", "x", "y", "has_key"].map(String::from).to_vec(),
                values,
            );
            (demo, Truth { switch_times, waypoints, flip_time, flip_position: path[flip_time] })
        })
        .collect()
}
