//! Lost lives during call-and-return: an option that loses a life has failed. Its last
//! transition is terminal with a penalty, the death animation is waited out with no-ops (its
//! frozen frames teach nothing), and the abstract state follows the respawn: every factor whose
//! features are back at the episode's start returns to the factor's start.

use crate::amdp::{AbstractMdp, AbstractState};
use crate::env::{Action, Env, Step};
use crate::error::{Error, Result};

/// Watches the `dying` flag of a simulator's observation.
pub struct LifeWatch {
    dying: Option<usize>,
    start_observation: Vec<f64>,
}

impl LifeWatch {
    /// For an episode that began with `start_observation`; a simulator without a `dying`
    /// feature never loses a life.
    pub fn new(env: &dyn Env, start_observation: &[f64]) -> Self {
        let dying = env.feature_names().iter().position(|n| *n == "dying");
        LifeWatch { dying, start_observation: start_observation.to_vec() }
    }

    /// True when the simulator has lives to lose (a `dying` feature).
    pub fn has_lives(&self) -> bool {
        self.dying.is_some()
    }

    /// True when the step from `before` to `after` began a death.
    pub fn lost(&self, before: &[f64], after: &[f64]) -> bool {
        self.dying.is_some_and(|i| before[i] == 0.0 && after[i] != 0.0)
    }

    /// Steps no-ops until the death animation is over, telling `each` of every step (the
    /// observation before it, the action, the reward); returns the steps taken and, when the
    /// episode ended meanwhile, the step that ended it.
    pub fn wait_out(
        &self,
        env: &mut dyn Env,
        mut each: impl FnMut(&[f64], &Action, f64),
    ) -> Result<(u64, Option<Step>)> {
        let Some(i) = self.dying else { return Ok((0, None)) };
        let (mut steps, noop) = (0, Action::Discrete(0));
        while env.observation()[i] != 0.0 {
            let before = env.observation().to_vec();
            let s = env.step(&noop).map_err(|e| Error::Failed(e.to_string()))?;
            each(&before, &noop, s.reward);
            steps += 1;
            if s.done() {
                return Ok((steps, Some(s)));
            }
        }
        Ok((steps, None))
    }

    /// The abstract state after a respawn at `observation`.
    pub fn respawned(&self, amdp: &AbstractMdp, state: &AbstractState, observation: &[f64]) -> AbstractState {
        let mut back = state.clone();
        for (f, features) in amdp.binding.observation_index.iter().enumerate() {
            if features.iter().all(|&i| observation[i] == self.start_observation[i]) {
                back.0[f] = amdp.start.0[f];
            }
        }
        amdp.next_state(&back, observation)
    }
}
