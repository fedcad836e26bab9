//! What the demonstrations chose where: per abstract state, the options the demos' option
//! sequences started there, with counts. Policy reuse copies the most common; Q-learning with
//! [`super::MetaParams::demo_initiation`] lets only those start there.

use std::collections::{BTreeMap, HashMap};

use crate::amdp::{AbstractMdp, AbstractState};

/// Which option the demonstrations chose in each abstract state, with counts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemoChoices {
    choices: HashMap<AbstractState, BTreeMap<usize, u32>>,
}

impl DemoChoices {
    /// Replays every demonstration's option sequence through the abstract states from the start.
    pub fn from_amdp(amdp: &AbstractMdp) -> Self {
        let mut choices: HashMap<AbstractState, BTreeMap<usize, u32>> = HashMap::new();
        for seq in &amdp.demo_options {
            let mut state = amdp.start.clone();
            for id in seq {
                let Some(o) = amdp.options.iter().position(|o| &o.id == id) else { continue };
                *choices.entry(state.clone()).or_default().entry(o).or_default() += 1;
                state.0[amdp.options[o].factor] = Some(amdp.options[o].subgoal);
            }
        }
        DemoChoices { choices }
    }

    /// The options among `allowed` the demonstrations chose in `state` (none where they never were).
    pub fn started(&self, state: &AbstractState, allowed: &[usize]) -> Vec<usize> {
        self.choices
            .get(state)
            .map_or_else(Vec::new, |counts| allowed.iter().copied().filter(|o| counts.contains_key(o)).collect())
    }

    /// The option the demonstrations chose most often in `state` among `allowed` (ties: the
    /// lowest index).
    pub fn most_common(&self, state: &AbstractState, allowed: &[usize]) -> Option<usize> {
        let counts = self.choices.get(state)?;
        allowed
            .iter()
            .filter_map(|o| counts.get(o).map(|&c| (c, *o)))
            .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)))
            .map(|(_, o)| o)
    }
}
