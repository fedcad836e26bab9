//! Replaying recorded actions in a simulator: how a user checks a demonstration, and how two
//! simulators are compared on the same actions.

use super::{Action, Env};
use crate::demo::{DemoSource, Demonstration};
use crate::error::{Error, Result};

/// The trajectory `env` produces from `actions` after `reset(seed)`: columns `t`, the
/// simulator's features (the observation *before* each action), `action` and `reward`, one row
/// per action taken. Replay stops early when the episode ends; the second value is how many
/// actions were left unplayed.
pub fn replay(env: &mut dyn Env, actions: &[usize], seed: u64, source: DemoSource) -> Result<(Demonstration, usize)> {
    env.reset(seed);
    let mut columns = vec!["t".to_owned()];
    columns.extend(env.feature_names().iter().map(|s| s.to_string()));
    columns.extend(["action".to_owned(), "reward".to_owned()]);
    let mut values = Vec::with_capacity(actions.len() * columns.len());
    let mut played = 0;
    for (t, &a) in actions.iter().enumerate() {
        let before = env.observation().to_vec();
        let step = env
            .step(&Action::Discrete(a))
            .map_err(|e| Error::malformed(&source.file, format!("line {}, column \"action\"", t + 2), e.to_string()))?;
        values.push(t as f64);
        values.extend(before);
        values.extend([a as f64, step.reward]);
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
            if a.fract() != 0.0 || a < 0.0 || a > 1e9 {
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
