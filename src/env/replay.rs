//! Replaying recorded actions in a simulator: how a user checks a demonstration, and how two
//! simulators are compared on the same actions.

use super::{Action, ActionSpace, Env};
use crate::demo::{DemoSource, Demonstration};
use crate::error::{Error, Result};

/// The trajectory `env` produces from `actions` after `reset(seed)`: columns `t`, the
/// simulator's features (the observation *before* each action), the action (`action`, or
/// `action_0..` for continuous actions) and `reward`, one row per action taken. Replay stops
/// early when the episode ends; the second value is how many actions were left unplayed.
pub fn replay(env: &mut dyn Env, actions: &[Action], seed: u64, source: DemoSource) -> Result<(Demonstration, usize)> {
    env.reset(seed);
    let columns = step_columns(env);
    let mut values = Vec::with_capacity(actions.len() * columns.len());
    let mut played = 0;
    let where_ = if columns.iter().any(|c| c == "action") { "column \"action\"" } else { "the action_* columns" };
    for (t, a) in actions.iter().enumerate() {
        let before = env.observation().to_vec();
        let step = env
            .step(a)
            .map_err(|e| Error::malformed(&source.file, format!("line {}, {where_}", t + 2), e.to_string()))?;
        values.push(t as f64);
        push_step(&mut values, &before, a, step.reward);
        played += 1;
        if step.done() {
            break;
        }
    }
    Ok((Demonstration::new(source, columns, values), actions.len() - played))
}

/// The `action` column of `demo` as discrete actions; a value that is not a non-negative
/// integer is an error naming the file and line.
pub fn discrete_actions(demo: &Demonstration) -> Result<Vec<usize>> {
    let col = demo
        .column_index("action")
        .ok_or_else(|| Error::malformed(&demo.source.file, "line 1", "no column \"action\" to replay"))?;
    (0..demo.len())
        .map(|t| {
            let a = demo.row(t)[col];
            if a.fract() != 0.0 || !(0.0..=1e9).contains(&a) {
                return Err(Error::malformed(
                    &demo.source.file,
                    format!("line {}, column \"action\"", t + 2),
                    format!("expected an action number, found {a}"),
                ));
            }
            Ok(a as usize)
        })
        .collect()
}

/// The columns of a replayed trajectory: `t`, `env`'s features, the action's, `reward`.
pub fn step_columns(env: &dyn Env) -> Vec<String> {
    let mut columns = vec!["t".to_owned()];
    columns.extend(env.feature_names().iter().map(|s| s.to_string()));
    columns.extend(action_columns(&env.action_space()));
    columns.push("reward".to_owned());
    columns
}

/// Appends one step after its `t`: the observation before it, the action, the reward.
pub fn push_step(values: &mut Vec<f64>, observation: &[f64], action: &Action, reward: f64) {
    values.extend(observation);
    match action {
        Action::Discrete(i) => values.push(*i as f64),
        Action::Continuous(v) => values.extend(v),
    }
    values.push(reward);
}

/// The CSV columns of an action: `action`, or `action_0..action_{dim-1}`.
pub fn action_columns(space: &ActionSpace) -> Vec<String> {
    match space {
        ActionSpace::Discrete(_) => vec!["action".to_owned()],
        ActionSpace::Continuous { dim, .. } => (0..*dim).map(|j| format!("action_{j}")).collect(),
    }
}

/// Checks that `demo` holds every step (its `t` column, if any, never skips): `purpose` (replay,
/// training on its steps) needs each action's next observation. The error names the line.
pub fn every_step(demo: &Demonstration, purpose: &str) -> Result<()> {
    let Some(tc) = demo.column_index("t") else { return Ok(()) };
    match (1..demo.len()).find(|&t| demo.row(t)[tc] != demo.row(t - 1)[tc] + 1.0) {
        Some(t) => Err(Error::malformed(
            &demo.source.file,
            format!("line {}, column \"t\"", t + 2),
            format!("rows skip steps (recorded every k-th step); {purpose} needs every step (hsg demos --every 1)"),
        )),
        None => Ok(()),
    }
}

/// The actions of `demo` for a simulator with action space `space`: the `action` column for a
/// discrete space, `action_0..` for a continuous one. A demonstration recorded every k-th step
/// (its `t` column skips) cannot be replayed: the error names the line.
pub fn recorded_actions(demo: &Demonstration, space: &ActionSpace) -> Result<Vec<Action>> {
    let ActionSpace::Continuous { dim, .. } = space else {
        return Ok(discrete_actions(demo)?.into_iter().map(Action::Discrete).collect());
    };
    let file = &demo.source.file;
    let cols = (0..*dim)
        .map(|j| {
            demo.column_index(&format!("action_{j}"))
                .ok_or_else(|| Error::malformed(file, "line 1", format!("no column \"action_{j}\" to replay")))
        })
        .collect::<Result<Vec<usize>>>()?;
    every_step(demo, "replay")?;
    Ok((0..demo.len()).map(|t| Action::Continuous(cols.iter().map(|&c| demo.row(t)[c]).collect())).collect())
}
