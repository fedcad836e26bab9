//! Probabilistic policy reuse (the paper's second meta-controller): with a probability decayed
//! linearly from 0.9 to 0 over 5M steps ([`PolicyReuseParams`]), copy the option the
//! demonstrations chose in this abstract state ([`super::DemoChoices`]); otherwise, and where the demos
//! never were, the Q-table's epsilon-greedy choice. It learns as [`QLearning`] does.

use std::path::Path;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{CallOutcome, Choice, Decision, MetaController, MetaParams, Phase, QLearning};
use crate::amdp::{AbstractMdp, AbstractState};
use crate::error::Result;

/// Probabilistic policy reuse: copy the demonstrations' choice with probability decaying
/// linearly from `start` to 0 over `decay_steps` primitive steps (paper: 0.9 over 5M steps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyReuseParams {
    /// Probability at step 0.
    pub start: f64,
    /// Steps until the probability reaches 0.
    pub decay_steps: u64,
}

impl Default for PolicyReuseParams {
    fn default() -> Self {
        PolicyReuseParams { start: 0.9, decay_steps: 5_000_000 }
    }
}

impl PolicyReuseParams {
    /// The reuse probability after `step` primitive steps.
    pub fn probability(&self, step: u64) -> f64 {
        if self.decay_steps == 0 {
            return 0.0;
        }
        self.start * (1.0 - step as f64 / self.decay_steps as f64).max(0.0)
    }
}

/// Q-learning that reuses the demonstrations' choices early on.
#[derive(Debug, Clone)]
pub struct PolicyReuse {
    reuse: PolicyReuseParams,
    q: QLearning,
}

impl PolicyReuse {
    /// Reuses the choices of `amdp`'s demonstrations as `reuse` says, learning with `params`.
    pub fn new(reuse: PolicyReuseParams, params: MetaParams, amdp: &AbstractMdp) -> Self {
        PolicyReuse { reuse, q: QLearning::for_amdp(params, amdp) }
    }
}

impl MetaController for PolicyReuse {
    fn choose(&mut self, at: &Decision<'_>, rng: &mut ChaCha8Rng) -> Option<Choice> {
        if at.phase == Phase::Train && rng.gen::<f64>() < self.reuse.probability(at.step) {
            if let Some(o) = self.q.demos().most_common(at.state, at.allowed) {
                return Some(Choice::call(o));
            }
        }
        self.q.choose(at, rng)
    }

    fn call_ended(&mut self, call: &CallOutcome<'_>, rng: &mut ChaCha8Rng) {
        self.q.call_ended(call, rng);
    }

    fn greedy(&self, state: &AbstractState, allowed: &[usize]) -> Option<(usize, Option<f64>)> {
        self.q.greedy(state, allowed)
    }

    fn checkpoint(&self, dir: &Path) -> Result<()> {
        self.q.checkpoint(dir)
    }

    fn restore(&mut self, dir: &Path) -> Result<()> {
        self.q.restore(dir)
    }

    fn save(&self, run_dir: &Path) -> Result<()> {
        self.q.save(run_dir)
    }

    fn load(&mut self, run_dir: &Path) -> Result<()> {
        self.q.load(run_dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_reuse_decays_linearly_from_point_nine_to_zero() {
        let reuse = PolicyReuseParams { start: 0.9, decay_steps: 1000 };
        assert_eq!(reuse.probability(0), 0.9);
        assert!((reuse.probability(250) - 0.675).abs() < 1e-12);
        assert!((reuse.probability(500) - 0.45).abs() < 1e-12);
        assert_eq!(reuse.probability(1000), 0.0);
        assert_eq!(reuse.probability(5000), 0.0);
        assert_eq!(PolicyReuseParams::default().probability(2_500_000), 0.45);
    }
}
