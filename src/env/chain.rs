//! The stochastic decision process of h-DQN's paper (Kulkarni et al. 2016, section 4.1): the
//! smallest task on which that baseline is known to learn, and where its implementation here is
//! checked (configs/chain-hdqn.toml, tests/hdqn_chain.rs).
//!
//! Six states in a row; an episode starts in the second. `LEFT` moves one state left; `RIGHT`
//! one state right with probability 1/2 (else one left), and stays in the sixth. The episode
//! ends on entering the first state and pays 1 if the sixth was visited on the way, 1/100
//! otherwise. The observation is the state alone, so a flat learner cannot tell the way out
//! from the way back; h-DQN's meta-controller can, by choosing the sixth state as its goal and
//! then the first. Pressing `RIGHT` until the sixth state is reached (a fair walk from one
//! state out, five to go) succeeds in 1 episode of 5, the best any policy does; random actions
//! in 1 of about 121.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Action, ActionSpace, Env, Frame, InvalidAction, ObservationSpace, Step};
use crate::demo::{DemoSource, Demonstration};

/// The simulator's name (`--env chain`).
pub const NAME: &str = "chain";
/// States, numbered 1 to 6.
pub const STATES: usize = 6;
/// The state an episode starts in.
pub const START: usize = 2;
/// What the episode pays when the sixth state was visited.
pub const VISITED_REWARD: f64 = 1.0;
/// What it pays otherwise.
pub const UNVISITED_REWARD: f64 = 0.01;
/// Steps before an episode is truncated (the paper's episodes end only in the first state; a
/// policy that stays in the sixth would never end).
pub const MAX_STEPS: usize = 200;
const LEFT: usize = 0;
const RIGHT: usize = 1;
const CELL: usize = 16;

/// The chain's state: where the agent is, whether it has visited the sixth state, and the
/// episode's random draws.
#[derive(Debug, Clone)]
pub struct Chain {
    state: usize,
    visited: bool,
    steps: usize,
    rng: ChaCha8Rng,
    observation: [f64; 1],
}

impl Default for Chain {
    fn default() -> Self {
        Chain::new()
    }
}

impl Chain {
    /// A chain at the start of an episode of seed 0.
    pub fn new() -> Self {
        let mut chain =
            Chain { state: START, visited: false, steps: 0, rng: ChaCha8Rng::seed_from_u64(0), observation: [0.0] };
        chain.reset(0);
        chain
    }
}

impl Env for Chain {
    fn feature_names(&self) -> &'static [&'static str] {
        &["state"]
    }

    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace { names: self.feature_names(), low: vec![1.0], high: vec![STATES as f64] }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(vec!["LEFT", "RIGHT"])
    }

    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.state = START;
        self.visited = false;
        self.steps = 0;
        self.observation = [START as f64];
    }

    fn step(&mut self, action: &Action) -> Result<Step, InvalidAction> {
        let space = self.action_space();
        let a = match action {
            Action::Discrete(a) if space.contains(action) => *a,
            _ => return Err(InvalidAction { action: action.clone(), space }),
        };
        let right = a == RIGHT && self.rng.gen_bool(0.5);
        self.state = if right { (self.state + 1).min(STATES) } else { self.state.saturating_sub(1).max(1) };
        self.visited |= self.state == STATES;
        self.steps += 1;
        self.observation = [self.state as f64];
        let terminated = self.state == 1;
        let reward = match (terminated, self.visited) {
            (true, true) => VISITED_REWARD,
            (true, false) => UNVISITED_REWARD,
            (false, _) => 0.0,
        };
        Ok(Step { reward, terminated, truncated: !terminated && self.steps >= MAX_STEPS })
    }

    fn observation(&self) -> &[f64] {
        &self.observation
    }

    /// Six cells in a row: the agent's white, the sixth green once visited, the others grey.
    fn render(&self) -> Frame {
        let (width, height) = (STATES * CELL, CELL);
        let mut rgb = vec![0u8; width * height * 3];
        for y in 0..height {
            for x in 0..width {
                let cell = x / CELL + 1;
                let edge = x % CELL == 0 || y == 0 || y == height - 1;
                let colour = match cell {
                    _ if edge => [40, 40, 40],
                    c if c == self.state => [255, 255, 255],
                    c if c == STATES && self.visited => [60, 180, 75],
                    _ => [128, 128, 128],
                };
                rgb[(y * width + x) * 3..][..3].copy_from_slice(&colour);
            }
        }
        Frame { width, height, rgb }
    }

    fn is_success(&self, step: &Step) -> bool {
        step.terminated && step.reward == VISITED_REWARD
    }

    /// Never: every episode ends in the first state, and one that did not visit the sixth is
    /// paid less, not lost (h-DQN's controller is paid for reaching its goal only, as in their
    /// paper; a failure reward there taught the first state's controller to press RIGHT).
    fn is_failure(&self, _step: &Step) -> bool {
        false
    }
}

/// `n` demonstrations of the best policy that succeeded: `RIGHT` until the sixth state, then
/// `LEFT` home. Episodes whose walk out fell back to the first state (4 in 5) are not kept; the
/// k-th kept is the first success from episode seed `seed * 1000 + k` on.
pub fn demonstrations(n: usize, seed: u64) -> crate::Result<Vec<Demonstration>> {
    let mut chain = Chain::new();
    let mut demos = Vec::with_capacity(n);
    let mut episode_seed = seed.wrapping_mul(1000);
    while demos.len() < n {
        chain.reset(episode_seed);
        let mut actions = Vec::new();
        loop {
            let action = Action::Discrete(if chain.visited { LEFT } else { RIGHT });
            let step = chain.step(&action).expect("LEFT and RIGHT are the chain's actions");
            actions.push(action);
            if step.done() {
                break;
            }
        }
        if chain.visited {
            let source = DemoSource { file: format!("demo_{:02}.csv", demos.len()).into(), episode: None };
            demos.push(super::replay(&mut chain, &actions, episode_seed, source)?.0);
        }
        episode_seed = episode_seed.wrapping_add(1);
    }
    Ok(demos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's process: LEFT always moves left, RIGHT half the time, the sixth state holds,
    /// and the first ends the episode paying for the visit or not.
    #[test]
    fn the_chain_moves_and_pays_as_kulkarni_et_al_describe() {
        let mut chain = Chain::new();
        let (mut rights, mut tries) = (0, 0);
        for seed in 0..400 {
            chain.reset(seed);
            let step = chain.step(&Action::Discrete(RIGHT)).unwrap();
            tries += 1;
            if chain.observation()[0] == 3.0 {
                rights += 1;
            } else {
                assert_eq!(chain.observation()[0], 1.0);
                assert!(step.terminated && step.reward == UNVISITED_REWARD && !chain.is_success(&step));
            }
        }
        assert!((160..240).contains(&rights), "RIGHT moved right {rights} times in {tries}");
        chain.reset(7);
        let step = chain.step(&Action::Discrete(LEFT)).unwrap();
        assert!(step.terminated && step.reward == UNVISITED_REWARD);
        assert!(chain.step(&Action::Discrete(2)).is_err(), "two actions only");
        // Out to the sixth state and back: paid 1.
        let demo = &demonstrations(1, 3).unwrap()[0];
        let state = demo.column_index("state").unwrap();
        let reward = demo.column_index("reward").unwrap();
        let last = demo.row(demo.len() - 1);
        assert_eq!(last[reward], VISITED_REWARD);
        assert!((0..demo.len()).any(|t| demo.row(t)[state] == STATES as f64));
    }

    /// Pressing RIGHT until the sixth state succeeds in about 1 episode of 5 (the best policy),
    /// random actions in about 1 of 121: what a learning test must beat.
    #[test]
    fn going_right_succeeds_in_a_fifth_of_episodes_and_random_actions_almost_never() {
        let success = |policy: &dyn Fn(&Chain, &mut ChaCha8Rng) -> usize| {
            let (mut chain, mut rng) = (Chain::new(), ChaCha8Rng::seed_from_u64(1));
            (0..4000u64)
                .filter(|&seed| {
                    chain.reset(seed);
                    loop {
                        let step = chain.step(&Action::Discrete(policy(&chain, &mut rng))).unwrap();
                        if step.done() {
                            return chain.is_success(&step);
                        }
                    }
                })
                .count() as f64
                / 4000.0
        };
        let right = success(&|c, _| if c.visited { LEFT } else { RIGHT });
        let random = success(&|_, rng| rng.gen_range(0..2));
        assert!((0.17..0.23).contains(&right), "going right: {right}");
        assert!(random < 0.02, "random: {random}");
    }
}
