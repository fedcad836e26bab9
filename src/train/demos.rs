//! The demonstrations as experience for the options, or for the flat learner (config `demos`,
//! used with `[dqn] demo_fraction`), and as (observation, action) pairs for behaviour cloning
//! of PPO options (`[ppo] bc_epochs`).
//!
//! Each demonstration is cut where it reaches a subgoal, exactly as experience sharing cuts the
//! agent's own steps: the steps since the previous subgoal become experiences of every option
//! whose subgoal the last step reached, with that option's intrinsic reward, done on the last
//! step. The transitions come from the CSV rows themselves (the observation before each action
//! and the next row's), so no simulator seed has to match; a demo's last step, which has no next
//! row, counts where it paid and entered a goal region (the door it opens: `goal_entered`). An option that is rarely run to
//! success (the door, reached from the respawn point after a jump over a fatal gap) otherwise
//! hardly ever sees its subgoal; with them every minibatch can hold a few steps that do.

use std::path::{Path, PathBuf};

use crate::agent::replay::{Experience, SharedSegment};
use crate::amdp::AbstractMdp;
use crate::demo::Demonstration;
use crate::env::room::actions::{ActionSet, ATARI_ACTIONS};
use crate::env::{Env, Simulator};
use crate::error::{Error, Result};

/// The CSV files of the `demos` folder, sorted by name.
pub fn demo_files(config: &Path, folder: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(folder)
        .map_err(|e| Error::malformed(config, "demos", format!("cannot read the folder {}: {e}", folder.display())))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::malformed(config, "demos", format!("no .csv files in {}", folder.display())));
    }
    Ok(files)
}

/// A demonstration as the simulator sees it: each row's observation (the simulator's features,
/// in its order) and each action as an index of the room's action set.
struct DemoSteps {
    observations: Vec<Vec<f64>>,
    actions: Vec<usize>,
}

/// The steps of `demo`, whose `action` column holds Atari action numbers, taken as indices of
/// the room's configured action set `actions`. A missing feature column, a skipped step, or an
/// action the set lacks is an error naming the file and line (such an action would mean nothing
/// to the learner, or lie outside its network's outputs).
fn demo_steps(demo: &Demonstration, env: &dyn Env, actions: ActionSet) -> Result<DemoSteps> {
    let file = &demo.source.file;
    let columns = env
        .feature_names()
        .iter()
        .map(|name| {
            demo.column_index(name).ok_or_else(|| {
                Error::malformed(
                    file,
                    "line 1",
                    format!("no column \"{name}\": training on demonstrations needs every feature of the simulator"),
                )
            })
        })
        .collect::<Result<Vec<usize>>>()?;
    let indices = crate::env::discrete_actions(demo)?
        .iter()
        .enumerate()
        .map(|(t, &a)| {
            actions.index_of(a).ok_or_else(|| {
                let name = ATARI_ACTIONS.get(a).copied().unwrap_or("no Atari action");
                Error::malformed(
                    file,
                    format!("line {}, column \"action\"", t + 2),
                    format!(
                        "action {a} ({name}) is not in the room's action set ({}: {})",
                        serde_json::to_string(&actions).unwrap_or_default(),
                        actions.names().join(", ")
                    ),
                )
            })
        })
        .collect::<Result<Vec<usize>>>()?;
    crate::env::every_step(demo, "training on demonstrations")?;
    let observations = (0..demo.len()).map(|t| columns.iter().map(|&c| demo.row(t)[c]).collect()).collect();
    Ok(DemoSteps { observations, actions: indices })
}

/// Demonstrated (observation, action) pairs, for behaviour cloning of continuous-action options.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ActionPairs {
    /// Observations, the simulator's features in its order.
    pub observations: Vec<Vec<f64>>,
    /// The action taken at each (`action_0..`).
    pub actions: Vec<Vec<f64>>,
}

/// Every row of `demo` as an (observation, action) pair; rows may skip steps (`--every 5`).
fn demo_pairs(demo: &Demonstration, env: &dyn Env) -> Result<ActionPairs> {
    let file = &demo.source.file;
    let missing = |name: &str| {
        Error::malformed(
            file,
            "line 1",
            format!("no column \"{name}\": behaviour cloning needs every feature and action column"),
        )
    };
    let find = |name: &str| demo.column_index(name).ok_or_else(|| missing(name));
    let features = env.feature_names().iter().map(|n| find(n)).collect::<Result<Vec<usize>>>()?;
    let actions =
        crate::env::action_columns(&env.action_space()).iter().map(|n| find(n)).collect::<Result<Vec<usize>>>()?;
    let pick = |columns: &[usize], t: usize| columns.iter().map(|&c| demo.row(t)[c]).collect::<Vec<f64>>();
    Ok(ActionPairs {
        observations: (0..demo.len()).map(|t| pick(&features, t)).collect(),
        actions: (0..demo.len()).map(|t| pick(&actions, t)).collect(),
    })
}

/// Per option, the pairs of the demos' pieces that led to its subgoal: each demo cut where it
/// reaches a subgoal, as [`option_experiences`] cuts it; the rows after the last subgoal belong
/// to no option.
pub fn option_action_pairs(demos: &[Demonstration], amdp: &AbstractMdp, env: &dyn Env) -> Result<Vec<ActionPairs>> {
    let mut out = vec![ActionPairs::default(); amdp.options.len()];
    for demo in demos {
        let pairs = demo_pairs(demo, env)?;
        let mut start = 0;
        for t in 0..demo.len().saturating_sub(1) {
            let reached = amdp.newly_reached(&pairs.observations[t], &pairs.observations[t + 1]);
            for &o in &reached {
                out[o].observations.extend_from_slice(&pairs.observations[start..=t]);
                out[o].actions.extend_from_slice(&pairs.actions[start..=t]);
            }
            if !reached.is_empty() {
                start = t + 1;
            }
        }
    }
    Ok(out)
}

/// The flat agent's pairs: every row of every demo.
pub fn flat_action_pairs(demos: &[Demonstration], env: &dyn Env) -> Result<ActionPairs> {
    let mut out = ActionPairs::default();
    for demo in demos {
        let pairs = demo_pairs(demo, env)?;
        out.observations.extend(pairs.observations);
        out.actions.extend(pairs.actions);
    }
    Ok(out)
}

/// Per option (in the amdp's order), its experiences from `demos` (see `demo_steps` for
/// what the CSVs must hold).
pub fn option_experiences(
    demos: &[Demonstration],
    amdp: &AbstractMdp,
    env: &dyn Env,
    actions: ActionSet,
) -> Result<Vec<Vec<Experience>>> {
    let mut out = vec![Vec::new(); amdp.options.len()];
    for demo in demos {
        let steps = demo_steps(demo, env, actions)?;
        let mut segment = SharedSegment::default();
        let last = demo.len().saturating_sub(1);
        for t in 0..demo.len() {
            let before = &steps.observations[t];
            let after = if t < last {
                steps.observations[t + 1].clone()
            } else {
                match goal_entered(demo, before, amdp, env) {
                    Some(after) => after,
                    None => break,
                }
            };
            segment.record(before, steps.actions[t], &after);
            let reached = amdp.newly_reached(before, &after);
            if !reached.is_empty() {
                segment.share_with(
                    &reached,
                    |o, e| out[o].push(e),
                    |o, b, a| amdp.options[o].intrinsic_reward(amdp, b, a),
                );
            }
        }
    }
    Ok(out)
}

/// Where a demo's last step, which paid (its `reward` is positive) and ended it, took the agent,
/// when that is into a goal region that an option targets (the door the demo opens): the CSV
/// holds no row after it, so the position is taken on the region's edge, on the way from the
/// last row toward its centre (the room: 128.5 where the agent stands at 129). Without it the
/// door's option, whose subgoal is the door itself, had no demo segment ending on it. `None`
/// when the step did not pay, or no goal option's target lies within twice its region's radius
/// of the last row.
fn goal_entered(demo: &Demonstration, last: &[f64], amdp: &AbstractMdp, env: &dyn Env) -> Option<Vec<f64>> {
    let reward = demo.column_index("reward").map(|c| demo.row(demo.len() - 1)[c])?;
    if reward <= 0.0 {
        return None;
    }
    let names = env.feature_names();
    let goals = env.goal_regions();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for option in &amdp.options {
        let index = &amdp.binding.observation_index[option.factor];
        let features: Vec<&str> = index.iter().map(|&i| names[i]).collect();
        let Some(goal) = goals.iter().find(|g| g.features == features.as_slice() && g.center == option.target) else {
            continue;
        };
        let offset: Vec<f64> = index.iter().zip(&goal.center).map(|(&i, c)| last[i] - c).collect();
        let distance = offset.iter().map(|d| d * d).sum::<f64>().sqrt();
        if distance > 2.0 * goal.radius || best.as_ref().is_some_and(|(d, _)| *d <= distance) {
            continue;
        }
        let scale = if distance > 0.0 { goal.radius * (1.0 - 1e-6) / distance } else { 0.0 };
        let mut after = last.to_vec();
        for ((&i, c), d) in index.iter().zip(&goal.center).zip(&offset) {
            after[i] = c + d * scale.min(1.0);
        }
        best = Some((distance, after));
    }
    best.map(|(_, after)| after)
}

/// The flat learner's experiences from `demos` (DQfD, Hester et al. 2018: the demonstrations
/// kept in the replay for the whole run) in `simulator`: every step with its extrinsic reward as
/// the flat learner's own is paid ([`super::flat_learner_reward`]: its sign in the room and the
/// game); a lost life ends a transition, and a demo's last step, whose next row the CSV does not
/// hold, is terminal (the episode ended there: a door).
pub fn flat_experiences(
    demos: &[Demonstration],
    env: &dyn Env,
    simulator: Simulator,
    actions: ActionSet,
) -> Result<Vec<Experience>> {
    let lives = env.feature_names().iter().position(|n| *n == "lives");
    let mut out = Vec::new();
    for demo in demos {
        let steps = demo_steps(demo, env, actions)?;
        let reward = demo.column_index("reward").ok_or_else(|| {
            Error::malformed(
                &demo.source.file,
                "line 1",
                "no column \"reward\": a flat learner learns from the demos' rewards",
            )
        })?;
        for t in 0..demo.len() {
            let last = t + 1 == demo.len();
            let observation = steps.observations[t].clone();
            let next_observation = if last { observation.clone() } else { steps.observations[t + 1].clone() };
            let lost = lives.is_some_and(|l| next_observation[l] < observation[l]);
            out.push(Experience {
                action: steps.actions[t],
                reward: super::flat_learner_reward(simulator, demo.row(t)[reward]),
                done: last || lost,
                observation,
                next_observation,
            });
        }
    }
    Ok(out)
}
