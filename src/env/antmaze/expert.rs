//! The scripted expert of `hsg demos --env antmaze`: a trotting gait (a central pattern
//! generator) steered closed-loop along waypoints through the maze.
//!
//! Gait: diagonal legs (1 and 3, 2 and 4) swing in phase, the pairs half a cycle apart. Each hip
//! follows `amplitude * sin(phase)` in the direction that pushes the torso forward (its own +x)
//! while the foot is down; each ankle lifts its foot by `lift * max(0, cos(phase + phase_lag))`
//! so that the swinging leg clears the ground (phase_lag 1.57 walked fastest, about 0.4 m/s at
//! 2 Hz, measured with examples/ant_probe.rs). It starts at full stride: growing the stride over
//! the first second made the start a regime of its own, which TSC found as a subgoal. Steering
//! widens the stride of one side's legs and shortens the other's.
//!
//! Follower: when the heading error to the next waypoint exceeds 0.3 rad the ant stops and turns
//! on the spot (about 20 degrees per second; steering while walking mostly crabs sideways), else
//! it walks with a small proportional correction; a waypoint within [`WAYPOINT_RADIUS`] is
//! passed. Per-demo variation: the episode's reset noise, the gait frequency, and the corner
//! waypoints, each shifted within its corridor.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::maze::{GOAL, ROUTE};
use super::{AntMaze, AntMazeConfig, FRAME_SKIP, PHYSICS_DT};
use crate::demo::{DemoSource, Demonstration};
use crate::env::{Action, Env};
use crate::error::{Error, Result};

/// A waypoint counts as reached within this distance (m).
pub const WAYPOINT_RADIUS: f64 = 0.4;

/// The trotting gait's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    /// Cycles per second.
    pub frequency: f64,
    /// Phase of the foot lift relative to the hip swing (radians).
    pub phase_lag: f64,
    /// Foot lift, in ankle action units (1 = the ankle's whole half-range).
    pub lift: f64,
}

impl Default for Gait {
    fn default() -> Self {
        Gait { frequency: 2.0, phase_lag: 1.57, lift: 1.0 }
    }
}

/// Which way each hip pushes the torso forward (+x of the torso) while its foot is down.
const FORWARD_SIGN: [f64; 4] = [1.0, 1.0, -1.0, -1.0];
/// Legs on the torso's left (+y): 1 and 2.
const LEFT: [bool; 4] = [true, true, false, false];

impl Gait {
    /// The action at time `t` (seconds) with hip amplitude `forward` and steering `turn`
    /// (action units; positive turns left, counter-clockwise).
    pub fn action(&self, t: f64, forward: f64, turn: f64) -> [f64; 8] {
        let mut a = [0.0; 8];
        for leg in 0..4 {
            let phase =
                2.0 * std::f64::consts::PI * self.frequency * t + if leg % 2 == 0 { 0.0 } else { std::f64::consts::PI };
            // Turning left: the right legs stride longer, the left ones shorter.
            let amplitude = if LEFT[leg] { forward - turn } else { forward + turn };
            a[2 * leg] = (FORWARD_SIGN[leg] * amplitude * phase.sin()).clamp(-1.0, 1.0);
            a[2 * leg + 1] = (-self.lift * (phase + self.phase_lag).cos().max(0.0)).clamp(-1.0, 1.0);
        }
        a
    }
}

/// The waypoint follower's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Follower {
    /// Steering per radian of heading error while walking.
    pub turn_gain: f64,
    /// Largest steering while walking: more makes the trot crab sideways.
    pub max_turn: f64,
    /// Hip amplitude when walking.
    pub forward: f64,
    /// Above this heading error (radians) the ant stops and turns on the spot.
    pub spin_above: f64,
    /// Steering when turning on the spot (about 20 degrees per second at 2 Hz).
    pub spin: f64,
}

impl Default for Follower {
    fn default() -> Self {
        Follower { turn_gain: 0.5, max_turn: 0.1, forward: 0.5, spin_above: 0.3, spin: 0.5 }
    }
}

impl Follower {
    /// (forward, turn) for a torso at `position` heading `yaw` toward `target`. `spinning` is
    /// the direction of a turn on the spot under way (0 when walking): a turn keeps its
    /// direction until it faces the target, else a heading error near pi flips it back and forth.
    pub fn command(&self, position: (f64, f64), yaw: f64, target: (f64, f64), spinning: &mut f64) -> (f64, f64) {
        let bearing = (target.1 - position.1).atan2(target.0 - position.0);
        let error = wrap(bearing - yaw);
        if *spinning != 0.0 && error.abs() > self.spin_above / 2.0 {
            return (0.0, self.spin * *spinning);
        }
        if error.abs() > self.spin_above {
            *spinning = error.signum();
            (0.0, self.spin * *spinning)
        } else {
            *spinning = 0.0;
            (self.forward, (self.turn_gain * error).clamp(-self.max_turn, self.max_turn))
        }
    }
}

/// An angle in (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

/// One expert episode's plan: its reset seed, gait and waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Seed of the episode's reset.
    pub seed: u64,
    /// The gait.
    pub gait: Gait,
    /// The follower.
    pub follower: Follower,
    /// Waypoints after the start, the goal last.
    pub waypoints: Vec<(f64, f64)>,
}

impl Plan {
    /// The plan of demo seed `seed`: gait frequency 1.8-2.2 Hz, each corner waypoint shifted
    /// up to 0.6 m within its corridor.
    pub fn for_seed(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x61_6e74_6d61_7a65);
        let gait = Gait { frequency: rng.gen_range(1.8..2.2), ..Gait::default() };
        let mut waypoints: Vec<(f64, f64)> = ROUTE[1..ROUTE.len() - 1]
            .iter()
            .map(|&(x, y)| (x + rng.gen_range(-0.6..0.6), y + rng.gen_range(-0.6..0.6)))
            .collect();
        waypoints.push(GOAL);
        Plan { seed, gait, follower: Follower::default(), waypoints }
    }
}

/// What an expert episode did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpertRun {
    /// Per control step: the observation before it, the action, the reward.
    pub steps: Vec<(Vec<f64>, [f64; 8], f64)>,
    /// The goal was reached.
    pub reached_goal: bool,
}

/// Plays `plan` in `env` until the episode ends.
pub fn run(env: &mut AntMaze, plan: &Plan) -> ExpertRun {
    env.reset(plan.seed);
    let mut steps = Vec::new();
    let mut next = 0;
    let mut spinning = 0.0;
    let dt = PHYSICS_DT as f64 * FRAME_SKIP as f64;
    loop {
        let position = env.position();
        while next + 1 < plan.waypoints.len() {
            let w = plan.waypoints[next];
            if (w.0 - position.0).hypot(w.1 - position.1) < WAYPOINT_RADIUS {
                next += 1;
            } else {
                break;
            }
        }
        let (forward, turn) = plan.follower.command(position, env.yaw(), plan.waypoints[next], &mut spinning);
        // On a 1e-4 grid, so that the CSV's four decimals replay the episode exactly.
        let action = plan.gait.action(env.steps() as f64 * dt, forward, turn).map(round);
        let observation = env.observation().to_vec();
        let s = env.step(&Action::Continuous(action.to_vec())).expect("the gait's actions are in [-1, 1]");
        steps.push((observation, action, s.reward));
        if s.done() {
            return ExpertRun { steps, reached_goal: s.reward > 0.0 };
        }
    }
}

/// `n` expert demonstrations (demo `i` plays [`Plan::for_seed`]`(seed * 1000 + i)`), each row
/// every `every`-th control step: columns `t` (the control step), the observation, the
/// action, and `reward` (summed over the steps since the previous row). Fails if one misses
/// the goal.
pub fn demonstrations(n: usize, seed: u64, every: usize) -> Result<Vec<Demonstration>> {
    if every == 0 {
        return Err(Error::parameter("--every", "must be at least 1"));
    }
    let mut columns: Vec<String> = vec!["t".into()];
    columns.extend(super::FEATURES.iter().map(|s| s.to_string()));
    columns.extend((0..8).map(|j| format!("action_{j}")));
    columns.push("reward".into());
    let mut env = AntMaze::new(AntMazeConfig::default());
    (0..n)
        .map(|i| {
            let demo_seed = seed.wrapping_mul(1000).wrapping_add(i as u64);
            let played = run(&mut env, &Plan::for_seed(demo_seed));
            if !played.reached_goal {
                let (x, y) = env.position();
                let steps = played.steps.len();
                return Err(Error::Failed(format!(
                    "the antmaze expert missed the goal on seed {demo_seed}: stopped at ({x:.2}, {y:.2}) after {steps} steps"
                )));
            }
            let mut values = Vec::new();
            let mut reward = 0.0;
            for (t, (obs, action, r)) in played.steps.iter().enumerate() {
                reward += r;
                let last = t + 1 == played.steps.len();
                if t % every == 0 || last {
                    values.push(t as f64);
                    values.extend(obs.iter().map(|v| round(*v)));
                    values.extend(action);
                    values.push(reward);
                    reward = 0.0;
                }
            }
            let source = DemoSource { file: format!("demo_{i:02}.csv").into(), episode: None };
            Ok(Demonstration::new(source, columns.clone(), values))
        })
        .collect()
}

/// Four decimals keep the shipped files small (a millimetre, a tenth of a milliradian).
fn round(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}
