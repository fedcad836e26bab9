//! The greedy route of a trained run, for seeing why it fails without reading CSVs: from the
//! start, the option the meta-controller picks greedily in each abstract state, its value, and
//! how that option's calls from that state ended in training (options.csv) and in eval; then
//! the state its subgoal leads to, until the route ends or comes back.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::records::{OptionCallRow, OptionEnd, OptionRecord};
use crate::agent::meta::MetaController;
use crate::amdp::AbstractMdp;

/// One abstract state of the greedy route.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteStep {
    /// The abstract state ([`AbstractMdp::state_name`]).
    pub state: String,
    /// The option the meta-controller picks there.
    pub option: String,
    /// Its value there (the Q-table's; none for the fixed sequence).
    pub value: Option<f64>,
    /// How the option's calls from this state ended in training, by end (as options.csv names
    /// them).
    pub training: BTreeMap<&'static str, usize>,
    /// The same in eval.
    pub eval: BTreeMap<&'static str, usize>,
}

/// The greedy route of `meta` over `amdp`, with the training calls of options.csv and the
/// eval's calls; empty for a meta-controller that does not choose by abstract state (h-DQN).
pub fn greedy_route(
    amdp: &AbstractMdp,
    meta: &dyn MetaController,
    training: &[OptionCallRow],
    eval: &[OptionRecord],
) -> Vec<RouteStep> {
    let mut route = Vec::new();
    let mut state = amdp.start.clone();
    let mut seen = BTreeSet::new();
    while seen.insert(state.0.clone()) {
        let Some((o, value)) = meta.greedy(&state, &amdp.allowed(&state)) else { break };
        let option = &amdp.options[o];
        let name = amdp.state_name(&state);
        let count = |ends: &mut dyn Iterator<Item = OptionEnd>| {
            let mut counted: BTreeMap<&'static str, usize> = OptionEnd::ALL.iter().map(|e| (e.name(), 0)).collect();
            for end in ends {
                *counted.entry(end.name()).or_insert(0) += 1;
            }
            counted
        };
        let training = count(
            &mut training.iter().filter(|c| c.state == name && c.option == option.id && !c.acting_only).map(|c| c.end),
        );
        let eval =
            count(&mut eval.iter().filter(|c| c.state == state && c.option == o && !c.acting_only).map(|c| c.end));
        route.push(RouteStep { state: name, option: option.id.clone(), value, training, eval });
        state.0[option.factor] = Some(option.subgoal);
    }
    route
}

/// The route as lines of text: per state, the option and its value, and how its calls ended in
/// training and in eval.
pub fn route_text(route: &[RouteStep]) -> String {
    let ends = |counts: &BTreeMap<&'static str, usize>| {
        let get = |e: OptionEnd| counts.get(e.name()).copied().unwrap_or(0);
        let total: usize = counts.values().sum();
        if total == 0 {
            return "no calls".to_owned();
        }
        let (reached, timed_out, lost) = (get(OptionEnd::Reached), get(OptionEnd::TimedOut), get(OptionEnd::LostLife));
        format!(
            "{total} calls, {:.0}% reached, {timed_out} timed out, {lost} lost a life, {} other",
            100.0 * reached as f64 / total as f64,
            total - reached - timed_out - lost
        )
    };
    let width = route.iter().map(|s| s.state.len()).max().unwrap_or(0);
    route
        .iter()
        .map(|step| {
            let value = step.value.map_or_else(String::new, |v| format!(" (value {v:.1})"));
            format!(
                "  {:<width$} -> {}{value}\n  {:<width$}    training: {}; eval: {}\n",
                step.state,
                step.option,
                "",
                ends(&step.training),
                ends(&step.eval)
            )
        })
        .collect()
}
